"""Hostile input and hostile environments (issue 18): one clear line, never a traceback, never a bad file.

The CLI cases run ``tetherlib.cli.main`` in this process (its exit code and stderr are what a shell
sees; an uncaught exception fails the test), and a sample of them, plus everything that depends on the
process itself (closed stdout, /dev/full, Ctrl-C, permissions, standard input), in subprocesses.
Grids are tiny (``--step-deg 45``: 5 x 5 attitudes).
"""

import contextlib
import importlib.util
import json
import math
import os
import pathlib
import re
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import tetherlib
from conftest import cli_in_this_process
from tetherlib import cache, cli
from tetherlib._validation import ATOL_MIN, SQRT_TINY, kernel_limits

FAST = ["--step-deg", "45"]
MAP = ["map", "--lp0", "1", "--tension", "1", *FAST]
PREDICT = ["predict", "--altitude-km", "1200", "--length-km", "2.85", "--tension-mN", "100", "--mass-kg", "17.5",
           "--speed-mps", "5", *FAST]
DESIGN = ["design", "--altitude-km", "1200", "--length-km", "3", "--tension-mN", "50:200", "--speed-mps", "3:6",
          "--total-mass-kg", "70", "--min-body-mass-kg", "12", *FAST]
SETPRIV = shutil.which("setpriv")


def sweep_args(out, *extra):
    return ["sweep", "--lp0", "1", "--tension", "1", "--out", str(out), "--quiet", *FAST, *extra]


def replace(args, option, value):
    """``args`` with the value of ``option`` replaced (or appended)."""
    args = list(args)
    if option in args:
        args[args.index(option) + 1] = value
        return args
    return args + [option, value]


def strict(text):
    """``json.loads`` that refuses NaN and Infinity, as JavaScript's ``JSON.parse`` does."""
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def run_process(argv, **kwargs):
    return subprocess.run([sys.executable, "-m", "tetherlib", *argv], capture_output=True, text=True,
                          timeout=300, **kwargs)


def assert_one_line(code, err, command, fragments, expected_code=2):
    assert code == expected_code, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith(f"tetherlib {command}: error:") or command is None, lines[0]
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


# --------------------------------------------------------------------------------------------
# The table: every case of issue 18 that is a bad value
# --------------------------------------------------------------------------------------------

CLI_CASES = [
    # 1. large finite numbers: the integrator's range (kernel_limits), named by option
    (replace(MAP, "--lp0", "1e300"), ["--lp0 must be in [", "integrator"]),
    (replace(MAP, "--lp0", "1e154"), ["--lp0 must be in ["]),
    (replace(MAP, "--tension", "1e153"), ["--tension must be in [0, "]),
    (MAP + ["--drag", "1e150"], ["--drag must be in [0, "]),
    (MAP + ["--atol", "1e-200"], ["--atol must be in ["]),
    (MAP + ["--initial-length", "1e-200"], ["--initial-length must be in ["]),
    (replace(PREDICT, "--length-km", "1e-300"), ["L'0 from --speed-mps, --length-km"]),
    (replace(PREDICT, "--tension-mN", "1e300"), ["T0 from --tension-mN"]),
    (replace(PREDICT, "--speed-mps", "1e300"), ["L'0 from --speed-mps"]),
    (replace(PREDICT, "--mass-kg", "1e-300"), ["T0 from --tension-mN, the mass"]),
    (replace(PREDICT, "--altitude-km", "1e300"), ["--altitude-km must be in [0, "]),
    (replace(DESIGN, "--altitude-km", "1e300"), ["--altitude-km must be in [0, "]),
    (replace(DESIGN, "--speed-mps", "3:1e300"), ["L'0 from --speed-mps"]),
    (["sweep", "--lp0", "1e300", "--tension", "1", "--out", "x.npz", *FAST], ["--lp0 must be in ["]),
    # 2. memory bombs: the memory budget, before any work
    (["sweep", "--lp0", "0.2:22:100000:log", "--tension", "0.1:220:100000:log", "--out", "x.npz"],
     ["--lp0 x --tension", "memory budget"]),
    (replace(MAP, "--step-deg", "0.001"), ["--step-deg", "memory budget", "smallest step"]),
    # 7. smaller ones
    (replace(DESIGN, "--length-km", "1e200"), ["--length-km must be below half the orbit radius"]),
    (replace(PREDICT, "--length-km", "10000"), ["--length-km must be below half the orbit radius"]),
    (["sweep", "--lp0", "-1:2:3", "--tension", "1", "--out", "x.npz", *FAST], ["--lp0 entry must be in (0, inf)"]),
    (["sweep", "--lp0", "1", "--tension", "-1,2", "--out", "x.npz", *FAST], ["--tension entry must be in [0, inf)"]),
    (replace(DESIGN, "--tension-mN", "-5:3"), ["--tension-mN must be in [0, inf)"]),
    (MAP[:-1] + ["7"], ["--step-deg must divide 90"]),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.npz", "--chunk-pairs", "0", *FAST], ["--chunk-pairs"]),
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "x.npz", "--scheduler-timeout", "0", *FAST],
     ["--scheduler-timeout must be in (0, 3600]"]),
    (["sweep", "--lp0", "0.2:22:nan", "--tension", "1", "--out", "x.npz"], ["--lp0", "count"]),
    # 5. the output path, before any work
    (["sweep", "--lp0", "1", "--tension", "1", "--out", "maps.txt", *FAST], ["--out must be a path ending in .npz"]),
]


@pytest.mark.parametrize("argv, fragments", CLI_CASES, ids=[" ".join(c[0][:1] + c[0][-2:]) for c in CLI_CASES])
def test_cli_bad_value_is_one_line_naming_the_option(argv, fragments, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli_in_this_process(argv, capsys)
    assert_one_line(code, err, argv[0], fragments)
    assert out == "" and list(tmp_path.iterdir()) == []  # nothing written


@pytest.mark.parametrize("index", [0, 6, 14, 18])
def test_cli_cases_in_a_real_process(index, tmp_path):
    argv, fragments = CLI_CASES[index]
    out = run_process(argv, cwd=tmp_path)
    assert_one_line(out.returncode, out.stderr, argv[0], fragments)


API_CASES = [
    (lambda: tetherlib.deployment_map(1e300, 1.0, step_deg=45), r"^lp0 must be in \[1\.49e-154, "),
    (lambda: tetherlib.deployment_map(1.0, 1e300, step_deg=45), r"^tension must be in \[0, "),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, drag=1e150), r"^drag must be in \[0, "),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, atol=1e-200), r"^atol must be in \["),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, initial_length=1e-200), r"^initial_length must be"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=0.001), r"^step_deg = 0\.001 makes a 180001 x 180001"),
    (lambda: tetherlib.sweep([1e300], [1.0], step_deg=45, progress=False), r"^lp0_values must be in \["),
    (lambda: tetherlib.sweep([1.0], [1e300], step_deg=45, progress=False), r"^tension_values must be in \[0, "),
    (lambda: tetherlib.sweep(tetherlib.log_values(0.2, 22, 100000), tetherlib.log_values(0.1, 220, 100000),
                             progress=False), r"^lp0_values x tension_values = '100000 x 100000' makes"),
    (lambda: tetherlib.sweep("2", [1.0], step_deg=45, progress=False), r"^lp0_values must be an array of real"),
    (lambda: tetherlib.sweep([True], [1.0], step_deg=45, progress=False), r"^lp0_values must be an array of real"),
    (lambda: tetherlib.sweep([1.0], ["2"], step_deg=45, progress=False), r"^tension_values must be an array of real"),
    (lambda: tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, scheduler_timeout=-1),
     r"^scheduler_timeout must be in \(0, 3600\]"),
    (lambda: tetherlib.trajectory(1e300, 1.0, 0.0, 0.0), r"^lp0 must be in \["),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0.0, 0.0, max_steps=10**8), r"^max_steps = 100000000 makes"),
    (lambda: tetherlib.log_values(0.2, 22, 2.7), r"^count must be a whole number in \[1, 1000000\], got 2\.7"),
    (lambda: tetherlib.log_values(0.2, 22, math.nan), r"^count must be a whole number"),
    (lambda: tetherlib.log_values(0.2, 22, 1e10), r"^count must be a whole number"),
    (lambda: tetherlib.log_values(0.2, 22, 10**10), r"^count must be a whole number in \[1, 1000000\]"),
    (lambda: tetherlib.to_nondimensional(1e300, 2850, 0.1, 17.5, 5), r"^altitude_m must be in \[0, "),
    (lambda: tetherlib.to_nondimensional(1200e3, 2850, 1e300, 1e-300, 5), r"^T0 = tension_N / .* overflows"),
    (lambda: tetherlib.orbital_rate(1e300), r"^altitude_m must be in \[0, "),
    (lambda: tetherlib.design.design(1e300, 3e3, (0.05, 0.2), (3, 6), total_mass_kg=70, min_body_mass_kg=12),
     r"^altitude_m must be in"),
    (lambda: tetherlib.design.design(1200e3, 3e3, (0.05, 0.2), (3, 1e300), total_mass_kg=70, min_body_mass_kg=12,
                              step_deg=45), r"^L'0 from speed_range_mps"),
    (lambda: tetherlib.design.design(1200e3, 1e203, (0.05, 0.2), (3, 6), total_mass_kg=70, min_body_mass_kg=12,
                              step_deg=45), r"^length_m must be below half the orbit radius"),
    (lambda: tetherlib.design.deployment_margin(1e300, 1.0), r"^lp0, tension: the margin"),
]


