"""Two-channel gain matrix effect FMU (see :mod:`fmus.effects`)."""
