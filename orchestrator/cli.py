"""The ``rotorcosim`` command line.

Each subcommand lives in its own module under :mod:`orchestrator.commands` and exposes
``register(subparsers) -> argparse.ArgumentParser``; the parser it returns carries ``func=run`` where
``run(args) -> dict | int``. A dict result is printed as one JSON object with ``--json`` and as a short
human summary otherwise. Errors derived from :class:`fmus.errors.RotorcosimError` become one line on
stderr and a non-zero exit code; ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
import traceback

import numpy as np

from fmus.errors import RotorcosimError
from orchestrator import __version__, commands


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return str(obj)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (argparse's own print the usage block first)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    """Return the top-level parser with every subcommand module registered."""
    parser = _Parser(
        prog="rotorcosim",
        description="FMI co-simulation for rotating machinery on magnetic, viscoelastic and moving supports.",
    )
    parser.add_argument("--version", action="version", version=f"rotorcosim {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):  # shared helpers of the commands, not commands
            continue
        try:
            module = importlib.import_module(f"{commands.__name__}.{info.name}")
        except ImportError as exc:
            # A command whose dependencies are missing stays visible and says why it cannot run,
            # instead of taking every other command down with it.
            cmd = _unavailable(sub, info.name.replace("_", "-"), exc)
        else:
            cmd = module.register(sub)
        cmd.add_argument("--json", action="store_true", help="print one JSON object on stdout")
        cmd.add_argument("--debug", action="store_true", help="show the full traceback on error")
    return parser


def _unavailable(sub, name: str, exc: ImportError) -> argparse.ArgumentParser:
    reason = f"{type(exc).__name__}: {exc}"
    cmd = sub.add_parser(name, help=f"(unavailable: {reason})")

    def run(args):
        raise RotorcosimError(f"this command cannot run here: {reason} (see 'rotorcosim doctor')")

    cmd.set_defaults(func=run)
    return cmd


def _print_human(result: dict) -> None:
    summary = result.get("summary")
    if summary:
        print(summary)
        return
    for key, value in result.items():
        if isinstance(value, (list, dict)):
            value = json.dumps(value, default=_json_default)
            if len(value) > 200:
                value = value[:197] + "..."
        print(f"{key}: {value}")


#: Exit status when the reader of stdout went away (``rotorcosim ... | head``): 128 + SIGPIPE, what a shell
#: reports for a tool that SIGPIPE ended, so ``set -o pipefail`` scripts see the same as with other tools.
EXIT_BROKEN_PIPE = 141


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; return the exit code (0 success, 2 bad input, 1 unexpected failure, 141 stdout closed
    by its reader)."""
    try:
        code = _main(argv)
        sys.stdout.flush()  # inside the guard: a closed pipe shows here, not in the interpreter's exit
        return code
    except BrokenPipeError:
        # The standard recipe: point stdout at /dev/null so the interpreter's final flush stays quiet.
        import os

        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return EXIT_BROKEN_PIPE


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        result = args.func(args)
    except RotorcosimError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"rotorcosim {args.command}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print(f"rotorcosim {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        raise  # the reader of stdout went away: quiet exit (main)
    except Exception as exc:  # noqa: BLE001 - last resort: one line, never a bare traceback
        if args.debug:
            traceback.print_exc()
        print(f"rotorcosim {args.command}: unexpected error: {type(exc).__name__}: {exc} "
              "(rerun with --debug for the traceback)", file=sys.stderr)
        return 1
    if isinstance(result, int):
        return result
    if result is not None:
        if args.json:
            print(json.dumps(result, default=_json_default))
        else:
            _print_human(result)
    return 0
