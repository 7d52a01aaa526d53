"""Added mass at a station (sensor, accelerometer, coupling half, nut): a point mass on the station's node.

Plausible range: 1e-4 to 0.1 of the rotor's mass. Written as a new ``[[point_masses]]`` entry.
"""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Param, Target, register
from orchestrator.calibration.modal.candidates._util import rotor_mass


@register
class AddedMass(ModalCandidate):
    name = "added_mass"
    changes = "a point mass added at a station"

    def targets(self, rf, definition):
        return [Target(f"station {s} (node {n})", {"station": s, "node": int(n)})
                for s, n in sorted(definition.stations.items(), key=lambda kv: kv[1])]

    def parameters(self, rf, definition, target):
        m = rotor_mass(definition)
        return [Param("mass", "kg", (0.01 * m, 0.002 * m), 1e-4 * m, 0.1 * m, True, 0.0)]

    def apply(self, rf, target, values):
        out = rf.copy()
        m_file = values["mass"] / rf.mass
        entry = {"node": target.data["node"], "mass": float(m_file),
                 "name": f"updating: added mass at {target.data['station']}"}
        out.data.setdefault("point_masses", []).append(entry)
        k = len(out.data["point_masses"]) - 1
        return out, [Change(f"point_masses[{k}]", "absent", f"mass {m_file:.6g} at node {target.data['node']}",
                            "mass", f"added mass {values['mass']:.4g} kg at station {target.data['station']}")]
