"""Sweeps over (L̃′₀, T̃₀): AD and PFD grids as in Figs. 12–15.

Every (L̃′₀, T̃₀) pair runs the whole IP grid; all trajectories of a chunk of
pairs go to one parallel kernel call, and the chunks drive a tqdm progress bar.
Results are cached on disk (:mod:`tetherlib.cache`) keyed by every input and the
library version.
"""

import math
from dataclasses import dataclass

import numpy as np
from tqdm.auto import tqdm

from . import cache as disk_cache
from ._validation import check_array, check_number
from .core.constants import INITIAL_LENGTH
from .core.grid import reduce_grid
from .core.stepper import FAILED, FULL
from .maps import (
    DEFAULT_ATOL,
    DEFAULT_MAX_STEPS,
    DEFAULT_RTOL,
    attitude_grid,
    check_engine,
    check_gravity,
    check_options,
    fold_holds,
    integrate_reduced,
)

TRAJECTORIES_PER_CHUNK = 60_000
CUDA_TRAJECTORIES_PER_CHUNK = 4_000_000
"""Trajectories per kernel launch with ``engine="cuda"`` (a GPU needs ~10⁶ threads in flight)."""


@dataclass(frozen=True)
class Sweep:
    """AD and PFD over an outer grid of (L̃′₀, T̃₀); rows T̃₀, columns L̃′₀ (as the paper's grids).

    Attributes
    ----------
    lp0 : ndarray, shape (n_lp0,)
        L̃′₀ values (columns).
    tension : ndarray, shape (n_tension,)
        T̃₀ values (rows).
    average_deployment, full_deployment : ndarray, shape (n_tension, n_lp0)
        AD and PFD in %; NaN where any trajectory failed.
    failed_count : ndarray of int, shape (n_tension, n_lp0)
        Failed trajectories per pair.
    mean_steps : ndarray, shape (n_tension, n_lp0)
        Mean accepted steps per trajectory.
    final_length : ndarray or None, shape (n_tension, n_lp0, n_pitch, n_roll)
        The maps themselves, when requested with ``keep_maps=True``.
    pitch_deg, roll_deg : ndarray
        The IP grid axes.
    settings : dict
        step_deg, rtol, atol, drag, initial_length, formulation.
    """

    lp0: np.ndarray
    tension: np.ndarray
    average_deployment: np.ndarray
    full_deployment: np.ndarray
    failed_count: np.ndarray
    mean_steps: np.ndarray
    final_length: np.ndarray | None
    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    settings: dict

    def to_arrays(self):
        """The sweep as a flat dict of arrays (settings prefixed ``setting_``)."""
        arrays = {name: getattr(self, name) for name in
                  ("lp0", "tension", "average_deployment", "full_deployment", "failed_count",
                   "mean_steps", "pitch_deg", "roll_deg")}
        if self.final_length is not None:
            arrays["final_length"] = self.final_length
        arrays.update({f"setting_{name}": np.asarray(value) for name, value in self.settings.items()})
        return arrays

    def select(self, lp0_range=(0.0, np.inf), tension_range=(0.0, np.inf)):
        """The sub-grid whose L̃′₀ and T̃₀ lie inside the closed ranges (as the paper's zoomed grids)."""
        columns = (self.lp0 >= lp0_range[0]) & (self.lp0 <= lp0_range[1])
        rows = (self.tension >= tension_range[0]) & (self.tension <= tension_range[1])
        pick = np.ix_(rows, columns)
        return Sweep(lp0=self.lp0[columns], tension=self.tension[rows],
                     average_deployment=self.average_deployment[pick], full_deployment=self.full_deployment[pick],
                     failed_count=self.failed_count[pick], mean_steps=self.mean_steps[pick],
                     final_length=None if self.final_length is None else self.final_length[pick],
                     pitch_deg=self.pitch_deg, roll_deg=self.roll_deg, settings=dict(self.settings))

    def to_npz(self, path):
        """Write the sweep to ``path`` (.npz) atomically."""
        disk_cache.save_npz_atomic(path, **self.to_arrays())

    @classmethod
    def from_arrays(cls, arrays):
        settings = {name[len("setting_"):]: arrays[name].item() for name in arrays if name.startswith("setting_")}
        return cls(lp0=arrays["lp0"], tension=arrays["tension"],
                   average_deployment=arrays["average_deployment"], full_deployment=arrays["full_deployment"],
                   failed_count=arrays["failed_count"], mean_steps=arrays["mean_steps"],
                   final_length=arrays.get("final_length"), pitch_deg=arrays["pitch_deg"],
                   roll_deg=arrays["roll_deg"], settings=settings)

    @classmethod
    def from_npz(cls, path):
        with np.load(path) as data:
            return cls.from_arrays({name: data[name] for name in data.files})


def log_values(low, high, count):
    """``count`` log-spaced values from ``low`` to ``high`` (both > 0), as the paper's 101-point axes."""
    low = check_number("low", low, 0.0, math.inf, low_open=True, high_open=True)
    high = check_number("high", high, low, math.inf, low_open=True, high_open=True)
    return np.geomspace(low, high, int(count))


