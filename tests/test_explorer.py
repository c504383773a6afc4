"""The explorer: what the page computes and draws must be what the library computes.

The in-page integrator (``tetherlib/explorer.js``) is run here by Node.js, the same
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
from tetherlib import explorer
from tetherlib.core import constants
from tetherlib.core.grid import reduce_grid
from tetherlib.core.stepper import method_constants
from tetherlib.integration import integrate_reduced
from tetherlib.maps import attitude_grid
from tetherlib.options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, Options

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
             ad: m.ad, pfd: m.pfd, worst: m.worst, best: m.best, trajectories: m.trajectories,
             extremes: m.extremes };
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
    from studies.case_studies import grid_axes
    from studies.paper import log_axes
    from tetherlib.sweeps import log_values

    grids = [log_axes(101), grid_axes(30), (log_values(0.2, 22.0, 16), log_values(0.1, 220.0, 16))]
    for lp0, tension in PAIRS:
        for lp0_values, tension_values in grids:
            on_grid = (np.isclose(lp0_values, lp0, rtol=1e-6).any() and np.isclose(tension_values, tension, rtol=1e-6).any())
            assert not on_grid, (lp0, tension)


def test_the_dip_pair_needs_the_dip_search():
    """Without the search inside a step (ode45's sign test at the step ends) the map of DIP_PAIR differs."""
    options = Options(rtol=1e-8, atol=1e-10, initial_length=constants.INITIAL_LENGTH, max_steps=100_000)
    arrays = [np.array([v]) for v in DIP_PAIR]
    def final_length(event_checks):
        return integrate_reduced(*arrays, options.reduced_grid(), options, event_checks).final_length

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


def test_explorer_hands_the_page_the_library_constants():
    view = explorer.explore(step_deg=30, log_points=4)
    assert view.engine == "page"
    assert view.method == method_constants()
    assert view.physics == {"mu": constants.EARTH_MU_M3PS2, "earthRadius": constants.EARTH_RADIUS_M,
                            "standardGravity": constants.STANDARD_GRAVITY_MPS2}
    assert view.reference_tolerance == explorer.REFERENCE_TOLERANCE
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
    assert view.final_length_b64 == view.outcome_b64 == "", "the page computes the maps it draws"
    library_maps_equal(view, tetherlib.deployment_map(view.lp0, view.tension, 30.0))   # the kernel's read-back


def test_the_background_is_the_books_log_map(cache_dir):
    """The explorer (in the library) takes the paper's ranges and shades the log map of Figs. 14–15 that the
    book's studies compute (studies.paper): the same sweep, so chapter 05 reads the front page's from the cache."""
    from studies import paper
    from tetherlib.plotting import deployment_shade

    assert explorer.LP0_RANGE == paper.LOG_LP0_RANGE and explorer.TENSION_RANGE == paper.LOG_TENSION_RANGE
    view = explorer.explore(log_points=4)
    cached = sorted(cache_dir.rglob("*"))
    book = paper.log_maps(points=4, progress=False)
    assert sorted(cache_dir.rglob("*")) == cached, "the book's log map is the explorer's, read from the cache"
    shades = deployment_shade(book.average_deployment, book.full_deployment >= 100.0).astype(np.uint8)
    assert view.log_shades_b64 == base64.b64encode(shades.tobytes()).decode("ascii")
    assert view.log_range == [*paper.LOG_LP0_RANGE, *paper.LOG_TENSION_RANGE]


def run_page_functions(tmp_path, calls):
    """Call exported functions of explorer.js under Node: ``calls`` is a list of [name, [arguments]]."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    shutil.copy(explorer.ESM, tmp_path / "explorer.mjs")
    (tmp_path / "calls.json").write_text(json.dumps(calls))
    (tmp_path / "call.mjs").write_text("""import * as page from "./explorer.mjs";
import { readFileSync } from "fs";
const calls = JSON.parse(readFileSync(new URL("./calls.json", import.meta.url), "utf8"));
console.log(JSON.stringify(calls.map(([name, args]) => page[name](...args))));""")
    done = subprocess.run([node, str(tmp_path / "call.mjs")], capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def test_page_eq7_is_the_librarys_to_the_bit(tmp_path):
    """The mission panel converts with the library's constants and operations (both ways): every Table 1 row
    and Case A step gives the book's pair exactly, and the pair back gives its T₀ and L̇₀ exactly."""
    from studies.paper import CASE_A, TABLE_1

    physics = explorer.PHYSICS
    rng = np.random.default_rng(7)
    missions = [(c.altitude_m, c.length_m, c.tension_N, c.mass_kg, c.speed_mps)
                for c in (*TABLE_1, *(step.configuration for step in CASE_A))]
    missions += [(float(rng.uniform(200e3, 36000e3)), float(rng.uniform(100, 1e5)), float(rng.uniform(0, 2)),
                  float(rng.uniform(1, 500)), float(rng.uniform(0.1, 20))) for _ in range(200)]
    calls = [["toNondimensional", [physics, *m]] for m in missions]
    pairs = run_page_functions(tmp_path, calls)
    assert [tuple(pair) for pair in pairs] == [tetherlib.to_nondimensional(*m) for m in missions]
    back = run_page_functions(tmp_path, [["toDimensional", [physics, lp0, tension, m[0], m[1], m[3]]]
                                         for (lp0, tension), m in zip(pairs, missions)])
    assert [tuple(b) for b in back] == [tetherlib.to_dimensional(lp0, tension, m[0], m[1], m[3])
                                        for (lp0, tension), m in zip(pairs, missions)]
    row_3 = TABLE_1[2]
    tension_N, speed = back[2]
    assert (f"{tension_N * 1e3:.6g}", f"{speed:.6g}") == ("100", "5"), "the panel shows row 3's 100 mN and 5 m/s"
    assert (row_3.tension_N, row_3.speed_mps) == (0.1, 5.0)


def test_page_sums_the_ad_in_the_librarys_order(tmp_path):
    """Given the same final lengths, the page's AD is DeploymentMap.average_deployment to the bit (NumPy's pairwise
    summation); a plain running sum is not, for some of these maps (the test can tell them apart)."""
    maps = [tetherlib.deployment_map(lp0, tension, step) for lp0, tension in PAIRS[:4] for step in (5.0, 2.5)]
    maps += [tetherlib.deployment_map(2.02, 2.87, 1.0), tetherlib.deployment_map(0.37, 0.55, 15.0)]
    rng = np.random.default_rng(3)
    arrays = [m.final_length.ravel().tolist() for m in maps] + [rng.random(size).tolist() for size in (5, 8, 9, 127,
                                                                                                       128, 129, 300)]
    expected = [m.average_deployment for m in maps] + [100.0 * float(np.mean(a)) for a in arrays[len(maps):]]
    page = run_page_functions(tmp_path, [["averageDeployment", [a]] for a in arrays])
    assert page == expected
    def running_sum(values):   # left to right (Python's sum() compensates, since 3.12)
        total = 0.0
        for value in values:
            total += value
        return total

    assert [100.0 * (running_sum(a) / len(a)) for a in arrays] != expected


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match=r"^lp0 must be in \[0.2, 22\]"):
        explorer.explore(lp0=30.0, step_deg=30, log_points=4)
    with pytest.raises(ValueError, match="^step_deg must divide 90"):
        explorer.explore(step_deg=7.0, log_points=4)
    with pytest.raises(ValueError, match="^engine must be 'kernel'"):
        explorer.explore(step_deg=0.5, engine="page", log_points=4)
    with pytest.raises(ValueError, match="^drag must be in"):
        explorer.explore(drag=-1.0, step_deg=30, log_points=4)
    view = explorer.explore(step_deg=30, log_points=4)
    with pytest.raises(ValueError, match=r"^tension must be in \[0.1, 220\]"):
        view.tension = 0.01
    with pytest.raises(ValueError, match="^gravity='exact' needs engine='kernel'"):
        view.gravity = "exact"
    assert view.tension == pytest.approx(explorer.mission_pair()[1]) and view.gravity == "linear"


