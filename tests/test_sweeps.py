"""Sweeps over (L̃'0, T̃0) and their on-disk cache."""

import numpy as np
import pytest

import tetherlib
from tetherlib import cache


def test_sweep_matches_individual_maps():
    lp0 = np.array([0.8, 1.5, 2.2])
    tension = np.array([0.5, 1.4, 3.0])
    result = tetherlib.sweep(lp0, tension, step_deg=10, progress=False, cache=False, keep_maps=True)
    assert result.average_deployment.shape == (3, 3)  # rows T̃0, columns L̃'0
    for i, t in enumerate(tension):
        for j, lp in enumerate(lp0):
            single = tetherlib.deployment_map(lp, t, step_deg=10)
            assert result.average_deployment[i, j] == pytest.approx(single.average_deployment, abs=1e-12)
            assert result.full_deployment[i, j] == pytest.approx(single.full_deployment, abs=1e-12)
            np.testing.assert_array_equal(result.final_length[i, j], single.final_length)


def test_sweep_trends():
    # Section V: AD grows with L̃'0 and falls with T̃0.
    lp0 = tetherlib.log_values(0.5, 5.0, 6)
    tension = tetherlib.log_values(0.3, 10.0, 6)
    result = tetherlib.sweep(lp0, tension, step_deg=15, progress=False, cache=False)
    ad = result.average_deployment
    assert np.all(np.diff(ad, axis=1) >= -1e-9)
    assert np.all(np.diff(ad, axis=0) <= 1e-9)
    assert np.all(result.full_deployment <= ad + 1e-9)


def test_sweep_cache_round_trip(tmp_path, monkeypatch):
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    args = ([1.0, 2.0], [1.0], 30)
    first = tetherlib.sweep(*args, progress=False)
    files = list(tmp_path.glob("*.npz"))
    assert len(files) == 1
    # A tampered cache file is what the second call returns: proof that it reads the cache.
    data = dict(np.load(files[0]))
    data["average_deployment"] = data["average_deployment"] - 1.0  # still in [0, 100]: a value it could hold
    np.savez(files[0], **data)
    second = tetherlib.sweep(*args, progress=False)
    np.testing.assert_allclose(second.average_deployment, first.average_deployment - 1.0)
    # Other inputs, or another library version, are another key.
    tetherlib.sweep([1.0, 2.0], [1.0], 30, rtol=1e-7, progress=False)
    assert len(list(tmp_path.glob("*.npz"))) == 2
    key = cache.cache_key("sweep", a=1)
    monkeypatch.setattr(tetherlib, "__version__", "0.0.0-other")
    assert cache.cache_key("sweep", a=1) != key
    assert not list(tmp_path.glob(".*tmp"))  # no half-written files left


def test_stopped_sweep_resumes_with_the_missing_chunks(tmp_path, monkeypatch):
    monkeypatch.setenv("TETHERLIB_CACHE_DIR", str(tmp_path))
    lp0, tension = [0.5, 1.0, 2.0, 4.0], [0.3, 1.0, 3.0]
    complete = tetherlib.sweep(lp0, tension, 30, progress=False, chunk_pairs=1, keep_maps=True)
    assert (complete.chunks_computed, complete.chunks_reused) == (12, 0)
    files = sorted(tmp_path.glob("*.npz"))
    assert len(files) == 12
    for path in files[::3]:  # as if the run had stopped before these
        path.unlink()
    resumed = tetherlib.sweep(lp0, tension, 30, progress=False, chunk_pairs=1, keep_maps=True)
    assert (resumed.chunks_computed, resumed.chunks_reused) == (4, 8)
    for name in ("average_deployment", "full_deployment", "failed_count", "mean_steps", "final_length"):
        np.testing.assert_array_equal(getattr(resumed, name), getattr(complete, name))
    # Chunks stored without maps are recomputed when the maps are wanted, and serve sweeps without them.
    without = tetherlib.sweep([8.0], [1.0], 30, progress=False)
    assert without.chunks_computed == 1
    assert tetherlib.sweep([8.0], [1.0], 30, progress=False, keep_maps=True).chunks_computed == 1
    assert tetherlib.sweep([8.0], [1.0], 30, progress=False).chunks_computed == 0


def test_progress_bar_counts_chunks(capsys):
    tetherlib.sweep([0.5, 1.0, 2.0], [1.0], 30, chunk_pairs=1, cache=False, progress=True)
    assert "3/3" in capsys.readouterr().err


def test_npz_round_trip(tmp_path):
    result = tetherlib.sweep([1.0, 2.0], [0.5, 1.0], 30, progress=False, cache=False)
    path = tmp_path / "maps.npz"
    result.to_npz(path)
    loaded = tetherlib.Sweep.from_npz(path)
    np.testing.assert_array_equal(loaded.average_deployment, result.average_deployment)
    assert loaded.settings["rtol"] == result.settings["rtol"]


def test_atomic_write_leaves_nothing_on_failure(tmp_path):
    class Unsaveable:
        def __array__(self, *args, **kwargs):
            raise RuntimeError("cannot convert")

    with pytest.raises(RuntimeError):
        cache.save_npz_atomic(tmp_path / "x.npz", a=Unsaveable())
    assert list(tmp_path.iterdir()) == []


def test_fully_deployed_pairs_are_exactly_100_percent():
    result = tetherlib.sweep([5.0, 22.0], [0.1, 1.0], step_deg=15, progress=False, cache=False)
    assert np.all(result.full_deployment == 100.0)
    assert np.all(result.average_deployment == 100.0)
