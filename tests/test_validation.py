"""Bad input: one-line ValueError naming the parameter and its allowed range."""

import dataclasses
import math

import numpy as np
import pytest

import tetherlib
from tetherlib.core.equations import EXACT, LINEAR, MASSIVE, SPHERICAL
from tetherlib.maps import compute_map
from tetherlib.options import DEFAULT_ATOL, DEFAULT_RTOL, Options
from tetherlib.sweeps import compute_sweep

GOOD = dict(altitude_m=1200e3, length_m=2850.0, tension_N=0.1, mass_kg=17.5, speed_mps=5.0)


def _one_line_naming(error, name):
    message = str(error.value)
    assert "\n" not in message
    assert message.startswith(name), message
    return message


@pytest.mark.parametrize("name, value", [
    ("altitude_m", -1.0), ("altitude_m", math.nan), ("length_m", 0.0), ("length_m", -5.0),
    ("tension_N", -0.1), ("mass_kg", -17.5), ("mass_kg", math.inf), ("speed_mps", 0.0),
    ("speed_mps", "fast"), ("speed_mps", None),
])
def test_to_nondimensional(name, value):
    with pytest.raises(ValueError) as error:
        tetherlib.to_nondimensional(**{**GOOD, name: value})
    message = _one_line_naming(error, name)
    assert "[" in message or "(" in message  # the allowed range is named


@pytest.mark.parametrize("call, name", [
    (lambda: tetherlib.to_dimensional(-1, 1, 1e6, 1e3, 10), "lp0"),
    (lambda: tetherlib.to_dimensional(1, math.nan, 1e6, 1e3, 10), "tension"),
    (lambda: tetherlib.to_dimensional(1, 1, -7e6, 1e3, 10), "altitude_m"),
    (lambda: tetherlib.orbital_rate(-6_400_000), "altitude_m"),
    (lambda: tetherlib.orbital_rate(1e6, mu_m3ps2=0), "mu_m3ps2"),
    (lambda: tetherlib.effective_mass(-12, 58), "mass_a_kg"),
    (lambda: tetherlib.effective_mass(12, 0), "mass_b_kg"),
    (lambda: tetherlib.to_nondimensional_drag(-1, 100, 10), "drag_kgpm"),
    (lambda: tetherlib.polar_final_length(0, 1, 1e-5), "lp0"),
    (lambda: tetherlib.attitude_grid(7), "step_deg"),
    (lambda: tetherlib.attitude_grid(0), "step_deg"),
    (lambda: tetherlib.log_values(0, 1, 3), "low"),
    (lambda: tetherlib.deployment_map(0.0, 1.0), "lp0"),
    (lambda: tetherlib.deployment_map(1.0, -1.0), "tension"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=7), "step_deg"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, rtol=0), "rtol"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, rtol=0.5), "rtol"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, atol=-1), "atol"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, drag=-1), "drag"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, initial_length=0), "initial_length"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, max_steps=2.5), "max_steps"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, formulation="polar"), "formulation"),
    (lambda: tetherlib.sweep([1.0, -2.0], [1.0], progress=False), "lp0_values"),
    (lambda: tetherlib.sweep([1.0], [], progress=False), "tension_values"),
    (lambda: tetherlib.sweep([1.0], [np.nan], progress=False), "tension_values"),
    (lambda: tetherlib.sweep([1.0], [1.0], rtol=0, progress=False), "rtol"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 95.0, 0.0), "pitch_deg"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0.0, -91.0), "roll_deg"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0.0, 0.0, max_step=0), "max_step"),
    (lambda: tetherlib.trajectory(math.inf, 1.0, 0.0, 0.0), "lp0"),
])
def test_public_functions(call, name):
    with pytest.raises(ValueError) as error:
        call()
    _one_line_naming(error, name)


