"""Speed of one 37 × 37 deployment map and of the 101 × 101 sweep (prints figures; asserts nothing).

Run with ``make bench``.  One map at rtol 1e-6 / atol 1e-9 (the issue's
benchmark settings) for (L̃′₀, T̃₀) = (1.8332, 2.1891) (Table 1, row 3), by

* tetherlib (numba Dormand–Prince, both cores, φ-mirror and θ = ±90°
  symmetries: 684 of the 1369 trajectories integrated), in each formulation;
* SciPy ``solve_ivp`` (RK45 with the same two terminal events, all 1369
  trajectories, one core), on the same two formulations.

Then the paper's full 101 × 101 log sweep (T̃₀ ∈ [0.1, 220], L̃′₀ ∈ [0.2, 22])
at the same tolerances and at the library defaults, cache off: wall and CPU (all threads) time, and at
rtol 1e-6 issue 33's target, ≤ 6 s wall (:mod:`_targets`), met or missed (``--sweeps N``: N sweeps each, median
and range; default 1).  The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not).
"""

import argparse
import math
import os
import platform
import statistics
import sys
import time

import numba
import numpy as np
from scipy.integrate import solve_ivp

import tetherlib
from tetherlib.core.equations import cartesian_from_spherical

LP0, TENSION = 1.8332, 2.1891
RTOL, ATOL = 1e-6, 1e-9


def spherical_rhs(t, y, tension):
    """Eqs. (4)–(6) in NumPy-free Python, for SciPy."""
    L, Lp, th, thp, ph, php = y
    s = thp + 1.0
    cth, sth, cph, sph = math.cos(th), math.sin(th), math.cos(ph), math.sin(ph)
    tan_term = php * sph / cph if abs(cph) > 1e-15 else 0.0
    return [Lp, L * ((s * s + 3 * cth * cth) * cph * cph + php * php - 1) - tension, thp,
            2 * s * tan_term - 2 * Lp / L * s - 3 * cth * sth, php,
            -2 * Lp / L * php - (s * s + 3 * cth * cth) * cph * sph]


def cartesian_rhs(t, y, tension):
    x, yy, z, vx, vy, vz = y
    pull = tension / math.sqrt(x * x + yy * yy + z * z)
    return [vx, vy, vz, 2 * vy + 3 * x - pull * x, -2 * vx - pull * yy, -z - pull * z]


def scipy_map(formulation):
    cartesian = formulation == "cartesian"

    def stopped(t, y, tension):
        return y[0] * y[3] + y[1] * y[4] + y[2] * y[5] if cartesian else y[1]

    def full(t, y, tension):
        return (math.sqrt(y[0] ** 2 + y[1] ** 2 + y[2] ** 2) if cartesian else y[0]) - 1.0

    stopped.terminal, stopped.direction = True, -1
    full.terminal, full.direction = True, 1
    angles = np.deg2rad(tetherlib.attitude_grid(5.0))
    final = np.empty((angles.size, angles.size))
    for i, pitch in enumerate(angles):
        for j, roll in enumerate(angles):
            start = (1e-5, LP0, pitch, 0.0, roll, 0.0)
            if cartesian:
                start = cartesian_from_spherical(start)
            solution = solve_ivp(cartesian_rhs if cartesian else spherical_rhs, (0.0, 100.0), start,
                                 rtol=RTOL, atol=ATOL, events=(stopped, full), args=(TENSION,))
            if solution.t_events[1].size:
                final[i, j] = 1.0
            else:
                event = solution.y_events[0][0]
                final[i, j] = math.sqrt(event[0] ** 2 + event[1] ** 2 + event[2] ** 2) if cartesian else event[0]
    return final


