"""The explorers: what the page computes and draws must be what the library computes.

The in-page integrator (``tetherlib/studies/explorer.js``) is run here by Node.js, the same
ES module the browser loads, against :func:`tetherlib.deployment_map`; the book page itself is
driven in headless Chromium by ``tests/test_explorer_browser.py``.
"""

import base64
import json
import math
import re
import shutil
import subprocess

import numpy as np
import pytest

import tetherlib
from tetherlib.core import constants
from tetherlib.core.grid import reduce_grid
from tetherlib.core.stepper import method_constants
from tetherlib.maps import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, attitude_grid, integrate_reduced
from tetherlib.studies import explorer

# Pairs on no grid of the book (among them the paper's (2.02, 2.87)); (0.25, 0.13) has an IP whose
# stop is a dip of L′ below 0 that recovers inside one step; (3.3, 0.9) deploys fully from every IP.
PAIRS = [(2.02, 2.87), (0.37, 0.55), (1.2345, 13.7), (6.66, 41.3), (15.1, 150.7), (0.25, 0.13), (3.3, 0.9)]
DIP_PAIR = (0.25, 0.13)


def decode(text):
    return np.frombuffer(base64.b64decode(text), dtype=np.uint8)


def run_page_kernel(tmp_path, calls):
    """Run explorer.js under Node: ``calls`` is a list of {"map": [lp0, tension, step, settings]} or
    {"trajectory": [lp0, tension, pitch_deg, roll_deg, settings]}; returns their results."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed (make node_modules needs it)")
    shutil.copy(explorer.ESM, tmp_path / "explorer.mjs")
    (tmp_path / "input.json").write_text(json.dumps({"method": method_constants(), "calls": calls}))
    (tmp_path / "run.mjs").write_text("""