def brute_force_extremes(result):
    """Worst/best by a loop over the IPs, the rule written out (closest to the local vertical, then θ₀, φ₀)."""
    out = {}
    for name, value in (("worst", np.nanmin(result.final_length)), ("best", np.nanmax(result.final_length))):
        tied = [(math.cos(math.radians(p)) * math.cos(math.radians(r)), p, r)
                for i, p in enumerate(result.pitch_deg) for j, r in enumerate(result.roll_deg)
                if abs(result.final_length[i, j] - value) <= explorer.TIE_TOLERANCE]
        _, pitch, roll = max(tied)
        out[name] = {"final_length": float(value), "count": len(tied), "pitch_deg": pitch, "roll_deg": roll}
    return out


def test_ties_are_counted_and_the_representative_follows_the_rule(tmp_path):
    pairs = [*PAIRS, (2.02, 1.40), (1.8332, 2.1891)]
    page = run_page_kernel(tmp_path, [{"map": [lp0, tension, 5.0, settings()]} for lp0, tension in pairs])
    for (lp0, tension), shown in zip(pairs, page):
        result = tetherlib.deployment_map(lp0, tension)
        python = explorer.extremes(result.final_length, result.outcome, result.pitch_deg, result.roll_deg)
        assert python == {**brute_force_extremes(result), "all_equal": python["all_equal"]}
        assert shown["extremes"]["all_equal"] == python["all_equal"]
        for name in ("worst", "best"):   # the same IPs tie in the page; lengths agree to the page's 1e-9
            same_length = pytest.approx(python[name]["final_length"], abs=1e-9)
            assert shown["extremes"][name] == {**python[name], "final_length": same_length}, (lp0, tension)
    # the mission pair: the orbit normal (the whole φ₀ = ±90° columns, 2 × 37 IPs) is worst, 227 IPs deploy fully
    mission = explorer.extremes(*(getattr(tetherlib.deployment_map(1.8332, 2.1891), name)
                                  for name in ("final_length", "outcome", "pitch_deg", "roll_deg")))
    assert mission["worst"]["count"] == 74 and mission["worst"]["roll_deg"] == 90.0
    assert mission["best"]["count"] == 227 and mission["best"]["final_length"] == 1.0
    # (2.02, 1.40) deploys fully from every IP: one tie of all 1369
    uniform = explorer.extremes(*(getattr(tetherlib.deployment_map(2.02, 1.40), name)
                                  for name in ("final_length", "outcome", "pitch_deg", "roll_deg")))
    assert uniform["all_equal"] and uniform["best"]["count"] == uniform["worst"]["count"] == 37 * 37