@pytest.mark.parametrize("call, match", API_CASES)
def test_api_bad_value_is_one_line_value_error(call, match):
    with pytest.raises(ValueError, match=match) as error:
        call()
    assert "\n" not in str(error.value)


def test_sweep_refuses_what_deployment_map_refuses():
    for bad in ("2", True):
        with pytest.raises(ValueError, match="^lp0 must be a real number"):
            tetherlib.deployment_map(bad, 1.0, step_deg=45)
        with pytest.raises(ValueError, match="^lp0_values must be an array of real numbers"):
            tetherlib.sweep([bad], [1.0], step_deg=45, progress=False)


# --------------------------------------------------------------------------------------------
# The derived range: inside it the integrator runs without an exception
# --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("atol", [1e-10, 1e-3, ATOL_MIN])
def test_edges_of_the_derived_range_run_without_an_exception(atol):
    limits = kernel_limits(atol)
    assert limits["lp0"] == pytest.approx(atol * math.sqrt(sys.float_info.max / 6) / 8, rel=1e-12)
    for lp0, tension, drag in [(limits["lp0"], limits["tension"], 0.0), (SQRT_TINY, limits["tension"], 0.0),
                               (limits["lp0"], 0.0, limits["drag_speed_sq"] / limits["lp0"] ** 2), (SQRT_TINY, 0.0, 0.0)]:
        for initial_length in (SQRT_TINY, 0.5):
            with np.errstate(all="ignore"), _quiet():
                result = tetherlib.deployment_map(lp0, tension, step_deg=45, atol=atol, drag=drag,
                                                  initial_length=initial_length, max_steps=2000)
            # Each IP either finished or is reported as failed: no exception, no value out of [0, 1].
            finished = result.final_length[np.isfinite(result.final_length)]
            assert np.all((finished >= 0) & (finished <= 1))
            assert result.failed_count == np.count_nonzero(np.isnan(result.final_length))
        with pytest.raises(ValueError, match="lp0"):
            tetherlib.deployment_map(limits["lp0"] * 1.01, tension, step_deg=45, atol=atol)
        with pytest.raises(ValueError, match="tension"):
            tetherlib.deployment_map(lp0, limits["tension"] * 1.01, step_deg=45, atol=atol)


class _quiet:
    def __enter__(self):
        import warnings

        self.context = warnings.catch_warnings()
        self.context.__enter__()
        warnings.simplefilter("ignore", RuntimeWarning)

    def __exit__(self, *exc):
        return self.context.__exit__(*exc)


def test_trajectory_at_the_edge_of_the_range():
    limits = kernel_limits(1e-10)
    with _quiet():
        run = tetherlib.trajectory(limits["lp0"], 1.0, 30.0, 30.0, max_steps=2000)
    assert run.outcome in (tetherlib.FULL, tetherlib.FAILED)


# --------------------------------------------------------------------------------------------
# --json is strict JSON
# --------------------------------------------------------------------------------------------

def test_map_json_with_failed_runs_is_strict_with_reasons(capsys):
    code, out, err = cli_in_this_process(MAP + ["--drag", "1e20", "--json"], capsys)
    assert code == 0, err
    report = strict(out)
    assert report["failed"] == report["attitudes"] == 25
    assert report["average_deployment"] is None and "25 of 25 trajectories failed" in report["average_deployment_reason"]
    assert report["full_deployment"] is None and report["full_deployment_reason"]
    assert report["worst_ip"]["final_length"] is None and report["worst_ip"]["final_length_reason"]
    # The text output says the same without a Python error message.
    code, out, err = cli_in_this_process(MAP + ["--drag", "1e100"], capsys)
    assert code == 0 and "AD = undefined (25 of 25 trajectories failed)" in out
    assert "All-NaN" not in err and "error" not in err


def test_sweep_and_design_json_are_strict(capsys, tmp_path):
    code, out, err = cli_in_this_process(sweep_args(tmp_path / "s.npz", "--lp0", "1,2", "--drag", "1e20", "--json",
                                         "--no-cache"), capsys)
    assert code == 0, err
    report = strict(out)
    assert report["average_deployment_range"] == [None, None] and report["average_deployment_range_reason"]
    code, out, err = cli_in_this_process(DESIGN + ["--margin", "0.1", "--json"], capsys)
    assert code == 0, err
    report = strict(out)
    assert math.isfinite(report["largest_margin"]["margin"])


def test_strict_json_replaces_every_non_finite_number():
    text = json.dumps(cli.strict_json({"a": math.nan, "b": [1.0, math.inf], "c": {"d": -math.inf}, "e": 2},
                                      {"a": "why a"}), allow_nan=False)
    assert strict(text) == {"a": None, "a_reason": "why a", "b": [1.0, None], "b_reason": "an entry is not a finite number",
                            "c": {"d": None, "d_reason": "not a finite number (-inf)"}, "e": 2}


# --------------------------------------------------------------------------------------------
# The cache: dtype checked, an unusable folder is a warning
# --------------------------------------------------------------------------------------------


def test_cache_file_with_the_right_shapes_and_wrong_dtype_is_recomputed(cache_dir):
    first = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False)
    (victim,) = cache_dir.glob("*.npz")
    arrays = dict(np.load(victim))
    np.savez(victim, **{name: value.astype(str) for name, value in arrays.items()})
    with pytest.warns(cache.CacheWarning, match="expected dtype float64, found <U"):
        second = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False)
    assert second.average_deployment.dtype == np.float64 and second.chunks_computed == 1
    np.testing.assert_array_equal(second.average_deployment, first.average_deployment)


def test_a_folder_where_a_cache_file_should_be(cache_dir):
    first = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False)
    (victim,) = cache_dir.glob("*.npz")
    victim.unlink()
    victim.mkdir()
    with pytest.warns(cache.CacheWarning) as caught:
        second = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False)
    assert any("recomputing" in str(w.message) for w in caught)
    assert any("not cached" in str(w.message) for w in caught)
    np.testing.assert_array_equal(second.average_deployment, first.average_deployment)


@pytest.mark.parametrize("setting", ["empty", "a file", "under a file"])
def test_unusable_cache_folder_is_one_warning_and_the_run_goes_on(setting, tmp_path, monkeypatch):
    (tmp_path / "file").write_text("not a folder")
    value = {"empty": "", "a file": str(tmp_path / "file"), "under a file": str(tmp_path / "file" / "sub")}[setting]
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", value)
    monkeypatch.chdir(tmp_path)
    with pytest.warns(cache.CacheWarning, match="running without the cache") as caught:
        result = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False)
    assert len(caught) == 1 and result.chunks_computed == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]  # nothing written into the working folder


def _as_unprivileged(argv):
    """``argv`` run without the capabilities that let root ignore file modes (shared/notes/toolchain.md)."""
    if os.geteuid() != 0:
        return argv
    if SETPRIV is None:
        pytest.skip("running as root without setpriv")
    return [SETPRIV, "--bounding-set=-dac_override,-dac_read_search", *argv]


