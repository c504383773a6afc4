"""Speed of the GPU engine on the paper's 101 × 101 sweep, and its agreement with the CPU engine.

Prints figures, asserts nothing.  Run ``.venv/bin/python benchmarks/bench_gpu.py`` on a machine
with an NVIDIA GPU (docs/gpu.md); without one it says so and exits 0.

For the 101 × 101 log sweep (T̃₀ ∈ [0.1, 220], L̃′₀ ∈ [0.2, 22], 5° IP grid: 684 of the 1369
IPs integrated per pair, the rest filled by symmetry) it reports

* the CUDA kernel alone (inputs and outputs resident on the GPU): trajectories per second
  (target: 10⁸/s on an H100-class GPU);
* ``tetherlib.sweep(..., engine="cuda")`` end to end (host arrays, transfers, AD/PFD), and the same
  sweep with ``engine="cpu"`` on this machine's cores;
* the largest per-IP difference in final length between the engines, and whether the full
  deployment counts (PFD), outcomes and failures agree at every pair.

Options: ``--size N`` for an N × N sweep (default 101), ``--step-deg`` (default 5),
``--rtol``/``--atol`` (default: the library's), ``--repeats`` for the kernel timing;
``NUMBA_ENABLE_CUDASIM=1 ... --check-on-simulator --size 2 --step-deg 45`` runs this script's
code on numba's simulator (a check of the script, not a measurement).  Figures measured on a GPU are
added to ``benchmarks/RESULTS.md`` (``--no-record``: not); the simulator's never are.
"""

import argparse
import os
import platform
import sys
import time

import numba
import numpy as np

import tetherlib
from tetherlib.core.constants import INITIAL_LENGTH
from tetherlib.core.grid import reduce_grid
from tetherlib.options import DEFAULT_MAX_STEPS, Options


def _gpu_or_reason(simulator_ok):
    """(numba.cuda, None) where a GPU is usable, else (None, why not)."""
    if numba.config.ENABLE_CUDASIM and not simulator_ok:
        return None, "NUMBA_ENABLE_CUDASIM=1: numba's CUDA simulator is not a GPU, timings would be meaningless"
    try:
        from tetherlib.core.cuda import check_cuda

        return check_cuda(), None
    except ValueError as error:
        return None, str(error)


