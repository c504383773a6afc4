"""tetherlib: deployment of tethered satellite systems (Mantri, Mazzoleni & Padgett).

Two floors, each importing only from the floor below it:

* :mod:`tetherlib.core` — the kernels: float-only numba code on tuples (constants,
  the equations of motion, the Dormand–Prince stepper with its event location,
  the attitude grid and its symmetries, the parallel batch loop).  It imports
  nothing else of tetherlib; other engines compile from it (on a GPU:
  :mod:`tetherlib.core.cuda`, the ``cuda`` extra).
* the library, at the package top — the validated public API a mission designer
  imports.  Every entry point checks its inputs once, into one
  :class:`~tetherlib.options.Options` value (tolerances, formulation, model, grid,
  engine; the validators are :mod:`~tetherlib._validation`), and integrates through
  :mod:`~tetherlib.integration`: nondimensional parameters (:mod:`~tetherlib.parameters`), maps
  (:mod:`~tetherlib.maps`, their end attitudes :mod:`~tetherlib.end_attitude`), trajectories (:mod:`~tetherlib.trajectory`), sweeps
  and their cache (:mod:`~tetherlib.sweeps`, :mod:`~tetherlib.cache`; on a Dask
  cluster: :mod:`~tetherlib.distributed`, the ``distributed`` extra), the
  full-deployment law (:mod:`~tetherlib.full_deployment`), the design tool
  (:mod:`~tetherlib.design`), plotting (:mod:`~tetherlib.plotting`), the
  explorer widget (:mod:`~tetherlib.explorer`, the ``widgets`` extra) and the CLI
  (:mod:`~tetherlib.cli`, what it prints: :mod:`~tetherlib.report`).

The generators behind the book's chapters are the book's, not the package's: the
``studies`` package in ``book/studies`` of the repository, which imports tetherlib
(nothing in tetherlib imports it).  Importing ``tetherlib`` loads none of the
optional extras.
"""

__version__ = "0.5.0"

from ._environment import checked_numba_threads

checked_numba_threads()  # before numba reads it

from .core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, INITIAL_LENGTH, STANDARD_GRAVITY_MPS2
from .core.stepper import FAILED, FULL, STOPPED
from .maps import DeploymentMap, attitude_grid, deploy_attitudes, deployment_map
from .options import DEFAULT_ATOL, DEFAULT_RTOL
from .trajectory import Trajectory, trajectory  # not lazy: the submodule's name is also the function's

_LAZY = {
    "full_deployment_speed": "full_deployment", "onset_speed": "full_deployment",
    "polar_final_length": "full_deployment",
    "effective_mass": "parameters", "orbital_rate": "parameters", "to_dimensional": "parameters",
    "to_nondimensional": "parameters", "to_nondimensional_drag": "parameters",
    "Sweep": "sweeps", "log_values": "sweeps", "sweep": "sweeps",
}
"""Public names imported on first use (PEP 562), name → submodule: a first map needs none of them, and the sweeps
bring the disk cache and the Dask code with them."""

_LAZY_MODULES = {"full_deployment", "parameters", "sweeps", "cache", "distributed", "_streams"}
"""Submodules that ``import tetherlib`` used to load and no longer does: ``tetherlib.sweeps`` etc. still work."""


def __getattr__(name):
    """A public name of :data:`_LAZY` (or any submodule, e.g. ``tetherlib.sweeps``), imported on first use."""
    import importlib

    if name in _LAZY:
        value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
        globals()[name] = value
        return value
    if name in _LAZY_MODULES:
        return importlib.import_module(f".{name}", __name__)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "EARTH_MU_M3PS2", "EARTH_RADIUS_M", "INITIAL_LENGTH", "STANDARD_GRAVITY_MPS2",
    "polar_final_length", "full_deployment_speed", "onset_speed", "attitude_grid",
    "DEFAULT_ATOL", "DEFAULT_RTOL", "DeploymentMap", "deploy_attitudes", "deployment_map",
    "effective_mass", "orbital_rate", "to_dimensional", "to_nondimensional", "to_nondimensional_drag",
    "FAILED", "FULL", "STOPPED", "Sweep", "log_values", "sweep", "Trajectory", "trajectory",
]
