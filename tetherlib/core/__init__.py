"""The kernels: float-only numba functions on tuples, no heap allocation, no units, no validation.

* :mod:`~tetherlib.core.constants` — physical constants and the default L̃(0);
* :mod:`~tetherlib.core.equations` — the equations of motion (Eqs. 4–6 and their
  rotating-frame Cartesian form, exact inverse-square gravity) and the Jacobi integral;
* :mod:`~tetherlib.core.stepper` — Dormand–Prince 5(4) with terminal events located
  on its dense output;
* :mod:`~tetherlib.core.grid` — the grid of initial positions and its symmetries;
* :mod:`~tetherlib.core.kernel` — how kernels are compiled (into their callers) and cached (named for
  the kernel sources); :mod:`~tetherlib.core._numba`, the one module that reaches into numba's internals;
* :mod:`~tetherlib.core.batch` — many trajectories on all cores (a ``nogil`` loop on a few threads),
  compiled once per model of the equations of motion;
* :mod:`~tetherlib.core.rebuild` — a kernel's Python function re-created with other callees;
* :mod:`~tetherlib.core.cuda` — the same kernels rebuilt for numba.cuda (``engine="cuda"``).

Nothing here imports the rest of tetherlib; the validated API is at the package top.
"""
