"""The validators every entry point shares: each returns the value it checked, normalised, or raises a
one-line ``ValueError`` that names the parameter and the range it must lie in.

This is the one place where inputs are checked, as ``scipy/integrate/_ivp/common.py`` (``validate_tol``,
``validate_max_step``, ...) is for scipy's solvers.  :class:`tetherlib.options.Options` builds the options of a
computation from them; the entry points check their own arguments (a pair (L̃′₀, T̃₀), an attitude, a range of
a design) with them too.  A caller with names of its own (the command line's ``--rtol``) passes them as
``name`` or rewrites the message (:func:`tetherlib.cli.option_names`).
"""

import math
import os
import sys
import tempfile
from numbers import Real
from pathlib import Path

import numpy as np

from .core.constants import EARTH_RADIUS_M


def check_number(name, value, low=-math.inf, high=math.inf, low_open=False, high_open=False):
    """Return ``value`` as float after checking it is finite and inside the interval.

    The interval is ``[low, high]``; ``low_open``/``high_open`` exclude an end.
    """
    if type(value) is float and value - value == 0.0 and (low < value if low_open else low <= value) and (
            value < high if high_open else value <= high):
        return value  # the common case (a finite float inside), without the ABC checks and the message's interval
    interval = _interval(low, high, low_open, high_open)
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (Real, np.floating, np.integer)):
        raise ValueError(f"{name} must be a real number in {interval}, got {_short(value)}")
    value = _as_float(name, value, f"in {interval}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number in {interval}, got {value!r}")
    below = value <= low if low_open else value < low
    above = value >= high if high_open else value > high
    if below or above:
        raise ValueError(f"{name} must be in {interval}, got {value!r}")
    return value


def _as_float(name, value, where):
    """``float(value)`` of a real number, or a one-line ``ValueError`` for one no float can hold (an int or a fraction
    beyond ±1.8e308, which ``float`` refuses with an ``OverflowError`` that names no parameter)."""
    try:
        return float(value)
    except OverflowError:
        size = f"an integer of {_digits(value)} digits" if isinstance(value, int) else "a number"
        raise ValueError(f"{name} must be a real number {where}, got {size}, too large for a float "
                         f"(the largest is {FLOAT_MAX:.4g})") from None


def check_flag(name, value):
    """A switch (``cache``, ``keep_maps``, ``use_symmetry``, ``progress``, ``verify``): ``True`` or ``False``, a numpy
    bool too; returned as ``bool``.

    Anything else is refused rather than taken by its truth value: ``cache="no"`` is a non-empty string, so true,
    and would read and write the cache it was meant to keep out of.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} must be True or False, got {_short(value)}")


def check_positive(name, value):
    """A finite number > 0."""
    return check_number(name, value, 0.0, math.inf, low_open=True, high_open=True)


def check_nonnegative(name, value):
    """A finite number ≥ 0."""
    return check_number(name, value, 0.0, math.inf, high_open=True)


def check_fraction(name, value):
    """A number in the open interval (0, 1): a mass fraction, an initial length L̃(0) of the closed forms."""
    return check_number(name, value, 0.0, 1.0, low_open=True, high_open=True)


def check_array(name, values, low=-math.inf, high=math.inf, low_open=False, high_open=False):
    """A non-empty 1-D float array, every entry finite and inside the interval."""
    if isinstance(values, np.ma.MaskedArray):  # np.asarray would drop the mask and use the values under it
        masked = int(np.count_nonzero(np.ma.getmaskarray(values)))
        if masked:
            raise ValueError(f"{name} is a masked array with {masked} masked entr{'y' if masked == 1 else 'ies'}: "
                             f"pass the values to use only (e.g. {name}.compressed())")
        values = np.ma.getdata(values)
    try:
        raw = np.asarray(values)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an array of real numbers, got {_short(values)}") from None
    if raw.dtype.kind not in "iuf":  # no strings ("2"), booleans ([True]), objects or complex numbers
        raise ValueError(f"{name} must be an array of real numbers, got {_short(values)} (dtype {raw.dtype})")
    array = np.atleast_1d(raw.astype(float))
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"{name} must be a non-empty 1-D array, got shape {array.shape}")
    inside = np.isfinite(array)
    inside &= (array > low) if low_open else (array >= low)
    inside &= (array < high) if high_open else (array <= high)
    if not inside.all():  # the first entry outside, with check_number's message
        check_number(f"{name} entry", array[np.argmin(inside)], low, high, low_open, high_open)
    return array


def check_same_length(names, first, second):
    """Two checked arrays (:func:`check_array`) of one length, named ``names = (first_name, second_name)``."""
    if first.size != second.size:
        raise ValueError(f"{names[0]} and {names[1]} must have the same length, got {first.size} and {second.size}")
    return first, second


def check_choice(name, value, choices):
    """``value`` if it is one of the strings ``choices`` (a formulation, a gravity model, an engine)."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {', '.join(choices)}, got {value!r}")
    return value


