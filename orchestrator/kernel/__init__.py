"""Compiled stepping kernel of the master: C code (kernel.c) that runs macro steps of a compiled plan.

:mod:`orchestrator.kernel.build` compiles and loads the library (Zig toolchain, user cache keyed by the
source hash); :mod:`orchestrator.kernel.plan` builds the plan from a :class:`orchestrator.master.Master` and
runs it. :class:`~orchestrator.master.Master` uses it automatically when every component is called through
ctypes function pointers (every FMU loaded in-process); ``Master(..., kernel=False)`` or the environment
variable ``ROTORCOSIM_KERNEL=0`` keeps the Python path. Both paths give the same results bit for bit.
"""

from orchestrator.kernel.build import KernelUnavailable, load_library
from orchestrator.kernel.plan import KernelPlan, compile_plan, kernel_requested

__all__ = ["KernelUnavailable", "load_library", "KernelPlan", "compile_plan", "kernel_requested"]
