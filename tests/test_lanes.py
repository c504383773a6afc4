"""The lane kernel (:mod:`tetherlib.core.lanes`): every lane gives the scalar stepper's bits, whatever its neighbours do.

The truth is :func:`tetherlib.core.stepper.deploy`, the generic scalar kernel (the model chosen at run time), one
trajectory per call; the lane kernel runs the same trajectories eight at a time, in SIMD lanes, each lane finishing
when its trajectory does and taking the next.  Every result must be equal byte for byte (``tobytes``: NaNs of failed
runs and signed zeros included).
"""

import math

import numpy as np
import pytest

from tetherlib.core import batch, lanes
from tetherlib.core.equations import ECCENTRIC, ECCENTRIC_EXACT, EXACT, LINEAR, MASSIVE, SPHERICAL
from tetherlib.core.stepper import FAILED, FULL, STOPPED, deploy

# (model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly)
MODELS = {
    "spherical": (SPHERICAL, 0.0, 0.5, 0.0, 0.0, 0.0),
    "linear": (LINEAR, 0.0, 0.5, 0.0, 0.0, 0.0),
    "exact": (EXACT, 0.05, 0.3, 0.0, 0.0, 0.0),
    "massive": (MASSIVE, 0.0, 0.3, 0.4, 0.0, 0.0),
    "eccentric": (ECCENTRIC, 0.0, 0.5, 0.0, 0.2, 1.1),
    "eccentric_exact": (ECCENTRIC_EXACT, 0.02, 0.3, 0.0, 0.1, 2.5),
}


def random_batch(seed, count, parameters=5):
    """``count`` random trajectories over ``parameters`` random (L̃′₀, T̃₀, k̃) sets: stops after a few steps,
    full deployments after many, slow ones in between, so that lanes finish at very different step counts."""
    rng = np.random.default_rng(seed)
    lp0 = np.exp(rng.uniform(np.log(0.05), np.log(20.0), parameters))
    tension = np.exp(rng.uniform(np.log(0.01), np.log(100.0), parameters))
    drag = np.where(rng.random(parameters) < 0.5, 0.0, rng.uniform(0.0, 2.0, parameters))
    task_parameter = rng.integers(0, parameters, count)
    pitch = rng.uniform(-math.pi / 2, math.pi / 2, count)
    roll = rng.uniform(-math.pi / 2, math.pi / 2, count)
    return lp0, tension, drag, task_parameter, pitch, roll


def scalar(trajectories, model, rtol, atol, max_steps, event_checks):
    """The scalar kernel, one call per trajectory: (final length, outcome, steps, final time, end state) arrays."""
    lp0, tension, drag, task_parameter, pitch, roll = trajectories
    rows = [deploy(lp0[p], tension[p], drag[p], pitch[k], roll[k], 1e-5, rtol, atol, math.inf, max_steps, *model[:1],
                   *model[1:], event_checks, np.empty(0), np.empty((0, 6)))
            for k, p in enumerate(task_parameter)]
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows], np.int8),
            np.array([r[2] for r in rows], np.int64), np.array([r[3] for r in rows]),
            np.array([r[5] for r in rows]).reshape(-1, 6))


def in_lanes(trajectories, model, rtol, atol, max_steps, event_checks):
    """The same through :func:`tetherlib.core.batch.deploy_many` (the lane kernel)."""
    lp0, tension, drag, task_parameter, pitch, roll = trajectories
    count = task_parameter.shape[0]
    outputs = (np.full(count, -1.0), np.full(count, -1, np.int8), np.full(count, -1, np.int64), np.full(count, -1.0),
               np.full((count, 6), -1.0))
    batch.deploy_many(lp0, tension, drag, task_parameter, pitch, roll, 1e-5, rtol, atol, max_steps, *model,
                      event_checks, *outputs)
    return outputs


def assert_same_bytes(got, want):
    names = ("final_length", "outcome", "steps", "final_time", "end_state")
    for name, a, b in zip(names, got, want):
        assert a.dtype == b.dtype and a.shape == b.shape, name
        if a.tobytes() != b.tobytes():
            differ = np.flatnonzero(np.any((a != b) & ~(np.isnan(a) & np.isnan(b)), axis=tuple(range(1, a.ndim))))
            raise AssertionError(f"{name} differs from the scalar kernel's in trajectories {differ[:10]}")


@pytest.mark.parametrize("name", sorted(MODELS))
@pytest.mark.parametrize("count", [1, 3, 4, 5, 37, 130])
def test_every_model_in_lanes_gives_the_scalar_bits(monkeypatch, name, count):
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    trajectories = random_batch(count, count)
    want = scalar(trajectories, MODELS[name], 1e-6, 1e-9, 100_000, 0)
    got = in_lanes(trajectories, MODELS[name], 1e-6, 1e-9, 100_000, 0)
    assert_same_bytes(got, want)
    if count >= 37:  # lanes that end at very different step counts, stops and full deployments mixed
        assert {STOPPED, FULL} <= set(got[1].tolist())
        assert got[2].max() >= 2 * got[2].min()