import { makeKernel, deploymentMap, trajectory } from "./explorer.mjs";
import { readFileSync } from "fs";
const input = JSON.parse(readFileSync(new URL("./input.json", import.meta.url), "utf8"));
const kernel = makeKernel(input.method);
const out = input.calls.map(call => {
  if (call.map) {
    const m = deploymentMap(kernel, ...call.map);
    return { finalLength: Array.from(m.finalLength), outcome: Array.from(m.outcome), steps: Array.from(m.steps),
             ad: m.ad, pfd: m.pfd, worst: m.worst, best: m.best, trajectories: m.trajectories };
  }
  const r = trajectory(kernel, ...call.trajectory, 0);
  return { finalLength: r.finalLength, outcome: r.outcome, steps: r.steps, finalTime: r.finalTime,
           time: r.time, x: r.x, y: r.y, z: r.z };
});
console.log(JSON.stringify(out));
""")
    done = subprocess.run([node, str(tmp_path / "run.mjs")], capture_output=True, text=True, check=True)
    return json.loads(done.stdout.replace("NaN", "null"))


def settings(rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL):
    """The page's integration settings (as MapView hands them over) for the library's defaults."""
    return {"rtol": rtol, "atol": atol, "initialLength": constants.INITIAL_LENGTH, "maxSteps": DEFAULT_MAX_STEPS,
            "drag": 0.0}


@pytest.mark.parametrize("step_deg, rtol, atol", [(5.0, 1e-8, 1e-10), (10.0, 1e-6, 1e-9)])
def test_page_kernel_gives_the_library_maps(tmp_path, step_deg, rtol, atol):
    calls = [{"map": [lp0, tension, step_deg, settings(rtol, atol)]} for lp0, tension in PAIRS]
    for (lp0, tension), page in zip(PAIRS, run_page_kernel(tmp_path, calls)):
        expected = tetherlib.deployment_map(lp0, tension, step_deg, rtol, atol)
        final = np.array(page["finalLength"]).reshape(expected.final_length.shape)
        np.testing.assert_allclose(final, expected.final_length, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(np.array(page["outcome"]).reshape(expected.outcome.shape), expected.outcome)
        np.testing.assert_array_equal(np.array(page["steps"]).reshape(expected.steps.shape), expected.steps)
        assert page["ad"] == pytest.approx(expected.average_deployment, abs=1e-9)
        assert page["pfd"] == expected.full_deployment
        assert (page["worst"]["pitchDeg"], page["worst"]["rollDeg"]) == expected.worst[:2]
        assert (page["best"]["pitchDeg"], page["best"]["rollDeg"]) == expected.best[:2]
        reduced = reduce_grid(expected.pitch_deg, expected.roll_deg)
        assert page["trajectories"] == reduced.task_pitch_deg.size


def test_the_pairs_lie_on_no_grid_of_the_book():
    from tetherlib.studies.case_studies import grid_axes
    from tetherlib.studies.paper import log_axes
    from tetherlib.sweeps import log_values

    grids = [log_axes(101), grid_axes(30), (log_values(0.2, 22.0, 16), log_values(0.1, 220.0, 16))]
    for lp0, tension in PAIRS:
        for lp0_values, tension_values in grids:
            on_grid = (np.isclose(lp0_values, lp0, rtol=1e-6).any() and np.isclose(tension_values, tension, rtol=1e-6).any())
            assert not on_grid, (lp0, tension)


def test_the_dip_pair_needs_the_dip_search():
    """Without the search inside a step (ode45's sign test at the step ends) the map of DIP_PAIR differs."""
    angles = attitude_grid(5.0)
    reduced = reduce_grid(angles, angles)
    arrays = [np.array([v]) for v in (*DIP_PAIR, 0.0)]
    def final_length(event_checks):
        return integrate_reduced(*arrays, reduced, constants.INITIAL_LENGTH, 1e-8, 1e-10, 100_000, True,
                                 event_checks).final_length

    searched, ends_only = final_length(0), final_length(1)
    assert np.max(np.abs(searched - ends_only)) > 0.1


def test_page_trajectory_is_the_library_trajectory(tmp_path):
    ips = [(30.0, 45.0), (-60.0, 10.0), (90.0, 0.0)]
    calls = [{"trajectory": [2.02, 2.87, pitch, roll, settings()]} for pitch, roll in ips]
    for (pitch, roll), page in zip(ips, run_page_kernel(tmp_path, calls)):
        expected = tetherlib.trajectory(2.02, 2.87, pitch, roll)
        assert page["steps"] == expected.steps and page["outcome"] == expected.outcome
        assert page["finalLength"] == pytest.approx(expected.final_length, abs=1e-9)
        np.testing.assert_allclose(page["time"], expected.time, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(np.column_stack([page["x"], page["y"], page["z"]]), expected.state[:, :3],
                                   rtol=0, atol=1e-9)


def test_the_script_types_no_constant_of_the_method():
    """Tableau, dense output and controller reach the page through the `method` traitlet only."""
    source = explorer.ESM.read_text()
    literals = {float(text) for text in re.findall(r"(?<![\w.])\d+\.\d+(?:e-?\d+)?", source)}
    constants_ = [v for value in method_constants().values() for v in (value if isinstance(value, list) else [value])]
    fractional = {abs(float(v)) for v in constants_ if float(v) != int(v)}
    assert literals & fractional == set()
    assert "/ 6561" not in source and "6561" not in source


def test_static_explorer_hands_the_page_the_library_constants():
    view = explorer.static_explorer(step_deg=30, log_points=4, progress=False)
    assert view.mode == "compute"
    assert view.method == method_constants()
    assert view.physics == {"mu": constants.EARTH_MU_M3PS2, "earthRadius": constants.EARTH_RADIUS_M}
    assert view.rtol == DEFAULT_RTOL and view.atol == DEFAULT_ATOL and view.initial_length == constants.INITIAL_LENGTH
    assert view.max_steps == DEFAULT_MAX_STEPS and view.drag == 0.0
    assert view.step_deg == 30.0 and view.step_choices == [30.0, 5.0, 2.5, 1.0]
    # the starting pair is Table 1, row 3 (h = 1200 km, L_f = 2.85 km, 100 mN, 17.5 kg, 5 m/s) by Eq. (7),
    # from the paper's Eq. (8) at h = 1200 km: Ω L_f = 2.8714 m/s and L_f Ω² = 0.0027482 m/s² for L_f = 3 km
    omega_squared, omega = 0.0027482 / 3000.0, 2.8714 / 3000.0
    assert view.lp0 == pytest.approx(5.0 / (omega * 2850.0), rel=1e-4)
    assert view.tension == pytest.approx(0.1 / (17.5 * 2850.0 * omega_squared), rel=1e-4)
    assert len(decode(view.log_shades_b64)) == view.log_lp0_count * view.log_tension_count == 16
    json.dumps(view.get_state(), allow_nan=False)   # what the page receives is plain JSON (no NaN)
    state_size = sum(len(str(value)) for value in view.get_state().values())
    assert state_size < 100_000, "no precomputed maps travel with the page"


def test_page_eq7_uses_the_library_constants(tmp_path):
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    shutil.copy(explorer.ESM, tmp_path / "explorer.mjs")
    physics = json.dumps({"mu": constants.EARTH_MU_M3PS2, "earthRadius": constants.EARTH_RADIUS_M})
    (tmp_path / "run.mjs").write_text(f"""import {{ toNondimensional }} from "./explorer.mjs";
console.log(JSON.stringify(toNondimensional({physics}, 1000e3, 2400, 0.185, 10, 3)));""")
    page = json.loads(subprocess.run([node, str(tmp_path / "run.mjs")], capture_output=True, text=True,
                                     check=True).stdout)
    expected = tetherlib.to_nondimensional(1000e3, 2400, 0.185, 10, 3)
    assert page == pytest.approx(expected, rel=1e-14)


def test_bad_pairs_are_rejected():
    with pytest.raises(ValueError, match=r"^lp0 must be in \[0.2, 22\]"):
        explorer.static_explorer(lp0=30.0, step_deg=30, log_points=4, progress=False)
    with pytest.raises(ValueError, match="^step_deg must divide 90"):
        explorer.static_explorer(step_deg=7.0, log_points=4, progress=False)


def test_encoding_of_a_map():
    result = tetherlib.deployment_map(1.8332, 2.1891, step_deg=10)
    codes = decode(explorer.encode_final_length(result.final_length, result.outcome)).reshape(result.final_length.shape)
    full = result.outcome == tetherlib.FULL
    assert np.all(codes[full] == explorer.FULL_CODE)
    np.testing.assert_array_equal(codes[~full], np.floor(200 * result.final_length[~full]))


def test_live_explorer_recomputes_on_every_change():
    live = explorer.live_explorer(log_points=4, progress=False)
    live.lp0.value, live.tension.value = 1.4664, 1.0943
    expected = tetherlib.deployment_map(live.lp0.value, live.tension.value)
    assert live.view.current_ad == pytest.approx(expected.average_deployment, abs=1e-12)
    live.step.value = 10.0
    assert live.view.n_angles == 19
    # dimensional inputs set the sliders through Eq. (7)
    live.inputs["tension_mN"].value, live.inputs["speed_mps"].value = 75.0, 4.0
    live._from_dimensional()
    lp0, tension = tetherlib.to_nondimensional(1200e3, 2850.0, 0.075, 17.5, 4.0)
    assert live.lp0.value == pytest.approx(lp0, rel=0.02)  # the slider snaps to its 0.005-decade step
    assert live.tension.value == pytest.approx(tension, rel=0.02)
    assert live.view.current_ad == pytest.approx(
        tetherlib.deployment_map(live.lp0.value, live.tension.value, 10.0).average_deployment, abs=1e-12)


def test_live_explorer_accepts_any_grid_step():
    live = explorer.live_explorer(step_deg=30.0, log_points=4, progress=False)
    assert live.view.n_angles == 7
    json.dumps(live.view.get_state(), allow_nan=False)
    with pytest.raises(ValueError, match="^step_deg must divide 90"):
        explorer.live_explorer(step_deg=7.0, log_points=4, progress=False)


def test_live_explorer_picture_shows_the_library_map():
    figure = explorer.live_explorer_figure(1.2345, 13.7, step_deg=30, log_points=4, progress=False)
    expected = tetherlib.deployment_map(1.2345, 13.7, 30)
    title = figure.axes[0].get_title()
    assert f"AD = {expected.average_deployment:.2f} %" in title and f"PFD = {expected.full_deployment:.2f} %" in title
    marked = [line.get_xydata().tolist() for ax in figure.axes for line in ax.get_lines()]
    assert [[1.2345, 13.7]] in marked
    assert not math.isnan(expected.average_deployment)
