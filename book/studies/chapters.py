"""Checks for the book chapters' papermill parameters.

Each chapter's first cell after its parameters calls :func:`check_parameters`
with every parameter it takes, so a bad value fails there with the library's
one-line ``ValueError`` instead of deep inside a computation.  That includes the
memory budget (``TETHERLIB_MEMORY_BUDGET_GIB``): a grid step whose grid of initial
attitudes, or a number of Monte Carlo samples whose trajectories, would not fit is
refused there, by the library's own rule (:func:`tetherlib._validation.check_map_memory`,
:func:`~tetherlib._validation.check_attitudes_memory`), not found out by a
``MemoryError`` or the machine's swap in a later cell.
"""

from tetherlib._validation import (
    check_attitudes_memory,
    check_map_memory,
    check_nonnegative,
    check_number,
    check_positive,
    check_step_deg,
    check_tolerances,
    check_whole,
)


def _whole(low, high):
    return lambda name, value: check_whole(name, value, low, high)


def _grid_step(name, value):
    step_deg = check_step_deg(value, name)
    check_map_memory(step_deg, name)
    return step_deg


def _samples(name, value):
    return check_attitudes_memory(name, check_whole(name, value, 10, 10**7), "samples")


def _angle(name, value):
    return check_number(name, value, -90.0, 90.0)


def _anomaly_step(name, value):
    value = check_number(name, value, 0.0, 180.0, low_open=True)
    count = 360.0 / value
    if abs(count - round(count)) > 1e-9 * count:
        raise ValueError(f"{name} must divide 360 (360/n degrees for a whole n >= 2), got {value!r}")
    return value


RULES = {
    "step_deg": _grid_step,
    "log_points": _whole(2, 401),
    "grid_points": _whole(2, 60),
    "points": _whole(2, 40),
    "samples": _samples,
    "altitude_km": check_nonnegative,
    "length_km": check_positive,
    "tension_mN": check_nonnegative,
    "mass_kg": check_positive,
    "speed_mps": check_positive,
    "lp0": check_positive,
    "tension": check_nonnegative,
    "drag": check_nonnegative,
    "pitch_deg": _angle,
    "roll_deg": _angle,
    "sigma_deg": lambda name, value: check_number(name, value, 0.0, 90.0, low_open=True),
    "seed": _whole(0, 2**32 - 1),
    "margin": lambda name, value: check_number(name, value, 0.0, 1.0, high_open=True),
    "fine_step_deg": _grid_step,
    "sensitivity_step_deg": _grid_step,
    "refinements": _whole(0, 30),
    "initial_length": lambda name, value: check_number(name, value, 0.0, 1.0, low_open=True, high_open=True),
    "elastic_step_deg": _grid_step,
    "segments": _whole(2, 256),
    "elastic_missions": _whole(1, 8),
    "rebound_step_deg": _grid_step,
    "rule_step_deg": _grid_step,
    "anomaly_step_deg": _anomaly_step,
}


def check_parameters(**parameters):
    """Validate chapter parameters by name; ``rtol``/``atol`` are checked together.

    Returns nothing (so that a chapter's check cell shows no output).

    Raises
    ------
    ValueError
        One line naming the first bad parameter and its allowed range, or an unknown name.
    """
    for name, value in parameters.items():
        if name in ("rtol", "atol"):
            continue
        if name not in RULES:
            raise ValueError(f"{name} is not a parameter any chapter knows; known: "
                             f"{', '.join(sorted(RULES) + ['atol', 'rtol'])}")
        RULES[name](name, value)
    if "rtol" in parameters or "atol" in parameters:
        check_tolerances(parameters.get("rtol", 1e-8), parameters.get("atol", 1e-10))