def sweep(lp0_values, tension_values, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
          drag=0.0, initial_length=INITIAL_LENGTH, max_steps=DEFAULT_MAX_STEPS,
          formulation="cartesian", keep_maps=False, progress=True, cache=True, gravity="linear",
          length_ratio=None, mass_fraction=None, engine="cpu"):
    """AD and PFD for every pair of an outer grid of L̃′₀ × T̃₀ (Figs. 12–15).

    Parameters
    ----------
    lp0_values : array_like
        L̃′₀ values (> 0), the columns of the result.
    tension_values : array_like
        T̃₀ values (≥ 0), the rows of the result.
    step_deg, rtol, atol, drag, initial_length, max_steps, formulation, gravity, length_ratio, mass_fraction
        As for :func:`tetherlib.deployment_map`.
    keep_maps : bool
        Also return every deployment map (memory: 8 bytes × pairs × IPs).
    progress : bool
        Show a tqdm progress bar.
    cache : bool
        Read/write the on-disk cache (:mod:`tetherlib.cache`).
    engine : {"cpu", "cuda"}
        As for :func:`tetherlib.deployment_map` (``"cuda"`` is recorded in ``settings`` and the cache key).

    Returns
    -------
    Sweep
    """
    lp0_values = check_array("lp0_values", lp0_values, 0.0, math.inf, low_open=True, high_open=True)
    tension_values = check_array("tension_values", tension_values, 0.0, math.inf, high_open=True)
    rtol, atol, initial_length, max_steps, drag, cartesian = check_options(
        rtol, atol, initial_length, max_steps, drag, formulation)
    length_ratio, mass_fraction = check_gravity(gravity, length_ratio, mass_fraction, formulation)
    engine = check_engine(engine)
    angles = attitude_grid(step_deg)
    settings = dict(step_deg=float(step_deg), rtol=rtol, atol=atol, drag=drag,
                    initial_length=initial_length, formulation=formulation, max_steps=max_steps)
    if gravity != "linear":  # the linear key is unchanged, so existing caches stay valid
        settings.update(gravity=gravity, length_ratio=length_ratio, mass_fraction=mass_fraction)
    if engine != "cpu":  # equal to rounding, not bit for bit: its own key (the CPU key is unchanged)
        settings.update(engine=engine)
    key = disk_cache.cache_key("sweep", lp0=lp0_values, tension=tension_values, keep_maps=bool(keep_maps),
                               **settings)
    if cache:
        stored = disk_cache.load(key)
        if stored is not None:
            return Sweep.from_arrays(stored)

    reduced = reduce_grid(angles, angles, fold=fold_holds(length_ratio, mass_fraction))
    tension_grid, lp0_grid = np.meshgrid(tension_values, lp0_values, indexing="ij")
    lp0_flat, tension_flat = lp0_grid.ravel(), tension_grid.ravel()
    n_sets, n_tasks = lp0_flat.size, reduced.weight.size
    weight = reduced.weight  # whole numbers: full maps give exactly 100 %
    total = reduced.weight.sum()
    average = np.empty(n_sets)
    full = np.empty(n_sets)
    failed = np.empty(n_sets, dtype=np.int64)
    mean_steps = np.empty(n_sets)
    maps = np.empty((n_sets,) + reduced.source.shape) if keep_maps else None
    chunk = max(1, (CUDA_TRAJECTORIES_PER_CHUNK if engine == "cuda" else TRAJECTORIES_PER_CHUNK) // n_tasks)
    with tqdm(total=n_sets, desc="sweep (L'0, T0) pairs", unit="pair", disable=not progress) as bar:
        for start in range(0, n_sets, chunk):
            part = slice(start, min(start + chunk, n_sets))
            lp0_part = lp0_flat[part]
            final, outcome, steps = integrate_reduced(
                lp0_part, tension_flat[part], np.full(lp0_part.size, drag), reduced,
                initial_length, rtol, atol, max_steps, cartesian, 0, length_ratio, mass_fraction,
                engine=engine)[:3]
            failed_here = (outcome == FAILED) @ reduced.weight
            average[part] = np.where(failed_here > 0, np.nan, 100.0 * (np.nan_to_num(final) @ weight) / total)
            full[part] = np.where(failed_here > 0, np.nan, 100.0 * ((outcome == FULL) @ weight) / total)
            failed[part] = failed_here
            mean_steps[part] = steps @ weight / total
            if keep_maps:
                maps[part] = final[:, reduced.source]
            bar.update(lp0_part.size)
    shape = tension_grid.shape
    result = Sweep(
        lp0=lp0_values, tension=tension_values, average_deployment=average.reshape(shape),
        full_deployment=full.reshape(shape), failed_count=failed.reshape(shape),
        mean_steps=mean_steps.reshape(shape),
        final_length=None if maps is None else maps.reshape(shape + reduced.source.shape),
        pitch_deg=angles, roll_deg=angles, settings=settings)
    if cache:
        disk_cache.store(key, **result.to_arrays())
    return result
