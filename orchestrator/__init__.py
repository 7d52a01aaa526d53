"""rotorcosim orchestrator: SSP reading, the FMI 2.0 co-simulation master, experiments, calibration, CLI."""

__version__ = "0.1.0"
