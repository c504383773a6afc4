"""The peer benchmark, ``benchmarks/bench_peers.py``, on a tiny grid: its peers compute tetherlib's map.

One run of the benchmark (a 45° grid: 5 × 5 attitudes, 12 trajectories; one round, one map per process)
with SciPy's two engines, heyoka.py's batch driver and its thread ensemble where heyoka is installed (it
is an optional extra, ``peers``), and an engine whose package is missing, which the benchmark skips with
a line.  The checks are on AD, PFD and final lengths against tetherlib's, never on times.
"""

import importlib.util
import math
import pathlib

import pytest

BENCH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "bench_peers.py"
HEYOKA = importlib.util.find_spec("heyoka") is not None
# |ΔAD| (pp) and final lengths allowed against tetherlib: the engines integrate the same trajectories at the
# same tolerances, so they differ by their truncation errors (SciPy's RK45 is tetherlib's Dormand–Prince).
AGREEMENT = {"rtol 1e-6": (1e-4, 1e-5), "defaults": (1e-6, 1e-7)}


@pytest.fixture(scope="module")
def figures(tmp_path_factory):
    """The benchmark's JSON and printed output, its heyoka-ensemble-process engine made to need a missing package."""
    spec = importlib.util.spec_from_file_location("bench_peers", BENCH)
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    bench.ENGINES["heyoka-ensemble-process"] = ("tetherlib_no_such_package", False)
    engines = ["scipy-rk45", "scipy-dop853", "heyoka-ensemble-process"]
    if HEYOKA:
        engines += ["heyoka-batch", "heyoka-ensemble-thread"]
    out = tmp_path_factory.mktemp("peers") / "peers.json"
    import contextlib
    import io
    import json

    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        status = bench.main(["--step-deg", "45", "--rounds", "1", "--blocks", "1", "--maps", "1",
                             "--engines", ",".join(engines), "--json", str(out), "--no-record"])
    assert status == 0
    return json.loads(out.read_text()), printed.getvalue()


def check_engine(figures, engine):
    data, _ = figures
    assert data["counts"] == [12, 25]
    assert engine in data["engines"]
    for label, (ad_tolerance, length_tolerance) in AGREEMENT.items():
        ours, theirs = data["settings"][label]["tetherlib"], data["settings"][label][engine]
        assert theirs["failed"] == 0 and math.isfinite(theirs["ad"])
        assert theirs["delta_ad"] <= ad_tolerance, (engine, label, theirs["ad"], ours["ad"])
        assert theirs["delta_full_count"] == 0, (engine, label)
        assert theirs["max_delta_length"] <= length_tolerance, (engine, label)
        assert theirs["delta_ad"] == pytest.approx(abs(theirs["ad"] - ours["ad"]), abs=0)


@pytest.mark.parametrize("engine", ["scipy-rk45", "scipy-dop853"])
def test_scipy_computes_tetherlibs_map(figures, engine):
    check_engine(figures, engine)


@pytest.mark.skipif(not HEYOKA, reason="heyoka.py is not installed (the optional extra peers)")
@pytest.mark.parametrize("engine", ["heyoka-batch", "heyoka-ensemble-thread"])
def test_heyoka_computes_tetherlibs_map(figures, engine):
    check_engine(figures, engine)


def test_a_missing_peer_is_skipped_with_a_line(figures):
    data, printed = figures
    assert "heyoka-ensemble-process" not in data["engines"]
    line = next(line for line in printed.splitlines() if line.startswith("heyoka-ensemble-process:"))
    assert "skipped" in line and "tetherlib_no_such_package is not installed" in line and "[peers]" in line
