"""Deployment maps: final length over the grid of initial positions (Figs. 3–11).

The average deployment (AD) is the mean final length over all IPs in % of
L_f; the percentage of full deployment (PFD) is the share of IPs that reach
L_f (Section IV).
"""

import math
import warnings
from dataclasses import dataclass, field

import numpy as np

from ._validation import (
    check_array,
    check_attitudes_memory,
    check_map_memory,
    check_pair,
    check_same_length,
    check_step_deg,
)
from .core.constants import INITIAL_LENGTH
from .core.grid import attitude_angles
from .core.stepper import FAILED, FULL, STOPPED
from .end_attitude import grid_end_attitude
from .integration import integrate_reduced, integrate_tasks
from .options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, Options, cached_options


def attitude_grid(step_deg=5.0):
    """IP angles θ₀ (or φ₀) in degrees from −90 to 90 inclusive in steps of ``step_deg`` (a divisor of 90).

    The axis of a θ₀ × φ₀ grid, so ``step_deg`` must make a grid within the memory budget, as for
    :func:`deployment_map` (:func:`~tetherlib._validation.check_map_memory`).
    """
    step_deg = check_step_deg(step_deg)
    check_map_memory(step_deg)
    return attitude_angles(step_deg)


END_ATTITUDE = ("end_pitch_deg", "end_roll_deg", "end_pitch_rate", "end_roll_rate")
"""The fields of :class:`DeploymentMap` that :func:`~tetherlib.end_attitude.grid_end_attitude` gives, in its order."""


class _EndAttitude:
    """A field of :class:`DeploymentMap` in :data:`END_ATTITUDE`, worked out on first read.

    Most callers want AD and PFD only, and the four arrays cost arctan2 at every IP.  A value given to the
    constructor is kept as it is; None, the default, is filled in from the map's ``_end_states`` (the
    arguments of :func:`~tetherlib.end_attitude.grid_end_attitude`) when there are any.
    """

    def __set_name__(self, owner, name):
        self.name = name

    def __get__(self, instance, owner=None):
        if instance is None:
            return None  # the field's default
        values = instance.__dict__
        if values.get(self.name) is None and values.get("_end_states") is not None:
            for name, value in zip(END_ATTITUDE, grid_end_attitude(*values["_end_states"])):
                if values.get(name) is None:
                    values[name] = value
        return values.get(self.name)

    def __set__(self, instance, value):  # the frozen dataclass's __init__ only
        instance.__dict__[self.name] = value


@dataclass(frozen=True)
class DeploymentMap:
    """Final deployed length over a θ₀ × φ₀ grid of initial positions for one (L̃′₀, T̃₀).

    Attributes
    ----------
    lp0, tension, drag : float
        L̃′₀, T̃₀ and k̃.
    pitch_deg, roll_deg : ndarray
        Grid axes: rows θ₀ (ascending), columns φ₀ (ascending), degrees.
    final_length : ndarray, shape (len(pitch_deg), len(roll_deg))
        L̃ at the end of each run (1 = full deployment, NaN = failed).
    outcome : ndarray of int8
        :data:`~tetherlib.core.stepper.STOPPED`, :data:`~tetherlib.core.stepper.FULL` or
        :data:`~tetherlib.core.stepper.FAILED` per IP.
    steps : ndarray of int
        Accepted integration steps per IP.
    rtol, atol, initial_length : float
        The integration settings used.
    duration : ndarray
        Time t̃ = tΩ from release to the terminal event per IP (divide by 2π for orbits; on an eccentric orbit
        t̃ = nt, n the mean motion).
    end_pitch_deg, end_roll_deg : ndarray
        θ and φ at the event, degrees (θ in (−180°, 180°], φ in [−90°, 90°]; θ is NaN on the pole).
    end_pitch_rate, end_roll_rate : ndarray
        θ′ and φ′ at the event (rad per unit t̃): the libration the deployment leaves.  These four
        are worked out from the end states when first read (:func:`~tetherlib.end_attitude.grid_end_attitude`).
    gravity : str
        ``"linear"`` (the paper's model) or ``"exact"``.
    length_ratio, mass_fraction : float or None
        ε = L_f/(R_e + h) and m_A/(m_A + m_B) of exact gravity (None for linear), or the f of a massive tether.
    tether_mass_ratio : float
        μ = ρL_f/m̄ (0: the paper's massless tether).
    eccentricity, true_anomaly_deg : float
        e of the centre of mass's orbit and the true anomaly ν₀ of the release, degrees (0, 0: the paper's
        circular orbit).
    """

    lp0: float
    tension: float
    drag: float
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    final_length: np.ndarray
    outcome: np.ndarray
    steps: np.ndarray
    rtol: float
    atol: float
    initial_length: float
    duration: np.ndarray | None = None
    end_pitch_deg: np.ndarray | None = _EndAttitude()
    end_roll_deg: np.ndarray | None = _EndAttitude()
    end_pitch_rate: np.ndarray | None = _EndAttitude()
    end_roll_rate: np.ndarray | None = _EndAttitude()
    gravity: str = "linear"
    length_ratio: float | None = None
    mass_fraction: float | None = None
    tether_mass_ratio: float = 0.0
    eccentricity: float = 0.0
    true_anomaly_deg: float = 0.0
    _end_states: tuple | None = field(default=None, repr=False, compare=False)
    """(end states of the trajectories, reduced grid, axes): what :data:`END_ATTITUDE` are worked out from."""

    @property
    def count(self):
        """Number of IPs in the grid."""
        return self.final_length.size

    @property
    def full_count(self):
        return int(np.count_nonzero(self.outcome == FULL))

    @property
    def stopped_count(self):
        return int(np.count_nonzero(self.outcome == STOPPED))

    @property
    def failed_count(self):
        return int(np.count_nonzero(self.outcome == FAILED))

    @property
    def average_deployment(self):
        """AD: mean final length over all IPs, % of L_f (NaN if any run failed)."""
        if self.failed_count:
            return math.nan
        return 100.0 * float(np.mean(self.final_length))

    @property
    def full_deployment(self):
        """PFD: share of IPs reaching full length, % (NaN if any run failed)."""
        if self.failed_count:
            return math.nan
        return 100.0 * self.full_count / self.count

    def _extreme(self, pick):
        index = np.unravel_index(pick(self.final_length), self.final_length.shape)
        return float(self.pitch_deg[index[0]]), float(self.roll_deg[index[1]]), float(self.final_length[index])

    @property
    def worst(self):
        """(θ₀ in °, φ₀ in °, final length) of the IP that deploys least (first in row order)."""
        return self._extreme(np.nanargmin)

    @property
    def best(self):
        """(θ₀ in °, φ₀ in °, final length) of the IP that deploys most (first in row order)."""
        return self._extreme(np.nanargmax)