def check_pair(lp0, tension):
    """The nondimensional pair of Eq. (7): L̃′₀ a finite number > 0, T̃₀ a finite number ≥ 0; as floats."""
    lp0 = check_positive("lp0", lp0)
    tension = check_nonnegative("tension", tension)
    return lp0, tension


def check_range(name, values, low=0.0, low_open=False):
    """A (low, high) pair, low ≤ high, both in the allowed interval; a single number is (v, v)."""
    if np.ndim(values) == 0:
        values = (values, values)
    try:
        first, second = values
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (low, high) pair of numbers, got {values!r}") from None
    first = check_number(name, first, low, math.inf, low_open=low_open, high_open=True)
    second = check_number(name, second, low, math.inf, low_open=low_open, high_open=True)
    if first > second:
        raise ValueError(f"{name} must have low <= high, got low {first:g} > high {second:g}")
    return first, second


def check_max_step(max_step, name="max_step"):
    """The largest step in t̃: a number in (0, inf] (inf: no limit but the error control's)."""
    if isinstance(max_step, (bool, np.bool_)) or not isinstance(max_step, (Real, np.floating, np.integer)):
        raise ValueError(f"{name} must be a number in (0, inf], got {_short(max_step)}")
    value = _as_float(name, max_step, "in (0, inf]")
    if not value > 0:  # NaN too
        raise ValueError(f"{name} must be a number in (0, inf], got {value!r}")
    return value


BISECTION_TOLERANCE_MIN = sys.float_info.epsilon
"""Smallest relative bracket width a bisection on floats can reach, ε = 2⁻⁵² ≈ 2.2e-16.

A bracket [low, high] of two adjacent floats is ulp(low) ≤ ε·low ≤ ε·high wide, and its midpoint rounds to one
of its ends, so it never narrows further: a loop run until ``high - low <= tolerance * high`` ends for every
``tolerance ≥ ε`` and, below it, may halve the same bracket for ever.
"""


def check_relative_tolerance(name, value, high=0.1):
    """A relative bracket width of a bisection: a number in [:data:`BISECTION_TOLERANCE_MIN`, ``high``]."""
    interval = _interval(BISECTION_TOLERANCE_MIN, high, False, False)
    if isinstance(value, (Real, np.floating, np.integer)) and not isinstance(value, (bool, np.bool_)):
        number = _as_float(name, value, f"in {interval}")
        if 0.0 <= number < BISECTION_TOLERANCE_MIN:
            raise ValueError(f"{name} must be in {interval}: a bracket of two adjacent floats is about that wide "
                             f"relative to its upper end, and bisection cannot narrow it further; got {number!r}")
    return check_number(name, value, BISECTION_TOLERANCE_MIN, high)


def check_step_deg(step_deg, name="step_deg"):
    """The initial-position grid step: a divisor of 90°, i.e. 90/n for a whole n ≥ 1."""
    step_deg = check_number(name, step_deg, 0.0, 90.0, low_open=True)
    count = 90.0 / step_deg
    if abs(count - round(count)) > 1e-9 * count:
        raise ValueError(f"{name} must divide 90 (90/n degrees for a whole n >= 1), got {step_deg!r}")
    return step_deg


def check_attitude(pitch_deg, roll_deg):
    """One initial position (θ₀, φ₀) in degrees, each in [−90, 90]; returned as floats."""
    return check_number("pitch_deg", pitch_deg, -90.0, 90.0), check_number("roll_deg", roll_deg, -90.0, 90.0)


