"""``rotorcosim build-fmus``: build every subsystem FMU (and rotor FMUs) into a build folder."""

from __future__ import annotations

import warnings
from pathlib import Path


def register(sub):
    p = sub.add_parser(
        "build-fmus",
        help="build every subsystem FMU into a build folder",
        description="Build the FMI 2.0 co-simulation FMUs (pythonfmu) of every fmus/<kind>/slave.py, "
        "one rotor FMU per --rotor definition (and examples/hmbtr/rotor.toml as "
        "hmbtr_rotor when it exists).",
    )
    p.add_argument("--out", default="build/fmus", help="output folder (default build/fmus)")
    p.add_argument("--examples", default="examples",
                   help="copy the FMUs each example's SSD references into its resources/ (default examples; "
                   "'' to skip)")
    p.add_argument(
        "--rotor",
        action="append",
        default=[],
        metavar="ROTOR.toml",
        help="rotor definition to build a rotor FMU from (repeatable)",
    )
    p.add_argument(
        "--name",
        action="append",
        default=[],
        metavar="NAME",
        help="FMU name for the matching --rotor (default <folder>_rotor)",
    )
    p.add_argument(
        "--ssp",
        action="append",
        default=[],
        metavar="SYSTEM",
        help="an SSD, .ssv or system folder whose controller laws and sample periods the native controller "
        "FMU must hold besides the examples' (repeatable; the pythonfmu controller designs any law at run time)",
    )
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--native", dest="python", action="store_false",
                      help="(default) build the native (C, no Python needed) variant of every kind that has "
                      "one (fmus/native; pythonfmu for the others and for rotors on a rotating base)")
    kind.add_argument("--python", dest="python", action="store_true",
                      help="build every FMU with pythonfmu (the host then needs Python; docs/fmus.md)")
    # Both flags share one destination: without an explicit default argparse takes --native's (True).
    p.set_defaults(func=run, python=False)
    return p


def run(args) -> dict:
    from fmus.build import build_all
    from fmus.errors import DefinitionError

    if len(args.name) > len(args.rotor):
        raise DefinitionError(None, "--name", "each --name needs a --rotor")
    names = args.name + [None] * (len(args.rotor) - len(args.name))
    rotors = [(Path(r), n) for r, n in zip(args.rotor, names, strict=True)]
    if args.ssp and args.python:
        raise DefinitionError(None, "--ssp", "is for the native controller (the pythonfmu one designs any law "
                              "at run time): drop --python or --ssp")
    ssp_files = [f for s in args.ssp for f in _ssp_files(Path(s))]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        paths = build_all(Path(args.out), rotors=rotors, native=not args.python, controller_ssp=ssp_files)
    skipped = [str(w.message) for w in caught]
    installed = []
    if args.examples and Path(args.examples).is_dir():
        from orchestrator.examples import install_fmus

        installed = [str(p) for p in install_fmus(Path(args.out), Path(args.examples), native=not args.python)]
    lines = [str(p) for p in paths] + [f"warning: {s}" for s in skipped]
    if installed:
        lines.append(f"installed {len(installed)} FMU copies into the examples' resources/ folders")
    return {"fmus": [str(p) for p in paths], "skipped": skipped, "installed": installed,
            "summary": "\n".join(lines)}


def _ssp_files(path: Path) -> list[Path]:
    """The SSDs and .ssv files an ``--ssp`` argument names: the file itself, or those of a folder."""
    from fmus.errors import DefinitionError

    if path.is_dir():
        files = sorted(path.glob("*.ssd")) + sorted(path.glob("*.ssv"))
        if not files:
            raise DefinitionError(path, "--ssp", "the folder holds no .ssd or .ssv file")
        return files
    if not path.is_file():
        raise DefinitionError(path, "--ssp", "no such file or folder")
    if path.suffix.lower() not in (".ssd", ".ssv"):
        raise DefinitionError(path, "--ssp", "expected an .ssd or .ssv file, or a system folder")
    return [path]
