"""Time history of one deployment, for plots and tests."""

import math
from dataclasses import dataclass

import numpy as np

from ._validation import check_attitude, check_max_step, check_memory, check_pair, check_whole
from .core.constants import INITIAL_LENGTH
from .core.stepper import deploy
from .integration import kernel_errors
from .options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, Options
from .orbit import from_anomaly, release_speed


@dataclass(frozen=True)
class Trajectory:
    """Accepted steps of one run, ending at its terminal event, in the paper's variables.

    Attributes
    ----------
    time : ndarray
        Nondimensional time t̃ = tΩ (t̃ = nt, n the mean motion, on an eccentric orbit: the mean anomaly elapsed).
    length, length_rate : ndarray
        L̃ and L̃′.
    pitch, pitch_rate, roll, roll_rate : ndarray
        θ, θ′, φ, φ′ (rad, rad per unit t̃); θ is unwrapped (continuous).
    state : ndarray, shape (n, 6)
        The integrated state, in the form given by ``formulation`` (rates per unit t̃).
    final_length : float
        L̃ at the terminal event (1 for full deployment, NaN if failed).
    outcome : int
        :data:`~tetherlib.STOPPED`, :data:`~tetherlib.FULL` or :data:`~tetherlib.FAILED`.
    steps : int
        Accepted steps.
    formulation : str
        ``"cartesian"`` or ``"spherical"``.
    true_anomaly : ndarray or None
        The centre of mass's true anomaly ν at each point, rad (from ν₀, not wrapped), on an eccentric orbit
        (the integrator's independent variable there); None on the circular orbit.
    """

    time: np.ndarray
    length: np.ndarray
    length_rate: np.ndarray
    pitch: np.ndarray
    pitch_rate: np.ndarray
    roll: np.ndarray
    roll_rate: np.ndarray
    state: np.ndarray
    final_length: float
    outcome: int
    steps: int
    formulation: str
    true_anomaly: np.ndarray | None = None


def spherical_from_cartesian(state):
    """Rows ``(x, y, z, x', y', z')`` → columns L, L′, θ (unwrapped), θ′, φ, φ′."""
    x, y, z, vx, vy, vz = np.asarray(state, dtype=float).T
    in_plane_sq = x * x + y * y
    length = np.sqrt(in_plane_sq + z * z)
    in_plane = np.sqrt(in_plane_sq)
    with np.errstate(divide="ignore", invalid="ignore"):
        length_rate = (x * vx + y * vy + z * vz) / length
        pitch = np.unwrap(np.arctan2(y, x))
        pitch_rate = (x * vy - y * vx) / in_plane_sq
        roll = np.arctan2(z, in_plane)
        roll_rate = (vz * in_plane_sq - z * (x * vx + y * vy)) / (length**2 * in_plane)
    return length, length_rate, pitch, pitch_rate, roll, roll_rate


def trajectory(lp0, tension, pitch_deg, roll_deg, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
               drag=0.0, initial_length=INITIAL_LENGTH, max_steps=DEFAULT_MAX_STEPS,
               max_step=math.inf, formulation="cartesian", event_checks=0, gravity="linear", length_ratio=None,
               mass_fraction=None, tether_mass_ratio=0.0, eccentricity=0.0, true_anomaly_deg=0.0):
    """Integrate one deployment from the IP (θ₀, φ₀) and return its time history.

    Parameters
    ----------
    lp0, tension : float
        L̃′₀ (> 0) and T̃₀ (≥ 0), Eq. (7).
    pitch_deg, roll_deg : float
        Initial position θ₀, φ₀ in degrees, each in [−90, 90].
    rtol, atol, drag, initial_length, max_steps, formulation, gravity, length_ratio, mass_fraction, tether_mass_ratio
        As for :func:`tetherlib.deployment_map`.
    eccentricity, true_anomaly_deg : float
        The orbit of the centre of mass and the release's place on it, as for :func:`tetherlib.deployment_map`.
    max_step : float
        Largest step in t̃ (> 0; smaller values give smoother plots); in the true anomaly ν, rad, on an eccentric
        orbit.
    event_checks : int
        0 (default): the library's event search.  n ≥ 1: emulate a detector that sees the stop
        only between n equally spaced sign checks per step (1: step ends, as ``ode45``).

    Returns
    -------
    Trajectory
    """
    lp0, tension = check_pair(lp0, tension)
    pitch_deg, roll_deg = check_attitude(pitch_deg, roll_deg)
    options = Options(rtol=rtol, atol=atol, initial_length=initial_length, max_steps=max_steps,
                      formulation=formulation, gravity=gravity, length_ratio=length_ratio,
                      mass_fraction=mass_fraction, tether_mass_ratio=tether_mass_ratio, drag=drag, step_deg=None,
                      eccentricity=eccentricity, true_anomaly_deg=true_anomaly_deg)
    max_step = check_max_step(max_step)
    event_checks = check_whole("event_checks", event_checks, 0, 10_000)
    options.check_kernel_range(lp0, tension)
    capacity = options.max_steps + 2
    check_memory("max_steps", options.max_steps, 56 * capacity, "room for that many recorded steps",
                 "pass fewer max_steps")
    times = np.empty(capacity)
    states = np.empty((capacity, 6))
    speed = float(release_speed(lp0, *options.kernel_orbit)) if options.eccentric else lp0
    with kernel_errors(lp0, tension):
        final_length, outcome, accepted, _, recorded, _ = deploy(
            speed, tension, options.drag, math.radians(pitch_deg), math.radians(roll_deg), options.initial_length,
            options.rtol, options.atol, max_step, options.max_steps, *options.kernel_model, *options.kernel_orbit,
            event_checks, times, states)
    times, states = times[:recorded].copy(), states[:recorded].copy()
    anomaly = None
    if options.eccentric:
        anomaly = options.kernel_orbit[1] + times
        times, states = from_anomaly(*options.kernel_orbit, times, states)
    if options.cartesian:
        columns = spherical_from_cartesian(states)
    else:
        columns = tuple(states[:, i] for i in range(6))
    length, length_rate, pitch, pitch_rate, roll, roll_rate = columns
    return Trajectory(time=times, length=length, length_rate=length_rate, pitch=pitch,
                      pitch_rate=pitch_rate, roll=roll, roll_rate=roll_rate, state=states,
                      final_length=float(final_length), outcome=int(outcome), steps=int(accepted),
                      formulation=options.formulation, true_anomaly=anomaly)