def test_read_only_cache_folder_and_output_folder(tmp_path):
    folder = tmp_path / "cache"
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(folder))
    base = [sys.executable, "-m", "tetherlib", *sweep_args(tmp_path / "first.npz", "--lp0", "1,2")]
    assert subprocess.run(base, env=env, capture_output=True, timeout=300).returncode == 0
    read_only = tmp_path / "read-only"
    read_only.mkdir()
    for path in (folder, read_only):
        path.chmod(0o500)
    try:
        # A read-only cache is read (the chunk is reused) with one warning.
        second = [sys.executable, "-m", "tetherlib", *sweep_args(tmp_path / "second.npz", "--lp0", "1,2", "--json")]
        reuse = subprocess.run(_as_unprivileged(second), env=env, capture_output=True, text=True, timeout=300)
        assert reuse.returncode == 0, reuse.stderr
        assert strict(reuse.stdout)["chunks_reused"] == 1
        lines = reuse.stderr.strip().splitlines()
        assert len(lines) == 1 and "cannot be written" in lines[0] and "warning" in lines[0], reuse.stderr
        # An output folder that cannot be written is refused before the work.
        out = subprocess.run(_as_unprivileged([sys.executable, "-m", "tetherlib", *sweep_args(
            read_only / "maps.npz", "--no-cache")]), capture_output=True, text=True, timeout=300)
        assert_one_line(out.returncode, out.stderr, "sweep", ["--out cannot be written"])
    finally:
        for path in (folder, read_only):
            path.chmod(0o700)


@pytest.mark.parametrize("where", ["a directory", "under a file", "a directory named .npz"])
def test_output_path_is_checked_before_any_work(where, tmp_path, capsys, monkeypatch):
    (tmp_path / "file").write_text("")
    (tmp_path / "maps.npz").mkdir()
    out = {"a directory": tmp_path, "under a file": tmp_path / "file" / "maps.npz",
           "a directory named .npz": tmp_path / "maps.npz"}[where]

    def no_work(*args, **kwargs):
        raise AssertionError("the sweep ran")

    monkeypatch.setattr(tetherlib.sweeps, "sweep", no_work)
    code, _, err = cli_in_this_process(sweep_args(out, "--no-cache"), capsys)
    assert_one_line(code, err, "sweep", ["--out"])


# --------------------------------------------------------------------------------------------
# Closed stdout, a full disk, Ctrl-C, clusters
# --------------------------------------------------------------------------------------------

def test_closed_stdout_and_full_disk_are_one_line():
    closed = subprocess.run([sys.executable, "-m", "tetherlib", *MAP, "--json"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True, timeout=300,
                            preexec_fn=lambda: os.close(1))
    assert_one_line(closed.returncode, closed.stderr, "map", ["standard output is closed"], expected_code=1)
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    with open("/dev/full", "w") as full:
        out = subprocess.run([sys.executable, "-m", "tetherlib", *MAP, "--json"], stdout=full,
                             stderr=subprocess.PIPE, text=True, timeout=300)
    assert_one_line(out.returncode, out.stderr, "map", ["cannot write the output", "No space left"], expected_code=1)


CTRL_C_IN_A_WRITE = """
import os, signal, sys
import numpy
from tetherlib.cli import main

original, writes = numpy.savez, []


def savez(*arguments, **keywords):  # Ctrl-C lands inside the third chunk's write, after its first bytes
    writes.append(1)
    if len(writes) == 3:
        os.kill(os.getpid(), signal.SIGINT)
    return original(*arguments, **keywords)


if __name__ == "__main__":
    # Python's own Ctrl-C handler, as in a terminal: a process started in the background by a shell without job
    # control (nohup, `cmd &` in a script) inherits SIGINT ignored, and Python then installs none.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    numpy.savez = savez
    sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("scheduler", [None, pytest.param("local:2", marks=pytest.mark.slow)])
def test_ctrl_c_during_a_sweep_is_one_line_exit_130_and_resumes(scheduler, tmp_path, monkeypatch):
    """Ctrl-C landing inside a chunk's write (chosen, not raced): the file is written whole first, then the sweep
    stops with one line and exit code 130; the next run resumes from the three chunks kept."""
    if scheduler:
        pytest.importorskip("distributed")
    cache_dir = tmp_path / "cache"
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(cache_dir))
    env = dict(os.environ)
    argv = ["sweep", "--lp0", "0.3:5:4:log", "--tension", "0.2:6:3:log", "--step-deg", "30", "--chunk-pairs", "1",
            "--quiet", "--json", "--out", str(tmp_path / "maps.npz")] + (["--scheduler", scheduler] if scheduler else [])
    script = tmp_path / "ctrl_c.py"  # a file: local:N workers are spawned processes, which import their parent's main
    script.write_text(CTRL_C_IN_A_WRITE)
    interrupted = subprocess.run([sys.executable, str(script), *argv], env=env, capture_output=True, text=True,
                                 timeout=300)
    assert interrupted.returncode == 130, interrupted.stderr
    lines = interrupted.stderr.strip().splitlines()
    assert len(lines) == 1 and "interrupted" in lines[0] and "resumes" in lines[0], interrupted.stderr
    kept = sorted(cache_dir.glob("*.npz"))
    assert len(kept) == 3 and not list(cache_dir.glob("*.tmp"))
    for path in kept:
        assert cache.load(path.stem) is not None  # whole, and recording its own key
    again = run_process(argv[:argv.index("--out") + 2], env=env)
    assert again.returncode == 0, again.stderr
    report = strict(again.stdout)
    assert (report["chunks_computed"], report["chunks_reused"]) == (12 - 3, 3)


def test_unreachable_scheduler_fails_within_its_timeout():
    pytest.importorskip("distributed")
    start = time.monotonic()
    with pytest.raises(ConnectionError, match=r"^scheduler 'tcp://127\.0\.0\.1:1' did not answer within "
                                              r"scheduler_timeout=1 s"):
        tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, cache=False, scheduler="tcp://127.0.0.1:1",
                        scheduler_timeout=1.0)
    assert time.monotonic() - start < 20  # not distributed's default of 30 s


def test_local_cluster_from_standard_input_says_it_needs_a_script_file(tmp_path):
    pytest.importorskip("distributed")
    code = "import tetherlib\ntetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, scheduler='local:2')\n"
    out = subprocess.run([sys.executable, "-"], input=code, capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 1
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("ValueError: scheduler 'local:N' starts worker processes") and "__main__" in last
    assert "Nanny" not in out.stderr
    # A script file whose work is not under a __main__ guard: refused too, before any worker starts.
    script = tmp_path / "no_guard.py"
    script.write_text(code)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.returncode == 1 and "__main__" in out.stderr.strip().splitlines()[-1] and "Nanny" not in out.stderr
    guarded = tmp_path / "guarded.py"
    guarded.write_text("import tetherlib\nif __name__ == '__main__':\n    tetherlib.distributed.check_spawnable()\n"
                       "    print('spawnable')\n")
    out = subprocess.run([sys.executable, str(guarded)], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert out.stdout == "spawnable\n", out.stderr
    cli_out = run_process(sweep_args(tmp_path / "x.npz", "--scheduler", "tcp://127.0.0.1:1",
                                     "--scheduler-timeout", "1", "--no-cache"))
    assert_one_line(cli_out.returncode, cli_out.stderr, "sweep", ["--scheduler", "did not answer",
                                                                  "--scheduler-timeout=1"])


# --------------------------------------------------------------------------------------------
# A cache file proves whose it is (issue 31)
# --------------------------------------------------------------------------------------------

def _npy_header_only(shape, dtype="<f8"):
    """The bytes of a ``.npy`` file whose header claims ``shape`` and which holds no data."""
    import io

    stream = io.BytesIO()
    np.lib.format.write_array_header_1_0(stream, {"descr": dtype, "fortran_order": False, "shape": shape})
    return stream.getvalue()


def _tamper(victim, other, how):
    import zipfile

    arrays = dict(np.load(victim))
    if how == "another chunk's file copied in":
        shutil.copyfile(other, victim)
    elif how == "another chunk's file linked in":
        victim.unlink()
        victim.symlink_to(other)
    elif how == "written under no key":
        arrays.pop(cache.KEY)
        np.savez(victim, **arrays)
    elif how == "claims a huge array":
        with zipfile.ZipFile(victim, "a") as archive:
            archive.writestr("extra.npy", _npy_header_only((3 * 2**27,)))  # 3 GiB claimed, none of it stored
    elif how == "an extra array":
        np.savez(victim, **arrays, extra=np.zeros(3))
    else:
        name, value = {"NaN where nothing failed": ("average_deployment", math.nan),
                       "an infinite AD": ("average_deployment", math.inf),
                       "AD above 100 %": ("full_deployment", 100.5),
                       "2**62 failed trajectories": ("failed_count", 2**62),
                       "negative mean steps": ("mean_steps", -1.0)}[how]
        arrays[name] = np.full_like(arrays[name], value)
        np.savez(victim, **arrays)


TAMPERED = ["another chunk's file copied in", "another chunk's file linked in", "written under no key",
            "claims a huge array", "an extra array", "NaN where nothing failed", "an infinite AD", "AD above 100 %",
            "2**62 failed trajectories", "negative mean steps"]


@pytest.mark.parametrize("how", TAMPERED)
def test_a_cache_file_that_is_not_this_chunks_is_a_warning_and_a_recompute(cache_dir, how):
    first = tetherlib.sweep([1.0, 2.0], [1.0, 3.0], step_deg=45, chunk_pairs=2, progress=False)
    victim, other = sorted(cache_dir.glob("*.npz"))
    _tamper(victim, other, how)
    with pytest.warns(cache.CacheWarning, match="recomputing") as caught:
        second = tetherlib.sweep([1.0, 2.0], [1.0, 3.0], step_deg=45, chunk_pairs=2, progress=False)
    assert len(caught) == 1 and victim.name in str(caught[0].message)
    assert (second.chunks_computed, second.chunks_reused) == (1, 1)
    for name in ("average_deployment", "full_deployment", "failed_count", "mean_steps"):
        np.testing.assert_array_equal(getattr(second, name), getattr(first, name))


def test_a_cache_file_is_checked_against_the_memory_budget_before_it_is_read(cache_dir):
    import zipfile

    key = "0" * 32
    cache.store(key, values=np.arange(3.0))
    path = cache.path_of(key)
    with zipfile.ZipFile(path, "a") as archive:
        archive.writestr("huge.npy", _npy_header_only((2**37,)))  # 1 TiB claimed
    with pytest.warns(cache.CacheWarning, match="over the memory budget"):
        assert cache.load(key) is None
    assert not path.exists()


@pytest.mark.parametrize("kind", ["fifo", "folder"])
def test_something_not_a_file_in_a_cache_files_place_is_skipped_not_read(tmp_path, kind):
    """A FIFO in a cache file's place would block a reader for ever: it is left alone, with a warning."""
    cache_dir = tmp_path / "cache"
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(cache_dir))
    argv = sweep_args(tmp_path / "out.npz", "--json")
    assert run_process(argv, env=env).returncode == 0
    (victim,) = cache_dir.glob("*.npz")
    victim.unlink()
    os.mkfifo(victim) if kind == "fifo" else victim.mkdir()
    done = subprocess.run([sys.executable, "-m", "tetherlib", *argv], capture_output=True, text=True, timeout=120,
                          env=env)
    assert done.returncode == 0, done.stderr
    assert "Traceback" not in done.stderr and victim.name in done.stderr
    assert strict(done.stdout)["chunks_computed"] == 1


