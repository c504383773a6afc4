"""Sweeps over (L̃′₀, T̃₀): AD and PFD grids as in Figs. 12–15.

Every (L̃′₀, T̃₀) pair runs the whole IP grid.  The pairs, in row order, are cut
into chunks of a fixed number of pairs; a chunk is one task: all its
trajectories go to one parallel kernel call (:func:`compute_chunk`), in this
process or on a Dask cluster (:mod:`tetherlib.distributed`).  Each finished
chunk is written to the on-disk cache (:mod:`tetherlib.cache`) as soon as it
is done, keyed by its own pairs, the settings, the library version and the
kernel sources, so a sweep stopped at any moment (``kill -9`` included)
resumes: the same call again computes only the chunks that are missing.  The
chunks drive a tqdm progress bar.  A pair's results depend only on the pair
and the settings, and a chunk's on its pairs, so the result is bit for bit the
same whichever process computed which chunk.
"""

import contextlib
import math
import os
import warnings
from dataclasses import dataclass

import numpy as np

from . import cache as disk_cache
from ._streams import STDERR
from ._validation import (
    BYTES_PER_PAIR,
    BYTES_PER_TRAJECTORY,
    check_array,
    check_flag,
    check_memory,
    check_number,
    check_whole,
)
from .core.constants import INITIAL_LENGTH
from .core.grid import attitude_angles
from .core.stepper import FAILED, FULL
from .distributed import check_scheduler, connect, run_tasks
from .integration import integrate_reduced
from .options import DEFAULT_ATOL, DEFAULT_MAX_STEPS, DEFAULT_RTOL, Options

TRAJECTORIES_PER_CHUNK = 60_000
"""Default chunk size: this many distinct trajectories per task (enough work that a task's overhead is small, little
enough that an interrupted sweep loses little)."""
CUDA_TRAJECTORIES_PER_CHUNK = 4_000_000
"""Trajectories per kernel launch with ``engine="cuda"`` (a GPU needs ~10⁶ threads in flight)."""
CHUNK_ARRAYS = ("average_deployment", "full_deployment", "failed_count", "mean_steps")
"""What :func:`compute_chunk` returns for every pair (and ``final_length`` with the maps)."""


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
        step_deg, rtol, atol, drag, initial_length, formulation, max_steps, and the model's settings
        that differ from the paper's (:attr:`tetherlib.options.Options.settings`, what the cache key hashes).
    chunks_computed, chunks_reused : int
        How many chunks this call computed and how many it read from the cache
        (not saved with the sweep).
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
    chunks_computed: int = 0
    chunks_reused: int = 0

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


def show_progress(progress=True):
    """Whether to draw a progress bar: ``progress``, unless the environment variable
    ``TETHERLIB_PROGRESS=0`` or ``TQDM_DISABLE=1`` is set (the book's build sets both: a built page
    shows results, not a bar; tqdm's notebook bar ignores ``TQDM_DISABLE`` by itself)."""
    if os.environ.get("TETHERLIB_PROGRESS", "").strip().lower() in ("0", "false", "no", "off"):
        return False
    if os.environ.get("TQDM_DISABLE", "").strip().lower() in ("1", "true", "yes", "on"):
        return False
    return bool(progress)


MAX_AXIS_VALUES = 1_000_000
"""Most values :func:`log_values` makes (8 MB)."""


def log_values(low, high, count):
    """``count`` log-spaced values from ``low`` to ``high`` (both > 0), as the paper's 101-point axes.

    ``count`` is a whole number in [1, :data:`MAX_AXIS_VALUES`].
    """
    low = check_number("low", low, 0.0, math.inf, low_open=True, high_open=True)
    high = check_number("high", high, low, math.inf, low_open=True, high_open=True)
    count = check_whole("count", count, 1, MAX_AXIS_VALUES)
    return np.geomspace(low, high, count)


