"""rotorcosim subsystem models: physics (plain numpy) plus one thin FMU slave per subsystem."""

import os as _os

# Small dense problems (eigenvalues of a rotor, a 50-state loop, one FMU step) are what this project
# solves, thousands of times: multithreaded OpenBLAS makes them up to 40x slower on a 2-core machine and,
# with several embedded-Python FMUs in one process, its thread pool has crashed the interpreter at exit.
# One BLAS thread unless the user asked for more (must be set before numpy is first imported).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    _os.environ.setdefault(_var, "1")