@pytest.mark.parametrize("setting", ["HOME empty", "TETHERLIB_CACHE_DIR with ~"])
def test_the_cache_folder_from_the_environment(tmp_path, setting):
    env = {k: v for k, v in os.environ.items() if k not in ("TETHERLIB_CACHE_DIR", "XDG_CACHE_HOME")}
    if setting == "HOME empty":
        env["HOME"] = ""
    else:
        env.update(HOME=str(tmp_path / "home"), TETHERLIB_CACHE_DIR="~/sweeps")
    before = os.path.exists("/.cache/tetherlib")
    done = subprocess.run([sys.executable, "-m", "tetherlib", *sweep_args(tmp_path / "out.npz", "--json")], env=env,
                          cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert not (tmp_path / "~").exists() and os.path.exists("/.cache/tetherlib") == before
    if setting == "HOME empty":
        assert_one_line(0, done.stderr, None, ["tetherlib sweep: warning:", "HOME = ''", "TETHERLIB_CACHE_DIR"],
                        expected_code=0)
    else:
        assert done.stderr == "" and len(list((tmp_path / "home" / "sweeps").glob("*.npz"))) == 1


NUMBA_DISK_FULL = """
import errno, sys
from numba.core import caching


def full(self, *arguments):
    raise OSError(errno.ENOSPC, "No space left on device", self._index_path)


caching.IndexDataCacheFile.save = full
from tetherlib.cli import main
sys.exit(main(sys.argv[1:]))
"""


def test_a_numba_cache_that_cannot_be_written_is_a_warning_and_the_run_goes_on(tmp_path):
    """numba's cache on a full disk: the kernels compile (an empty cache: a copy of the package), the file cannot be
    written, and the map is computed all the same, with one warning."""
    package = tmp_path / "copy"
    shutil.copytree(os.path.dirname(tetherlib.__file__), package / "tetherlib",
                    ignore=shutil.ignore_patterns("__pycache__", "studies", "*.nbi", "*.nbc"))
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "NUMBA_DISABLE_JIT")}
    env["PYTHONPATH"] = str(package)
    done = subprocess.run([sys.executable, "-c", NUMBA_DISK_FULL, *MAP, "--json"], env=env, cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "compiling kernels" not in line]
    assert len(lines) == 1 and "numba's cache cannot be written" in lines[0] and "No space left" in lines[0], done.stderr
    want = tetherlib.deployment_map(1.0, 1.0, step_deg=45)
    assert strict(done.stdout)["average_deployment"] == pytest.approx(want.average_deployment, abs=0)


@pytest.mark.parametrize("threads", ["0", "-1", "abc", "", "2.5"])
def test_a_bad_numba_thread_count_is_one_line_not_a_traceback(threads):
    """numba reads NUMBA_NUM_THREADS at its import (0 or less: a traceback; not a number: a long warning): tetherlib
    checks it first. The CLI says so in one line (exit 2); Python raises a one-line ValueError at the first call."""
    env = dict(os.environ, NUMBA_NUM_THREADS=threads)
    done = run_process(MAP, env=env)
    assert_one_line(done.returncode, done.stderr, "map", ["NUMBA_NUM_THREADS", repr(threads)])
    python = subprocess.run([sys.executable, "-c", "import tetherlib\ntry:\n    tetherlib.deployment_map(1.0, 1.0)\n"
                             "except ValueError as error:\n    print(error)"], env=env, capture_output=True, text=True,
                            timeout=300)
    assert python.returncode == 0 and python.stderr == "", python.stderr
    assert "NUMBA_NUM_THREADS must be a whole number" in python.stdout and repr(threads) in python.stdout


# Schedulers, second pass (issue 31): every address checked up front, nothing hangs, a cluster that
# goes away is one line and keeps what was finished, SIGTERM leaves no leaked semaphores
# --------------------------------------------------------------------------------------------

SCHEDULER_CASES = [
    # address, fragments of the one line (after "--scheduler 'ADDRESS'" or "--scheduler must be")
    ("ucx://x", ["--scheduler 'ucx://x'", "distributed-ucxx", "not installed"]),
    ("tls://localhost:1", ["--scheduler 'tls://localhost:1'", "TLS settings", "CA_FILE", "not set"]),
    ("tcp://localhost:notaport", ["--scheduler 'tcp://localhost:notaport'", "port must be a whole number in "
                                  "[1, 65535], got 'notaport'"]),
    ("tcp://localhost:0", ["port must be a whole number in [1, 65535], got '0'"]),
    ("tcp://localhost:65536", ["port must be a whole number in [1, 65535], got '65536'"]),
    ("tcp://localhost:+1", ["got '+1'"]),
    ("tcp://localhost", ["--scheduler 'tcp://localhost' has no port", "'tcp://localhost:8786'"]),
    ("tcp://:8786", ["the host must be a name or an IP address, got ''"]),
    ("tcp://a b:8786", ["the host must be a name or an IP address, got 'a b'"]),
    ("tcp://::1:8786", ["IPv6 address goes in brackets", "'tcp://[::1]:8786'"]),
    ("inproc://x", ["--scheduler 'inproc://x'", "only inside the Python process that made it"]),
    ("inproc://127.0.0.1/1/1", ["only inside the Python process that made it"]),
    ("http://x", ["--scheduler must be 'local:N'", "got 'http://x'", "unknown scheme 'http'", "dashboard"]),
    ("gopher://x:70", ["unknown scheme 'gopher'"]),
    ("localhost:8786", ["--scheduler must be", "did you mean 'tcp://localhost:8786'?"]),
    ("x" * 500, ["--scheduler must be", "(500 characters)"]),
]