def check_tolerances(rtol, atol):
    """The Dormand–Prince error tolerances: rtol in [1e-13, 0.1), atol in [:data:`ATOL_MIN`, 0.1)."""
    rtol = check_number("rtol", rtol, 1e-13, 0.1, high_open=True)
    atol = check_number("atol", atol, ATOL_MIN, 0.1, high_open=True)  # the lower end: kernel_limits
    return rtol, atol


def check_whole(name, value, low, high):
    """A whole number (an int, not a bool or a float) in [low, high]; returned as int."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {_short(value)}")
    if not low <= value <= high:
        raise ValueError(f"{name} must be a whole number in [{low}, {high}], got {_short(value)}")
    return int(value)


def _short(values, limit=60):
    """``repr(values)``, cut at ``limit`` characters (an int too long for ``repr``, over 4300 digits, by its size)."""
    try:
        text = repr(values)
    except ValueError:  # sys.get_int_max_str_digits()
        return f"an integer of {_digits(values)} digits"
    return text if len(text) <= limit else text[:limit] + "..."


def _digits(value):
    """The decimal digits of the int ``value`` (about, beyond the 4300 that ``str`` converts)."""
    try:
        return str(len(str(abs(value))))
    except ValueError:
        return f"about {round(abs(value).bit_length() * math.log10(2))}"


def check_initial_length(initial_length, name="initial_length"):
    """L̃(0) in [√τ, 1): its square must be a normal float (:func:`kernel_limits`)."""
    return check_number(name, initial_length, SQRT_TINY, 1.0, high_open=True)


UNITS_M = {"m": 1.0, "km": 1e3}
"""Metres per unit of the lengths :func:`check_altitude` and :func:`check_tether_length` accept."""


def check_altitude(altitude, name="altitude_m", unit="m", earth_radius_m=EARTH_RADIUS_M):
    """An orbit altitude h ≥ 0 in ``unit``, up to where (R_e + h)³ in Ω² = μ/(R_e + h)³ is a finite float
    (:data:`RADIUS_MAX_M`)."""
    return check_number(name, altitude, 0.0, (RADIUS_MAX_M - earth_radius_m) / UNITS_M[unit], high_open=True)


def check_tether_length(altitude, length, name="length_m", unit="m"):
    """A tether length L_f shorter than half the orbit radius R_e + h, both in ``unit``.

    Either gravity model: Eq. (7) assumes L_f ≪ R_e + h, and at L_f ≥ R_e + h an end body would pass the
    Earth's centre.
    """
    limit = 0.5 * (EARTH_RADIUS_M / UNITS_M[unit] + altitude)
    if length >= limit:
        raise ValueError(f"{name} must be below half the orbit radius, {limit:g} {unit}, got {length!r}")
    return length


def _interval(low, high, low_open, high_open):
    left = "(" if low_open or low == -math.inf else "["
    right = ")" if high_open or high == math.inf else "]"
    return f"{left}{_fmt(low)}, {_fmt(high)}{right}"


def _fmt(x):
    if x == math.inf:
        return "inf"
    if x == -math.inf:
        return "-inf"
    return f"{x:.6g}"


# --------------------------------------------------------------------------------------------
# The range of inputs the integrator handles (derived from its floating-point arithmetic)
# --------------------------------------------------------------------------------------------

FLOAT_MAX = sys.float_info.max
"""Largest finite float, F ≈ 1.80e308."""
FLOAT_TINY = sys.float_info.min
"""Smallest normal float, ≈ 2.23e-308."""
SQRT_TINY = math.sqrt(FLOAT_TINY)
"""√(smallest normal float) ≈ 1.49e-154: the smallest L̃(0) and L̃′₀ whose squares and product are normal."""
SQRT_MAX_SIXTH = math.sqrt(FLOAT_MAX / 6.0)
"""√(F/6) ≈ 5.47e153: a sum of six squares of numbers up to this stays finite."""
RADIUS_MAX_M = FLOAT_MAX ** (1.0 / 3.0) / 2.0
"""Largest orbit radius R_e + h, m, whose cube (in Ω² = μ/(R_e + h)³) is a finite float, with a factor 8 to spare."""
GRAVITY_BOUND = 64.0
"""Bound on the gravity terms of the acceleration per unit L̃ at the release (linear: 3; exact: 55)."""


def kernel_limits(atol):
    """The largest L̃′₀, T̃₀ and k̃ L̃′₀² the integrator (``tetherlib.core.stepper.deploy``) handles at ``atol``.

    Derivation.  Let F ≈ 1.80e308 be the largest float and τ ≈ 2.23e-308 the smallest normal
    one.  The run starts at r = L₀ e, v = L̃′₀ e (|e| = 1) and evaluates, in this order:

    1. the length |r| = √(x² + y² + z²) and L̃′ = r·v/|r| (Cartesian form; the pull T̃/|r| and
       Eqs. 4–6's L̃′/L̃ divide by it).  x² + y² + z² = L₀² is a normal float, so |r| = L₀ > 0 to
       full precision, iff L₀ ≥ √τ ≈ 1.49e-154; below ≈ 1.6e-162 it is 0 and the first division
       by |r| raises ``ZeroDivisionError``.  With L̃′₀ ≥ √τ too, the stop event's function r·v =
       L₀ L̃′₀ ≥ τ starts as a normal positive number and v·v = L̃′₀² does not underflow.
    2. the derivative f(y₀) = (v, a) with a = (2v_y + 3x, −2v_x, −z) − (T̃₀ + k̃ L̃′₀²) r/|r|
       (linear gravity; exact gravity replaces 3x and −z by terms of size ≤ 55 L₀ while
       ε L₀ < 1/2, since |x̂ + u| ≥ 1/2 there bounds d(u) by 7 and its gradient by 48).  Every
       component is at most M = 2 L̃′₀ + 64 L₀ + T̃₀ + k̃ L̃′₀².
    3. Hairer's starting step: d₁ = rms(f_i / (atol + rtol |y_i|)) ≤ M/atol is a root mean
       square of six squares, finite iff each square is, which M/atol ≤ √(F/6) guarantees.  If
       d₁ overflows, h₀ = 0.01 d₀/d₁ = 0 and d₂ = … / h₀ raises ``ZeroDivisionError`` (an
       exception, not a failed run; d₀ ≤ 1/rtol never overflows).  With d₁ finite h₀ > 0, and an
       overflow of d₂ only gives h = 0: a run reported as failed, not an exception.
    4. every later step: an overflow anywhere makes the error norm non-finite, the step is
       rejected and shrunk, and a step that underflows ends the run as failed (NaN length).

    So the integrator is safe iff L₀, L̃′₀ ≥ √τ and M ≤ atol √(F/6).  Splitting that budget
    in four equal parts, one per term, gives bounds that name one parameter each:
    with Q = atol √(F/6) / 4, L̃′₀ ≤ Q/2, T̃₀ ≤ Q, k̃ L̃′₀² ≤ Q, and 64 L₀ < 64 ≤ Q, that is
    atol ≥ 256/√(F/6) ≈ 4.7e-152.  At the default atol = 1e-10: L̃′₀ ≤ 6.8e142, T̃₀ ≤ 1.4e143.

    Returns
    -------
    dict
        ``lp0``, ``tension``, ``drag_speed_sq`` (the bound on k̃ L̃′₀²), ``atol_min``.
    """
    quarter = atol * SQRT_MAX_SIXTH / 4.0
    return {"lp0": quarter / 2.0, "tension": quarter, "drag_speed_sq": quarter,
            "atol_min": 4.0 * GRAVITY_BOUND / SQRT_MAX_SIXTH}


ATOL_MIN = 4.0 * GRAVITY_BOUND / SQRT_MAX_SIXTH
"""Smallest absolute tolerance the integrator handles (:func:`kernel_limits`), ≈ 4.7e-152."""


def check_kernel_range(lp0, tension, drag, atol, names=None, factors=(1.0, 1.0)):
    """Raise a one-line ``ValueError`` unless (L̃′₀, T̃₀, k̃) lie in the range of :func:`kernel_limits`.

    ``lp0`` and ``tension`` may be arrays (every entry is checked, the extreme one is named);
    ``names`` maps ``"lp0"``, ``"tension"``, ``"drag"`` to the names the message uses.  ``factors``: what the
    integrator's L̃′₀ and T̃₀ are at most, per unit of the ones given (a release on an ellipse:
    :func:`tetherlib.orbit.release_factors`); the bounds are divided by them.
    """
    limits = kernel_limits(atol)
    if factors != (1.0, 1.0):
        speed, pull = factors
        limits = {"lp0": limits["lp0"] / speed, "tension": limits["tension"] / pull,
                  "drag_speed_sq": limits["drag_speed_sq"] / (speed * speed)}
    if type(lp0) is float and type(tension) is float:  # one pair (a map's): no arrays to make
        low = high = lp0
        highest_tension = tension
    else:
        lp0 = np.asarray(lp0, dtype=float)
        low, high = float(lp0.min()), float(lp0.max())
        highest_tension = float(np.asarray(tension, dtype=float).max())
    if not (low < SQRT_TINY or high > limits["lp0"] or highest_tension > limits["tension"]
            or drag * high * high > limits["drag_speed_sq"]):
        return
    names = {"lp0": "lp0", "tension": "tension", "drag": "drag", "atol": "atol", **(names or {})}
    why = f"(the range the integrator handles at {names['atol']}={atol:g}; see tetherlib._validation.kernel_limits)"
    if low < SQRT_TINY or high > limits["lp0"]:
        value = low if low < SQRT_TINY else high
        raise ValueError(f"{names['lp0']} must be in [{SQRT_TINY:.3g}, {limits['lp0']:.3g}] {why}, got {value!r}")
    if highest_tension > limits["tension"]:
        raise ValueError(f"{names['tension']} must be in [0, {limits['tension']:.3g}] {why}, "
                         f"got {highest_tension!r}")
    if drag * high * high > limits["drag_speed_sq"]:
        bound = limits["drag_speed_sq"] / (high * high)
        raise ValueError(f"{names['drag']} must be in [0, {bound:.3g}] at {names['lp0']} up to {high:g} {why}, "
                         f"got {drag!r}")


# --------------------------------------------------------------------------------------------
# Memory
# --------------------------------------------------------------------------------------------

DEFAULT_MEMORY_BUDGET_GIB = 4.0
"""Memory a single call may plan to use, GiB, unless ``TETHERLIB_MEMORY_BUDGET_GIB`` says otherwise."""
BYTES_PER_ATTITUDE = 256
"""Bytes a deployment map holds per initial attitude while it is built (its arrays and temporaries)."""
BYTES_PER_TRAJECTORY = 128
"""Bytes a sweep chunk holds per trajectory while it is integrated."""
BYTES_PER_PAIR = 96
"""Bytes a sweep holds per (L̃′₀, T̃₀) pair besides the maps (grids, results and their concatenation)."""


def memory_budget():
    """The memory budget in bytes: ``$TETHERLIB_MEMORY_BUDGET_GIB`` GiB (a number > 0), else 4 GiB."""
    text = os.environ.get("TETHERLIB_MEMORY_BUDGET_GIB", "").strip()
    gib = DEFAULT_MEMORY_BUDGET_GIB
    if text:
        try:
            gib = float(text)
        except ValueError:
            gib = math.nan
        if not (math.isfinite(gib) and gib > 0):
            raise ValueError(f"TETHERLIB_MEMORY_BUDGET_GIB must be a number > 0 (GiB), got {text!r}")
    return gib * 2**30


def _size(nbytes):
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20)):
        if nbytes >= scale:
            return f"{nbytes / scale:.3g} {unit}"
    return f"{nbytes / 2**10:.3g} KiB"


def check_memory(name, value, nbytes, what, advice):
    """A one-line ``ValueError`` naming ``name`` if ``nbytes`` exceeds :func:`memory_budget`."""
    budget = memory_budget()
    if nbytes > budget:
        raise ValueError(f"{name} = {value!r} makes {what}, about {_size(nbytes)}, over the memory budget of "
                         f"{_size(budget)} (TETHERLIB_MEMORY_BUDGET_GIB); {advice}")


def check_map_memory(step_deg, name="step_deg", maps=1):
    """The IP grid of ``step_deg`` (checked) must fit the memory budget."""
    side = 2 * round(90.0 / step_deg) + 1
    nbytes = maps * side * side * BYTES_PER_ATTITUDE
    if nbytes > memory_budget():
        largest = int(math.isqrt(int(memory_budget() // (maps * BYTES_PER_ATTITUDE))))
        count = max(1, (largest - 1) // 2)
        check_memory(name, step_deg, nbytes, f"a {side} x {side} grid of initial attitudes",
                     f"the smallest step within it is 90/{count} = {90 / count:.4g} degrees")
    return side


def check_attitudes_memory(name, count, unit="attitudes a call"):
    """``count`` trajectories from initial attitudes given one by one (:func:`tetherlib.deploy_attitudes`, a chapter's
    Monte Carlo ``samples``) must fit the memory budget, at :data:`BYTES_PER_ATTITUDE` each as for a map; the
    message says how many ``unit`` fit."""
    nbytes = count * BYTES_PER_ATTITUDE
    largest = int(memory_budget() // BYTES_PER_ATTITUDE)
    check_memory(name, count, nbytes, f"{count} trajectories to integrate at once", f"at most {largest} {unit} fit")
    return count


# --------------------------------------------------------------------------------------------
# Files
# --------------------------------------------------------------------------------------------

def check_output_path(name, path, suffix=".npz"):
    """Check, before any work, that ``path`` can be written: its suffix, no folder there, a writable folder, names
    within the file system's lengths (:func:`_check_name_lengths`)."""
    from .cache import temporary_affixes

    text = os.fspath(path)
    if not text.endswith(suffix):
        raise ValueError(f"{name} must be a path ending in {suffix}, got {text!r}")
    target = Path(text)
    parent = target.parent
    folder = parent
    while not _exists(folder):
        folder = folder.parent
    temporary_prefix, temporary_suffix = temporary_affixes(target)
    extra = len(os.fsencode(temporary_prefix + temporary_suffix)) + TEMPORARY_RANDOM - len(os.fsencode(target.name))
    _check_name_lengths(name, target, folder, extra)  # first: a stat of a name too long raises
    if target.is_dir():
        raise ValueError(f"{name} is a directory, not a file: {text!r}")
    if not folder.is_dir():
        raise ValueError(f"{name} cannot be created: {str(folder)!r} is a file, not a directory")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{name} cannot be written: no permission to write in {str(folder)!r}")
    if folder == parent:  # try it: permissions are not the only reason a write fails (read-only mounts)
        try:  # under the very name it will be written through (save_npz_atomic), so its length is tried too
            handle, probe = tempfile.mkstemp(dir=parent, prefix=temporary_prefix, suffix=temporary_suffix)
        except OSError as error:
            raise ValueError(f"{name} cannot be written in {str(parent)!r}: {error.strerror}") from None
        os.close(handle)
        os.unlink(probe)
    return target