def time_tetherlib(formulation, repeats=30):
    tetherlib.deployment_map(LP0, TENSION, rtol=RTOL, atol=ATOL, formulation=formulation)  # compile / load
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        result = tetherlib.deployment_map(LP0, TENSION, rtol=RTOL, atol=ATOL, formulation=formulation)
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times), result


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    parser.add_argument("--sweeps", type=int, default=1, help="101 x 101 sweeps per tolerance (default 1)")
    parser.add_argument("--no-maps", action="store_true", help="the sweeps only (no single maps, no SciPy)")
    args = parser.parse_args(argv)
    figures = {}
    print(f"tetherlib {tetherlib.__version__}, numba {numba.__version__} ({numba.config.THREADING_LAYER} "
          f"threading, {numba.get_num_threads()} threads), Python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs")
    print(f"one 37 x 37 map, (L'0, T0) = ({LP0}, {TENSION}), rtol {RTOL:g}, atol {ATOL:g}")
    for formulation in () if args.no_maps else ("cartesian", "spherical"):
        median, best, result = time_tetherlib(formulation)
        start = time.perf_counter()
        reference = scipy_map(formulation)
        scipy_seconds = time.perf_counter() - start
        difference = np.max(np.abs(reference - result.final_length))
        print(f"  {formulation:9s}: tetherlib {1e3 * median:7.2f} ms median ({1e3 * best:.2f} best; "
              f"{result.steps.mean():.1f} steps per trajectory; {result.count / median:,.0f} IPs/s) | "
              f"SciPy {scipy_seconds:6.2f} s ({result.count / scipy_seconds:,.0f} IPs/s) | "
              f"ratio {scipy_seconds / median:,.0f}x | max |dL| {difference:.1e}")
        figures[f"one map, {formulation}, median wall"] = (f"{1e3 * median:.2f} ms ({1e3 * best:.2f} best; "
                                                           f"{result.steps.mean():.1f} steps per trajectory)")
        figures[f"SciPy solve_ivp RK45, same map, {formulation}"] = (f"{scipy_seconds:.2f} s "
                                                                     f"({scipy_seconds / median:,.0f}x)")
    lp0 = tetherlib.log_values(0.2, 22.0, 101)
    tension = tetherlib.log_values(0.1, 220.0, 101)
    for label, rtol, atol in (("benchmark tolerances", RTOL, ATOL),
                              ("library defaults", tetherlib.DEFAULT_RTOL, tetherlib.DEFAULT_ATOL)):
        walls, cpus = [], []
        for _ in range(args.sweeps):
            start, cpu = time.perf_counter(), time.process_time()
            result = tetherlib.sweep(lp0, tension, rtol=rtol, atol=atol, cache=False, progress=False)
            walls.append(time.perf_counter() - start)
            cpus.append(time.process_time() - cpu)
        seconds = statistics.median(walls)
        print(f"101 x 101 sweep, {label} (rtol {rtol:g}, atol {atol:g}): {seconds:.1f} s wall "
              f"({min(walls):.1f}–{max(walls):.1f}), {statistics.median(cpus):.1f} s CPU, load average "
              f"{os.getloadavg()[0]:.1f}, {result.failed_count.sum()} failed trajectories, "
              f"{result.average_deployment.size * 1369 / seconds:,.0f} IPs/s")
        figures[f"101 x 101 sweep, rtol {rtol:g}"] = (f"{seconds:.1f} s wall ({min(walls):.1f}–{max(walls):.1f}), "
                                                      f"{statistics.median(cpus):.1f} s CPU")
        if rtol == RTOL:
            from _targets import SWEEP_TARGET, verdict  # benchmarks/_targets.py

            figures["target: 101 x 101 sweep, rtol 1e-6, wall"] = verdict(walls, SWEEP_TARGET, scale=1.0, unit="s")
            print(f"  target: {figures['target: 101 x 101 sweep, rtol 1e-6, wall']}")
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_deployment", figures, f"tetherlib {tetherlib.__version__}, numba {numba.__version__}, "
               f"{numba.get_num_threads()} numba threads; (L'0, T0) = ({LP0}, {TENSION}), rtol {RTOL:g}, atol {ATOL:g}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
