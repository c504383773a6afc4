"""MATLAB's ``ode45`` (the integrator the paper names) re-implemented on the dimensional Eqs. (1)–(3).

An independent second integrator, with the options that matter for the average deployment:
tolerances, time span, and which point is recorded as the final length (the located event, the
last step, or the last ``Refine`` output).  Used by :mod:`studies.ad_offset`.
"""

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from tetherlib._validation import check_positive, check_tolerances, check_whole
from tetherlib.core.constants import EARTH_MU_M3PS2, EARTH_RADIUS_M
from tetherlib.core.grid import reduce_grid
from tetherlib.core.stepper import FULL, STOPPED
from tetherlib.maps import attitude_grid
from tetherlib.parameters import orbital_rate

_ODE45_A = np.array([[0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                     [1 / 5, 0.0, 0.0, 0.0, 0.0, 0.0],
                     [3 / 40, 9 / 40, 0.0, 0.0, 0.0, 0.0],
                     [44 / 45, -56 / 15, 32 / 9, 0.0, 0.0, 0.0],
                     [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0.0, 0.0],
                     [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0.0]])


_ODE45_B = np.array([35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])


_ODE45_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


_ODE45_BI = np.array([[1.0, -183 / 64, 37 / 12, -145 / 128],
                      [0.0, 0.0, 0.0, 0.0],
                      [0.0, 1500 / 371, -1000 / 159, 1000 / 371],
                      [0.0, -125 / 32, 125 / 12, -375 / 64],
                      [0.0, 9477 / 3392, -729 / 106, 25515 / 6784],
                      [0.0, -11 / 7, 11 / 3, -55 / 28],
                      [0.0, 3 / 2, -4.0, 5 / 2]])


ODE45_UNFINISHED = 3
"""Outcome code of :func:`ode45_map`: the time span ended before either event."""


@njit(cache=True)
def _eqs_1_to_3(state, omega, tension_per_mass, misprint):
    """Eqs. (1)–(3) in SI units, state (L, L̇, θ, θ̇, φ, φ̇).

    ``misprint`` puts Eq. (6)'s misprinted 3cos²φ into Eq. (3) in place of 3cos²θ.
    """
    length, rate, pitch, pitch_rate, roll, roll_rate = state
    cos_roll, sin_roll = math.cos(roll), math.sin(roll)
    cos_pitch, sin_pitch = math.cos(pitch), math.sin(pitch)
    spin = pitch_rate + omega
    w2 = omega * omega
    gradient = 3.0 * w2 * cos_pitch * cos_pitch
    out = np.empty(6)
    out[0] = rate
    out[1] = length * (spin * spin * cos_roll * cos_roll + roll_rate * roll_rate
                       + gradient * cos_roll * cos_roll - w2) - tension_per_mass
    out[2] = pitch_rate
    out[3] = (2.0 * spin * roll_rate * sin_roll / cos_roll - 2.0 * rate / length * spin
              - 3.0 * w2 * cos_pitch * sin_pitch)
    out[4] = roll_rate
    roll_gradient = 3.0 * w2 * cos_roll * cos_roll if misprint else gradient
    out[5] = -2.0 * rate / length * roll_rate - (spin * spin + roll_gradient) * cos_roll * sin_roll
    return out


@njit(cache=True)
def _ode45_interpolate(y, f, h, s):
    """MATLAB's ntrp45 at t + s h."""
    out = y.copy()
    for j in range(4):
        power = s ** (j + 1)
        for i in range(7):
            c = h * _ODE45_BI[i, j] * power
            for k in range(6):
                out[k] += c * f[i, k]
    return out


@njit(cache=True)
def _ode45_event(state, which, length_m):
    return state[1] if which == 0 else state[0] - length_m


@njit(cache=True)
def _ode45_locate(y, f, h, which, length_m):
    """s in (0, 1] where the event changes sign on the interpolant (bisection to rounding)."""
    low, high = 0.0, 1.0
    value_low = _ode45_event(y, which, length_m)
    for _ in range(80):
        middle = 0.5 * (low + high)
        if middle <= low or middle >= high:
            break
        value = _ode45_event(_ode45_interpolate(y, f, h, middle), which, length_m)
        if (value > 0.0) == (value_low > 0.0) and value != 0.0:
            low, value_low = middle, value
        else:
            high = middle
    return high


@njit(cache=True)
def _ode45_deploy(y0, omega, tension_per_mass, length_m, final_time, rtol, atol, refine, misprint):
    """One deployment with ode45.m's algorithm; returns (event L, last-step L, last-output L, outcome, steps).

    The three lengths are L at the located L̇ = 0 event, at the last accepted step before it and at the
    last ``refine`` output point before it; a run that reaches L_f records L_f in all three.

    Error control as ode45.m with NormControl off: err = |h| ‖(f E) ./ max(|y|, |y_new|, AbsTol/RelTol)‖∞,
    accepted if err ≤ RelTol; step growth 1/(1.25 (err/RelTol)^(1/5)) capped at 5, first failure
    max(0.1, 0.8 (RelTol/err)^(1/5)), later failures ½; MaxStep = (t_final − t_0)/10; initial step from
    ‖f₀ ./ max(|y₀|, threshold)‖∞ / (0.8 RelTol^(1/5)).  Terminal events L̇ = 0 (decreasing) and
    L = L_f (increasing), located on ntrp45.  With ``refine`` (ode45's Refine, default 4) outputs per
    step, the output just before a terminal event is at t + (1 − 1/refine)(t_e − t).
    """
    power = 0.2
    threshold = atol / rtol
    y = y0.copy()
    t = 0.0
    f = np.zeros((7, 6))
    f[0] = _eqs_1_to_3(y, omega, tension_per_mass, misprint)
    max_step = 0.1 * final_time
    step = min(max_step, final_time)
    rh = 0.0
    for i in range(6):
        rh = max(rh, abs(f[0, i]) / max(abs(y[i]), threshold))
    rh /= 0.8 * rtol ** power
    if step * rh > 1.0:
        step = 1.0 / rh
    steps = 0
    while steps < 1_000_000:
        min_step = 16.0 * 2.220446049250313e-16 * abs(t)
        step = min(max_step, max(min_step, step))
        h = step
        last = False
        if 1.1 * step >= final_time - t:
            h = final_time - t
            step = h
            last = True
        no_failure = True
        while True:
            for stage in range(1, 6):
                z = y.copy()
                for j in range(stage):
                    for k in range(6):
                        z[k] += h * _ODE45_A[stage, j] * f[j, k]
                f[stage] = _eqs_1_to_3(z, omega, tension_per_mass, misprint)
            y_new = y.copy()
            for j in range(6):
                for k in range(6):
                    y_new[k] += h * _ODE45_B[j] * f[j, k]
            f[6] = _eqs_1_to_3(y_new, omega, tension_per_mass, misprint)
            error = 0.0
            for i in range(6):
                e = 0.0
                for j in range(7):
                    e += f[j, i] * _ODE45_E[j]
                error = max(error, abs(e) / max(max(abs(y[i]), abs(y_new[i])), threshold))
            error *= step
            if not math.isfinite(error):
                error = math.inf
            if error <= rtol:
                break
            if step <= min_step:
                return math.nan, math.nan, math.nan, 2, steps
            if no_failure:
                no_failure = False
                step = max(min_step, step * max(0.1, 0.8 * (rtol / error) ** power))
            else:
                step = max(min_step, 0.5 * step)
            h = step
            last = False
        steps += 1
        stopped = y_new[1] <= 0.0
        full = y_new[0] >= length_m
        if stopped or full:
            s_event = 1.0
            outcome = STOPPED
            if stopped:
                s_event = _ode45_locate(y, f, h, 0, length_m)
            if full:
                s_full = _ode45_locate(y, f, h, 1, length_m)
                if s_full <= s_event:
                    s_event = s_full
                    outcome = FULL
            if outcome == FULL:
                return length_m, length_m, length_m, outcome, steps
            output_length = y[0]
            if refine > 1:
                output_length = _ode45_interpolate(y, f, h, s_event * (refine - 1) / refine)[0]
            return _ode45_interpolate(y, f, h, s_event)[0], y[0], output_length, outcome, steps
        if no_failure:
            growth = 1.25 * (error / rtol) ** power
            step = step / growth if growth > 0.2 else 5.0 * step
        t += h
        y = y_new
        f[0] = f[6]
        if last:
            return y[0], y[0], y[0], ODE45_UNFINISHED, steps
    return math.nan, math.nan, math.nan, 2, steps


@njit(cache=True)
def _ode45_many(pitch, roll, initial_length, speed, omega, tension_per_mass, length_m, final_time, rtol, atol,
                refine, misprint, lengths, outcome, steps):
    for k in range(pitch.size):
        y0 = np.array([initial_length, speed, pitch[k], 0.0, roll[k], 0.0])
        event, last_step, last_output, code, count = _ode45_deploy(
            y0, omega, tension_per_mass, length_m, final_time, rtol, atol, refine, misprint)
        lengths[k, 0] = event
        lengths[k, 1] = last_step
        lengths[k, 2] = last_output
        outcome[k] = code
        steps[k] = count


RECORDINGS = ("event", "last_step", "last_output")
"""What :class:`Ode45Map` can record as a run's final length: the located L̇ = 0 event, the last
accepted step before it, or the last ``Refine`` output point before it."""


@dataclass(frozen=True)
class Ode45Map:
    """A deployment map from :func:`ode45_map` (rows θ₀, columns φ₀, as :class:`~tetherlib.DeploymentMap`).

    Attributes
    ----------
    pitch_deg, roll_deg : ndarray
        Grid axes, degrees.
    lengths : dict of ndarray
        Final length as a fraction of L_f for each of :data:`RECORDINGS` (full runs: 1).
    outcome : ndarray of int
        STOPPED, FULL, FAILED or :data:`ODE45_UNFINISHED` per IP.
    steps : ndarray of int
        Accepted steps per IP.
    settings : dict
        The options used.
    """

    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    lengths: dict
    outcome: np.ndarray
    steps: np.ndarray
    settings: dict

    def average_deployment(self, recording="event"):
        """AD in % with the final length taken as ``recording`` (one of :data:`RECORDINGS`)."""
        if recording not in RECORDINGS:
            raise ValueError(f"recording must be one of {', '.join(RECORDINGS)}, got {recording!r}")
        return 100.0 * float(np.mean(self.lengths[recording]))

    @property
    def full_count(self):
        return int(np.count_nonzero(self.outcome == FULL))

    @property
    def full_deployment(self):
        """PFD, %."""
        return 100.0 * self.full_count / self.outcome.size


def ode45_map(configuration, step_deg=5.0, rtol=1e-3, atol=1e-6, *, final_time_s=None, refine=4,
              initial_length_m=1e-5, misprint=False, mu_m3ps2=EARTH_MU_M3PS2, earth_radius_m=EARTH_RADIUS_M):
    """Deployment map of a dimensional configuration, integrated as MATLAB's ``ode45`` would (Section IV).

    An independent check of the paper's numerics: the dimensional Eqs. (1)–(3)
    in SI units (L in m, t in s), integrated with ode45.m's Dormand–Prince
    step control and event location (see :func:`_ode45_deploy`), from rest in
    the orbital frame with L(0) = ``initial_length_m`` and L̇(0) = L̇₀.  Unlike
    the library's integrator (SciPy's rms-norm controller on the
    nondimensional Cartesian form), its error test is ode45's max-norm with
    threshold AbsTol/RelTol, and its maximum step is a tenth of the time span.

    Parameters
    ----------
    configuration : studies.paper.Configuration
        h, L_f, T₀, m̄, L̇₀.
    step_deg : float
        IP grid step (a divisor of 90).
    rtol, atol : float
        ode45's RelTol and AbsTol (MATLAB's defaults: 1e-3, 1e-6).
    final_time_s : float or None
        End of the time span [0, t_f] in s (sets MaxStep = t_f/10); default one orbital period.
    refine : int
        ode45's Refine (outputs per step; default 4).
    initial_length_m : float
        L(0) in metres (the paper: "L(0) ≈ 1e-5").
    misprint : bool
        Integrate Eq. (3) with Eq. (6)'s misprinted 3cos²φ instead of 3cos²θ.
    mu_m3ps2, earth_radius_m : float
        Constants for Ω (defaults: the library's, which reproduce Eq. 8).

    Returns
    -------
    Ode45Map
    """
    rtol, atol = check_tolerances(rtol, atol)
    refine = check_whole("refine", refine, 1, 100)
    initial_length_m = check_positive("initial_length_m", initial_length_m)
    omega = orbital_rate(configuration.altitude_m, mu_m3ps2, earth_radius_m)
    if final_time_s is None:
        final_time_s = 2.0 * math.pi / omega
    final_time_s = check_positive("final_time_s", final_time_s)
    angles = attitude_grid(step_deg)
    reduced = reduce_grid(angles, angles)
    count = reduced.task_pitch_deg.size
    lengths = np.empty((count, 3))
    outcome = np.empty(count, dtype=np.int64)
    steps = np.empty(count, dtype=np.int64)
    _ode45_many(np.deg2rad(reduced.task_pitch_deg), np.deg2rad(reduced.task_roll_deg), initial_length_m,
                configuration.speed_mps, omega, configuration.tension_N / configuration.mass_kg,
                configuration.length_m, final_time_s, rtol, atol, refine, bool(misprint), lengths, outcome, steps)
    fraction = lengths / configuration.length_m
    return Ode45Map(
        pitch_deg=angles, roll_deg=angles,
        lengths={name: fraction[:, i][reduced.source] for i, name in enumerate(RECORDINGS)},
        outcome=outcome[reduced.source], steps=steps[reduced.source],
        settings=dict(step_deg=step_deg, rtol=rtol, atol=atol, final_time_s=final_time_s, refine=refine,
                      initial_length_m=initial_length_m, misprint=bool(misprint)))