def _exists(path):
    """``path`` exists (False for a name the system refuses to look up, one too long, say)."""
    try:
        os.stat(path)
    except (OSError, ValueError):
        return False
    return True


TEMPORARY_RANDOM = 8
"""Characters :func:`tempfile.mkstemp` puts between a temporary file's prefix and suffix."""


def _limit(folder, name, default):
    try:
        return os.pathconf(folder, name)
    except (OSError, ValueError):
        return default


def _check_name_lengths(name, target, folder, extra):
    """The names of ``target`` below the existing ``folder`` within the file system's limits: each at most its
    NAME_MAX bytes (the file's own with the ``extra`` bytes of the temporary file it is written through), the
    whole path within PATH_MAX; checked before any work, since the write that finds out comes after it."""
    name_max = _limit(folder, "PC_NAME_MAX", 255)
    path_max = _limit(folder, "PC_PATH_MAX", 4096)
    new, below = [], target
    while below != folder:  # the names that do not exist yet, folder first (folder is an ancestor: check_output_path)
        new.insert(0, below.name)
        below = below.parent
    for index, part in enumerate(new):
        size = len(os.fsencode(part))
        allowed = name_max - (extra if index == len(new) - 1 else 0)
        if size > allowed:
            what = "file name" if index == len(new) - 1 else "folder name"
            why = (f" ({name_max}, this file system's limit, less {extra} for the temporary file it is written "
                   "through)" if index == len(new) - 1 else " (this file system's limit)")
            shown = part if len(part) <= 40 else part[:40] + "..."
            raise ValueError(f"{name} cannot be written: its {what} {shown!r} is {size} bytes long, "
                             f"over the {allowed} that fit{why}")
    size = len(os.fsencode(os.path.abspath(target))) + extra
    if size >= path_max:
        raise ValueError(f"{name} cannot be written: its path is {size - extra} bytes long, over the "
                         f"{path_max - 1 - extra} that fit (PATH_MAX {path_max}, less {extra} for the temporary file)")