@pytest.mark.parametrize("name", ["linear", "spherical", "exact", "eccentric_exact"])
@pytest.mark.parametrize("max_steps", [0, 1, 6, 13, 60])
def test_failed_runs_in_lanes_give_the_scalar_bits(monkeypatch, name, max_steps):
    """A step limit that some trajectories reach and others not: FAILED lanes (NaN results) refilled mid-batch."""
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    trajectories = random_batch(100 + max_steps, 61)
    want = scalar(trajectories, MODELS[name], 1e-7, 1e-10, max_steps, 0)
    got = in_lanes(trajectories, MODELS[name], 1e-7, 1e-10, max_steps, 0)
    assert_same_bytes(got, want)
    assert FAILED in got[1].tolist() or max_steps == 60
    if max_steps == 60 or (max_steps == 13 and name != "spherical"):  # some runs fail, others end
        assert set(got[1].tolist()) - {FAILED}


@pytest.mark.parametrize("event_checks", [1, 2, 5])
@pytest.mark.parametrize("name", ["linear", "spherical", "massive"])
def test_the_study_event_detectors_in_lanes_give_the_scalar_bits(monkeypatch, name, event_checks):
    monkeypatch.setattr(batch, "thread_count", lambda: 1)
    trajectories = random_batch(7 * event_checks, 45)
    want = scalar(trajectories, MODELS[name], 1e-5, 1e-8, 100_000, event_checks)
    got = in_lanes(trajectories, MODELS[name], 1e-5, 1e-8, 100_000, event_checks)
    assert_same_bytes(got, want)


@pytest.mark.parametrize("threads", [2, 3])
def test_slices_on_threads_in_lanes_give_the_scalar_bits(monkeypatch, threads):
    """Several slices, each with its own scratch, on several threads (the defaults' tolerances)."""
    monkeypatch.setattr(batch, "thread_count", lambda: threads)
    monkeypatch.setattr(batch, "TRAJECTORIES_PER_THREAD", 8)
    monkeypatch.setattr(batch, "TRAJECTORIES_PER_SLICE", 9)
    trajectories = random_batch(5, 203)
    want = scalar(trajectories, MODELS["linear"], 1e-3, 1e-6, 100_000, 0)
    got = in_lanes(trajectories, MODELS["linear"], 1e-3, 1e-6, 100_000, 0)
    assert_same_bytes(got, want)


def test_a_masked_lane_changes_nothing_in_the_others():
    """The same trajectory gives the same bytes alone (the other lanes masked) and among others, in any lane."""
    model = MODELS["exact"]
    trajectories = random_batch(11, 2 * lanes.LANES + 3)
    together = in_lanes(trajectories, model, 1e-6, 1e-9, 100_000, 0)
    for k in (0, lanes.LANES // 2, lanes.LANES, 2 * lanes.LANES + 2):
        alone = tuple(np.asarray(a)[[k]] for a in trajectories[3:])
        one = in_lanes(trajectories[:3] + alone, model, 1e-6, 1e-9, 100_000, 0)
        assert_same_bytes(one, tuple(result[[k]] for result in together))


def test_the_scratch_holds_every_row():
    """Every row offset of :mod:`~tetherlib.core.lanes` is a distinct row inside the scratch of one call."""
    vectors = (lanes.Y, lanes.K1, lanes.Y_NEW, lanes.K3, lanes.K4, lanes.K5, lanes.K6, lanes.K7)
    singles = (lanes.T, lanes.H, lanes.TENSION, lanes.DRAG, lanes.ERROR, lanes.FINITE, lanes.SEARCH, lanes.POWER,
               lanes.VOUCHED)
    rows = [offset // lanes.LANES + i for offset in vectors for i in range(6)]
    rows += [offset // lanes.LANES for offset in singles]
    assert all(offset % lanes.LANES == 0 for offset in vectors + singles)
    assert sorted(rows) == list(range(lanes.ROWS))
    floats, counters = lanes.scratch(3)
    assert floats.shape == (3, lanes.ROWS * lanes.LANES) and counters.shape == (3, lanes.COUNTERS, lanes.LANES)
    for array in (floats, counters):  # a cache line's worth of bytes between two calls' scratch: no line shared
        starts = [array[i].ctypes.data for i in range(3)]
        assert all(array[i].flags.c_contiguous for i in range(3))
        assert all(later - start >= array[0].nbytes + lanes.CACHE_LINE for start, later in zip(starts, starts[1:]))
