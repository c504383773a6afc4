"""The speed targets of issue 33, for the benchmarks that measure them (``make bench``).

Each target is (figure, limit in seconds); :func:`verdict` prints the measured median and range beside it with
"met" or "missed" (met: the median is at or under the limit).  The figures are the issue's: a 37 × 37 map,
(L̃′₀, T̃₀) = (1.8332, 2.1891), on two numba threads, and the paper's 101 × 101 log sweep.
"""

import statistics

MAP_TARGETS = {
    ("rtol 1e-6", "wall"): 0.75e-3,
    ("rtol 1e-6", "cpu"): 1.2e-3,
    ("defaults", "wall"): 1.4e-3,
}
"""(setting of ``bench_regression.SETTINGS``, "wall" or "cpu") → the most one map may take on 2 threads, s."""
SWEEP_TARGET = 6.0
"""The most the 101 × 101 log sweep may take at rtol 1e-6 / atol 1e-9, wall, s."""


def verdict(values, limit, scale=1e3, unit="ms"):
    """``"median X (range A–B) ≤ LIMIT: met"`` (or ``missed``) for the measured ``values`` (s) and ``limit`` (s)."""
    median = statistics.median(values)
    met = "met" if median <= limit else "missed"
    spread = f"{min(values) * scale:.2f}–{max(values) * scale:.2f}"
    return f"median {median * scale:.2f} {unit} (range {spread}), target ≤ {limit * scale:g} {unit}: {met}"
