"""FE model updating from modal tests: pair measured and model modes, trace the residual to a named effect
of the candidate library (one plug-in module each in :mod:`.candidates`), add it with its evidence, report.

Entry point: :func:`orchestrator.calibration.modal.update.update` (``rotorcosim calibrate ROTOR.toml --data
MODAL_DATASET --out DIR``).
"""
