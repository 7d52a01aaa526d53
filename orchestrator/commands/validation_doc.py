"""``rotorcosim validation-doc`` — regenerate docs/VALIDATION.md from the seed reproductions."""

from __future__ import annotations

from pathlib import Path

from fmus.errors import DefinitionError
from orchestrator.validation_doc import generate, parse_previous


def register(sub):
    p = sub.add_parser("validation-doc", help="regenerate docs/VALIDATION.md from every example's reproduce.toml")
    p.add_argument("--examples", default="examples", help="folder holding the example folders [examples]")
    p.add_argument("--notes", default="docs/validation_notes", help="hand-written notes per example")
    p.add_argument("--out", default="docs/VALIDATION.md", help="output file [docs/VALIDATION.md]")
    p.add_argument("--previous", metavar="OLD.md", default=None,
                   help="an earlier VALIDATION.md: adds a 'before' column (its value for the same row)")
    p.add_argument("--results", metavar="DIR", default=None,
                   help="folder of saved reproductions <example>.json (rotorcosim reproduce EXAMPLE --json) to "
                   "render instead of running them")
    p.set_defaults(func=run)
    return p


def run(args) -> dict:
    previous = None
    if args.previous:
        path = Path(args.previous)
        if not path.is_file():
            raise DefinitionError(path, None, "previous document not found")
        previous = parse_previous(path.read_text(), file=path)
    if args.results and not Path(args.results).is_dir():
        raise DefinitionError(args.results, None, "results folder not found")
    text = generate(args.examples, notes_root=args.notes, previous=previous, results_root=args.results)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return {"written": str(args.out), "summary": f"wrote {args.out}"}
