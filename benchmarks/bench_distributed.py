"""Speed of a sweep on a Dask cluster of 1 and 2 worker processes, against this process (prints figures).

Run with ``.venv/bin/python benchmarks/bench_distributed.py [n_lp0 n_tension step_deg chunk_pairs]``
(default 21 × 21 pairs on the paper's 5° IP grid, 21 pairs a chunk: 21 chunks of
14,364 trajectories).  Cache off.  Every configuration is warmed up first (cluster
start and the workers' first load of the kernels are timed separately), then
timed best of ``REPEATS``.  Every result is checked bit for bit against the
single-process sweep.

* this process: numba's threads over all cores;
* ``local:N`` as :func:`tetherlib.sweep` starts it: N worker processes sharing
  the cores (``NUMBA_NUM_THREADS // N`` numba threads each);
* N workers of one numba thread each: how the work scales with workers.

The figures are added to ``benchmarks/RESULTS.md`` (``--no-record``: not).
"""

import argparse
import os
import platform
import time

import numba
import numpy as np

import tetherlib
from tetherlib import distributed as tl_distributed

REPEATS = 3


def timed(function):
    best = np.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        result = function()
        best = min(best, time.perf_counter() - start)
    return best, result


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sizes", nargs="*", type=int, metavar="n_lp0 n_tension step_deg chunk_pairs",
                        help="default 21 21 5 21")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args()
    if args.sizes and len(args.sizes) != 4:
        parser.error("give all four of n_lp0 n_tension step_deg chunk_pairs, or none")
    n_lp0, n_tension, step_deg, chunk_pairs = args.sizes or [21, 21, 5, 21]
    import distributed

    lp0 = tetherlib.log_values(0.2, 22.0, n_lp0)
    tension = tetherlib.log_values(0.1, 220.0, n_tension)
    options = dict(step_deg=step_deg, progress=False, cache=False, chunk_pairs=chunk_pairs)
    angles = tetherlib.attitude_grid(step_deg)
    trajectories = lp0.size * tension.size * ((angles.size - 1) * (angles.size // 2 + 1))
    print(f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
          f"load average {os.getloadavg()[0]:.1f}; numba {numba.__version__}, distributed {distributed.__version__}")
    print(f"sweep {n_tension} x {n_lp0} pairs, {step_deg:g} deg IP grid: {trajectories:,} trajectories, "
          f"{-(-lp0.size * tension.size // chunk_pairs)} chunks of {chunk_pairs} pairs")

    tetherlib.sweep(lp0[:1], tension[:1], **options)
    seconds, reference = timed(lambda: tetherlib.sweep(lp0, tension, **options))
    print(f"  this process ({numba.config.NUMBA_NUM_THREADS} numba threads): {seconds:6.2f} s  "
          f"{trajectories / seconds:10,.0f} trajectories/s")
    figures = {f"this process, {numba.config.NUMBA_NUM_THREADS} numba threads":
               f"{seconds:.2f} s ({trajectories / seconds:,.0f} trajectories/s)"}

    def run_cluster(label, workers, numba_threads):
        start = time.perf_counter()
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           env={"NUMBA_NUM_THREADS": str(numba_threads)},
                                           **tl_distributed.LOCAL_QUIET)
        client = distributed.Client(cluster)
        started = time.perf_counter() - start
        start = time.perf_counter()
        tetherlib.sweep(lp0[:workers], tension[:1], **dict(options, chunk_pairs=1), scheduler=client)
        warm = time.perf_counter() - start
        try:
            seconds, result = timed(lambda: tetherlib.sweep(lp0, tension, **options, scheduler=client))
        finally:
            client.close()
            cluster.close()
        same = all(np.array_equal(getattr(result, name), getattr(reference, name), equal_nan=True)
                   for name in ("average_deployment", "full_deployment", "failed_count", "mean_steps"))
        print(f"  {label:<36}: {seconds:6.2f} s  {trajectories / seconds:10,.0f} trajectories/s  "
              f"(cluster start {started:.1f} s, workers' first chunk {warm:.1f} s; bit-for-bit: {same})")
        figures[label] = (f"{seconds:.2f} s ({trajectories / seconds:,.0f} trajectories/s; cluster start "
                          f"{started:.1f} s, first chunk {warm:.1f} s; bit for bit: {same})")
        return seconds

    cores = numba.config.NUMBA_NUM_THREADS
    for workers in (1, 2):
        run_cluster(f"local:{workers} ({max(1, cores // workers)} numba threads each)", workers,
                    max(1, cores // workers))
    one = run_cluster("1 worker, 1 numba thread", 1, 1)
    two = run_cluster("2 workers, 1 numba thread each", 2, 1)
    print(f"  speed-up 1 -> 2 single-threaded workers: {one / two:.2f}x")
    figures["speed-up 1 -> 2 single-threaded workers"] = f"{one / two:.2f}x"
    if not args.no_record:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_distributed", figures, f"{n_tension} x {n_lp0} pairs, {step_deg:g} deg IP grid, {trajectories:,} "
               f"trajectories, chunks of {chunk_pairs} pairs, cache off, best of {REPEATS}; "
               f"distributed {distributed.__version__}")


if __name__ == "__main__":
    main()
