"""Where a map's time goes: the lane kernel alone, the batch call around it, the whole map; 1 and 2 threads (prints figures).

Run with ``.venv/bin/python benchmarks/bench_map_stages.py [--rounds N] [--rtol R --atol A] [--no-record]``.
In one process, round after round, each of these runs once, in turn (so that the machine's other jobs weigh on all
alike), for ``tetherlib.deployment_map(1.8332, 2.1891, rtol=1e-6, atol=1e-9)`` (684 trajectories):

* ``kernel``: the model's compiled :func:`~tetherlib.core.batch.deploy_range` on all trajectories, one call, one
  thread, on arrays made beforehand;
* ``deploy_many, T threads``: :func:`~tetherlib.core.batch.deploy_many` (its thread hand-off included);
* ``map, T threads``: the whole :func:`tetherlib.deployment_map` (validation, grid, arrays, result).

Each line gives the median CPU (all threads) and wall time.  The Python side of a map is the map less the kernel.  A
run on 2 threads whose wall time is below 0.7 of its CPU time had both threads running at once ("overlapped"); the
others ran one slice after the other (a busy machine): both are shown, since on a shared machine CPU time per
trajectory differs between the two.
"""

import argparse
import statistics
import sys
import time

import numpy as np

import tetherlib
from tetherlib.core import batch
from tetherlib.core.lanes import scratch
from tetherlib.options import Options

PAIR = (1.8332, 2.1891)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=1000, help="rounds (default 1000)")
    parser.add_argument("--rtol", type=float, default=1e-6)
    parser.add_argument("--atol", type=float, default=1e-9)
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args()
    settings = dict(rtol=args.rtol, atol=args.atol)
    tetherlib.deployment_map(*PAIR, **settings)  # loads (or compiles) the kernels
    options = Options(**settings)
    reduced = options.reduced_grid()
    count = reduced.task_pitch_deg.size
    outputs = (np.empty(count), np.empty(count, np.int8), np.empty(count, np.int64), np.empty(count),
               np.empty((count, 6)))
    inputs = (np.array([PAIR[0]]), np.array([PAIR[1]]), np.zeros(1), reduced.task_parameter, *reduced.task_radians,
              options.initial_length, options.rtol, options.atol, options.max_steps, *options.kernel_model,
              *options.kernel_orbit, 0)
    kernel = batch.deploy_range_for(options.kernel_model[0])
    lanes, counters = scratch(1)
    empty = (np.empty(0), np.empty((0, 6)))
    threads_of = batch.thread_count

    def with_threads(threads, run):
        def timed():
            batch.thread_count = lambda: threads
            try:
                run()
            finally:
                batch.thread_count = threads_of
        return timed

    stages = {"kernel": lambda: kernel(0, 1, lanes[0], counters[0], *inputs, *empty, *outputs)}
    for threads in (1, 2):
        stages[f"deploy_many, {threads} thread{'s' * (threads > 1)}"] = with_threads(
            threads, lambda: batch.deploy_many(*inputs, *outputs))
        stages[f"map, {threads} thread{'s' * (threads > 1)}"] = with_threads(
            threads, lambda: tetherlib.deployment_map(*PAIR, **settings))
    times = {name: [] for name in stages}
    for _ in range(args.rounds):
        for name, run in stages.items():
            cpu, wall = time.process_time_ns(), time.perf_counter_ns()
            run()
            times[name].append((time.process_time_ns() - cpu, time.perf_counter_ns() - wall))

    def median(runs, which):
        return statistics.median(run[which] for run in runs) / 1e3 if runs else float("nan")

    figures = {}
    print(f"per 37 x 37 map at rtol {args.rtol:g}, atol {args.atol:g}; medians of {args.rounds} rounds (µs)")
    for name, runs in times.items():
        line = f"CPU {median(runs, 0):.0f} µs, wall {median(runs, 1):.0f} µs"
        if name.endswith("2 threads"):
            overlapped = [run for run in runs if run[1] < 0.7 * run[0]]
            serial = [run for run in runs if run[1] >= 0.7 * run[0]]
            line += (f"; overlapped {len(overlapped)}: CPU {median(overlapped, 0):.0f}, wall {median(overlapped, 1):.0f}"
                     f"; one after the other {len(serial)}: CPU {median(serial, 0):.0f}, wall {median(serial, 1):.0f}")
        print(f"  {name:24s} {line}")
        figures[name] = line
    side = median(times["map, 1 thread"], 0) - median(times["kernel"], 0)
    figures["Python side (map, 1 thread, less the kernel), CPU"] = f"{side:.0f} µs"
    print(f"  Python side of a map (1 thread, CPU): {side:.0f} µs")
    if not args.no_record:
        sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parent))
        from _record import record

        record("bench_map_stages", figures, f"rtol {args.rtol:g}, atol {args.atol:g}; {args.rounds} rounds")


if __name__ == "__main__":
    main()
