"""Two-channel transport delay effect FMU (see :mod:`fmus.effects`)."""
