"""Two-channel first-order lag effect FMU (see :mod:`fmus.effects`)."""