# --------------------------------------------------------------------------------------------
# The options value every entry point builds once
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("bad, name", [
    (dict(rtol=0), "rtol"), (dict(atol=1.0), "atol"), (dict(initial_length=1.0), "initial_length"),
    (dict(max_steps=2.5), "max_steps"), (dict(drag=-1), "drag"), (dict(formulation="polar"), "formulation"),
    (dict(step_deg=7), "step_deg"), (dict(engine="tpu"), "engine"), (dict(gravity="newton"), "gravity"),
    (dict(gravity="exact"), "length_ratio"), (dict(length_ratio=0.1), "length_ratio"),
    (dict(gravity="exact", length_ratio=0.1, mass_fraction=0.5, formulation="spherical"), "gravity"),
    (dict(tether_mass_ratio=2e3), "tether_mass_ratio"),
    (dict(tether_mass_ratio=1, gravity="exact"), "tether_mass_ratio"),
    (dict(tether_mass_ratio=1, mass_fraction=1.0), "mass_fraction"),
])
def test_options_are_checked_when_made(bad, name):
    with pytest.raises(ValueError) as error:
        Options(**bad)
    _one_line_naming(error, name)
    with pytest.raises(ValueError) as error:  # a changed copy is checked again
        dataclasses.replace(Options(), **bad)
    _one_line_naming(error, name)


def test_options_carry_normalised_values_and_the_kernels_arguments():
    default = Options()
    assert (default.rtol, default.atol, default.max_steps) == (DEFAULT_RTOL, DEFAULT_ATOL, 100_000)
    assert default.step_deg == 5.0 and default.mass_fraction is None and default.engine == "cpu"
    assert default.kernel_model == (LINEAR, 0.0, 0.5, 0.0) and default.fold
    assert Options(formulation="spherical").kernel_model == (SPHERICAL, 0.0, 0.5, 0.0)
    massive = Options(tether_mass_ratio=0.2)
    assert massive.mass_fraction == 0.5 and massive.kernel_model == (MASSIVE, 0.0, 0.5, 0.2) and massive.fold
    exact = Options(gravity="exact", length_ratio=3e-4, mass_fraction=0.3, step_deg=np.int64(30))
    assert exact.kernel_model == (EXACT, 3e-4, 0.3, 0.0) and not exact.fold
    assert type(exact.step_deg) is float and exact.reduced_grid().pitch_deg.size == 7
    assert Options(step_deg=None).step_deg is None  # no grid: no step, no memory check


def test_sweep_settings_keep_the_keys_of_the_paper_model():
    """A setting at the paper's value stays out of a sweep's settings, so the cache keys computed before it stay."""
    paper = dict(step_deg=30.0, rtol=1e-8, atol=1e-10, drag=0.0, initial_length=1e-5, formulation="cartesian",
                 max_steps=100_000)
    assert Options(step_deg=30).settings == paper
    assert Options(step_deg=30, tether_mass_ratio=0.2).settings == {**paper, "tether_mass_ratio": 0.2,
                                                                    "mass_fraction": 0.5}
    assert Options(step_deg=30, gravity="exact", length_ratio=3e-4, mass_fraction=0.3).settings == {
        **paper, "gravity": "exact", "length_ratio": 3e-4, "mass_fraction": 0.3}
    assert Options(step_deg=30, use_symmetry=False).settings == {**paper, "use_symmetry": False}
    assert tetherlib.sweep([1.0], [1.0], 30, progress=False, cache=False).settings == paper


def test_an_entry_point_given_options_computes_what_the_public_function_does():
    options = Options(step_deg=30, drag=0.3, rtol=1e-6)
    given = compute_map(1.5, 1.0, options)
    public = tetherlib.deployment_map(1.5, 1.0, 30, rtol=1e-6, drag=0.3)
    for name in ("final_length", "outcome", "steps", "duration", "end_pitch_rate"):
        np.testing.assert_array_equal(getattr(given, name), getattr(public, name))
    swept = compute_sweep([1.5], [1.0], options, progress=False, cache=False, keep_maps=True)
    np.testing.assert_array_equal(swept.final_length[0, 0], public.final_length)
    with pytest.raises(ValueError, match="^lp0 must be"):
        compute_map(-1.0, 1.0, options)
