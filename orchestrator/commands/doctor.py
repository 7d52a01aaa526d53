"""``rotorcosim doctor``: can this machine build and run the Python FMUs?"""

from __future__ import annotations

import contextlib
import ctypes.util
import importlib
import io
import json
import sys
import sysconfig
import tempfile
from pathlib import Path


def register(sub):
    p = sub.add_parser(
        "doctor",
        help="check that this machine can build and run the FMUs",
        description="Checks pythonfmu, the libpython shared library the FMU binary needs, "
        "numpy/scipy/control/fmpy, and builds and steps a tiny FMU.",
    )
    p.set_defaults(func=run)
    return p


def _check_import(name: str) -> dict:
    try:
        mod = importlib.import_module(name)
        return {"check": f"import {name}", "ok": True, "detail": getattr(mod, "__version__", "")}
    except Exception as exc:  # noqa: BLE001 - reporting is the point
        return {"check": f"import {name}", "ok": False, "detail": f"{type(exc).__name__}: {exc}"}


def _check_libpython() -> dict:
    libdir = sysconfig.get_config_var("LIBDIR") or ""
    ldlib = sysconfig.get_config_var("LDLIBRARY") or ""
    found = [str(Path(libdir) / ldlib)] if libdir and ldlib and (Path(libdir) / ldlib).exists() else []
    if not found:
        lib = ctypes.util.find_library(f"python{sys.version_info.major}.{sys.version_info.minor}")
        if lib:
            found = [lib]
    shared = bool(sysconfig.get_config_var("Py_ENABLE_SHARED"))
    ok = bool(found) or shared
    detail = (
        found[0]
        if found
        else (
            "no libpython shared library found: the FMU binary embeds Python and "
            "needs it; use a Python built with --enable-shared"
        )
    )
    return {"check": "libpython shared library", "ok": ok, "detail": detail}


def _check_tiny_fmu() -> dict:
    try:
        import numpy as np
        from fmpy import simulate_fmu

        from fmus.build import build_fmu

        with tempfile.TemporaryDirectory() as tmp:
            fmu = build_fmu("amplifier", tmp, name="doctor_amplifier")
            from fmpy.validation import validate_fmu

            problems = validate_fmu(str(fmu))
            inp = np.array([(0.0, 1.0), (1.0, 1.0)], dtype=[("time", float), ("axis_1.u", float)])
            with contextlib.redirect_stdout(io.StringIO()):  # FMPy prints warnings on stdout
                res = simulate_fmu(
                    str(fmu),
                    stop_time=1e-3,
                    step_size=1e-4,
                    output_interval=1e-4,
                    input=inp,
                    output=["axis_1.i_c"],
                )
            ok = not problems and np.isfinite(res["axis_1.i_c"][-1]) and res["axis_1.i_c"][-1] > 0.1
            i_c = res["axis_1.i_c"][-1]
            detail = f"built, validated ({len(problems)} problems), stepped: i_c(1 ms) = {i_c:.4f} A"
            return {"check": "build + validate + step a tiny FMU", "ok": bool(ok), "detail": detail}
    except Exception as exc:  # noqa: BLE001
        return {
            "check": "build + validate + step a tiny FMU",
            "ok": False,
            "detail": f"{type(exc).__name__}: {exc}",
        }


def run(args) -> dict:
    checks = [_check_import(m) for m in ("pythonfmu", "numpy", "scipy", "control", "fmpy", "libcosimpy")]
    checks.append(_check_libpython())
    if all(c["ok"] for c in checks[:5]):
        checks.append(_check_tiny_fmu())
    ok = all(c["ok"] for c in checks if c["check"] != "import libcosimpy")
    lines = [f"[{'ok' if c['ok'] else 'MISSING'}] {c['check']}: {c['detail']}" for c in checks]
    result = {"ok": ok, "checks": checks, "summary": "\n".join(lines)}
    if not ok:  # say what is missing and exit non-zero
        print(json.dumps(result) if getattr(args, "json", False) else result["summary"])
        return 1
    return result
