"""The grid of initial positions (IPs) and the symmetries that shrink it.

The paper's IPs are θ₀, φ₀ ∈ [−90°, 90°] in 5° steps: 37 × 37 = 1369.  Two
exact symmetries of Eqs. (4)–(6) mean fewer trajectories need integrating:

* φ → −φ (with φ′ → −φ′) maps solutions onto solutions, so the column φ₀
  equals the column −φ₀;
* the equations depend on θ only through cos²θ and cos θ sin θ, which have
  period π, so θ₀ = −90° and θ₀ = +90° are the same physical state.

With a 5° step this leaves 36 × 19 = 684 distinct trajectories.

With exact (inverse-square) gravity on unequal end bodies the second holds no
more (θ → θ + π is r → −r, which swaps the bodies, then z → −z), only the first:
``reduce_grid(..., fold=False)``.
"""

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np


def attitude_angles(step_deg):
    """IP angles in degrees from −90 to 90 inclusive in steps of ``step_deg`` (unchecked: a divisor of 90)."""
    count = int(round(90.0 / step_deg))
    return np.linspace(-90.0, 90.0, 2 * count + 1)


@dataclass(frozen=True)
class ReducedGrid:
    """The distinct trajectories of a θ₀ × φ₀ grid and how they fill the full grid.

    Attributes
    ----------
    pitch_deg, roll_deg : ndarray
        The full grid axes (rows θ₀, columns φ₀).
    task_pitch_deg, task_roll_deg : ndarray
        One entry per trajectory to integrate.
    source : ndarray of int, shape (len(pitch_deg), len(roll_deg))
        Index of the computed trajectory that gives each IP's result.
    weight : ndarray of int
        How many IPs each computed trajectory stands for (sums to the grid size).
    """

    pitch_deg: np.ndarray
    roll_deg: np.ndarray
    task_pitch_deg: np.ndarray
    task_roll_deg: np.ndarray
    source: np.ndarray
    weight: np.ndarray

    @cached_property
    def task_radians(self):
        """``(task_pitch, task_roll)``: :attr:`task_pitch_deg` and :attr:`task_roll_deg` in radians
        (``np.deg2rad``), worked out on first use and read-only, as the kernels take them."""
        radians = np.deg2rad(self.task_pitch_deg), np.deg2rad(self.task_roll_deg)
        for array in radians:
            array.setflags(write=False)
        return radians

    @cached_property
    def task_parameter(self):
        """The parameter set of every trajectory of a grid of one pair: zeros (int64), read-only."""
        zeros = np.zeros(self.task_pitch_deg.size, dtype=np.int64)
        zeros.setflags(write=False)
        return zeros


@lru_cache(maxsize=32)
def reduced_square_grid(step_deg, use_symmetry=True, fold=True):
    """:func:`reduce_grid` of the square grid ``attitude_angles(step_deg)`` × itself (unchecked ``step_deg``), memoised
    on the step: what every map of a given step integrates, read-only."""
    angles = attitude_angles(step_deg)
    return reduce_grid(angles, angles, use_symmetry=use_symmetry, fold=fold)


def reduce_grid(pitch_deg, roll_deg, use_symmetry=True, fold=True):
    """Distinct trajectories of the grid ``pitch_deg × roll_deg`` under the two symmetries.

    ``fold=False`` uses the φ₀ → −φ₀ mirror only (θ₀ = −90° is integrated as well).  The result is
    memoised (every map of a sweep has the same grid, and working it out is a noticeable part of a
    small map's time), so its arrays are read-only.
    """
    pitch_deg = np.ascontiguousarray(pitch_deg, dtype=float)
    roll_deg = np.ascontiguousarray(roll_deg, dtype=float)
    return _reduce_grid(pitch_deg.tobytes(), roll_deg.tobytes(), bool(use_symmetry), bool(fold))


@lru_cache(maxsize=32)
def _reduce_grid(pitch_bytes, roll_bytes, use_symmetry, fold):
    pitch_deg = np.frombuffer(pitch_bytes, dtype=float).copy()
    roll_deg = np.frombuffer(roll_bytes, dtype=float).copy()
    pitch_index = np.arange(pitch_deg.size)
    roll_index = np.arange(roll_deg.size)
    if use_symmetry:
        for j, roll in enumerate(roll_deg):
            mirror = np.flatnonzero(roll_deg == abs(roll))
            if roll < 0 and mirror.size:
                roll_index[j] = mirror[0]
        top = np.flatnonzero(pitch_deg == 90.0)
        if top.size and fold:
            pitch_index[pitch_deg == -90.0] = top[0]
    pairs = pitch_index[:, None] * roll_deg.size + roll_index[None, :]
    unique, source = np.unique(pairs, return_inverse=True)
    source = source.reshape(pairs.shape)
    weight = np.bincount(source.ravel(), minlength=unique.size)
    arrays = dict(pitch_deg=pitch_deg, roll_deg=roll_deg, task_pitch_deg=pitch_deg[unique // roll_deg.size],
                  task_roll_deg=roll_deg[unique % roll_deg.size], source=source, weight=weight)
    for array in arrays.values():
        array.setflags(write=False)
    return ReducedGrid(**arrays)
