"""``rotorcosim validation-doc`` — regenerate docs/VALIDATION.md from the seed reproductions."""

from __future__ import annotations

from pathlib import Path

from orchestrator.validation_doc import generate


def register(sub):
    p = sub.add_parser("validation-doc", help="regenerate docs/VALIDATION.md from every example's reproduce.toml")
    p.add_argument("--examples", default="examples", help="folder holding the example folders [examples]")
    p.add_argument("--notes", default="docs/validation_notes", help="hand-written notes per example")
    p.add_argument("--out", default="docs/VALIDATION.md", help="output file [docs/VALIDATION.md]")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    text = generate(args.examples, notes_root=args.notes)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return {"written": str(args.out), "summary": f"wrote {args.out}"}
