"""Seed reproduction: run what an example's ``reproduce.toml`` declares and tabulate seed vs model.

``reproduce.toml`` format::

    example = "hmbtr"
    title = "HMBTR test rig (thesis)"

    [[runs]]
    id = "appendix_b"            # unique within the file
    runner = "modes"             # a runner registered in orchestrator.runners
    args = { rotor = "rotor.toml", speed_rpm = 0.0 }

    [[runs.rows]]
    quantity = "first bending mode"
    source = "Table 6"
    seed = 112.0                 # the seed's number (or a string such as "beyond zone B")
    unit = "Hz"
    key = "flexible_frequencies_hz.0"   # dotted path into the runner's result; integers index lists
    note = "..."                 # optional: the interpretation behind the number
    previous = "..."             # optional: the quantity this row had in the previous VALIDATION.md

The result is ``{"example", "title", "rows": [{"quantity", "source", "seed", "model", "unit",
"deviation_pct", "note"}]}``; ``deviation_pct`` is ``100 (model - seed) / seed`` for numeric pairs.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from fmus.errors import DefinitionError
from orchestrator.runners import get_runner

REQUIRED_ROW_FIELDS = ("quantity", "source", "seed", "unit", "key")


@dataclass(frozen=True)
class ReproductionTable:
    """The side-by-side table of one example."""

    example: str
    title: str
    rows: list[dict]

    def to_dict(self) -> dict:
        return {"example": self.example, "title": self.title, "rows": self.rows}


def _select(result, key: str, file: Path, field: str):
    value = result
    for part in key.split("."):
        try:
            value = value[int(part)] if isinstance(value, (list, tuple)) else value[part]
        except (KeyError, IndexError, ValueError, TypeError):
            raise DefinitionError(file, field, f"key {key!r} not in the runner's result "
                                  f"(has: {sorted(result) if isinstance(result, dict) else type(result)})") from None
    return value


def _deviation(seed, model):
    if isinstance(seed, (int, float)) and isinstance(model, (int, float)) and seed != 0:
        if math.isfinite(model):
            return 100.0 * (model - seed) / abs(seed)
    return None


def reproduce(example_dir: str | Path, *, only: list[str] | None = None) -> ReproductionTable:
    """Run the reproduction declared in ``example_dir/reproduce.toml``.

    Parameters
    ----------
    example_dir : path
        An example folder holding ``reproduce.toml``.
    only : list of str, optional
        Run ids to run; all when omitted.
    """
    example_dir = Path(example_dir)
    file = example_dir / "reproduce.toml"
    if not file.is_file():
        raise DefinitionError(file, None, "no reproduce.toml in this example folder")
    with open(file, "rb") as fh:
        try:
            spec = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise DefinitionError(file, None, f"invalid TOML: {exc}") from None
    rows: list[dict] = []
    for i, run in enumerate(spec.get("runs", [])):
        where = f"runs[{i}]"
        for name in ("id", "runner"):
            if name not in run:
                raise DefinitionError(file, f"{where}.{name}", "missing required field")
        if only and run["id"] not in only:
            continue
        try:
            fn = get_runner(run["runner"])
        except KeyError:
            raise DefinitionError(file, f"{where}.runner", f"unknown runner {run['runner']!r}") from None
        result = fn(example_dir, **run.get("args", {}))
        for j, row in enumerate(run.get("rows", [])):
            rwhere = f"{where}.rows[{j}]"
            for name in REQUIRED_ROW_FIELDS:
                if name not in row:
                    raise DefinitionError(file, f"{rwhere}.{name}", "missing required field")
            model = _select(result, row["key"], file, f"{rwhere}.key")
            if hasattr(model, "item"):
                model = model.item()
            note = row.get("note", "")
            extra = result.get("notes", {}).get(row["key"]) if isinstance(result, dict) else None
            rows.append({
                "quantity": row["quantity"],
                "source": row["source"],
                "seed": row["seed"],
                "model": model,
                "unit": row["unit"],
                "deviation_pct": _deviation(row["seed"], model),
                "note": "; ".join(s for s in (note.rstrip(".") if extra else note, extra) if s),
                "run": run["id"],
                **({"previous": row["previous"]} if "previous" in row else {}),
            })
    return ReproductionTable(spec.get("example", example_dir.name), spec.get("title", ""), rows)