def deployment_map(lp0, tension, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
                   drag=0.0, initial_length=INITIAL_LENGTH, max_steps=DEFAULT_MAX_STEPS,
                   use_symmetry=True, formulation="cartesian", gravity="linear", length_ratio=None,
                   mass_fraction=None, engine="cpu", tether_mass_ratio=0.0, eccentricity=0.0, true_anomaly_deg=0.0):
    """Deployment over the grid of initial positions for one (L̃′₀, T̃₀) (Figs. 3–11).

    Parameters
    ----------
    lp0 : float
        Nondimensional separation speed L̃′₀ = L̇₀/(Ω L_f) (Eq. 7), > 0.
    tension : float
        Nondimensional tension T̃₀ = T₀/(m̄ L_f Ω²) (Eq. 7), ≥ 0.
    step_deg : float
        IP grid step in degrees, a divisor of 90 (paper: 5°, 37 × 37 IPs).
    rtol, atol : float
        Error tolerances of the Dormand–Prince integrator.
    drag : float
        k̃ in T̃ = T̃₀ + k̃ L̃′² (0: the paper's constant tension).
    initial_length : float
        L̃(0), in (0, 1) (paper: 1e-5).
    max_steps : int
        Step attempts allowed per trajectory before it is reported as failed.
    use_symmetry : bool
        Integrate only the distinct trajectories (φ₀ ≥ 0, θ₀ ≠ −90°) and fill the
        rest by symmetry; ``False`` integrates every IP (for testing).  With exact gravity
        and unequal bodies θ₀ = −90° is integrated too (r → −r is no symmetry then).
    formulation : {"cartesian", "spherical"}
        Which of the two equivalent forms of the model to integrate (see
        :mod:`tetherlib.core.equations`); both give the same map to the tolerance.
    gravity : {"linear", "exact"}
        ``"linear"``: the paper's linearised (Hill) gravity, results depend on (L̃′₀, T̃₀) only.
        ``"exact"``: each end body in inverse-square gravity, the centre of mass on its circular
        orbit (:func:`~tetherlib.core.equations.rhs_exact`); needs the two numbers below and
        ``formulation="cartesian"``.
    length_ratio : float
        ε = L_f/(R_e + h), in (0, 0.5); exact gravity only (L_f/a on an eccentric orbit).
    mass_fraction : float
        m_A/(m_A + m_B), in (0, 1), of the body A at the +e end (the end the attitude vector
        points to); exact gravity, or a tether with mass (A is then the deployer; default ½).
    engine : {"cpu", "cuda"}
        Where the trajectories are integrated (:data:`~tetherlib.options.ENGINES`): the CPU cores, or an NVIDIA GPU
        running the same kernel source (final lengths equal to rounding, not bit for bit).
    tether_mass_ratio : float
        μ = ρL_f/m̄ ≥ 0, the tether's mass over the dry bodies' effective mass: a straight tether of
        linear density ρ paid out of body A (:func:`~tetherlib.core.equations.rhs_massive`; linear
        gravity, Cartesian formulation).  0, the default, is the paper's massless tether, bit for bit.
    eccentricity : float
        e in [0, 1) of the Keplerian orbit of the centre of mass (:mod:`tetherlib.orbit`); 0, the default, is the
        paper's circular orbit, bit for bit.  On an ellipse (L̃′₀, T̃₀) and t̃ are in units of the mean motion n
        (Eq. 7 with Ω → n); with exact gravity ε = L_f/a (a the semi-major axis), below (1 − e)/2.  Needs a
        massless tether and ``formulation="cartesian"``.
    true_anomaly_deg : float
        ν₀, the centre of mass's true anomaly at the release measured from perigee, degrees, in [−360, 360]
        (0: at perigee, 180: at apogee); only with ``eccentricity > 0``.

    Returns
    -------
    DeploymentMap
    """
    return compute_map(lp0, tension, cached_options(
        rtol=rtol, atol=atol, initial_length=initial_length, max_steps=max_steps, formulation=formulation,
        gravity=gravity, length_ratio=length_ratio, mass_fraction=mass_fraction,
        tether_mass_ratio=tether_mass_ratio, drag=drag, step_deg=step_deg, use_symmetry=use_symmetry,
        engine=engine, eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg))