def sweep(lp0_values, tension_values, step_deg=5.0, rtol=DEFAULT_RTOL, atol=DEFAULT_ATOL, *,
          drag=0.0, initial_length=INITIAL_LENGTH, max_steps=DEFAULT_MAX_STEPS,
          formulation="cartesian", keep_maps=False, progress=True, cache=True, gravity="linear",
          length_ratio=None, mass_fraction=None, engine="cpu", scheduler=None, chunk_pairs=None,
          scheduler_timeout=3.0, tether_mass_ratio=0.0, eccentricity=0.0, true_anomaly_deg=0.0):
    """AD and PFD for every pair of an outer grid of L̃′₀ × T̃₀ (Figs. 12–15).

    Parameters
    ----------
    lp0_values : array_like
        L̃′₀ values (> 0), the columns of the result.
    tension_values : array_like
        T̃₀ values (≥ 0), the rows of the result.
    step_deg, rtol, atol, drag, initial_length, max_steps, formulation, gravity, length_ratio, mass_fraction
        As for :func:`tetherlib.deployment_map`.
    tether_mass_ratio : float
        μ = ρL_f/m̄ of a tether with mass, as for :func:`tetherlib.deployment_map` (0: massless; the
        cache key of a massless sweep is unchanged).
    eccentricity, true_anomaly_deg : float
        The centre of mass's orbit and the release's true anomaly, as for :func:`tetherlib.deployment_map`
        (recorded in ``settings`` and the cache key only when e > 0: circular keys are unchanged).
    keep_maps : bool
        Also return every deployment map (memory: 8 bytes × pairs × IPs).
    progress : bool
        Show a tqdm progress bar over the chunks (in terminals and live notebooks), unless the
        environment switches bars off (:func:`show_progress`).
    cache : bool
        Read/write every chunk in the on-disk cache (:mod:`tetherlib.cache`): a call
        that was stopped resumes where it stopped.
    engine : {"cpu", "cuda"}
        As for :func:`tetherlib.deployment_map` (``"cuda"`` is recorded in ``settings`` and the cache key).
    scheduler : None, str or distributed.Client
        Where the chunks run: None, in this process (numba's threads); ``"local:N"``, a
        Dask cluster of N worker processes on this machine, started for this call;
        ``"tcp://host:port"``, the Dask scheduler at that address; or a
        ``distributed.Client``.  See :mod:`tetherlib.distributed`.
    chunk_pairs : int, optional
        (L̃′₀, T̃₀) pairs per chunk, the unit of work, caching and progress (default:
        :data:`TRAJECTORIES_PER_CHUNK` distinct trajectories a chunk, :data:`CUDA_TRAJECTORIES_PER_CHUNK`
        with ``engine="cuda"``).
    scheduler_timeout : float
        Seconds to wait for a scheduler address to answer (default 3) before a one-line
        ``ConnectionError``.

    Returns
    -------
    Sweep
        Bit for bit the same for every ``scheduler`` and whether chunks came from the cache
        (for a given ``engine``).
    """
    return compute_sweep(lp0_values, tension_values, Options(
        rtol=rtol, atol=atol, initial_length=initial_length, max_steps=max_steps, formulation=formulation,
        gravity=gravity, length_ratio=length_ratio, mass_fraction=mass_fraction,
        tether_mass_ratio=tether_mass_ratio, drag=drag, step_deg=step_deg, engine=engine, eccentricity=eccentricity,
        true_anomaly_deg=true_anomaly_deg),
        keep_maps=keep_maps, progress=progress, cache=cache, scheduler=scheduler, chunk_pairs=chunk_pairs,
        scheduler_timeout=scheduler_timeout)