def test_page_integrates_drag_as_the_library(tmp_path):
    calls = [{"map": [2.02, 2.87, 10.0, {**settings(), "drag": 0.3}]}]
    page = run_page_kernel(tmp_path, calls)[0]
    expected = tetherlib.deployment_map(2.02, 2.87, 10.0, drag=0.3)
    np.testing.assert_allclose(np.array(page["finalLength"]).reshape(expected.final_length.shape),
                               expected.final_length, rtol=0, atol=1e-9)
    assert page["pfd"] == expected.full_deployment


def library_maps_equal(view, expected):
    np.testing.assert_array_equal(view.final_length, expected.final_length)
    np.testing.assert_array_equal(view.outcome, expected.outcome)
    assert view.current_ad == expected.average_deployment and view.current_pfd == expected.full_deployment
    assert view.current_extremes == explorer.extremes(expected.final_length, expected.outcome, expected.pitch_deg,
                                                      expected.roll_deg)
    assert view.n_angles == expected.pitch_deg.size


def test_the_kernel_engine_computes_each_pair_set_from_python():
    view = explorer.explore(2.02, 2.87, step_deg=30, engine="kernel", log_points=4)
    library_maps_equal(view, tetherlib.deployment_map(2.02, 2.87, 30.0))
    assert view.step_choices == [30.0, 5.0, 2.5, 1.0, 0.5]
    view.lp0 = 2.0231589   # an exact value is kept and computed exactly
    assert view.lp0 == 2.0231589 and view.computed_for["lp0"] == 2.0231589
    library_maps_equal(view, tetherlib.deployment_map(2.0231589, 2.87, 30.0))
    view.drag = 0.3
    library_maps_equal(view, tetherlib.deployment_map(2.0231589, 2.87, 30.0, drag=0.3))
    expected = tetherlib.deployment_map(2.0231589, 2.87, 30.0, drag=0.3)
    assert view.current_extremes == explorer.extremes(expected.final_length, expected.outcome, expected.pitch_deg,
                                                      expected.roll_deg)
    json.dumps(view.get_state(), allow_nan=False)


