"""Limit BLAS/LAPACK threads during many small dense eigenproblems.

A Campbell diagram solves hundreds of small eigenproblems; multi-threaded OpenBLAS spends more time
synchronizing threads than computing on them, badly so on a shared machine (measured on the project's
2-core box under load: a 120 x 120 ``eig`` took 230 ms multi-threaded vs 5 ms single-threaded). Uses
``threadpoolctl`` when installed; otherwise a no-op.
"""

from __future__ import annotations

import contextlib

try:  # optional: present in most scientific environments
    from threadpoolctl import threadpool_limits
except ImportError:  # pragma: no cover - depends on the environment
    threadpool_limits = None


def single_thread_blas():
    """Context manager restricting BLAS to one thread (no-op without threadpoolctl)."""
    if threadpool_limits is None:
        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")
