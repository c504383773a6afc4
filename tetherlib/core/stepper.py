"""Dormand–Prince 5(4) with exact terminal events, as one allocation-free numba kernel.

The method is the one MATLAB's ``ode45`` and SciPy's ``RK45`` use: the
Dormand & Prince (1980) pair, propagating the 5th-order solution (local
extrapolation), first-same-as-last, with SciPy's step-size controller
(safety 0.9, factor limits [0.2, 10], error exponent −1/5, rms error norm
with scale ``atol + rtol·max(|y|, |y_new|)``) and Hairer's initial step
(Hairer, Nørsett & Wanner, *Solving ODEs I*, II.4).

A deployment run ends at the first of two terminal events, located inside the
step on the method's 4th-order continuous extension (Shampine 1986, the
coefficients SciPy uses) by an Illinois (modified regula falsi) iteration:

* ``L′`` crosses 0 downwards: the deployer's static friction stops it; the
  final length is ``L`` at that instant (outcome :data:`STOPPED`);
* ``L`` reaches 1: full deployment, final length 1 (outcome :data:`FULL`).

A run that exceeds ``max_steps`` step attempts, whose step size underflows or
whose state becomes non-finite ends with outcome :data:`FAILED` and a NaN
final length.
"""

import math

from numba.types import Tuple, boolean, float64, int64

from .equations import (ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL, cartesian_from_spherical,
                        orbit_phase, rhs, rhs_cartesian, rhs_eccentric, rhs_eccentric_exact, rhs_exact, rhs_massive)
from .kernel import DENSE, FLOATS, STATE, STATES, kernel

# Compile time: numba's cost grows with the statements it types and lowers.  The stepper's
# arithmetic on 6-tuples (stage sums, error estimate, dense output) is therefore chains of two helpers
# shared by all of it, :func:`_times` (a·k) and :func:`_plus_times` (s + a·k), each compiled once, in the
# tableau's order: the very operations, in the very order, of the sums written out component by component
# (same bits; LLVM inlines the helpers, so the machine code is the same too), with half the statements.
# Every function here is a kernel (:mod:`~tetherlib.core.kernel`): compiled into the one numba dispatcher
# that calls it, so LLVM optimises and emits the whole stepper once.

STOPPED = 0
"""Outcome code: deployment stopped at L′ = 0 before L = 1."""
FULL = 1
"""Outcome code: the tether deployed to its full length."""
FAILED = 2
"""Outcome code: the integration failed (step limit, step underflow or non-finite state)."""

# Dormand–Prince 5(4) tableau.
C2, C3, C4, C5 = 1 / 5, 3 / 10, 4 / 5, 8 / 9
A21 = 1 / 5
A31, A32 = 3 / 40, 9 / 40
A41, A42, A43 = 44 / 45, -56 / 15, 32 / 9
A51, A52, A53, A54 = 19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729
A61, A62, A63, A64, A65 = 9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656
B1, B3, B4, B5, B6 = 35 / 384, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84
# Error estimate: y5 − y4 = h Σ E_i k_i.
E1, E3, E4, E5, E6, E7 = -71 / 57600, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40
# Continuous extension: y(t + σh) = y + h Σ_j (Σ_i k_i P_ij) σ^(j+1), j = 0..3.
P1 = (1.0, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432)
P3 = (0.0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799)
P4 = (0.0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072)
P5 = (0.0, 127303824393 / 49829197408, -318862633887 / 49829197408, 701980252875 / 199316789632)
P6 = (0.0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844)
P7 = (0.0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423)

SAFETY = 0.9
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
ERROR_EXPONENT = -1.0 / 5.0
ROOT_ITERATIONS = 100


RHS = STATE(STATE, float64, float64, float64, int64, float64, float64, float64, float64, float64)
"""The signature of ``_f``: (state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass,
eccentricity, anomaly) → derivative."""