def test_exact_gravity_and_fine_grids_go_to_the_kernel():
    view = explorer.explore(2.02, 2.87, step_deg=30, gravity="exact", length_ratio=0.05, mass_fraction=0.7,
                            log_points=4)
    assert view.engine == "kernel"
    expected = tetherlib.deployment_map(2.02, 2.87, 30.0, gravity="exact", length_ratio=0.05, mass_fraction=0.7)
    library_maps_equal(view, expected)
    assert view.computed_for["gravity"] == "exact"
    assert not np.array_equal(expected.final_length, tetherlib.deployment_map(2.02, 2.87, 30.0).final_length)
    with pytest.raises(ValueError, match="^engine must be 'kernel'"):
        view.engine = "page"
    with pytest.raises(ValueError, match="length_ratio"):
        explorer.explore(gravity="exact", log_points=4)
    fine = explorer.explore(step_deg=0.5, log_points=4)
    assert fine.engine == "kernel" and fine.n_angles == 361
    with pytest.raises(ValueError, match="^engine must be 'kernel'"):
        fine.engine = "page"
    view = explorer.explore(step_deg=30, log_points=4)
    with pytest.raises(ValueError, match="^step_deg under 1 deg needs engine='kernel'"):
        view.step_deg = 0.5
    with view.hold_trait_notifications():   # both at once: the kernel computes the fine grid
        view.engine, view.step_deg = "kernel", 0.5
    assert view.n_angles == 361 and view.computed_for["step_deg"] == 0.5


def test_reading_back_is_immediate_and_exact(monkeypatch):
    """In the cell that sets a pair (and so under Run All), the read-back describes that pair, computed by the
    kernel with tetherlib.deployment_map and equal to it bit for bit, whichever engine draws; `set` computes one map."""
    view = explorer.explore(step_deg=5.0, log_points=4)
    for lp0, tension in [(2.02, 2.87), (0.37, 0.55), (15.1, 150.7)]:
        view.lp0, view.tension = lp0, tension
        expected = tetherlib.deployment_map(lp0, tension)
        library_maps_equal(view, expected)
        assert view.computed_for == {"lp0": lp0, "tension": tension, "step_deg": 5.0, "engine": "kernel",
                                     "drag": 0.0, "gravity": "linear"}
        assert view.current_map.average_deployment == expected.average_deployment
    computed = []
    library_map = explorer.MapView.library_map
    monkeypatch.setattr(explorer.MapView, "library_map", lambda self: computed.append(1) or library_map(self))
    assert view.set(1.2345, 13.7) is None
    assert computed == [1], "one map for the pair set at once"
    library_maps_equal(view, tetherlib.deployment_map(1.2345, 13.7))
    view.set(tension=0.9, step_deg=2.5)
    library_maps_equal(view, tetherlib.deployment_map(1.2345, 0.9, 2.5))
    with pytest.raises(ValueError, match=r"^tension must be in \[0.1, 220\]"):
        view.set(3.3, 500.0)
    assert (view.lp0, view.tension, view.step_deg) == (1.2345, 0.9, 2.5), "a rejected pair changes nothing"
    with pytest.raises(ValueError, match="^step_deg under 1 deg needs engine='kernel'"):
        view.set(step_deg=0.5)
    library_maps_equal(view, tetherlib.deployment_map(1.2345, 0.9, 2.5))
    # the page's report of what it drew does not touch the kernel's read-back
    view.set_state({"page_map": {"lp0": 1.2345, "tension": 0.9, "step_deg": 2.5, "ad": 1.0, "pfd": 0.0}})
    assert view.current_ad == tetherlib.deployment_map(1.2345, 0.9, 2.5).average_deployment
    assert view.page_map["ad"] == 1.0


