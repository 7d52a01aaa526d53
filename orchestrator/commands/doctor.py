"""``rotorcosim doctor``: can this machine build and run the Python FMUs and the native FMUs?"""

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
        "numpy/scipy/control/fmpy, builds and steps a tiny FMU, builds a native FMU with the Zig toolchain "
        "and runs it in a C host with an empty environment, and says what a non-Python host needs for a "
        "pythonfmu FMU.",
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


def _c_host(tmp: Path) -> Path:
    """Compile the project's Python-free FMI host (fmus/native/c/host.c) with the Zig toolchain."""
    import subprocess

    from fmus.native import compile as cc

    exe = tmp / "host"
    cmd = [sys.executable, "-m", "ziglang", "cc", "-target", "x86_64-linux-gnu.2.17", "-std=c99", "-O2",
           f"-I{cc.C_DIR}", "-o", str(exe), str(cc.C_DIR / "host.c"), "-ldl", "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    return exe


def _host_run(exe: Path, fmu: Path, folder: Path, env_prefix: list[str]):
    """Run ``fmu`` (its linux64 binary) in the C host; ``(returncode, last stderr line)``."""
    import subprocess
    import zipfile

    from fmpy import read_model_description

    with zipfile.ZipFile(fmu) as z:
        z.extractall(folder)
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    lib = folder / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
    args = [*env_prefix, str(exe), "-n", str(lib), (folder / "resources").as_uri(), md.guid, "50", "1e-4",
            str(vr["axis_1.u"]), str(vr["axis_1.i_c"])]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=120)
    tail = (proc.stderr.strip().splitlines() or [""])[-1][:200]
    return proc.returncode, tail


def _check_native() -> list[dict]:
    """Build a native FMU, validate and step it in FMPy, and run it in a C host under ``env -i``; then try
    a pythonfmu FMU in the same host (what a non-Python FMI tool sees)."""
    out = []
    name = "native FMU: build (Zig), validate, step in FMPy, run in a C host with an empty environment"
    try:
        import numpy as np
        from fmpy import simulate_fmu
        from fmpy.validation import validate_fmu

        from fmus.native.amplifier import build_native_amplifier

        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            fmu = build_native_amplifier(tmp, name="doctor_native_amplifier", platforms=("linux64",))
            problems = validate_fmu(str(fmu))
            inp = np.array([(0.0, 1.0), (1.0, 1.0)], dtype=[("time", float), ("axis_1.u", float)])
            with contextlib.redirect_stdout(io.StringIO()):
                res = simulate_fmu(str(fmu), stop_time=1e-3, step_size=1e-4, output_interval=1e-4, input=inp,
                                   output=["axis_1.i_c"])
            exe = _c_host(tmp)
            code, tail = _host_run(exe, fmu, tmp / "native", ["env", "-i"])
            i_c = float(res["axis_1.i_c"][-1])
            ok = not problems and np.isfinite(i_c) and i_c > 0.1 and code == 0
            out.append({"check": name, "ok": bool(ok),
                        "detail": f"{len(problems)} validation problems, i_c(1 ms) = {i_c:.4f} A, C host exit {code}"
                        + ("" if code == 0 else f": {tail}")})
            out.append(_check_pythonfmu_in_c_host(exe, tmp))
    except Exception as exc:  # noqa: BLE001 - reporting is the point
        out.append({"check": name, "ok": False, "detail": f"{type(exc).__name__}: {exc}"})
    return out


def _check_pythonfmu_in_c_host(exe: Path, tmp: Path) -> dict:
    """Informational: a pythonfmu FMU in a C host needs libpython preloaded and the packages on its path."""
    import os

    from fmus.build import build_fmu

    fmu = build_fmu("amplifier", tmp / "py", name="doctor_py_amplifier")
    code, tail = _host_run(exe, fmu, tmp / "py_bare", ["env", "-i"])
    libdir, ldlib = sysconfig.get_config_var("LIBDIR") or "", sysconfig.get_config_var("LDLIBRARY") or ""
    lib = Path(libdir) / ldlib
    detail = f"empty environment: exit {code} ({tail or 'no message'})"
    if lib.exists() and lib.suffix != ".a":
        env = ["env", "-i", f"LD_PRELOAD={lib}", f"PATH={Path(sys.executable).parent}:/usr/bin:/bin",
               f"HOME={os.environ.get('HOME', '/tmp')}"]
        code2, tail2 = _host_run(exe, fmu, tmp / "py_preload", env)
        detail += f"; with LD_PRELOAD={lib} and this venv on PATH: exit {code2}" + (
            "" if code2 == 0 else f" ({tail2 or 'pythonfmu 0.7 crashes at exit in some runs'})")
    else:
        detail += "; no shared libpython to preload (a Python built with --enable-shared is needed)"
    return {"check": "pythonfmu FMU in a non-Python host (informational: use the native FMUs there)",
            "ok": True, "informational": True, "detail": detail}


def run(args) -> dict:
    checks = [_check_import(m) for m in ("pythonfmu", "numpy", "scipy", "control", "fmpy", "libcosimpy")]
    checks.append(_check_libpython())
    if all(c["ok"] for c in checks[:5]):
        checks.append(_check_tiny_fmu())
        checks.extend(_check_native())
    ok = all(c["ok"] for c in checks if c["check"] != "import libcosimpy")
    lines = [f"[{'ok' if c['ok'] else 'MISSING'}] {c['check']}: {c['detail']}" for c in checks]
    result = {"ok": ok, "checks": checks, "summary": "\n".join(lines)}
    if not ok:  # say what is missing and exit non-zero
        print(json.dumps(result) if getattr(args, "json", False) else result["summary"])
        return 1
    return result
