"""The command line, run as a user would: ``python -m tetherlib``."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from conftest import cli_in_this_process

import tetherlib


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tetherlib", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_map_json_matches_library():
    out = run("map", "--lp0", "1.8332", "--tension", "2.1891", "--step-deg", "10", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    expected = tetherlib.deployment_map(1.8332, 2.1891, step_deg=10)
    assert report["average_deployment"] == pytest.approx(expected.average_deployment, abs=1e-12)
    assert report["full_deployment"] == pytest.approx(expected.full_deployment, abs=1e-12)
    assert {"lp0", "tension", "worst_ip", "best_ip"} <= set(report)


def test_predict_table_1_row():
    out = run("predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100",
              "--mass-kg", "17.5", "--speed-mps", "5", "--json")
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout)
    assert report["lp0"] == pytest.approx(1.833, abs=1e-3)
    assert report["tension"] == pytest.approx(2.189, abs=1e-3)
    assert report["average_deployment"] == pytest.approx(76.98, abs=0.3)
    assert report["full_deployment"] == pytest.approx(16.58, abs=0.6)
    # Two end bodies of 35 kg are an effective mass of 17.5 kg.
    masses = run("predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100",
                 "--masses-kg", "35", "35", "--speed-mps", "5", "--json")
    assert json.loads(masses.stdout)["average_deployment"] == report["average_deployment"]
    # Time to the event: orbits × the orbital period 2π √((R_e + h)³ / (g R_e²)) in minutes.
    period_min = 2 * np.pi * np.sqrt((6378e3 + 1200e3) ** 3 / (9.8 * 6378e3**2)) / 60
    for key in ("min", "median", "max"):
        assert report["duration_min"][key] == pytest.approx(report["duration_orbits"][key] * period_min, rel=1e-12)
    # The polar IPs stop first, at tan t = L'0 / (L0 + T0) (closed form of Eq. 4 on the orbit normal).
    polar = np.arctan2(report["lp0"], report["initial_length"] + report["tension"]) / (2 * np.pi)
    assert report["duration_orbits"]["min"] == pytest.approx(polar, rel=1e-7)


def test_predict_text_names_worst_and_best():
    out = run("predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "50",
              "--mass-kg", "17.5", "--speed-mps", "4")
    assert out.returncode == 0
    assert "AD = 88.5" in out.stdout and "worst attitude" in out.stdout and "best attitude" in out.stdout


def test_sweep_writes_npz(tmp_path):
    target = tmp_path / "maps.npz"
    out = run("sweep", "--lp0", "0.5:2:3:log", "--tension", "0.5,2", "--step-deg", "30", "--out",
              str(target), "--quiet", "--no-cache")
    assert out.returncode == 0, out.stderr
    result = tetherlib.Sweep.from_npz(target)
    assert result.average_deployment.shape == (2, 3)
    np.testing.assert_allclose(result.lp0, np.geomspace(0.5, 2, 3))
    single = tetherlib.deployment_map(result.lp0[1], 2.0, step_deg=30)
    assert result.average_deployment[1, 1] == pytest.approx(single.average_deployment, abs=1e-12)
    assert [p.name for p in tmp_path.iterdir()] == ["maps.npz"]


BAD_INPUT = [
    (["map", "--lp0", "-1", "--tension", "2"], "--lp0"),
    (["map", "--lp0", "1", "--tension", "nan"], "--tension"),
    (["map", "--lp0", "x", "--tension", "2"], "--lp0"),
    (["map", "--lp0", "1", "--tension", "2", "--rtol", "0"], "--rtol"),
    (["map", "--lp0", "1", "--tension", "2", "--step-deg", "7"], "--step-deg"),
    (["map", "--lp0", "1", "--tension", "2", "--formulation", "polar"], "--formulation"),
    (["map", "--lp0", "1", "--tension", "2", "--colour", "red"], "--colour"),
    (["map", "--tension", "2"], "--lp0"),
    (["predict", "--altitude-km", "-100", "--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "17.5",
      "--speed-mps", "5"], "--altitude-km"),
    (["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "-1",
      "--speed-mps", "5"], "--mass-kg"),
    (["predict", "--altitude-km", "1200", "--length-km", "0", "--tension-mN", "100", "--mass-kg", "10",
      "--speed-mps", "5"], "--length-km"),
    (["predict", "--altitude-km", "1200", "--length-km", "2", "--tension-mN", "100", "--speed-mps", "5"],
     "--mass-kg"),
    (["sweep", "--lp0", "0.2:22:0:log", "--tension", "1", "--out", "x.npz"], "--lp0"),
    (["sweep", "--lp0", "-1:2:3:log", "--tension", "1", "--out", "x.npz"], "--lp0"),
    (["sweep", "--lp0", "1", "--tension", "-1", "--out", "x.npz"], "--tension"),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.txt", "--step-deg", "45"], "--out"),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.npz", "--chunk-pairs", "0"], "--chunk-pairs"),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.npz", "--scheduler", "local:0"], "local:N"),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.npz", "--scheduler", "host:8786"], "--scheduler"),
    (["frobnicate"], "frobnicate"),
    (["map", "--lp0", "1", "--tension", "2", "--tether-mass-ratio", "-1"], "--tether-mass-ratio"),
    (["map", "--lp0", "1", "--tension", "2", "--tether-mass-ratio", "1", "--formulation", "spherical"],
     "--tether-mass-ratio > 0 needs --formulation"),
    (["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "17.5",
      "--speed-mps", "5", "--atol", "1e-200"], "--atol must be in"),
    (["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "17.5",
      "--speed-mps", "5", "--tether-mass-kg", "20000"], "--tether-mass-kg must be at most 1000 effective masses"),
]
"""Bad input, each with the option its one-line error must name."""
IN_A_PROCESS = [0, 8, 12, 19]
"""The cases (one per command, and an unknown command) also run as ``python -m tetherlib``: exit status and
stderr of the process itself (no traceback).  Every case runs :func:`tetherlib.cli.main` here, the code that
process runs, without paying a fresh interpreter and numba's cache load for each."""