@kernel(RHS)
def _f(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    """The right-hand side of model ``model`` (:data:`~tetherlib.core.equations.SPHERICAL`, ``LINEAR``, ``EXACT``,
    ``MASSIVE``, ``ECCENTRIC``, ``ECCENTRIC_EXACT``) at the independent variable ``t``: t̃ for the circular models
    (which do not depend on it), ν − ν₀ for the eccentric ones (``anomaly`` = ν₀, rad)."""
    if model == MASSIVE:
        return rhs_massive(state, tension, drag, tether_mass, mass_fraction)
    if model == EXACT:
        return rhs_exact(state, tension, drag, length_ratio, mass_fraction)
    if model == SPHERICAL:
        return rhs(state, tension, drag)
    if model == ECCENTRIC:
        cosine, sine = orbit_phase(anomaly + t)
        return rhs_eccentric(state, cosine, sine, tension, drag, eccentricity)
    if model == ECCENTRIC_EXACT:
        cosine, sine = orbit_phase(anomaly + t)
        return rhs_eccentric_exact(state, cosine, sine, tension, drag, eccentricity, length_ratio, mass_fraction)
    return rhs_cartesian(state, tension, drag)


# The same, one model each: the per-model steppers of :func:`tetherlib.core.batch.deploy_range_for` call one of
# these where :func:`deploy` calls ``_f``, so that their model is a compile-time constant (no branch at every
# stage, and a cold start compiles only the model in use).
@kernel(RHS)
def _f_spherical(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    return rhs(state, tension, drag)


@kernel(RHS)
def _f_linear(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    return rhs_cartesian(state, tension, drag)


@kernel(RHS)
def _f_exact(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    return rhs_exact(state, tension, drag, length_ratio, mass_fraction)


@kernel(RHS)
def _f_massive(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    return rhs_massive(state, tension, drag, tether_mass, mass_fraction)


@kernel(RHS)
def _f_eccentric(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly):
    cosine, sine = orbit_phase(anomaly + t)
    return rhs_eccentric(state, cosine, sine, tension, drag, eccentricity)


@kernel(RHS)
def _f_eccentric_exact(state, t, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity,
                       anomaly):
    cosine, sine = orbit_phase(anomaly + t)
    return rhs_eccentric_exact(state, cosine, sine, tension, drag, eccentricity, length_ratio, mass_fraction)


RHS_OF_MODEL = {SPHERICAL: _f_spherical, LINEAR: _f_linear, EXACT: _f_exact, MASSIVE: _f_massive,
                ECCENTRIC: _f_eccentric, ECCENTRIC_EXACT: _f_eccentric_exact}
"""Model code → the right-hand side of that model alone, with ``_f``'s arguments."""


# numba compiles the builtins min and max as dispatchers of their own, each optimised and emitted on its own;
# these are kernels, with the builtins' semantics for two floats (NaN and
# signed zeros included: tests/test_kernel.py).
@kernel(float64(float64, float64))
def _min(a, b):
    """min(a, b): ``a`` unless ``b < a``."""
    return b if b < a else a


@kernel(float64(float64, float64))
def _max(a, b):
    """max(a, b): ``a`` unless ``b > a``."""
    return b if b > a else a


@kernel(STATE(float64, STATE))
def _times(a, k):
    """a·k for a 6-tuple k."""
    return (a * k[0], a * k[1], a * k[2], a * k[3], a * k[4], a * k[5])


@kernel(STATE(STATE, float64, STATE))
def _plus_times(s, a, k):
    """s + a·k for 6-tuples s, k (the stage sums are chains of these, in the tableau's order)."""
    return (s[0] + a * k[0], s[1] + a * k[1], s[2] + a * k[2], s[3] + a * k[3], s[4] + a * k[4], s[5] + a * k[5])


@kernel(float64(STATE, STATE, STATE, float64, float64))
def _rms_norm(v, a, b, rtol, atol):
    """√(Σ (v_i / s_i)² / 6), s_i = atol + rtol·max(|a_i|, |b_i|): SciPy's error norm (a = b in the initial step)."""
    total = 0.0
    for i in range(6):
        ratio = v[i] / (atol + rtol * _max(abs(a[i]), abs(b[i])))
        total += ratio * ratio
    return math.sqrt(total / 6.0)


@kernel(boolean(STATE, STATE))
def _all_finite(a, b):
    """Whether every component of the 6-tuples ``a`` and ``b`` is finite."""
    finite = True
    for i in range(6):
        finite = finite & math.isfinite(a[i]) & math.isfinite(b[i])
    return finite


@kernel(float64(STATE, STATE, float64, float64, float64, float64, int64, float64, float64, float64, float64, float64))
def initial_step(state, derivative, tension, drag, rtol, atol, model, length_ratio, mass_fraction,
                 tether_mass, eccentricity, anomaly):
    """Hairer's starting step size for a 5(4) pair (as SciPy's ``select_initial_step``), from t = 0."""
    d0 = _rms_norm(state, state, state, rtol, atol)
    d1 = _rms_norm(derivative, state, state, rtol, atol)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    probe = _f(_plus_times(state, h0, derivative), h0, tension, drag, model, length_ratio, mass_fraction, tether_mass,
               eccentricity, anomaly)
    d2 = _rms_norm(_plus_times(probe, -1.0, derivative), state, state, rtol, atol) / h0
    if d1 <= 1e-15 and d2 <= 1e-15:
        h1 = _max(1e-6, h0 * 1e-3)
    else:
        h1 = (0.01 / _max(d1, d2)) ** (1.0 / 5.0)
    return _min(100.0 * h0, h1)


@kernel(STATE(float64, STATE, STATE, STATE, STATE, STATE, STATE, float64, float64, float64, float64, float64, float64))
def _dense_coefficients(h, k1, k3, k4, k5, k6, k7, p1, p3, p4, p5, p6, p7):
    """h Σ_i p_i k_i (p = column j of P): the 6-tuple of the coefficients of σ^(j+1) in the continuous extension."""
    return _times(h, _plus_times(_plus_times(_plus_times(_plus_times(_plus_times(
        _times(p1, k1), p3, k3), p4, k4), p5, k5), p6, k6), p7, k7))


@kernel(STATE(STATE, DENSE, float64))
def _dense_state(y, q, sigma):
    """The continuous extension at t + σh (``q``: the four coefficient 6-tuples, :func:`_dense_coefficients`)."""
    q0, q1, q2, q3 = q
    return _plus_times(y, sigma, _plus_times(q0, sigma, _plus_times(q1, sigma, _plus_times(q2, sigma, q3))))


@kernel(float64(STATE, int64, boolean))
def _event_value(state, which, cartesian):
    """which = 0: a quantity with the sign of L′; which = 1: L − 1."""
    if which == 1:
        if cartesian:
            return math.sqrt(state[0] * state[0] + state[1] * state[1] + state[2] * state[2]) - 1.0
        return state[0] - 1.0
    if cartesian:
        return state[0] * state[3] + state[1] * state[4] + state[2] * state[5]
    return state[1]


@kernel(float64(STATE, DENSE, float64, int64, boolean))
def _event_at(y, q, sigma, which, cartesian):
    """:func:`_event_value` on the continuous extension at t + σh."""
    return _event_value(_dense_state(y, q, sigma), which, cartesian)


@kernel(float64(STATE, DENSE, int64, boolean, float64, float64, float64, float64))
def _crossing(y, q, which, cartesian, a, b, g_left, g_right):
    """σ in (a, b] where the event function changes sign on the step (Illinois iteration)."""
    fa, fb = g_left, g_right
    side = 0
    for _ in range(ROOT_ITERATIONS):
        if fb == 0.0 or b - a <= 4e-16:
            break
        c = (a * fb - b * fa) / (fb - fa)
        if not (a < c < b):
            c = 0.5 * (a + b)
        fc = _event_at(y, q, c, which, cartesian)
        if fc == 0.0:
            return c
        if (fc > 0.0) == (fb > 0.0):
            b, fb = c, fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb *= 0.5
            side = 1
    return b


@kernel(Tuple((float64, int64, STATE))(STATE, float64, STATE, STATE, STATE, STATE, STATE, STATE, boolean, int64,
                                       boolean, float64, float64))
def _locate(y, h, k1, k3, k4, k5, k6, k7, cartesian, checks, dip, rate_new, excess_new):
    """(σ in (0, 1], outcome, state) of the first terminal event on a step, or (2, STOPPED, y) if there is none.

    The step from ``y`` has stages ``k1 … k7`` (``k7`` at its end, where the L′-signed event quantity is
    ``rate_new`` and L − 1 is ``excess_new``); the events are sought on its continuous extension.
    ``checks = 0`` (the library): a stop where L′ crosses 0, also inside the step when ``dip`` says L′
    may dip below 0 there and recover (its minimum is then found by golden-section search).
    ``checks = n ≥ 1``: a stop is seen only between n equally spaced samples of the step; 1 compares
    the sign at the step ends only, as MATLAB's ``ode45`` does, and steps over such a dip.  For studies
    of such detectors (the book's `studies.tolerance`, `…stop_detection`, `…attitude_step` and
    `…initial_length`); the library itself searches every step.
    """
    q = (_dense_coefficients(h, k1, k3, k4, k5, k6, k7, P1[0], P3[0], P4[0], P5[0], P6[0], P7[0]),
         _dense_coefficients(h, k1, k3, k4, k5, k6, k7, P1[1], P3[1], P4[1], P5[1], P6[1], P7[1]),
         _dense_coefficients(h, k1, k3, k4, k5, k6, k7, P1[2], P3[2], P4[2], P5[2], P6[2], P7[2]),
         _dense_coefficients(h, k1, k3, k4, k5, k6, k7, P1[3], P3[3], P4[3], P5[3], P6[3], P7[3]))
    # The stop is sought on [0, 1] cut into `checks` equal parts, the sign of the L′-signed quantity compared
    # at their ends; the library (checks = 0) takes one part, [0, σ_low], σ_low = 1 or where a dip is lowest.
    parts, last, rate_last = checks, 1.0, rate_new
    if checks == 0:
        parts = 1
        if dip:  # golden-section search for (σ, value) of the smallest L′-signed quantity on the step
            ratio = 0.6180339887498949
            a, b = 0.0, 1.0
            c, d = b - ratio * (b - a), a + ratio * (b - a)
            fc = _event_at(y, q, c, 0, cartesian)
            fd = _event_at(y, q, d, 0, cartesian)
            for _ in range(40):
                if fc < fd:
                    b, d, fd = d, c, fc
                    c = b - ratio * (b - a)
                    fc = _event_at(y, q, c, 0, cartesian)
                else:
                    a, c, fc = c, d, fd
                    d = a + ratio * (b - a)
                    fd = _event_at(y, q, d, 0, cartesian)
            last, rate_last = (c, fc) if fc < fd else (d, fd)
    excess_start = _event_value(y, 1, cartesian)
    sigma, outcome = 2.0, STOPPED
    left, rate_left = 0.0, _event_value(y, 0, cartesian)
    for j in range(1, parts + 1):
        if j == parts:
            right, rate = last, rate_last
        else:
            right = j / parts
            rate = _event_at(y, q, right, 0, cartesian)
        if rate <= 0.0:
            stop = _crossing(y, q, 0, cartesian, left, right, rate_left, rate)
            excess = _event_at(y, q, stop, 1, cartesian)
            if excess < 0.0:
                sigma, outcome = stop, STOPPED
            else:  # L grows until L′ = 0, so L = 1 before the stop is one crossing in [0, stop]
                sigma, outcome = _crossing(y, q, 1, cartesian, 0.0, stop, excess_start, excess), FULL
            break
        left, rate_left = right, rate
    if sigma > 1.0 and excess_new >= 0.0:
        sigma, outcome = _crossing(y, q, 1, cartesian, 0.0, 1.0, excess_start, excess_new), FULL
    if sigma > 1.0:
        return sigma, outcome, y
    return sigma, outcome, _dense_state(y, q, sigma)


@kernel(int64(FLOATS, STATES, int64, float64, STATE))
def _record(times_out, states_out, row, t, state):
    """Write ``t`` and ``state`` to row ``row`` of the record if it has room; the number of rows written."""
    if row >= times_out.shape[0]:
        return row
    times_out[row] = t
    for i in range(6):
        states_out[row, i] = state[i]
    return row + 1


ORBIT_ARGS = (int64, float64, float64, float64, float64, float64)
"""The numba types of the model arguments every stepper piece passes to ``_f``: model, length_ratio, mass_fraction,
tether_mass, eccentricity, anomaly."""


@kernel(Tuple((STATE, STATE, float64))(float64, float64, float64, float64, float64, float64, float64, float64,
                                       *ORBIT_ARGS))
def _start(lp0, tension, drag, pitch, roll, initial_length, rtol, atol, model, length_ratio, mass_fraction,
           tether_mass, eccentricity, anomaly):
    """(y, k1, h): the integrated state at release from rest (arguments as :func:`deploy`), its derivative, and
    :func:`initial_step` (before ``max_step`` caps it)."""
    y = (initial_length, lp0, pitch, 0.0, roll, 0.0)
    if model != SPHERICAL:
        y = cartesian_from_spherical(y)
    k1 = _f(y, 0.0, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    h = initial_step(y, k1, tension, drag, rtol, atol, model, length_ratio, mass_fraction, tether_mass, eccentricity,
                     anomaly)
    return y, k1, h


@kernel(boolean(float64, float64))
def _step_underflows(t, h):
    """Whether the step size ``h`` at ``t`` is too small (or not finite) to go on: the run has failed."""
    return h <= 10.0 * 2.220446049250313e-16 * _max(abs(t), 1e-300) or not math.isfinite(h)


ATTEMPT = Tuple((STATE, STATE, STATE, STATE, STATE, STATE, float64, boolean))
"""What :func:`_attempt` returns: y_new, k3 … k7, the error norm, and whether all of it is finite."""


@kernel(ATTEMPT(STATE, STATE, float64, float64, float64, float64, float64, float64, *ORBIT_ARGS))
def _attempt(y, k1, t, h, tension, drag, rtol, atol, model, length_ratio, mass_fraction, tether_mass, eccentricity,
             anomaly):
    """One Dormand–Prince step attempt of size ``h`` from ``(t, y)``, ``k1`` = f(t, y).

    Returns ``(y_new, k3, k4, k5, k6, k7, error_norm, finite)``: the 5th-order solution at t + h, the stages the
    continuous extension needs (``k7`` = f(t + h, y_new)), SciPy's rms norm of the error estimate, and whether
    the norm, ``y_new`` and ``k7`` are all finite.  The lane kernel (:mod:`~tetherlib.core.lanes`) calls it for
    every lane with the same arguments, so that both do the same operations in the same order.
    """
    # The stages: y + h Σ_j a_ij k_j, the sum in the order of the tableau's row.
    k2 = _f(_plus_times(y, h * A21, k1), t + C2 * h, tension, drag, model, length_ratio, mass_fraction,
            tether_mass, eccentricity, anomaly)
    k3 = _f(_plus_times(y, h, _plus_times(_times(A31, k1), A32, k2)), t + C3 * h,
            tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    k4 = _f(_plus_times(y, h, _plus_times(_plus_times(_times(A41, k1), A42, k2), A43, k3)), t + C4 * h,
            tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    k5 = _f(_plus_times(y, h, _plus_times(_plus_times(_plus_times(_times(A51, k1), A52, k2), A53, k3), A54, k4)),
            t + C5 * h, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    k6 = _f(_plus_times(y, h, _plus_times(_plus_times(_plus_times(_plus_times(_times(A61, k1), A62, k2), A63, k3),
                                                      A64, k4), A65, k5)),
            t + h, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    y_new = _plus_times(y, h, _plus_times(_plus_times(_plus_times(_plus_times(_times(B1, k1), B3, k3), B4, k4),
                                                      B5, k5), B6, k6))
    k7 = _f(y_new, t + h, tension, drag, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
    # The rms norm of the error estimate h Σ E_i k_i, scaled by atol + rtol max(|y|, |y_new|).
    error = _times(h, _plus_times(_plus_times(_plus_times(_plus_times(_plus_times(_times(E1, k1), E3, k3), E4, k4),
                                                                      E5, k5), E6, k6), E7, k7))
    error_norm = _rms_norm(error, y, y_new, rtol, atol)
    return y_new, k3, k4, k5, k6, k7, error_norm, math.isfinite(error_norm) and _all_finite(y_new, k7)


@kernel(float64(float64))
def _power(error_norm):
    """``error_norm ** ERROR_EXPONENT``, the controller's power (libm's ``pow``; +∞ for 0, as C's ``pow``, where
    numba's default error model would raise).  The lane kernel computes most of these in vector arithmetic,
    :func:`tetherlib.core.fifth_root.power_of_error`, the same bits."""
    return error_norm**ERROR_EXPONENT if error_norm != 0.0 else math.inf


@kernel(float64(float64, float64, boolean))
def _shrunk_step(h, power, finite):
    """The step size after a rejected attempt (error norm ≥ 1, or something not finite), ``power`` = :func:`_power`
    of its error norm (not read where the attempt is not finite)."""
    if not finite:
        return h * MIN_FACTOR
    return h * _max(MIN_FACTOR, SAFETY * power)


@kernel(float64(float64, float64, float64, boolean))
def _grown_step(h, error_norm, power, rejected_last):
    """The next step size after an accepted step (``max_step`` not yet applied): SciPy's controller; ``power`` =
    :func:`_power` of ``error_norm``."""
    if error_norm == 0.0:
        factor = MAX_FACTOR
    else:
        factor = _min(MAX_FACTOR, SAFETY * power)
    if rejected_last:
        factor = _min(1.0, factor)
    return h * factor


@kernel(Tuple((float64, float64, boolean, boolean))(STATE, STATE, STATE, STATE, boolean, int64))
def _event_suspected(y, k1, y_new, k7, cartesian, event_checks):
    """Whether an accepted step from ``y`` (derivative ``k1``) to ``y_new`` (``k7``) is to be searched for an event.

    Returns ``(rate_new, excess_new, dip, search)``: the L′-signed event quantity and L − 1 at the step's end,
    whether L′ may dip below 0 inside the step and recover, and whether :func:`_locate` is to search the step.
    """
    rate_new = _event_value(y_new, 0, cartesian)
    excess_new = _event_value(y_new, 1, cartesian)
    # L′ may dip below 0 and recover inside one step: where its slope turns from − to +,
    # the step is searched too, so that such a stop is not stepped over.
    dip = False
    if event_checks == 0 and rate_new > 0.0 and excess_new < 0.0:
        # d/dt of the L′-signed quantity at both ends of the step: L″, or |v|² + r·a
        if cartesian:
            slope = (y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
                     + y[0] * k1[3] + y[1] * k1[4] + y[2] * k1[5])
            slope_new = (y_new[3] * y_new[3] + y_new[4] * y_new[4] + y_new[5] * y_new[5]
                         + y_new[0] * k7[3] + y_new[1] * k7[4] + y_new[2] * k7[5])
        else:
            slope, slope_new = k1[1], k7[1]
        dip = slope < 0.0 and slope_new > 0.0
    return rate_new, excess_new, dip, rate_new <= 0.0 or excess_new >= 0.0 or dip or event_checks > 1


EVENT = Tuple((float64, float64, int64, STATE))
"""What :func:`_step_event` returns: σ (> 1: no event), final length, outcome, state at the event."""


@kernel(EVENT(STATE, float64, STATE, STATE, STATE, STATE, STATE, STATE, STATE, boolean, int64))
def _step_event(y, h, k1, k3, k4, k5, k6, k7, y_new, cartesian, event_checks):
    """The terminal event on an accepted step from ``y`` to ``y_new`` (stages as :func:`_locate`), if any.

    Returns ``(sigma, final_length, outcome, state_event)``: σ in (0, 1] where the event is (σ > 1, and the other
    three meaningless, when there is none), L̃ there, :data:`STOPPED` or :data:`FULL`, and the state there in the
    integrated form.
    """
    rate_new, excess_new, dip, search = _event_suspected(y, k1, y_new, k7, cartesian, event_checks)
    if search:
        sigma, outcome, state_event = _locate(y, h, k1, k3, k4, k5, k6, k7, cartesian, event_checks, dip,
                                              rate_new, excess_new)
        if sigma <= 1.0:
            if outcome == FULL:
                final_length = 1.0
            elif cartesian:
                final_length = math.sqrt(state_event[0] * state_event[0] + state_event[1] * state_event[1]
                                         + state_event[2] * state_event[2])
            else:
                final_length = state_event[0]
            return sigma, final_length, outcome, state_event
    return 2.0, math.nan, STOPPED, y_new


@kernel(Tuple((float64, int64, int64, float64, int64, STATE))(
    float64, float64, float64, float64, float64, float64, float64, float64, float64, int64, int64, float64, float64,
    float64, float64, float64, int64, FLOATS, STATES))
def deploy(lp0, tension, drag, pitch, roll, initial_length, rtol, atol, max_step, max_steps,
           model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks, times_out,
           states_out):
    """Integrate one deployment from rest in the orbital frame until a terminal event.

    Parameters
    ----------
    lp0, tension, drag : float
        L̃′₀, T̃₀ and k̃ (Eq. 7; k̃ = 0 is the paper's model).  For the eccentric models ``lp0`` is dL̃/dν at
        the release and T̃₀ is in units of the mean motion (:func:`tetherlib.orbit.release_speed`).
    pitch, roll : float
        Initial position θ₀, φ₀, rad.
    initial_length : float
        L̃(0).
    rtol, atol : float
        Relative and absolute error tolerances.
    max_step : float
        Largest step size allowed in the independent variable (``math.inf`` for none).
    max_steps : int
        Largest number of step attempts before the run is declared failed.
    model : int
        :data:`~tetherlib.core.equations.SPHERICAL` (0): the paper's Eqs. (4)–(6),
        :func:`~tetherlib.core.equations.rhs`; ``LINEAR`` (1): the same model in Cartesian form,
        :func:`~tetherlib.core.equations.rhs_cartesian`; ``EXACT`` (2): inverse-square gravity on
        each end body, :func:`~tetherlib.core.equations.rhs_exact` (Cartesian); ``MASSIVE`` (3): a
        straight tether with mass, :func:`~tetherlib.core.equations.rhs_massive` (Cartesian); ``ECCENTRIC`` (4)
        and ``ECCENTRIC_EXACT`` (5): the centre of mass on a Keplerian ellipse, linear or exact gravity,
        :func:`~tetherlib.core.equations.rhs_eccentric`, :func:`~tetherlib.core.equations.rhs_eccentric_exact`
        (Cartesian), integrated in the true anomaly: the independent variable is ν − ν₀ and ′ = d/dν.
    length_ratio, mass_fraction : float
        ε = L_f/(R_e + h) (``EXACT``; L_f/a for ``ECCENTRIC_EXACT``) and m_A/(m_A + m_B) (``EXACT``,
        ``ECCENTRIC_EXACT`` and ``MASSIVE``; ignored otherwise).
    tether_mass : float
        μ = ρL_f/m̄ of ``MASSIVE`` (ignored otherwise).
    eccentricity, anomaly : float
        e and the true anomaly ν₀ at release, rad, of the eccentric models (ignored otherwise).
    event_checks : int
        0 (the library): every step is searched for the stop, including a dip of L′ below 0
        inside the step.  n ≥ 1: emulate a detector that checks the sign of L′ only at n
        equally spaced points of each step (1: the step ends, as ``ode45``).
    times_out, states_out : float arrays, shapes (n,) and (n, 6)
        Where accepted steps are written, in the integrated form and variable (n = 0 records nothing).

    Returns
    -------
    final_length : float
        L̃ at the terminal event (1 for full deployment, NaN if failed).
    outcome : int
        :data:`STOPPED`, :data:`FULL` or :data:`FAILED`.
    accepted : int
        Number of accepted steps.
    final_time : float
        The independent variable at the event: t̃, or ν − ν₀ for the eccentric models.
    recorded : int
        Number of rows written to ``times_out``/``states_out``.
    end_state : tuple of 6 floats
        The state at the event in rotating-frame Cartesian form ``(x, y, z, x′, y′, z′)``
        whichever form was integrated (NaN if failed).
    """
    cartesian = model != SPHERICAL
    y, k1, h = _start(lp0, tension, drag, pitch, roll, initial_length, rtol, atol, model, length_ratio, mass_fraction,
                      tether_mass, eccentricity, anomaly)
    t = 0.0
    recorded = _record(times_out, states_out, 0, t, y)
    h = _min(h, max_step)
    accepted = 0
    rejected_last = False
    for _ in range(max_steps):
        if _step_underflows(t, h):
            break
        y_new, k3, k4, k5, k6, k7, error_norm, finite = _attempt(y, k1, t, h, tension, drag, rtol, atol, model,
                                                                 length_ratio, mass_fraction, tether_mass,
                                                                 eccentricity, anomaly)
        power = _power(error_norm)
        if not finite or error_norm >= 1.0:
            h = _shrunk_step(h, power, finite)
            rejected_last = True
            continue
        accepted += 1
        # Terminal events inside [t, t + h], located on the continuous extension.
        sigma, final_length, outcome, state_event = _step_event(y, h, k1, k3, k4, k5, k6, k7, y_new, cartesian,
                                                                event_checks)
        if sigma <= 1.0:
            final_time = t + sigma * h
            recorded = _record(times_out, states_out, recorded, final_time, state_event)
            end_state = state_event if cartesian else cartesian_from_spherical(state_event)
            return final_length, outcome, accepted, final_time, recorded, end_state
        t += h
        y = y_new
        k1 = k7
        recorded = _record(times_out, states_out, recorded, t, y)
        h = _min(_grown_step(h, error_norm, power, rejected_last), max_step)
        rejected_last = False
    return math.nan, FAILED, accepted, t, recorded, (math.nan, math.nan, math.nan, math.nan, math.nan, math.nan)


def method_constants():
    """Every constant of :func:`deploy` by name: tableau, dense output, step controller, outcome codes.

    For ports of the kernel to another language (the book's explorer integrates in the browser):
    they take the numbers from here, so that none is typed twice.  Tuples become lists.
    """
    from .equations import _POLE_COS

    names = ("C2", "C3", "C4", "C5", "A21", "A31", "A32", "A41", "A42", "A43", "A51", "A52", "A53", "A54",
             "A61", "A62", "A63", "A64", "A65", "B1", "B3", "B4", "B5", "B6", "E1", "E3", "E4", "E5", "E6", "E7",
             "P1", "P3", "P4", "P5", "P6", "P7", "SAFETY", "MIN_FACTOR", "MAX_FACTOR", "ERROR_EXPONENT",
             "ROOT_ITERATIONS", "STOPPED", "FULL", "FAILED")
    values = {name: globals()[name] for name in names}
    values = {name: list(value) if isinstance(value, tuple) else value for name, value in values.items()}
    values["POLE_COS"] = _POLE_COS
    return values