def compute_map(lp0, tension, options):
    """:func:`deployment_map` of the pair (``lp0``, ``tension``) with validated :class:`~tetherlib.options.Options`.

    The entry for a caller that holds its options already (the design tool, the full-deployment
    measurements, the command line): the pair is checked here, the options were when they were made.
    A map with failed trajectories comes with a ``RuntimeWarning``.

    Returns
    -------
    DeploymentMap
    """
    lp0, tension = check_pair(lp0, tension)
    options.check_kernel_range(lp0, tension)
    reduced = options.reduced_grid()
    angles = reduced.pitch_deg.copy()  # the map's own (writable) axes
    run = integrate_reduced(np.array([lp0]), np.array([tension]), reduced, options)
    source = reduced.source
    result = DeploymentMap(
        lp0=lp0, tension=tension, drag=options.drag, pitch_deg=angles, roll_deg=angles,
        final_length=run.final_length[0][source], outcome=run.outcome[0][source],
        steps=run.steps[0][source], rtol=options.rtol, atol=options.atol, initial_length=options.initial_length,
        duration=run.final_time[0][source], gravity=options.gravity, length_ratio=options.length_ratio,
        mass_fraction=options.mass_fraction, tether_mass_ratio=options.tether_mass_ratio,
        eccentricity=options.eccentricity, true_anomaly_deg=options.true_anomaly_deg, _end_states=(run.end_state[0], reduced, reduced.pitch_deg))  # read-only axes, not the map's own
    if FAILED in run.outcome[0] and result.failed_count:  # (the trajectories first: fewer than the IPs)
        warnings.warn(f"{result.failed_count} of {result.count} trajectories failed at "
                      f"lp0={lp0:g}, tension={tension:g}; AD and PFD are NaN", RuntimeWarning, stacklevel=3)
    return result


def deploy_attitudes(lp0, tension, pitch_deg, roll_deg, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *, drag=0.0,
                     initial_length=INITIAL_LENGTH, max_steps=DEFAULT_MAX_STEPS, formulation="cartesian",
                     gravity="linear", length_ratio=None, mass_fraction=None, tether_mass_ratio=0.0, eccentricity=0.0,
                     true_anomaly_deg=0.0):
    """Final lengths for arbitrary initial positions (not a grid), e.g. Monte Carlo samples.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ (> 0) and T̃₀ (≥ 0), Eq. (7).
    pitch_deg, roll_deg : array_like
        Equal-length arrays of θ₀ and φ₀ in degrees, each in [−90, 90], as many as fit the memory budget
        (:func:`~tetherlib._validation.check_attitudes_memory`; a masked array only with no entry masked).
    rtol, atol, drag, initial_length, max_steps, formulation, gravity, length_ratio, mass_fraction, tether_mass_ratio
        As for :func:`deployment_map`.
    eccentricity, true_anomaly_deg : float
        The orbit and the release's true anomaly, as for :func:`deployment_map`.

    Returns
    -------
    final_length, outcome : ndarray
        One entry per initial position (NaN and :data:`~tetherlib.core.stepper.FAILED` for failed runs).
    """
    lp0, tension = check_pair(lp0, tension)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, max_steps=max_steps,
                      formulation=formulation, gravity=gravity, length_ratio=length_ratio,
                      mass_fraction=mass_fraction, tether_mass_ratio=tether_mass_ratio, drag=drag, step_deg=None,
                      eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg)
    for name, values in (("pitch_deg", pitch_deg), ("roll_deg", roll_deg)):  # before check_array copies them
        if isinstance(values, np.ndarray):
            check_attitudes_memory(f"len({name})", values.size)
    pitch_deg = check_array("pitch_deg", pitch_deg, -90.0, 90.0)
    roll_deg = check_array("roll_deg", roll_deg, -90.0, 90.0)
    check_same_length(("pitch_deg", "roll_deg"), pitch_deg, roll_deg)
    check_attitudes_memory("len(pitch_deg)", pitch_deg.size)  # lists too (their entries take more than this copy)
    options.check_kernel_range(lp0, tension)
    run = integrate_tasks(np.array([lp0]), np.array([tension]), np.zeros(pitch_deg.size, dtype=np.int64),
                          pitch_deg, roll_deg, options)
    return run.final_length, run.outcome
