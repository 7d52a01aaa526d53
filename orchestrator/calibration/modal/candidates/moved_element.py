"""A disk or a bearing sitting one node off its assumed position (discrete: the neighbouring nodes).

No free parameter; counts as one in the evidence test. Written as the element's new ``node`` (its
``position`` key, if any, is replaced).
"""

from __future__ import annotations

from orchestrator.calibration.modal.candidates import Change, ModalCandidate, Target, register
from orchestrator.calibration.modal.candidates._util import raw_node, set_node


@register
class MovedElement(ModalCandidate):
    name = "moved_element"
    changes = "a disk or bearing moved to a neighbouring node"
    discrete = True

    def targets(self, rf, definition):
        n_nodes = definition.node_z.size
        out = []
        for table in ("disks", "bearings"):
            for i, t in enumerate(rf.data.get(table, [])):
                node = raw_node(rf, definition, t)
                for new in (node - 1, node + 1):
                    if 0 <= new < n_nodes:
                        z = definition.node_z[new] / rf.length
                        out.append(Target(f"{table}[{i}]" + (f" {t.get('name')}" if t.get("name") else "")
                                          + f" node {node} -> {new} (z = {z:.6g})",
                                          {"table": table, "index": i, "node": node, "new": new}))
        return out

    def apply(self, rf, target, values):
        d = target.data
        out = rf.copy()
        set_node(out.data[d["table"]][d["index"]], d["new"])
        return out, [Change(f"{d['table']}[{d['index']}].node", str(d["node"]), str(d["new"]), "-",
                            "moved to the neighbouring node")]