def compute_sweep(lp0_values, tension_values, options, *, keep_maps=False, progress=True, cache=True,
                  scheduler=None, chunk_pairs=None, scheduler_timeout=3.0):
    """:func:`sweep` of the grid ``lp0_values`` × ``tension_values`` with validated
    :class:`~tetherlib.options.Options` (the entry for a caller that holds its options already: the command line).

    The values and the other arguments, as for :func:`sweep`, are checked here; so is the memory all the
    pairs, and each chunk, will take.

    Returns
    -------
    Sweep
    """
    lp0_values = check_array("lp0_values", lp0_values, 0.0, math.inf, low_open=True, high_open=True)
    tension_values = check_array("tension_values", tension_values, 0.0, math.inf, high_open=True)
    keep_maps, progress, cache = (check_flag(name, value) for name, value in
                                  (("keep_maps", keep_maps), ("progress", progress), ("cache", cache)))
    options.check_kernel_range(lp0_values, tension_values, names={"lp0": "lp0_values", "tension": "tension_values"})
    angles = attitude_angles(options.step_deg)
    side = angles.size
    pairs = lp0_values.size * tension_values.size
    check_memory("lp0_values x tension_values", f"{lp0_values.size} x {tension_values.size}",
                 pairs * (BYTES_PER_PAIR + (8 * side * side if keep_maps else 0)),
                 f"{pairs} pairs" + (" with their maps (keep_maps)" if keep_maps else ""), "use fewer values")
    check_scheduler(scheduler)
    scheduler_timeout = check_number("scheduler_timeout", scheduler_timeout, 0.0, 3600.0, low_open=True)
    map_shape = (side, side)
    trajectories_per_pair = options.reduced_grid().weight.size
    if chunk_pairs is None:
        per_chunk = CUDA_TRAJECTORIES_PER_CHUNK if options.engine == "cuda" else TRAJECTORIES_PER_CHUNK
        chunk_pairs = max(1, per_chunk // trajectories_per_pair)
    chunk_pairs = check_whole("chunk_pairs", chunk_pairs, 1, 10**9)
    trajectories = min(chunk_pairs, pairs) * trajectories_per_pair
    check_memory("chunk_pairs", chunk_pairs, trajectories * BYTES_PER_TRAJECTORY + (
        min(chunk_pairs, pairs) * 8 * side * side if keep_maps else 0),
        f"chunks of {trajectories} trajectories", "use smaller chunks")

    tension_grid, lp0_grid = np.meshgrid(tension_values, lp0_values, indexing="ij")
    lp0_flat, tension_flat = lp0_grid.ravel(), tension_grid.ravel()
    chunks = [(lp0_flat[start:start + chunk_pairs], tension_flat[start:start + chunk_pairs])
              for start in range(0, lp0_flat.size, chunk_pairs)]
    results, computed = _run_chunks(chunks, options, keep_maps, map_shape, cache, scheduler, progress,
                                    scheduler_timeout)

    def gather(name):
        return np.concatenate([part[name] for part in results])

    shape = tension_grid.shape
    return Sweep(
        lp0=lp0_values, tension=tension_values, average_deployment=gather("average_deployment").reshape(shape),
        full_deployment=gather("full_deployment").reshape(shape), failed_count=gather("failed_count").reshape(shape),
        mean_steps=gather("mean_steps").reshape(shape),
        final_length=gather("final_length").reshape(shape + map_shape) if keep_maps else None,
        pitch_deg=angles, roll_deg=angles, settings=options.settings,
        chunks_computed=computed, chunks_reused=len(chunks) - computed)


def compute_chunk(lp0, tension, options, keep_maps=False):
    """AD, PFD, failed trajectories and mean steps of the pairs ``(lp0[i], tension[i])``: one task of a sweep.

    Parameters
    ----------
    lp0, tension : ndarray
        Equal-length arrays of L̃′₀ and T̃₀ (checked by :func:`compute_sweep`).
    options : Options
        The sweep's :class:`~tetherlib.options.Options`.
    keep_maps : bool
        Also return the maps (``final_length``, shape ``(n, n_pitch, n_roll)``).

    Returns
    -------
    dict of ndarray
        ``average_deployment``, ``full_deployment`` (%, NaN where a trajectory failed),
        ``failed_count``, ``mean_steps``, one entry per pair.  Runs in Dask workers too.
    """
    reduced = options.reduced_grid()
    final, outcome, steps = integrate_reduced(lp0, tension, reduced, options)[:3]
    weight = reduced.weight  # whole numbers: full maps give exactly 100 %
    total = weight.sum()
    failed = (outcome == FAILED) @ weight
    # A row-wise sum, not a BLAS product: the same bits whatever the process and its threads.
    deployed = np.sum(np.nan_to_num(final) * weight, axis=1)
    arrays = dict(average_deployment=np.where(failed > 0, np.nan, 100.0 * deployed / total),
                  full_deployment=np.where(failed > 0, np.nan, 100.0 * ((outcome == FULL) @ weight) / total),
                  failed_count=failed, mean_steps=steps @ weight / total)
    if keep_maps:
        arrays["final_length"] = final[:, reduced.source]
    return arrays


CHUNK_DTYPES = {"average_deployment": np.float64, "full_deployment": np.float64,
                "failed_count": np.int64, "mean_steps": np.float64}
"""The dtype of every array of a chunk (a cached file with another is discarded and recomputed)."""


def _load_chunk(key, count, keep_maps, map_shape):
    """A chunk's cached arrays, or None (absent, unreadable, out of range, or without the maps that are wanted)."""
    maps = {"final_length": (count,) + map_shape}
    stored = disk_cache.load(key, {name: (count,) for name in CHUNK_ARRAYS}, dict(CHUNK_DTYPES, final_length=np.float64),
                             optional=maps, check=lambda arrays: _chunk_out_of_range(arrays, math.prod(map_shape)))
    if stored is not None and keep_maps and "final_length" not in stored:
        return None  # computed without the maps: recomputed and overwritten
    return stored


def _chunk_out_of_range(arrays, trajectories):
    """Why a chunk's arrays cannot be what :func:`compute_chunk` wrote for a grid of ``trajectories`` IPs, or None."""
    failed = arrays["failed_count"]
    if not np.all((failed >= 0) & (failed <= trajectories)):
        return f"failed_count outside [0, {trajectories}]"
    for name in ("average_deployment", "full_deployment"):
        value = arrays[name]
        if not np.array_equal(np.isnan(value), failed > 0) or not np.all(np.isnan(value) | ((value >= 0) & (value <= 100))):
            return f"{name} outside [0, 100] (NaN only where a trajectory failed)"
    if not np.all(np.isfinite(arrays["mean_steps"]) & (arrays["mean_steps"] >= 0)):
        return "mean_steps negative or not finite"
    final = arrays.get("final_length")
    if final is not None and not np.all(np.isnan(final) | ((final >= 0) & (final <= 1))):
        return "final_length outside [0, 1]"
    return None


def _run_chunks(chunks, options, keep_maps, map_shape, cache, scheduler, progress, scheduler_timeout=3.0):
    """Every chunk's arrays (from the cache or computed, each stored as it finishes) and how many were computed."""
    settings = options.settings
    keys = [disk_cache.cache_key("sweep-chunk", lp0=lp0, tension=tension, **settings) for lp0, tension in chunks]
    writable = False
    if cache:
        folder, writable = disk_cache.usable_dir()
        cache = folder is not None
    results = [_load_chunk(key, lp0.size, keep_maps, map_shape) if cache else None
               for key, (lp0, _) in zip(keys, chunks)]
    todo = [i for i, stored in enumerate(results) if stored is None]
    from tqdm.auto import tqdm  # here, not at the top: its import brings asyncio's, for a bar only a sweep draws

    with contextlib.ExitStack() as stack:
        if scheduler is not None and todo:  # connect (or fail, in scheduler_timeout) before the bar starts
            scheduler = stack.enter_context(connect(scheduler, scheduler_timeout))
        # file=STDERR: a closed or full stderr loses the bar, not the sweep (tetherlib._streams)
        bar = stack.enter_context(tqdm(total=len(chunks), initial=len(chunks) - len(todo), desc="sweep chunks",
                                       unit="chunk", disable=not show_progress(progress), file=STDERR))

        def finished(j, arrays):
            nonlocal writable
            i = todo[j]
            if writable:
                try:
                    disk_cache.store(keys[i], strict=True, **arrays)
                except OSError as error:  # disk full, a folder in the file's place, permissions changed
                    writable = False
                    reason = error.strerror or type(error).__name__
                    warnings.warn(f"cannot write the cache file {keys[i]}.npz ({reason}); the remaining chunks "
                                  "are not cached", disk_cache.CacheWarning, stacklevel=2)
            results[i] = arrays
            bar.update()

        lp0_parts, tension_parts = [chunks[i][0] for i in todo], [chunks[i][1] for i in todo]
        if scheduler is None:
            for j, (lp0, tension) in enumerate(zip(lp0_parts, tension_parts)):
                finished(j, compute_chunk(lp0, tension, options, keep_maps))
        elif todo:
            run_tasks(scheduler, compute_chunk, (lp0_parts, tension_parts), finished,
                      names=[f"sweep-chunk-{i}-{keys[i]}" for i in todo], timeout=scheduler_timeout,
                      options=options, keep_maps=keep_maps)
    return results, len(todo)