@pytest.mark.parametrize("address, fragments", SCHEDULER_CASES, ids=[c[0][:30] for c in SCHEDULER_CASES])
def test_bad_scheduler_address_is_one_line_naming_the_option(address, fragments, capsys, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    import dask.config

    if address.startswith("ucx") and importlib.util.find_spec("distributed_ucxx"):
        pytest.skip("distributed-ucxx is installed")
    monkeypatch.chdir(tmp_path)
    with dask.config.set({"distributed.comm.tls.ca-file": None, "distributed.comm.tls.client.cert": None}):
        code, out, err = cli_in_this_process(sweep_args(tmp_path / "x.npz", "--scheduler", address, "--no-cache"),
                                             capsys)
    assert_one_line(code, err, "sweep", fragments)
    assert out == "" and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("address, match", [
    ("http://x", r"^scheduler must be 'local:N' .* got 'http://x': unknown scheme"),
    ("tcp://localhost:notaport", r"^scheduler 'tcp://localhost:notaport': the port must be a whole number"),
    ("inproc://x", r"^scheduler 'inproc://x': an inproc:// address exists only inside"),
    ("ucx://x:1", r"^scheduler 'ucx://x:1': the ucx:// protocol needs the package distributed-ucxx"),
])
def test_scheduler_is_checked_when_every_chunk_is_cached(address, match, cache_dir):
    pytest.importorskip("distributed")
    if address.startswith("ucx") and importlib.util.find_spec("distributed_ucxx"):
        pytest.skip("distributed-ucxx is installed")
    first = tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False)
    assert first.chunks_computed == 1
    with pytest.raises(ValueError, match=match) as error:
        tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, scheduler=address)
    assert "\n" not in str(error.value)


@contextlib.contextmanager
def _loopback_server(kind, seconds=60):
    """A server on a free port of 127.0.0.1 that never answers as Dask does: ``silent`` accepts connections and
    says nothing, ``http`` is Python's HTTP server (as Dask's dashboard on 8787 would be).  Yields the port;
    stopped when the block ends, or by itself after ``seconds``."""
    import http.server
    import socket
    import threading

    if kind == "http":
        class Quiet(http.server.SimpleHTTPRequestHandler):
            def log_message(self, *args):
                pass

        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Quiet)
        server.daemon_threads = True
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        stop = threading.Timer(seconds, server.shutdown)
        stop.daemon = True
        stop.start()
        try:
            yield server.server_address[1]
        finally:
            stop.cancel()
            server.shutdown()
            server.server_close()
        return
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(16)
    listener.settimeout(0.2)
    done = threading.Event()
    accepted = []

    def accept():
        end = time.monotonic() + seconds
        while not done.is_set() and time.monotonic() < end:
            try:
                accepted.append(listener.accept()[0])
            except OSError:
                pass

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield listener.getsockname()[1]
    finally:
        done.set()
        thread.join(5)
        for connection in accepted:
            connection.close()
        listener.close()


@pytest.mark.parametrize("kind", ["silent", "http"])
def test_a_port_that_does_not_answer_the_dask_handshake_is_one_line_within_the_timeout(kind, tmp_path):
    pytest.importorskip("distributed")
    with _loopback_server(kind) as port:
        start = time.monotonic()
        try:
            out = subprocess.run([sys.executable, "-m", "tetherlib", *sweep_args(
                tmp_path / "x.npz", "--scheduler", f"tcp://127.0.0.1:{port}", "--scheduler-timeout", "2",
                "--no-cache")], capture_output=True, text=True, timeout=60, cwd=tmp_path)
        except subprocess.TimeoutExpired:
            pytest.fail(f"a {kind} server on the port: still running after 60 s")
        elapsed = time.monotonic() - start
    assert_one_line(out.returncode, out.stderr, "sweep", [
        f"--scheduler 'tcp://127.0.0.1:{port}' accepted the connection but did not complete Dask's handshake "
        "within --scheduler-timeout=2 s", "port 8786"])
    assert elapsed < 2 + 20, elapsed  # the timeout, an interpreter's start and Dask's import on a loaded machine
    assert not (tmp_path / "x.npz").exists()


def test_the_python_api_bounds_the_handshake_too():
    pytest.importorskip("distributed")
    code = ("import sys, time, distributed, tetherlib\nstart = time.monotonic()\ntry:\n"
            "    tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, cache=False, "
            "scheduler=sys.argv[1], scheduler_timeout=1)\n"
            "except ConnectionError as error:\n    print(round(time.monotonic() - start, 1), error)\n")
    with _loopback_server("silent") as port:
        out = subprocess.run([sys.executable, "-c", code, f"tcp://127.0.0.1:{port}"], capture_output=True,
                             text=True, timeout=60)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    seconds, message = out.stdout.split(" ", 1)
    assert float(seconds) < 1 + 5, out.stdout
    assert message.startswith(f"scheduler 'tcp://127.0.0.1:{port}' accepted the connection but did not complete "
                              "Dask's handshake within scheduler_timeout=1 s"), message


CLUSTER_SWEEP = ["sweep", "--lp0", "0.3:5:24:log", "--tension", "0.2:6:10:log", "--step-deg", "30",
                 "--chunk-pairs", "1", "--quiet", "--json"]
CLUSTER_CHUNKS = 240


@contextlib.contextmanager
def _dask_cluster(tmp_path, workers=1):
    """A real ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, each in its own process group,
    killed when the block ends (and stopping by themselves after two minutes idle or alone).
    Yields ``(address, scheduler process, [worker processes])``."""
    import json as json_module

    file = tmp_path / "scheduler.json"
    quiet = dict(stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", "0", "--no-dashboard", "--scheduler-file", str(file),
                                  "--idle-timeout", "120"], **quiet)
    processes = [scheduler]
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline and scheduler.poll() is None:
            time.sleep(0.05)
        time.sleep(0.2)  # written whole
        address = json_module.loads(file.read_text())["address"]
        worker_processes = [subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--no-dashboard",
             "--host", "127.0.0.1", "--death-timeout", "60"], **quiet) for _ in range(workers)]
        processes += worker_processes
        yield address, scheduler, worker_processes
    finally:
        for process in processes:
            with contextlib.suppress(OSError):
                os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)


def _uninterrupted_cluster_sweep():
    return tetherlib.sweep(tetherlib.log_values(0.3, 5, 24), tetherlib.log_values(0.2, 6, 10), step_deg=30,
                           progress=False, cache=False)


def _assert_resumes_bit_for_bit(argv, env, cache_dir, out):
    cached = len(list(cache_dir.glob("*.npz")))
    assert 3 <= cached < CLUSTER_CHUNKS, "the sweep was not interrupted part-way: make it longer"
    again = run_process(argv, env=env)  # resumed in this machine's process, no scheduler
    assert again.returncode == 0, again.stderr
    report = strict(again.stdout)
    assert (report["chunks_computed"], report["chunks_reused"]) == (CLUSTER_CHUNKS - cached, cached)
    resumed, uninterrupted = tetherlib.Sweep.from_npz(out), _uninterrupted_cluster_sweep()
    for name in ("average_deployment", "full_deployment", "failed_count", "mean_steps"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(uninterrupted, name), err_msg=name)


@pytest.mark.slow
@pytest.mark.parametrize("victim, fragments", [
    ("scheduler", ["went away after", f"of {CLUSTER_CHUNKS} chunks had finished"]),
    ("worker", ["has had no worker for 3 s, after", f"of {CLUSTER_CHUNKS} chunks had finished",
                "DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT"]),
])
def test_a_cluster_that_goes_away_mid_sweep_is_one_line_and_the_sweep_resumes(victim, fragments, tmp_path):
    pytest.importorskip("distributed")
    cache_dir = tmp_path / "cache"
    out = tmp_path / "maps.npz"
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(cache_dir))
    with _dask_cluster(tmp_path) as (address, scheduler, workers):
        argv = CLUSTER_SWEEP + ["--out", str(out)]
        # Dask's own setting, for the sweep only (the scheduler keeps waiting for workers, as by default).
        sweep_env = dict(env, DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT="3s")
        process = subprocess.Popen([sys.executable, "-m", "tetherlib", *argv, "--scheduler", address,
                                    "--scheduler-timeout", "3"], env=sweep_env, stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 240
            while len(list(cache_dir.glob("*.npz"))) < 3 and process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.005)
            os.killpg((scheduler if victim == "scheduler" else workers[0]).pid, signal.SIGKILL)
            killed = time.monotonic()
            _, stderr = process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            pytest.fail(f"the sweep still waited 60 s after its {victim} was killed")
        finally:
            if process.poll() is None:
                process.kill()
                process.wait()
    assert time.monotonic() - killed < 30
    assert_one_line(process.returncode, stderr, "sweep", [f"--scheduler {address!r}", *fragments])
    assert not out.exists()
    _assert_resumes_bit_for_bit(argv, env, cache_dir, out)


