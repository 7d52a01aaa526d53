"""Native rotor FMU: the reduced state space of a rotor definition, executed by ``c/statespace.c``.

Same variables as the pythonfmu rotor (``fmus/rotor/slave.py``, taken from an instance of it), same
``rotor_model.npz`` in resources/ (``orchestrator/linear_providers.py`` reads it). The C side does the
exact ZOH with its own matrix exponential and applies the dormant modifications (pedestals, added masses,
modal damping scale) at initialization with the algebra of ``fmus/rotor/modifications.py``; this module
precomputes what does not depend on parameter values (index tables, the minimum-norm initial-state map).

Not native: the moving-base rotation terms (``base.wx|wy|wz``, ``base.alphaz`` on a model with moving-base
terms): a non-zero value makes fmi2DoStep return fmi2Error naming the Python rotor FMU. Initial
displacements together with an active pedestal are refused likewise (the state size changes).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from fmus.build import _identifier, _load_rotor
from fmus.native.package import package_native_fmu, real_indices
from fmus.rotor.modifications import force_stations, is_modal_form, mass_stations, pedestal_groups
from fmus.rotor.slave import _LIMIT_OF, BASE_INPUTS, BASE_PARAMETERS, MODEL_FILE, RotorFmu, save_model_npz

KIND = "statespace"


def rotor_arrays(model, slave) -> dict[str, np.ndarray]:
    """The arrays of ``model.rcn`` for ``model`` (a LinearRotorModel) and its twin ``slave``."""
    idx = real_indices(slave)
    inputs, outputs = list(model.inputs), list(model.outputs)
    base_names = [name for name, _, _ in BASE_INPUTS]
    kinds, in_idx = [], []
    for name in inputs:
        leaf = name.split(".", 1)[-1]
        if name in base_names and leaf[0] == "a" and leaf[1:] in ("x", "y", "z"):
            kinds.append(1)
            in_idx += [idx[name], idx[f"base.g{leaf[1:]}"], idx[f"base.g0{leaf[1:]}"]]
        elif name in base_names:
            kinds.append(2)
            in_idx += [idx[name], -1, -1]
        else:
            kinds.append(0)
            in_idx += [idx[name], idx.get(f"{name}_ext", -1), -1]
    disp = list(slave._disp)
    C = np.asarray(model.C, dtype=float)
    P = np.linalg.lstsq(C, np.eye(C.shape[0])[:, disp], rcond=None)[0] if disp else np.zeros((C.shape[1], 0))
    limit = []
    for name in base_names[:12]:
        leaf = name.split(".", 1)[1]
        kind = "alpha" if leaf.startswith("alpha") else leaf[0]
        limit.append(idx[_LIMIT_OF[kind]])
    modal = [model.n_states // 2 if is_modal_form(model) else 0, idx.get("modal_damping_scale", -1)]
    mass = []
    for s in mass_stations(model):
        for axis in "xy":
            fin, vout = f"{s}.F{axis}", f"{s}.v{axis}"
            if fin in inputs and vout in outputs:
                mass += [idx[f"added_mass.{s}"], inputs.index(fin), outputs.index(vout)]
    groups = pedestal_groups(model)
    ped = []
    for s in force_stations(model):
        axes = [a for a in "xy" if f"{s}.F{a}" in inputs]
        ped += [idx[f"pedestal.{s}.mass"], idx[f"pedestal.{s}.frequency_hz"], idx[f"pedestal.{s}.damping_ratio"],
                len(axes)]
        for axis in axes:
            rows = [(outputs.index(f"{st}.{leaf}"), off) for st in groups[s]
                    for leaf, off in ((axis, 0), (f"v{axis}", 1)) if f"{st}.{leaf}" in outputs]
            ped += [inputs.index(f"{s}.F{axis}"), len(rows)] + [v for pair in rows for v in pair]
    i64 = np.int64
    return {
        "ss.dims": np.array([model.n_states, len(inputs), len(outputs)], dtype=i64),
        "A0": np.asarray(model.A0, dtype=float), "A1": np.asarray(model.A1, dtype=float),
        "B": np.asarray(model.B, dtype=float), "C": C, "D": np.asarray(model.D, dtype=float),
        "in.speed": np.array([idx["speed"]], dtype=i64),
        "in.kind": np.array(kinds, dtype=i64), "in.idx": np.array(in_idx, dtype=i64),
        "out.idx": np.array([idx[name] for name in outputs], dtype=i64),
        "x0.idx": np.array([idx[f"initial.{outputs[k]}"] for k in disp], dtype=i64), "x0.P": P,
        "base.idx": np.array([idx[name] for name in base_names[:12]], dtype=i64),
        "base.limit": np.array(limit, dtype=i64),
        "base.g0": np.array([idx[name] for name, *_ in BASE_PARAMETERS[:3]], dtype=i64),
        "base.rotation": np.array([model.base is not None], dtype=i64),
        "mod.modal": np.array(modal, dtype=i64), "mod.mass": np.array(mass, dtype=i64),
        "mod.ped": np.array(ped, dtype=i64),
    }


def build_native_rotor(out_dir, *, name: str | None = None, rotor_definition=None, platforms=None) -> Path:
    """Build the native rotor FMU of ``rotor_definition`` into ``out_dir``; return the ``.fmu`` path.

    Parameters
    ----------
    out_dir : path-like
        Destination folder.
    name : str, optional
        modelName / file stem; default as ``fmus.build.build_fmu`` (``<folder>_rotor`` for a rotor file).
    rotor_definition : path-like or LinearRotorModel
        A rotor TOML, an ``.npz`` of :func:`fmus.rotor.slave.save_model_npz`, or a model object.
    platforms : tuple of str, optional
        FMI platforms to compile for (default all: linux64, win64, darwin64).
    """
    if rotor_definition is None:
        from fmus.errors import DefinitionError

        raise DefinitionError(None, "rotor_definition", "a rotor FMU needs a rotor definition")
    model = _load_rotor(rotor_definition)
    if name is None and not hasattr(rotor_definition, "A0"):
        name = f"{Path(rotor_definition).resolve().parent.name}_rotor"
    name = _identifier(name or "rotor")
    with tempfile.TemporaryDirectory(prefix="rotorcosim_native_") as tmp:
        npz = save_model_npz(model, Path(tmp) / MODEL_FILE)
        slave = RotorFmu(instance_name="build", resources=tmp)
        kw = {} if platforms is None else {"platforms": tuple(platforms)}
        return package_native_fmu(KIND, out_dir, slave=slave, name=name, arrays=rotor_arrays(model, slave),
                                  extra_resources=[npz], **kw)
