"""``rotorcosim reproduce EXAMPLE_DIR`` — the seed table beside the model's numbers."""

from __future__ import annotations

from orchestrator.reproduce import reproduce


def register(sub):
    p = sub.add_parser("reproduce", help="run an example's seed reproduction and print seed vs model")
    p.add_argument("example_dir", help="example folder holding reproduce.toml")
    p.add_argument("--only", action="append", metavar="RUN_ID", help="run only this run id (repeatable)")
    p.set_defaults(func=run)
    return p


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def run(args) -> dict:
    table = reproduce(args.example_dir, only=args.only).to_dict()
    lines = [f"{table['example']}: {table['title']}"]
    for r in table["rows"]:
        dev = "" if r["deviation_pct"] is None else f" ({r['deviation_pct']:+.1f} %)"
        lines.append(f"  {r['quantity']:<45} seed {_fmt(r['seed']):>10}  model {_fmt(r['model']):>10} "
                     f"{r['unit']}{dev}  [{r['source']}]")
    table["summary"] = "\n".join(lines)
    return table