@pytest.mark.slow
def test_a_scheduler_without_workers_is_one_line_after_the_no_workers_timeout(tmp_path):
    pytest.importorskip("distributed")
    with _dask_cluster(tmp_path, workers=0) as (address, _, _):
        env = dict(os.environ, TETHERLIB_CACHE_DIR=str(tmp_path / "cache"),
                   DASK_DISTRIBUTED__SCHEDULER__NO_WORKERS_TIMEOUT="2s")
        out = subprocess.run([sys.executable, "-m", "tetherlib", *sweep_args(tmp_path / "x.npz", "--scheduler",
                                                                             address)],
                             env=env, capture_output=True, text=True, timeout=120)
    assert_one_line(out.returncode, out.stderr, "sweep", [f"--scheduler {address!r} has had no worker for 2 s, "
                                                          "after 0 of 1 chunks had finished"])


@pytest.mark.slow
@pytest.mark.parametrize("target", ["the process", "its process group"])
def test_sigterm_during_a_local_cluster_sweep_leaves_no_leaked_semaphores(target, tmp_path):
    pytest.importorskip("distributed")
    cache_dir = tmp_path / "cache"
    out = tmp_path / "maps.npz"
    env = dict(os.environ, TETHERLIB_CACHE_DIR=str(cache_dir))
    argv = CLUSTER_SWEEP + ["--out", str(out)]
    process = subprocess.Popen([sys.executable, "-m", "tetherlib", *argv, "--scheduler", "local:2"], env=env,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while len(list(cache_dir.glob("*.npz"))) < 3 and process.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        if target == "the process":  # as `timeout`, `kill` and a batch system's time limit do
            process.terminate()
        else:
            os.killpg(process.pid, signal.SIGTERM)
        _, stderr = process.communicate(timeout=120)
        time.sleep(1)  # multiprocessing's resource tracker reports after the last process has gone
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
        with contextlib.suppress(OSError):
            os.killpg(process.pid, signal.SIGKILL)
    assert process.returncode == -signal.SIGTERM, stderr  # it still ends by SIGTERM, once the cluster is closed
    assert "leaked" not in stderr and stderr == "", stderr
    _assert_resumes_bit_for_bit(argv, env, cache_dir, out)


@pytest.fixture(scope="module")
def one_worker_client():
    """A LocalCluster of one worker process whose tasks are given up after the first worker death."""
    distributed = pytest.importorskip("distributed")
    import dask.config

    from tetherlib.distributed import LOCAL_QUIET

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), distributed.LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, **LOCAL_QUIET) as cluster, \
            distributed.Client(cluster) as client:
        yield client


@pytest.mark.slow
def test_a_task_whose_worker_dies_is_one_line(one_worker_client):
    from tetherlib.distributed import run_tasks

    results = []
    with pytest.raises(ConnectionError, match=r"^scheduler \(a distributed.Client of 'tcp://127\.0\.0\.1:\d+'\): "
                                              r"chunk 0 was given up after the worker running it died 1 time "
                                              r"\(out of memory\? killed\?") as error:
        run_tasks(one_worker_client, os._exit, ([3],), lambda i, value: results.append(i), names=["die"])
    assert "\n" not in str(error.value) and results == []
    # The cluster is still usable (its nanny started a new worker), and a task's own error is raised as it is.
    with pytest.raises(ValueError, match="invalid literal for int"):
        run_tasks(one_worker_client, int, (["x"],), lambda i, value: results.append(i), names=["own-error"])
    run_tasks(one_worker_client, int, (["3", "4"],), lambda i, value: results.append((i, value)))
    assert sorted(results) == [(0, 3), (1, 4)]


@pytest.mark.slow
def test_a_closed_client_is_refused_up_front(one_worker_client):
    import distributed

    client = distributed.Client(one_worker_client.scheduler.address, set_as_default=False)
    client.close()
    with pytest.raises(ValueError, match=r"^scheduler is a distributed.Client that is closed: give an open one$"):
        tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, cache=False, scheduler=client)


# --------------------------------------------------------------------------------------------
# Issue 31, the rest: a tolerance no bisection meets, the memory budget at every grid, standard error closed or
# full, messages in the user's terms, output names that are not ASCII
# --------------------------------------------------------------------------------------------

from studies.chapters import check_parameters  # noqa: E402 — the book's parameter checks (pythonpath: book)
from tetherlib import full_deployment  # noqa: E402

BISECTION_TOLERANCE_MIN = sys.float_info.epsilon
"""2⁻⁵², the narrowest relative bracket of a bisection on floats (_validation.BISECTION_TOLERANCE_MIN)."""
from tetherlib.design import design_point  # noqa: E402


@pytest.fixture
def bounded_bisection(monkeypatch):
    """full_deployment's integrations, counted: an AssertionError after 200 of them (an endless bisection fails
    the test instead of hanging it); yields the list of calls."""
    calls = []

    def counted(original):
        def call(*arguments, **keywords):
            calls.append(original.__name__)
            if len(calls) > 200:
                raise AssertionError("the bisection does not end")
            return original(*arguments, **keywords)
        return call

    for name in ("integrate_tasks", "compute_map"):
        monkeypatch.setattr(full_deployment, name, counted(getattr(full_deployment, name)))
    return calls


UNMEETABLE = [(function, tolerance) for function in ("onset_speed", "threshold_map")
              for tolerance in (1e-16, 2.0**-53, 1e-300, 5e-324, 0.0)]


@pytest.mark.parametrize("function, tolerance", UNMEETABLE)
def test_a_relative_tolerance_no_bisection_meets_is_refused_up_front(function, tolerance, bounded_bisection):
    """Below ε = 2⁻⁵² two adjacent floats are a bracket wider than the tolerance, whose midpoint is one of its
    ends: the loop went on for ever (issue 31, item 1). Refused before any integration."""
    with pytest.raises(ValueError, match=r"^relative_tolerance must be in \[2\.22045e-16, 0\.1\]: .*bisection cannot "
                                         rf"narrow it further; got {re.escape(repr(float(tolerance)))}$"):
        getattr(full_deployment, function)(1.0, 45, relative_tolerance=tolerance)
    assert bounded_bisection == []


@pytest.mark.parametrize("function", ["onset_speed", "threshold_map"])
def test_the_smallest_relative_tolerance_accepted_ends(function, bounded_bisection):
    speed = getattr(full_deployment, function)(1.0, 45, relative_tolerance=BISECTION_TOLERANCE_MIN)
    assert 0 < bounded_bisection.count("integrate_tasks" if function == "threshold_map" else "compute_map") <= 200
    assert np.all(np.isfinite(speed.speed if function == "threshold_map" else speed))


MEMORY_CASES = [  # (what, budget GiB or None for the default, call, message)
    ("chapter step_deg 0.02", None, lambda: check_parameters(step_deg=0.02, rtol=1e-8, atol=1e-10),
     r"^step_deg = 0\.02 makes a 9001 x 9001 grid of initial attitudes, about 19\.3 GiB, over the memory budget"),
    ("chapter step_deg 1e-9", None, lambda: check_parameters(step_deg=1e-9),
     r"^step_deg = 1e-09 makes a 180000000001 x 180000000001 grid"),
    ("chapter fine_step_deg", None, lambda: check_parameters(step_deg=5.0, fine_step_deg=0.04),
     r"^fine_step_deg = 0\.04"),
    ("chapter sensitivity_step_deg", 0.01, lambda: check_parameters(sensitivity_step_deg=0.5),
     r"^sensitivity_step_deg = 0\.5 makes a 361 x 361 grid"),
    ("chapter elastic_step_deg", 0.001, lambda: check_parameters(elastic_step_deg=1.0), r"^elastic_step_deg = 1\.0"),
    ("chapter samples", 0.1, lambda: check_parameters(samples=10**6),
     r"^samples = 1000000 makes 1000000 trajectories to integrate at once, .* at most 419430 samples fit$"),
    ("attitude_grid", None, lambda: tetherlib.attitude_grid(1e-9), r"^step_deg = 1e-09 makes"),
    ("threshold_map", None, lambda: full_deployment.threshold_map(1.0, 0.02), r"^step_deg = 0\.02 makes"),
    ("deploy_attitudes, 1e9 attitudes", None,
     lambda: tetherlib.deploy_attitudes(1.0, 1.0, np.broadcast_to(0.0, 10**9), np.broadcast_to(0.0, 10**9)),
     r"^len\(pitch_deg\) = 1000000000 makes 1000000000 trajectories to integrate at once, about 238 GiB, over the "
     r"memory budget of 4 GiB \(TETHERLIB_MEMORY_BUDGET_GIB\); at most 16777216 attitudes a call fit$"),
    ("deploy_attitudes, lists", 0.001, lambda: tetherlib.deploy_attitudes(1.0, 1.0, [0.0] * 10**4, [0.0] * 10**4),
     r"^len\(pitch_deg\) = 10000 makes"),
]