@pytest.mark.parametrize("args, name", BAD_INPUT)
def test_bad_input_is_one_line_exit_2(args, name, tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    status, _, err = cli_in_this_process(args, capsys)
    assert status == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert name in lines[0] and "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # nothing half-written


@pytest.mark.parametrize("case", IN_A_PROCESS)
def test_bad_input_is_one_line_exit_2_in_a_process(case, tmp_path):
    args, name = BAD_INPUT[case]
    out = run(*args, cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    assert name in lines[0] and "Traceback" not in out.stderr
    assert list(tmp_path.iterdir()) == []  # nothing half-written


def test_help_speaks_to_a_mission_designer():
    out = run("predict", "--help")
    assert out.returncode == 0
    for phrase in ("--altitude-km", "separation speed", "effective mass", "--masses-kg"):
        assert phrase in out.stdout


@pytest.mark.parametrize("args", [
    ["map", "--lp0", "1.8332", "--tension", "2.1891", "--step-deg", "30", "--json"],
    ["map", "--lp0", "1.8332", "--tension", "2.1891", "--step-deg", "30"],
])
def test_closed_output_pipe_ends_quietly(args):
    # `tetherlib map ... --json | head -c 10`, with the reader gone before anything is written.
    process = subprocess.Popen([sys.executable, "-m", "tetherlib", *args], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE)
    process.stdout.close()
    stderr = process.stderr.read().decode()
    process.stderr.close()
    assert process.wait(timeout=300) == 141  # as a tool ended by SIGPIPE
    assert stderr == ""


def test_head_reads_the_start_of_the_json():
    out = subprocess.run(f"{sys.executable} -m tetherlib map --lp0 1 --tension 1 --step-deg 30 --json | head -c 10",
                         shell=True, capture_output=True, text=True, timeout=300)
    assert out.stdout == '{"lp0": 1.'
    assert "Traceback" not in out.stderr and "Error" not in out.stderr


def test_sweep_text_reports_computed_and_reused_chunks(tmp_path):
    args = ["sweep", "--lp0", "0.5,1,2", "--tension", "1", "--step-deg", "30", "--chunk-pairs", "2",
            "--out", str(tmp_path / "maps.npz"), "--quiet"]
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(tmp_path / "cache"))
    first = subprocess.run([sys.executable, "-m", "tetherlib", *args], capture_output=True, text=True, env=env)
    assert "2 chunks computed, 0 reused" in first.stdout, first.stderr
    second = subprocess.run([sys.executable, "-m", "tetherlib", *args], capture_output=True, text=True, env=env)
    assert "0 chunks computed, 2 reused" in second.stdout, second.stderr


@pytest.mark.slow
def test_first_run_says_it_compiles_and_later_runs_do_not(tmp_path):
    # A fresh numba cache is what a first run after installing sees (on a CPU unlike the one of the package's own
    # compiled kernel: tetherlib/data/kernels off).
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"), TETHERLIB_SHIPPED_KERNELS="0")
    command = [sys.executable, "-m", "tetherlib", "map", "--lp0", "1", "--tension", "1", "--step-deg", "30", "--json"]
    cold = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert cold.returncode == 0, cold.stderr
    assert cold.stderr == "compiling kernels (first run only)\n"
    assert any((tmp_path / "numba").rglob("*.nbi"))
    warm = subprocess.run(command, capture_output=True, text=True, env=env, timeout=600)
    assert warm.returncode == 0 and warm.stderr == ""
    assert json.loads(warm.stdout) == json.loads(cold.stdout)
