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

__version__ = "0.4.0"

from ._environment import checked_numba_threads

checked_numba_threads()  # before numba reads it

from .core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M, INITIAL_LENGTH, STANDARD_GRAVITY_MPS2
from .core.stepper import FAILED, FULL, STOPPED
from .full_deployment import full_deployment_speed, onset_speed, polar_final_length
from .maps import DeploymentMap, attitude_grid, deploy_attitudes, deployment_map
from .options import DEFAULT_ATOL, DEFAULT_RTOL
from .parameters import effective_mass, orbital_rate, to_dimensional, to_nondimensional, to_nondimensional_drag
from .sweeps import Sweep, log_values, sweep
from .trajectory import Trajectory, trajectory

__all__ = [
    "EARTH_MU_M3PS2", "EARTH_RADIUS_M", "INITIAL_LENGTH", "STANDARD_GRAVITY_MPS2",
    "polar_final_length", "full_deployment_speed", "onset_speed", "attitude_grid",
    "DEFAULT_ATOL", "DEFAULT_RTOL", "DeploymentMap", "deploy_attitudes", "deployment_map",
    "effective_mass", "orbital_rate", "to_dimensional", "to_nondimensional", "to_nondimensional_drag",
    "FAILED", "FULL", "STOPPED", "Sweep", "log_values", "sweep", "Trajectory", "trajectory",
]