@pytest.mark.parametrize("what, budget, call, match", MEMORY_CASES, ids=[case[0] for case in MEMORY_CASES])
def test_every_grid_and_batch_of_attitudes_is_held_to_the_memory_budget(what, budget, call, match, monkeypatch):
    """Issue 31, item 2: the chapters' parameter checks, the axes of a grid and deploy_attitudes apply the memory
    budget before anything is allocated (a broadcast view of 1e9 attitudes is 8 bytes until it is copied)."""
    if budget is not None:
        monkeypatch.setenv("TETHERLIB_MEMORY_BUDGET_GIB", str(budget))
    with pytest.raises(ValueError, match=match) as error:
        call()
    assert "\n" not in str(error.value)


def test_within_the_budget_nothing_is_refused():
    assert check_parameters(step_deg=5.0, fine_step_deg=1.0, samples=10**4, rtol=1e-8, atol=1e-10) is None
    assert tetherlib.attitude_grid(0.1).size == 1801
    final, outcome = tetherlib.deploy_attitudes(1.0, 1.0, np.broadcast_to(0.0, 3), np.broadcast_to(10.0, 3))
    assert final.shape == outcome.shape == (3,)


@pytest.mark.book
def test_a_chapter_with_a_grid_over_the_budget_fails_in_its_check_cell(tmp_path):
    """``papermill -p step_deg 0.02`` on chapter 06 took ~10 GB and ran on: now its check cell refuses it."""
    import papermill

    notebook = pathlib.Path(__file__).resolve().parents[1] / "book" / "06_full_deployment.ipynb"
    with pytest.raises(papermill.PapermillExecutionError) as error:
        papermill.execute_notebook(str(notebook), str(tmp_path / "out.ipynb"), parameters={"step_deg": 0.02},
                                   kernel_name="python3", cwd=str(notebook.parent), progress_bar=False)
    assert error.value.ename == "ValueError" and error.value.evalue.startswith("step_deg = 0.02 makes a 9001 x 9001")
    executed = json.loads((tmp_path / "out.ipynb").read_text())
    code = [c for c in executed["cells"] if c["cell_type"] == "code"]
    failing = [i for i, c in enumerate(code) if any(o.get("output_type") == "error" for o in c.get("outputs", []))]
    assert failing == [2]  # parameters, injected parameters, then the check


def _without_stderr(kind):
    """subprocess keywords that give the child a closed (``2>&-``) or full (``2>/dev/full``) standard error."""
    if kind == "closed":
        return {"preexec_fn": lambda: os.close(2)}
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    return {"stderr": open("/dev/full", "w")}


STDERR_CASES = [  # (what, argv given an output folder, exit code, a file is written)
    ("map --json with a warning", lambda out: MAP + ["--drag", "1e20", "--json"], 0, False),
    ("sweep with its progress bar", lambda out: ["sweep", "--lp0", "1,2", "--tension", "1", *FAST, "--no-cache",
                                                 "--json", "--out", str(out / "maps.npz")], 0, True),
    ("a bad value", lambda out: replace(MAP, "--lp0", "-1"), 2, False),
    ("a number below the smallest float", lambda out: replace(MAP, "--lp0", "1e-400"), 2, False),
]


@pytest.mark.parametrize("kind", ["closed", "full"])
@pytest.mark.parametrize("what, argv, code, writes", STDERR_CASES, ids=[case[0] for case in STDERR_CASES])
def test_a_closed_or_full_stderr_never_costs_the_result(what, argv, code, writes, kind, tmp_path):
    """Issue 31, item 7: with stderr closed, a warning went into stdout before the JSON and the progress bar stopped
    the sweep (exit 1, no file); to a full stderr a warning dropped the JSON. What cannot be said is dropped now: the
    exit code is the command's, stdout holds the result (strict JSON) or nothing, the file is written."""
    env = {k: v for k, v in os.environ.items() if k not in ("TETHERLIB_PROGRESS", "TQDM_DISABLE")}
    keywords = _without_stderr(kind)
    try:
        done = subprocess.run([sys.executable, "-m", "tetherlib", *argv(tmp_path)], stdout=subprocess.PIPE, text=True,
                              timeout=300, env=env, cwd=tmp_path, **keywords)
    finally:
        if "stderr" in keywords:
            keywords["stderr"].close()
    assert done.returncode == code, done.stdout
    if code == 0:
        report = strict(done.stdout)
        assert done.stdout.count("\n") == 1 and report
    else:
        assert done.stdout == ""
    assert (tmp_path / "maps.npz").exists() == writes


def test_the_progress_bar_on_a_closed_stderr_in_python(monkeypatch, cache_dir):
    """The library's own bar (tqdm) on a process without stderr: the sweep is computed, not an AttributeError."""
    monkeypatch.delenv("TETHERLIB_PROGRESS", raising=False)
    monkeypatch.delenv("TQDM_DISABLE", raising=False)
    monkeypatch.setattr(sys, "stderr", None)
    result = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=True)
    assert result.chunks_computed == 1


NON_ASCII_NAMES = [  # (what, environment, the --out name, as the line says it)
    ("PYTHONIOENCODING=ascii", {"PYTHONIOENCODING": "ascii"}, "é€.npz", "\\xe9\\u20ac.npz"),
    ("a name that is no UTF-8, strict UTF-8 output", {"PYTHONIOENCODING": "utf-8", "LC_ALL": "C.UTF-8"},
     b"\xff.npz", "\\xff.npz"),
]


@pytest.mark.parametrize("what, env, name, shown", NON_ASCII_NAMES, ids=[case[0] for case in NON_ASCII_NAMES])
def test_an_output_name_the_terminal_cannot_show_is_escaped_not_a_traceback(what, env, name, shown, tmp_path):
    """Issue 31, item 4: the sweep wrote its file, then printing its name raised UnicodeEncodeError (a traceback,
    exit 1, after the work). The name is escaped as ``ls -b`` would, and the file is there."""
    folder = os.fsencode(tmp_path)
    out = folder + b"/" + (name if isinstance(name, bytes) else name.encode())
    argv = [os.fsencode(a) for a in [sys.executable, "-m", "tetherlib", *sweep_args("X")]]
    argv[argv.index(b"X")] = out
    done = subprocess.run(argv, capture_output=True, timeout=300,
                          env=dict(os.environ, TETHERLIB_CACHE_DIR=str(tmp_path / "cache"), **env))
    assert done.returncode == 0 and done.stderr == b"", done.stderr
    assert done.stdout.decode("ascii").startswith(f"wrote {tmp_path}/{shown}: 1 x 1 pairs")
    assert os.path.exists(out)


CLI_MESSAGE_CASES = [  # (argv, fragments of the one line, what it must not say)
    (MAP + ["--rtol", "1e-400"], ["argument --rtol: 1e-400 is below the smallest positive float (4.94e-324)"], ["0.0"]),
    (replace(MAP, "--tension", "-1e-400"), ["argument --tension: -1e-400 is below the smallest positive float"], []),
    (replace(MAP, "--lp0", "10e400"), ["argument --lp0: 10e400 is too large for a float (the largest is 1.798e+308)"],
     ["got inf"]),
    (replace(PREDICT, "--speed-mps", "1e999"), ["argument --speed-mps: 1e999 is too large for a float"], []),
    (replace(DESIGN, "--speed-mps", "3:1e-999"), ["argument --speed-mps: 1e-999 is below the smallest positive"], []),
    (["sweep", "--lp0", "1,1e-400", "--tension", "1", "--out", "x.npz"], ["argument --lp0: 1e-400 is below"], []),
    # masses worked out of --mass-a-kg and --mass-b-kg are named by them, not by --mass-kg (not given)
    (PREDICT[:PREDICT.index("--mass-kg")] + PREDICT[PREDICT.index("--mass-kg") + 2:] +
     ["--gravity", "exact", "--mass-a-kg", "1e300", "--mass-b-kg", "1"],
     ["the mass fraction m_A/(m_A + m_B) of --mass-a-kg and --mass-b-kg must be in (0, 1), got 1.0"],
     ["--mass-kg", "mass_fraction"]),
    (PREDICT[:PREDICT.index("--mass-kg")] + PREDICT[PREDICT.index("--mass-kg") + 2:] +
     ["--gravity", "exact", "--mass-a-kg", "1e-320", "--mass-b-kg", "1"],
     ["T0 = --tension-mN / (the effective mass of --mass-a-kg and --mass-b-kg x --length-km", "overflows"],
     ["--mass-kg", "mass_kg"]),
    (replace(PREDICT, "--mass-kg", "1e-320"), ["T0 = --tension-mN / (--mass-kg x --length-km"], []),  # given: named
    (PREDICT[:PREDICT.index("--mass-kg")] + PREDICT[PREDICT.index("--mass-kg") + 2:]
     + ["--masses-kg", "1e300", "1e-320"],
     ["the effective mass of --masses-kg"], ["--mass-kg "]),
    # an --out name the file system cannot hold, refused before the work
    (sweep_args("a" * 296 + ".npz"), ["--out cannot be written: its file name 'aaaa", "is 300 bytes long, over "
                                      "the 241 that fit (255, this file system's limit, less 14 for the temporary "
                                      "file"], []),
    (sweep_args("a" * 246 + ".npz"), ["is 250 bytes long, over the 241 that fit"], []),
    (sweep_args("b" * 300 + "/maps.npz"), ["its folder name 'bbbb", "is 300 bytes long, over the 255 that fit"], []),
]


