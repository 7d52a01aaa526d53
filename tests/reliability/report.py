"""Render the reliability suite's case records into docs/reliability.md (between the CASES markers).

Usage::

    ROTORCOSIM_RELIABILITY_SUMMARY=/tmp/rel.json .venv/bin/python -m pytest tests/reliability -q
    .venv/bin/python tests/reliability/report.py /tmp/rel.json docs/reliability.md

Counts are those of the records the suite wrote, never typed by hand.
"""

from __future__ import annotations

import json
import sys
from collections import Counter
from pathlib import Path

BEGIN, END = "<!-- CASES BEGIN (tests/reliability/report.py) -->", "<!-- CASES END -->"


def render(cases: list[dict]) -> str:
    total = len(cases)
    clear = sum(c["clear_error"] for c in cases)
    isolated = sum(c["isolated"] for c in cases)
    kept = [c for c in cases if c["rows_kept"] is not None]
    by_cat = Counter(c["category"] for c in cases)
    lines = [
        BEGIN,
        f"**{total} cases tried, {clear} with a clear outcome (a one-line error without traceback naming what "
        f"is wrong, or the documented exit status), {isolated} of them crashes, hangs or signals of a run in a "
        f"child process (--isolate or a Dask worker); every finished row kept in "
        f"{sum(c['rows_kept'] for c in kept)} of the {len(kept)} runs that wrote results.**",
        "",
        "| category | cases | clear outcome | in a child process | finished rows kept |",
        "|---|---|---|---|---|",
    ]
    for cat in sorted(by_cat):
        cs = [c for c in cases if c["category"] == cat]
        k = [c for c in cs if c["rows_kept"] is not None]
        rows = f"{sum(c['rows_kept'] for c in k)} / {len(k)}" if k else "-"
        lines.append(f"| {cat} | {len(cs)} | {sum(c['clear_error'] for c in cs)} | {sum(c['isolated'] for c in cs)} "
                     f"| {rows} |")
    lines += ["", "<details><summary>every case and its message</summary>", "",
              "| category | case | message |", "|---|---|---|"]
    for c in cases:
        msg = c["message"].replace("|", "\\|").replace("\n", " ")
        lines.append(f"| {c['category']} | {c['case'].replace('|', '/')} | `{msg}` |" if msg else
                     f"| {c['category']} | {c['case']} | |")
    lines += ["", "</details>", END]
    return "\n".join(lines)


def main(summary: str, doc: str) -> None:
    cases = json.loads(Path(summary).read_text(encoding="utf-8"))
    text = Path(doc).read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    Path(doc).write_text(head + render(cases) + tail, encoding="utf-8")


if __name__ == "__main__":
    main(*sys.argv[1:3])