def kernel_rate(cuda, lp0, tension, step_deg, rtol, atol, repeats):
    """Trajectories per second of the kernel alone, every array already on the GPU (best of ``repeats``)."""
    from tetherlib.core.cuda import deploy_many_cuda

    angles = tetherlib.attitude_grid(step_deg)
    reduced = reduce_grid(angles, angles)
    tension_grid, lp0_grid = np.meshgrid(tension, lp0, indexing="ij")
    n_sets, n_tasks = lp0_grid.size, reduced.weight.size
    count = n_sets * n_tasks
    host = (lp0_grid.ravel(), tension_grid.ravel(), np.zeros(n_sets), np.repeat(np.arange(n_sets), n_tasks),
            np.tile(np.deg2rad(reduced.task_pitch_deg), n_sets), np.tile(np.deg2rad(reduced.task_roll_deg), n_sets))
    inputs = [cuda.to_device(np.ascontiguousarray(a)) for a in host]
    outputs = [cuda.device_array(count), cuda.device_array(count, np.int8), cuda.device_array(count, np.int64),
               cuda.device_array(count), cuda.device_array((count, 6))]
    options = Options(step_deg=None)  # the paper's model, Cartesian form
    model = options.kernel_model + options.kernel_orbit
    times = []
    for _ in range(repeats):
        cuda.synchronize()
        start = time.perf_counter()
        deploy_many_cuda(*inputs, INITIAL_LENGTH, rtol, atol, DEFAULT_MAX_STEPS, *model, 0, *outputs)
        cuda.synchronize()
        times.append(time.perf_counter() - start)
    steps = outputs[2].copy_to_host()
    return count, min(times), float(steps.mean())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, default=101, help="N for an N x N (L'0, T0) sweep (default 101)")
    parser.add_argument("--step-deg", type=float, default=5.0, help="IP grid step (default 5)")
    parser.add_argument("--rtol", type=float, default=tetherlib.DEFAULT_RTOL)
    parser.add_argument("--atol", type=float, default=tetherlib.DEFAULT_ATOL)
    parser.add_argument("--repeats", type=int, default=3, help="kernel timings (best is quoted; default 3)")
    parser.add_argument("--threads-per-block", type=int, default=None,
                        help="CUDA block size (default tetherlib.core.cuda.THREADS_PER_BLOCK)")
    parser.add_argument("--check-on-simulator", action="store_true",
                        help="run even under NUMBA_ENABLE_CUDASIM=1 (to test this script; use e.g. "
                             "--size 2 --step-deg 45; timings meaningless)")
    parser.add_argument("--no-record", action="store_true", help="do not add the figures to benchmarks/RESULTS.md")
    args = parser.parse_args(argv)
    print(f"tetherlib {tetherlib.__version__}, numba {numba.__version__}, Python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs ({numba.get_num_threads()} numba threads)")
    cuda, reason = _gpu_or_reason(args.check_on_simulator)
    if cuda is None:
        print(f"no GPU to benchmark: {reason}")
        return 0
    from tetherlib.core import cuda as engine

    if args.threads_per_block:
        engine.THREADS_PER_BLOCK = args.threads_per_block
    device = cuda.get_current_device()
    name = getattr(device, "name", "numba's CUDA simulator")
    gpu_name = f"{name.decode() if isinstance(name, bytes) else name}, compute capability {device.compute_capability}"
    print(f"GPU: {gpu_name}, {engine.THREADS_PER_BLOCK} threads per block")

    start = time.perf_counter()
    tetherlib.deployment_map(1.8332, 2.1891, step_deg=45, engine="cuda")
    compile_seconds = time.perf_counter() - start
    print(f"compiling the CUDA kernel (once per process): {compile_seconds:.1f} s")

    lp0 = tetherlib.log_values(0.2, 22.0, args.size)
    tension = tetherlib.log_values(0.1, 220.0, args.size)
    settings = dict(step_deg=args.step_deg, rtol=args.rtol, atol=args.atol, keep_maps=True, progress=False,
                    cache=False)
    label = f"{args.size} x {args.size} sweep, {args.step_deg:g} deg IPs, rtol {args.rtol:g}, atol {args.atol:g}"

    count, seconds, mean_steps = kernel_rate(cuda, lp0, tension, args.step_deg, args.rtol, args.atol, args.repeats)
    print(f"{label}: kernel alone {seconds:.3f} s for {count:,} trajectories ({mean_steps:.1f} steps each): "
          f"{count / seconds:,.0f} trajectories/s (target 1e8/s on an H100)")

    start = time.perf_counter()
    gpu = tetherlib.sweep(lp0, tension, engine="cuda", **settings)
    gpu_seconds = time.perf_counter() - start
    start = time.perf_counter()
    cpu = tetherlib.sweep(lp0, tension, engine="cpu", **settings)
    cpu_seconds = time.perf_counter() - start
    ips = cpu.final_length.size
    print(f"{label}: sweep(engine='cuda') {gpu_seconds:.2f} s ({count / gpu_seconds:,.0f} trajectories/s, "
          f"{ips / gpu_seconds:,.0f} IPs/s) | sweep(engine='cpu') {cpu_seconds:.2f} s "
          f"({count / cpu_seconds:,.0f} trajectories/s) | {cpu_seconds / gpu_seconds:.1f}x")

    both = np.isfinite(gpu.final_length) & np.isfinite(cpu.final_length)
    difference = np.abs(gpu.final_length - cpu.final_length)[both]
    pfd_equal = np.array_equal(gpu.full_deployment, cpu.full_deployment, equal_nan=True)
    same = (gpu.full_deployment == cpu.full_deployment) | (np.isnan(gpu.full_deployment) & np.isnan(cpu.full_deployment))
    pairs_differing = int(np.count_nonzero(~same))
    print(f"agreement: max per-IP |dL| {difference.max():.2e} (IPs over 1e-9: {np.count_nonzero(difference > 1e-9)} "
          f"of {ips:,}); PFD equal at every pair: {pfd_equal} ({pairs_differing} pairs differ); "
          f"max |dAD| {np.nanmax(np.abs(gpu.average_deployment - cpu.average_deployment)):.2e} %; failed "
          f"trajectories {int(gpu.failed_count.sum())} (cuda) / {int(cpu.failed_count.sum())} (cpu); "
          f"NaN maps equal: {np.array_equal(np.isnan(gpu.final_length), np.isnan(cpu.final_length))}")
    if not args.no_record and not numba.config.ENABLE_CUDASIM:
        from _record import record  # benchmarks/_record.py (this script's folder is first on sys.path)

        record("bench_gpu", {
            "compiling the CUDA kernel": f"{compile_seconds:.1f} s",
            "kernel alone": f"{seconds:.3f} s for {count:,} trajectories ({count / seconds:,.0f} trajectories/s)",
            "sweep(engine='cuda'), end to end": f"{gpu_seconds:.2f} s ({count / gpu_seconds:,.0f} trajectories/s)",
            "sweep(engine='cpu'), this machine's cores": f"{cpu_seconds:.2f} s "
                                                         f"({cpu_seconds / gpu_seconds:.1f}x the GPU's)",
            "max per-IP |dL|, GPU against CPU": f"{difference.max():.2e} (IPs over 1e-9: "
                                                f"{np.count_nonzero(difference > 1e-9)} of {ips:,})",
            "PFD equal at every pair": pfd_equal,
        }, f"GPU: {gpu_name}, {engine.THREADS_PER_BLOCK} threads per block; {label}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
