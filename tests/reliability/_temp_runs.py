"""Child script of test_temp_space: runs in this process and runs through a Dask sweep; prints JSON.

Run with TMPDIR and ROTORCOSIM_FMU_CACHE pointing at private folders, so the test sees only what these
runs leave behind. Usage: ``python _temp_runs.py SYSTEM_DIR SYSTEM_SSP N_IN_PROCESS N_SWEEP``.
"""

import json
import os
import sys


def one_run(path):
    from orchestrator.master import load_system, simulate

    with load_system(path) as system:
        result = simulate(system, stop_time=0.1, step_size=0.01)
    return float(result["y_ramp"][-1])


def main():
    from orchestrator.sweep import map_points

    folder, archive, n_local, n_sweep = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    finals = [one_run(folder if i % 2 else archive) for i in range(n_local)]
    swept = map_points(one_run, [folder if i % 2 else archive for i in range(n_sweep)], progress=False,
                       n_workers=2)
    print(json.dumps({"in_process": finals, "sweep": swept}))
    sys.stdout.flush()
    os._exit(0)  # pythonfmu instances are parked, not freed: skip the interpreter's teardown


if __name__ == "__main__":
    main()