@pytest.mark.parametrize("argv, fragments, absent", CLI_MESSAGE_CASES,
                         ids=[" ".join(c[0][:1] + [a[:12] for a in c[0][-4:]]) for c in CLI_MESSAGE_CASES])
def test_cli_messages_say_what_was_received_in_the_users_terms(argv, fragments, absent, capsys, tmp_path,
                                                                monkeypatch):
    """Issue 31, item 8: 1e-400 was "got 0.0"; masses of --mass-a-kg and --mass-b-kg blamed --mass-kg or
    mass_fraction; a 300-character --out name failed after the computation."""
    monkeypatch.chdir(tmp_path)

    def no_work(*arguments, **keywords):
        raise AssertionError("the sweep ran")

    monkeypatch.setattr(tetherlib.sweeps, "compute_sweep", no_work)
    code, out, err = cli_in_this_process(argv, capsys)
    assert_one_line(code, err, argv[0], fragments)
    for text in absent:
        assert text not in err, (text, err)
    assert out == "" and list(tmp_path.iterdir()) == []


def test_predict_with_huge_equal_masses_runs(capsys):
    """m_A = m_B = 1e300 kg: m_A m_B overflowed, so the effective mass was inf and --mass-kg (not given) was blamed."""
    argv = (PREDICT[:PREDICT.index("--mass-kg")] + PREDICT[PREDICT.index("--mass-kg") + 2:]
            + ["--gravity", "exact", "--mass-a-kg", "1e300", "--mass-b-kg", "1e300", "--json"])
    code, out, err = cli_in_this_process(argv, capsys)
    assert code == 0, err
    assert strict(out)["inputs"]["effective_mass_kg"] == 5e299


@pytest.mark.parametrize("masses, expected", [((1e300, 1e300), 5e299), ((1e308, 1e308), 5e307), ((1e-200, 1e-200),
                                              5e-201), ((1e-320, 1.0), 1e-320), ((57.9, 12.1), 57.9 * 12.1 / 70.0)])
def test_effective_mass_neither_overflows_nor_underflows(masses, expected):
    assert tetherlib.effective_mass(*masses) == expected


def _savez_on_a_full_disk(stream, **arrays):
    import errno

    stream.write(b"PK")  # a few bytes, then the disk is full: a stream's write names no file
    raise OSError(errno.ENOSPC, "No space left on device")


def test_a_full_disk_names_the_file_it_could_not_write(capsys, tmp_path, monkeypatch):
    out = tmp_path / "maps.npz"
    monkeypatch.setattr(np, "savez", _savez_on_a_full_disk)
    code, _, err = cli_in_this_process(sweep_args(out, "--no-cache"), capsys)
    assert_one_line(code, err, "sweep", ["No space left on device", str(out)], expected_code=1)
    assert list(tmp_path.iterdir()) == []  # no temporary file left behind
    with pytest.raises(OSError, match="No space left on device") as error:
        cache.save_npz_atomic(out, values=np.arange(3.0))
    assert error.value.filename == str(out)


API_MESSAGE_CASES = [
    (lambda: tetherlib.deployment_map(10**400, 1.0, step_deg=45),
     r"^lp0 must be a real number in \(0, inf\), got an integer of 401 digits, too large for a float \(the largest is "
     r"1\.798e\+308\)$"),
    (lambda: tetherlib.deployment_map(1.0, -10**400, step_deg=45),
     r"^tension must be .* an integer of 401 digits, too large"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, rtol=10**400), r"^rtol must be .* too large for a float"),
    (lambda: tetherlib.deployment_map(10**5000, 1.0, step_deg=45),
     r"^lp0 .* an integer of about 5000 digits, too large"),
    (lambda: tetherlib.log_values(0.2, 22, 10**5000),
     r"^count must be a whole number in \[1, 1000000\], got an integer of about 5000 digits$"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0.0, 0.0, max_step=10**400),
     r"^max_step must be a real number in \(0, inf\], got an integer of 401 digits, too large for a float"),
    (lambda: tetherlib.trajectory(1.0, 1.0, 0.0, 0.0, max_step=True),
     r"^max_step must be a number in \(0, inf\], got True"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, rtol=0.0), r"^rtol must be in \[1e-13, 0\.1\), got 0\.0$"),
    (lambda: tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, cache="no"),
     r"^cache must be True or False, got 'no'$"),
    (lambda: tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, keep_maps="yes"),
     r"^keep_maps must be True or False, got 'yes'$"),
    (lambda: tetherlib.sweep([1.0], [1.0], step_deg=45, progress="no"), r"^progress must be True or False, got 'no'$"),
    (lambda: tetherlib.sweep([1.0], [1.0], step_deg=45, progress=False, cache=None),
     r"^cache must be True or False, got None$"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, use_symmetry="no"),
     r"^use_symmetry must be True or False, got 'no'$"),
    (lambda: tetherlib.deployment_map(1.0, 1.0, step_deg=45, use_symmetry=1), r"^use_symmetry must be True or False"),
    (lambda: design_point(1200e3, 2850, 0.1, 17.5, 5, step_deg=45, verify="no"),
     r"^verify must be True or False, got 'no'$"),
    (lambda: tetherlib.sweep(np.ma.array([1.0, 2.0], mask=[False, True]), [1.0], step_deg=45, progress=False),
     r"^lp0_values is a masked array with 1 masked entry: pass the values to use only \(e\.g\. "
     r"lp0_values\.compressed\(\)\)$"),
    (lambda: tetherlib.deploy_attitudes(1.0, 1.0, np.ma.masked_invalid([0.0, np.nan, np.nan]), [0.0, 0.0, 0.0]),
     r"^pitch_deg is a masked array with 2 masked entries"),
    (lambda: tetherlib.full_deployment_speed(np.ma.array([1.0, 2.0], mask=[True, False])),
     r"^tension is a masked array with 1 masked entry"),
]


@pytest.mark.parametrize("call, match", API_MESSAGE_CASES)
def test_api_messages_name_the_parameter_and_what_it_received(call, match, cache_dir):
    """Issue 31, item 8, in Python: 10**400 was an OverflowError naming nothing (10**5000 a ValueError of int's);
    cache='no' and keep_maps='yes' were taken as true; a masked array's mask was dropped (its hidden values used).
    A float 0.0 is "0.0" (kept)."""
    with pytest.raises(ValueError, match=match) as error:
        call()
    assert "\n" not in str(error.value)
    assert not cache_dir.exists() or not list(cache_dir.iterdir())  # refused before a chunk was computed


def test_numpy_bools_and_masked_arrays_with_nothing_masked_are_accepted(cache_dir):
    result = tetherlib.sweep(np.ma.array([1.0, 2.0]), [1.0], step_deg=45, progress=np.False_, cache=np.False_)
    plain = tetherlib.sweep([1.0, 2.0], [1.0], step_deg=45, progress=False, cache=False)
    np.testing.assert_array_equal(result.average_deployment, plain.average_deployment)
    assert not cache_dir.exists()


def test_an_option_given_twice_counts_with_its_last_value(capsys):
    """Kept as argparse has it (a wrapper's defaults can be overridden), and said in --help."""
    code, out, err = cli_in_this_process(replace(MAP, "--lp0", "5") + ["--lp0", "1", "--json"], capsys)
    assert code == 0, err
    assert strict(out)["lp0"] == 1.0
    assert "given twice counts with its last value" in cli.build_parser().format_help()
