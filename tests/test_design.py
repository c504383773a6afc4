"""The design tool: margins in closed form, case study B redone, verification maps, the ``design`` command."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from conftest import cli_in_this_process

import tetherlib
from tetherlib import design
from tetherlib import full_deployment as boundary
from tetherlib.core.constants import MINIMUM_BODY_MASS_PAPER_KG, TOTAL_MASS_PAPER_KG
from studies.paper import CASE_B_ALTITUDE_M, CASE_B_LENGTH_M, CASE_B_PAPER, GRID_LP0, GRID_TENSION

H, LF = CASE_B_ALTITUDE_M, CASE_B_LENGTH_M
PAPER_CHOICE = dict(tension_N=CASE_B_PAPER["tension_mN"] * 1e-3, mass_kg=17.5, speed_mps=CASE_B_PAPER["speed_mps"])


def case_b(**options):
    return design.design(H, LF, (0.050, 0.200), (3.0, 6.0), total_mass_kg=TOTAL_MASS_PAPER_KG,
                         min_body_mass_kg=MINIMUM_BODY_MASS_PAPER_KG, **options)


def test_margin_puts_the_worst_case_exactly_on_the_law():
    rng = np.random.default_rng(1)
    lp0 = rng.uniform(0.3, 25, 200)
    tension = rng.uniform(0, 220, 200)
    eps = design.deployment_margin(lp0, tension)
    real = eps > -1                                        # (1 + eps) T0 is a friction
    np.testing.assert_allclose((1 - eps[real]) * lp0[real],
                               boundary.full_deployment_speed((1 + eps[real]) * tension[real]), rtol=1e-12)
    assert np.all((eps >= 0) == (lp0 >= boundary.full_deployment_speed(tension)))
    assert real.sum() > 100 and np.any(eps[real] > 0) and np.any(eps[real] < 0)
    assert design.deployment_margin(boundary.full_deployment_speed(3.0), 3.0) == pytest.approx(0.0, abs=1e-14)
    # No tension: the law is L'0 >= sqrt(1 - L0^2), so eps = 1 - sqrt(1 - L0^2)/L'0.
    assert design.deployment_margin(2.0, 0.0) == pytest.approx(1 - math.sqrt(1 - 1e-10) / 2, rel=1e-12)


def test_tension_limit_and_speed_needed_invert_the_margin():
    for lp0, eps in ((2.09, 0.0), (2.09, 0.1), (10.0, 0.3)):
        assert design.deployment_margin(lp0, design.tension_limit(lp0, eps)) == pytest.approx(eps, abs=1e-12)
    for tension, eps in ((1.4, 0.0), (1.4, 0.1), (200.0, 0.05)):
        assert design.deployment_margin(design.speed_needed(tension, eps), tension) == pytest.approx(eps, abs=1e-12)
    assert design.tension_limit(2.0, 0.0) == pytest.approx(boundary.full_deployment_tension(2.0), rel=1e-14)


def test_paper_choice_margin_is_tight_in_deployment_maps():
    point = design.design_point(H, LF, **PAPER_CHOICE)
    assert (point.lp0, point.tension) == pytest.approx(CASE_B_PAPER["chosen"], abs=5e-3)
    assert 0.015 < point.margin < 0.025
    assert point.pfd == 100.0 and point.verified
    # Direct maps (paper's 5 deg grid): full with 99 % of the margin used up, not with 101 %.
    for factor, full in ((0.99, True), (1.01, False)):
        eps = factor * point.margin
        result = tetherlib.deployment_map((1 - eps) * point.lp0, (1 + eps) * point.tension)
        assert (result.full_deployment == 100.0) == full


def test_effective_mass_range():
    paper = design.effective_mass_range(total_mass_kg=70, min_body_mass_kg=12)
    assert (paper.low, paper.high) == pytest.approx((12 * 58 / 70, 17.5), rel=1e-14)
    assert paper.bodies_high == (35.0, 35.0) and paper.bodies_low == (12.0, 58.0)
    bodies = design.effective_mass_range(body_mass_ranges_kg=((20, 40), (10, 30)))
    assert (bodies.low, bodies.high) == pytest.approx((20 * 10 / 30, 40 * 30 / 70), rel=1e-14)
    assert design.effective_mass_range((10, 17.5)).high == 17.5
    assert design.effective_mass_range(12.0).low == 12.0


def test_case_b_redone():
    report = case_b(margin=0.1)
    assert report.reachable and report.meets_margin and report.verified
    # The box of Section VI.B (the paper prints its ends truncated, with m = 10 kg for the top of T0).
    assert report.lp0_range[1] == pytest.approx(CASE_B_PAPER["lp0_range"][1], abs=1e-4)
    assert report.tension_range[0] == pytest.approx(CASE_B_PAPER["tension_range"][0], abs=1e-3)
    best = report.largest_margin
    assert (best.tension_N, best.mass_kg, best.speed_mps) == (0.050, 17.5, 6.0)
    assert best.margin == pytest.approx(design.deployment_margin(*best_pair(best)), rel=1e-14)
    assert 0.12 < best.margin < 0.13 and best.pfd == 100.0 and best.worst_pfd == 100.0
    high = report.highest_tension
    assert high.margin >= 0.1 and high.worst_pfd == 100.0 and high.pfd == 100.0
    assert high.tension_N == pytest.approx(math.floor(report.tension_limit_N * 1e4) / 1e4, abs=1e-12)
    over = design.design_margin(H, LF, high.tension_N + 1e-4, 17.5, 6.0)
    assert over < 0.1                                      # 0.1 mN more friction loses the margin
    # Every friction in the range deploys fully at 6 m/s only up to the law's limit (~81 mN).
    plain = case_b()
    assert plain.highest_tension.tension_N == pytest.approx(0.0809, abs=1e-12)
    assert plain.highest_tension.verified


def best_pair(point):
    return point.lp0, point.tension


def test_law_reproduces_figure_22_full_points():
    low, high = CASE_B_PAPER["lp0_range"], CASE_B_PAPER["tension_range"]
    lp0, tension = np.meshgrid(GRID_LP0, GRID_TENSION)
    inside = (lp0 >= low[0]) & (lp0 <= low[1]) & (tension >= high[0]) & (tension <= high[1])
    full = inside & (lp0 >= boundary.full_deployment_speed(tension))
    assert sorted(zip(lp0[full], tension[full])) == sorted(CASE_B_PAPER["full_points"])


def test_feasible_fraction_matches_a_brute_force_count():
    report = case_b(margin=0.05, verify=False)
    tension = np.linspace(0.05, 0.2, 801)
    speed = np.linspace(3.0, 6.0, 801)
    eps = design.design_margin(H, LF, 1.0, 17.5, 1.0)  # warm-up of the converter (scalar path)
    assert eps < 0
    lp0 = speed[None, :] / (report.orbital_rate * LF)
    nondim = tension[:, None] / (17.5 * LF * report.orbital_rate**2)
    share = np.mean(design.deployment_margin(lp0, nondim) >= 0.05)
    assert report.feasible_fraction == pytest.approx(share, abs=3e-3)
    assert report.full_fraction > report.feasible_fraction > 0
    assert report.feasible_fraction_by_mass[-1] == pytest.approx(report.feasible_fraction, rel=1e-12)
    assert report.feasible_fraction_by_mass[0] == 0.0
    assert report.margin_grid.shape == (report.mass_grid_kg.size, report.tension_grid_N.size,
                                        report.speed_grid_mps.size)
    edge = report.boundary_speed_mps(report.tension_grid_N, 17.5, 0.05)
    np.testing.assert_allclose(design.deployment_margin(edge / (report.orbital_rate * LF),
                                                        report.tension_grid_N / (17.5 * LF * report.orbital_rate**2)),
                               0.05, atol=1e-12)


def test_unreachable_mission():
    report = design.design(300e3, 10e3, (0.05, 0.2), (3.0, 6.0), mass_range_kg=(10, 17.5), margin=0.1)
    assert not report.reachable and report.highest_tension is None
    assert report.largest_margin.margin < 0 and report.largest_margin.pfd < 100.0
    assert report.full_fraction == 0.0
    assert "NOT reachable" in report.summary()
    assert "**not** reachable" in report.summary_markdown()


def test_reports_fit_a_page_and_carry_the_reports_numbers():
    """The text report's lines fit 100 columns; the Markdown table shows each reported design's numbers."""
    report = case_b(margin=0.1, verify=False)
    assert max(len(line) for line in report.summary().splitlines()) <= 100
    markdown = report.summary_markdown()
    table = [line for line in markdown.splitlines() if line.startswith("| ")]
    assert len(table) == 1 + 1 + (report.highest_tension is not None)   # header and one row per design
    largest = report.largest_margin
    row = next(line for line in table if line.startswith("| largest margin"))
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert float(cells[1]) == pytest.approx(1e3 * largest.tension_N, abs=0.05)
    assert float(cells[2]) == pytest.approx(largest.speed_mps, rel=1e-3)
    assert cells[5] == f"{100 * largest.margin:.1f} %"


def test_fixed_values_are_degenerate_ranges():
    report = design.design(H, LF, 0.0673, 5.75, mass_range_kg=17.5, verify=False)
    assert report.full_fraction == 1.0 and report.feasible_fraction == 1.0
    assert report.largest_margin.margin == pytest.approx(design.design_margin(H, LF, **PAPER_CHOICE), rel=1e-14)


@pytest.mark.parametrize("call, name", [
    (lambda: design.deployment_margin(0.0, 1.0), "lp0"),
    (lambda: design.deployment_margin([1.0, -1.0], 1.0), "lp0"),
    (lambda: design.tension_limit(2.0, 1.0), "margin"),
    (lambda: design.speed_needed(-1.0), "tension"),
    (lambda: design.effective_mass_range(), "give exactly one"),
    (lambda: design.effective_mass_range((10, 17.5), total_mass_kg=70, min_body_mass_kg=12), "give exactly one"),
    (lambda: design.effective_mass_range(total_mass_kg=70), "total_mass_kg and min_body_mass_kg"),
    (lambda: design.effective_mass_range(total_mass_kg=70, min_body_mass_kg=40), "min_body_mass_kg"),
    (lambda: design.effective_mass_range((17.5, 10)), "mass_range_kg"),
    (lambda: design.design(H, LF, (0.2, 0.05), (3, 6), mass_range_kg=(10, 17.5)), "tension_range_N"),
    (lambda: design.design(H, LF, (0.05, 0.2), (0, 6), mass_range_kg=(10, 17.5)), "speed_range_mps"),
    (lambda: design.design(H, LF, (0.05, 0.2), (3, 6, 9), mass_range_kg=(10, 17.5)), "speed_range_mps"),
    (lambda: design.design(-1, LF, (0.05, 0.2), (3, 6), mass_range_kg=(10, 17.5)), "altitude_m"),
    (lambda: design.design(H, LF, (0.05, 0.2), (3, 6), mass_range_kg=(10, 17.5), margin=-0.1), "margin"),
    (lambda: design.design(H, LF, (0.05, 0.2), (3, 6), mass_range_kg=(10, 17.5), step_deg=7), "step_deg"),
    (lambda: design.design(H, LF, (0.05, 0.2), (3, 6), mass_range_kg=(10, 17.5), points=1), "points"),
    (lambda: design.design_point(H, LF, 0.05, 17.5, -3.0), "speed_mps"),
])
def test_bad_inputs_fail_with_one_line(call, name):
    with pytest.raises(ValueError) as error:
        call()
    message = str(error.value)
    assert message.startswith(name) and "\n" not in message


# --------------------------------------------------------------------------------------------
# tetherlib design (the command line, run as a user would)
# --------------------------------------------------------------------------------------------

CASE_B_ARGS = ["design", "--altitude-km", "1200", "--length-km", "3", "--tension-mN", "50:200",
               "--speed-mps", "3:6"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "tetherlib", *args], capture_output=True, text=True, timeout=300)


def test_cli_json_matches_library():
    out = run(*CASE_B_ARGS, "--total-mass-kg", "70", "--min-body-mass-kg", "12", "--margin", "0.1", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    expected = case_b(margin=0.1).to_dict()
    assert report["highest_tension"]["tension_mN"] == pytest.approx(expected["highest_tension"]["tension_mN"])
    assert report["largest_margin"]["margin"] == pytest.approx(expected["largest_margin"]["margin"])
    assert report["reachable"] and report["verified"]
    assert report["ranges"]["mass_kg"] == pytest.approx([12 * 58 / 70, 17.5])


def test_cli_text_report():
    out = run(*CASE_B_ARGS, "--mass-kg", "10:17.5")
    assert out.returncode == 0, out.stderr
    text = out.stdout
    assert "full deployment is reachable" in text and "largest margin: friction 50.0 mN" in text
    assert "highest friction that deploys fully: friction 80.9 mN" in text
    assert "PFD 100.00 %" in text and "WARNING" not in text
    bodies = run(*CASE_B_ARGS, "--body-masses-kg", "12:35", "12:35", "--json")
    assert bodies.returncode == 0, bodies.stderr
    assert json.loads(bodies.stdout)["largest_margin"]["body_masses_kg"] == [35.0, 35.0]


BAD_INPUT = [
    (["--tension-mN", "200:50", "--mass-kg", "10:17.5"], "--tension-mN"),
    (["--mass-kg", "10:17.5", "--margin", "1.5"], "--margin"),
    ([], "--mass-kg"),
    (["--total-mass-kg", "70", "--min-body-mass-kg", "40"], "--min-body-mass-kg"),
    (["--mass-kg", "10:17.5", "--speed-mps", "3:x"], "--speed-mps"),
]
"""Bad ``tetherlib design`` input and the option its one-line error must name (the first case also runs as
``python -m tetherlib``; every case through :func:`tetherlib.cli.main` in this process)."""


def bad_design_args(extra):
    args = list(CASE_B_ARGS)
    if "--tension-mN" in extra:
        args[args.index("--tension-mN"):args.index("--tension-mN") + 2] = []
    if "--speed-mps" in extra:
        args[args.index("--speed-mps"):args.index("--speed-mps") + 2] = []
    return [*args, *extra]


@pytest.mark.parametrize("extra, name", BAD_INPUT)
def test_cli_bad_input_is_one_line_and_exit_2(extra, name, capsys):
    status, out, err = cli_in_this_process(bad_design_args(extra), capsys)
    assert status == 2
    assert out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]


def test_cli_bad_input_is_one_line_and_exit_2_in_a_process():
    extra, name = BAD_INPUT[0]
    out = run(*bad_design_args(extra))
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0]