def test_a_pair_from_the_page_is_computed_by_the_kernel_at_once():
    """A pair the page sends (typed, dragged) arrives as one state update: one map, read back exactly."""
    view = explorer.explore(step_deg=30, log_points=4)
    view.set_state({"lp0": 6.66, "tension": 41.3, "step_deg": 15.0})
    library_maps_equal(view, tetherlib.deployment_map(6.66, 41.3, 15.0))


def test_the_shipped_background_is_current_and_used(cache_dir):
    """The package's background log map is the one explore() asks for (the library's tolerances, 101 points, 5°),
    computed by these kernel sources with the sweep settings of today's library; explore() reads it, computing
    and caching nothing, and shades the page's log map from it."""
    from tetherlib.core.kernel import source_hash
    from tetherlib.plotting import deployment_shade

    shipped = explorer.shipped_background()
    assert shipped is not None, f"{explorer.BACKGROUND_FILE} is missing: run tools/explorer_background.py"
    assert shipped["kernel_sources"] == source_hash(), "the kernels changed: run tools/explorer_background.py"
    assert shipped["settings"] == explorer.background_sweep(2, progress=False).settings
    np.testing.assert_array_equal(shipped["lp0"], tetherlib.log_values(*explorer.LP0_RANGE, 101))
    np.testing.assert_array_equal(shipped["tension"], tetherlib.log_values(*explorer.TENSION_RANGE, 101))
    cached = sorted(cache_dir.rglob("*"))
    view = explorer.explore(step_deg=30)
    assert explorer.background().source == "package data"
    assert sorted(cache_dir.rglob("*")) == cached, "nothing computed for the background"
    shades = deployment_shade(shipped["average_deployment"], shipped["full_deployment"] >= 100.0).astype(np.uint8)
    assert view.log_shades_b64 == base64.b64encode(shades.tobytes()).decode("ascii")
    assert view.log_lp0_count == view.log_tension_count == 101


def test_the_shipped_background_holds_the_sweep_it_names(cache_dir):
    """Sixteen pairs of the shipped map against a fresh sweep of them (bit for bit: a sweep's pairs do not depend
    on the grid around them); the whole map in the slow test below."""
    shipped = explorer.shipped_background()
    rng = np.random.default_rng(11)
    rows, columns = np.sort(rng.choice(101, 4, replace=False)), np.sort(rng.choice(101, 4, replace=False))
    fresh = tetherlib.sweep(shipped["lp0"][columns], shipped["tension"][rows], explorer.LOG_STEP_DEG, DEFAULT_RTOL,
                            DEFAULT_ATOL, progress=False)
    np.testing.assert_array_equal(shipped["average_deployment"][np.ix_(rows, columns)], fresh.average_deployment)
    np.testing.assert_array_equal(shipped["full_deployment"][np.ix_(rows, columns)], fresh.full_deployment)


@pytest.mark.slow
def test_the_shipped_background_equals_a_fresh_sweep(cache_dir):
    """The whole shipped map against a fresh 101 × 101 sweep (an empty cache: 10 201 maps computed; marked slow)."""
    import explorer_background   # tools/explorer_background.py

    assert explorer_background.differences(explorer.shipped_background(),
                                            explorer.background_sweep(progress=False)) == []


def test_the_background_is_computed_where_the_shipped_one_does_not_hold(monkeypatch):
    """Other kernel sources, points or tolerances than the shipped file's: the background is swept (with the
    progress bar the caller asked for), never read from a file made for another map."""
    swept = []
    monkeypatch.setattr(explorer, "background_sweep", lambda *args, **kwargs: swept.append((args, kwargs)) or
                        tetherlib.sweep([0.2, 22.0], [0.1, 220.0], 90.0, progress=False))
    assert explorer.background().source == "package data" and swept == []
    assert explorer.background(101, 1e-6, 1e-9).source == "sweep"
    assert explorer.background(51).source == "sweep"
    monkeypatch.setattr(explorer, "source_hash", lambda: "other kernels")
    assert explorer.background(progress=False).source == "sweep"
    assert swept[-1] == ((101, DEFAULT_RTOL, DEFAULT_ATOL), {"progress": False})
    monkeypatch.setattr(explorer, "BACKGROUND_FILE", explorer.BACKGROUND_FILE.with_name("missing.npz"))
    assert explorer.shipped_background() is None


def test_the_book_hands_the_explorer_table_1():
    """Chapter 05's references are Table 1's rows (rows 6 and 8, one configuration, once) with the paper's printed
    AD and PFD at the book's pairs, and its mission row 3's, the library's default mission."""
    from studies import explorer_references, paper

    references = explorer_references.table_1_references()
    assert len(references) == len({c.nondimensional for c in paper.TABLE_1}) == 8
    assert references[2] == {"label": "the paper's Table 1, row 3 (Fig. 5)", "lp0": paper.TABLE_1[2].nondimensional[0],
                             "tension": paper.TABLE_1[2].nondimensional[1], "ad": 76.98, "pfd": 16.58}
    assert references[5]["label"] == "the paper's Table 1, rows 6 and 8 (Figs. 7, 10)"
    assert explorer_references.starting_mission() == explorer.MISSION
    view = explorer.explore(step_deg=30, log_points=4, mission=explorer_references.starting_mission(),
                            references=references)
    assert (view.lp0, view.tension) == paper.TABLE_1[2].nondimensional
    assert view.references == references and view.dimensional == explorer.MISSION
    with pytest.raises(ValueError, match="^each reference must be a dict"):
        explorer.explore(step_deg=30, log_points=4, references=[{"label": "x"}])
    with pytest.raises(ValueError, match="^mission must be a dict"):
        explorer.explore(step_deg=30, log_points=4, mission={"altitude_km": 1.0})


def test_the_page_shows_a_printed_value_beside_its_pair(tmp_path):
    """referencesNear / referenceText (the readout beside AD and PFD): a Table 1 pair shows the paper's values,
    a pair within 4 significant digits of one shows them with the row's own pair, any other pair nothing."""
    from studies import explorer_references

    references = explorer_references.table_1_references()
    row_3, rows_6_8 = references[2], references[5]
    pairs = [(row_3["lp0"], row_3["tension"]), (1.8332, 2.1891), (2.02, 2.87), (rows_6_8["lp0"], rows_6_8["tension"])]
    found = run_page_functions(tmp_path, [["referencesNear", [references, lp0, tension, explorer.REFERENCE_TOLERANCE]]
                                          for lp0, tension in pairs])
    texts = run_page_functions(tmp_path, [["referenceText", [near, lp0, tension]]
                                          for near, (lp0, tension) in zip(found, pairs)])
    assert texts[0] == "printed in the paper's Table 1, row 3 (Fig. 5): AD 76.98 %, PFD 16.58 %"
    assert texts[1] == ("printed in the paper's Table 1, row 3 (Fig. 5) at its (L̃′₀, T̃₀) = (1.83299, 2.1887): "
                        "AD 76.98 %, PFD 16.58 %")
    assert texts[2] == ""
    assert texts[3] == "printed in the paper's Table 1, rows 6 and 8 (Figs. 7, 10): AD 88.43 %, PFD 48.14 %"


def test_a_slow_start_shows_a_progress_bar_and_a_quick_one_none(monkeypatch, capsys):
    """explore() shows a bar (on stderr here; a widget in a notebook) only once it has worked for a second, e.g.
    while numba compiles the first map's kernels, and removes it when done; the environment can switch it off."""
    import time

    monkeypatch.delenv("TETHERLIB_PROGRESS", raising=False)
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    explorer.explore(step_deg=30)
    assert "explorer" not in capsys.readouterr().err
    library_map = explorer.MapView.library_map
    monkeypatch.setattr(explorer, "PROGRESS_DELAY", 0.2)
    monkeypatch.setattr(explorer.MapView, "library_map", lambda self: time.sleep(0.6) or library_map(self))
    explorer.explore(step_deg=30, lp0=2.5)
    assert "explorer: first map:   0%" in capsys.readouterr().err
    monkeypatch.setenv("TETHERLIB_PROGRESS", "0")
    explorer.explore(step_deg=30, lp0=2.6)
    assert "explorer" not in capsys.readouterr().err
