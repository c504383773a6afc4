"""The GPU engine (``engine="cuda"``, :mod:`tetherlib.core.cuda`) without a GPU.

* ``test_sim_*``: the CUDA kernel run on numba's CUDA simulator gives the CPU engine's maps and
  sweeps.  The simulator must be switched on before ``numba.cuda`` is first imported, so
  :func:`test_under_the_simulator` runs them in a fresh pytest with ``NUMBA_ENABLE_CUDASIM=1``;
  in this process they skip.  ``benchmarks/bench_gpu.py``'s checks run in that same process
  (:func:`test_sim_bench_gpu_checks_run`): one simulator process in all, on 45° grids.
* The simulator runs kernels as Python, so a kernel that still called a CPU dispatcher would
  "work" there: :func:`test_no_cpu_dispatcher_is_reachable_from_the_cuda_build` walks the globals of
  everything the CUDA build calls.
* ``test_ptx_*``: the whole kernel compiled to PTX for an sm_90 GPU (NVVM needs no driver; only
  numba's lookup of the current GPU's compute capability is stubbed), in a fresh process.
"""

import dataclasses
import importlib.util
import json
import os
import pathlib
import subprocess
import sys
import types

import numpy as np
import pytest

from tetherlib import cli
from tetherlib.core import cuda as gpu
from tetherlib.core import stepper
from tetherlib.integration import integrate_reduced
from tetherlib.maps import deployment_map
from tetherlib.options import Options
from tetherlib.sweeps import sweep

numba_cuda = pytest.importorskip("numba.cuda", reason="numba-cuda is not installed")
from numba import config  # noqa: E402
from numba.core.dispatcher import Dispatcher  # noqa: E402

from tetherlib.core.kernel import Kernel  # noqa: E402

SIMULATOR = bool(config.ENABLE_CUDASIM)
needs_simulator = pytest.mark.skipif(not SIMULATOR, reason="runs under NUMBA_ENABLE_CUDASIM=1 (test_under_the_simulator)")
TOLERANCE = 1e-9
"""Largest difference in final length per IP allowed between the engines (the issue's figure)."""

# (lp0, tension, options): pairs whose 45° maps mix full and stopped deployments, one with friction
# growing with speed, one in the paper's spherical form of the equations, one with exact gravity, one with a
# tether of mass, two on an eccentric orbit.
CASES = [(1.8332, 2.1891, {}), (1.2, 0.3, {}), (1.8, 1.0, {"drag": 0.2}), (1.2, 0.3, {"formulation": "spherical"}),
         (1.2, 0.3, {"gravity": "exact", "length_ratio": 0.05, "mass_fraction": 0.3}),
         (1.8332, 2.1891, {"tether_mass_ratio": 0.1, "mass_fraction": 0.3}),
         (1.8332, 2.1891, {"eccentricity": 0.1, "true_anomaly_deg": 90.0}),
         (1.2, 0.3, {"eccentricity": 0.1, "true_anomaly_deg": 200.0, "gravity": "exact", "length_ratio": 0.05,
                     "mass_fraction": 0.3})]


@pytest.fixture(autouse=True)
def _one_thread_per_block_on_the_simulator(monkeypatch):
    """On the simulator, blocks of one thread, and a 50 ms thread switch interval.

    Its block manager runs each thread of a block as a Python thread and polls them in a busy loop, which
    starves the working ones: blocks of one thread (two in the benchmark's check,
    :func:`test_sim_bench_gpu_checks_run`) and a longer switch interval keep it fast.
    :func:`test_sim_threads_past_the_last_trajectory_write_nothing` launches blocks of 2, so that the
    kernel's bounds check (threads past the last trajectory) runs too."""
    if not SIMULATOR:
        yield
        return
    monkeypatch.setattr(gpu, "THREADS_PER_BLOCK", 1)
    interval = sys.getswitchinterval()
    sys.setswitchinterval(0.05)
    yield
    sys.setswitchinterval(interval)


def _run_pytest(selection, simulator):
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    if simulator:
        env["NUMBA_ENABLE_CUDASIM"] = "1"
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", __file__, "-k", selection],
                          capture_output=True, text=True, env=env, timeout=600)


@pytest.mark.skipif(SIMULATOR, reason="this is the simulator run")
def test_under_the_simulator():
    out = _run_pytest("test_sim_", simulator=True)
    assert out.returncode == 0, out.stdout[-4000:] + out.stderr[-2000:]
    assert " passed" in out.stdout and "skipped" not in out.stdout, out.stdout[-2000:]


@needs_simulator
@pytest.mark.parametrize("lp0, tension, options", CASES)
def test_sim_map_equals_cpu(lp0, tension, options):
    # The simulator runs every device function as Python: coarse grids and rtol 1e-6 keep it to seconds.
    cpu = deployment_map(lp0, tension, step_deg=45, rtol=1e-6, atol=1e-9, **options)
    cuda = deployment_map(lp0, tension, step_deg=45, rtol=1e-6, atol=1e-9, engine="cuda", **options)
    assert 0 < cpu.full_count < cpu.count  # the cases mix both outcomes
    np.testing.assert_array_equal(cuda.outcome, cpu.outcome)
    assert np.max(np.abs(cuda.final_length - cpu.final_length)) <= TOLERANCE
    np.testing.assert_allclose(cuda.duration, cpu.duration, rtol=0, atol=1e-9)
    np.testing.assert_allclose(cuda.end_roll_deg, cpu.end_roll_deg, rtol=0, atol=1e-7)


@needs_simulator
def test_sim_sampled_event_detector_equals_cpu():
    """The ``event_checks ≥ 1`` path (``ode45``-like detectors, used by the studies) on the device."""
    options = Options(initial_length=1e-5, rtol=1e-6, atol=1e-9, max_steps=100_000, step_deg=45)
    args = (np.array([1.8332, 1.2]), np.array([2.1891, 0.3]), options.reduced_grid())
    for checks in (1, 3):
        cpu = integrate_reduced(*args, options, event_checks=checks)
        cuda = integrate_reduced(*args, dataclasses.replace(options, engine="cuda"), event_checks=checks)
        np.testing.assert_array_equal(cuda.outcome, cpu.outcome)
        assert np.max(np.abs(cuda.final_length - cpu.final_length)) <= TOLERANCE


@needs_simulator
def test_sim_threads_past_the_last_trajectory_write_nothing(monkeypatch):
    """Three trajectories in blocks of two: the second block's second thread has no trajectory (on the simulator a
    write past the end of an output array raises), and the three results are the CPU engine's."""
    from tetherlib.core.batch import deploy_many

    monkeypatch.setattr(gpu, "THREADS_PER_BLOCK", 2)
    tasks = (np.array([1.8332, 1.2]), np.array([2.1891, 0.3]), np.zeros(2), np.array([0, 1, 1]),
             np.radians([10.0, -40.0, 60.0]), np.radians([0.0, 30.0, -75.0]), 1e-5, 1e-6, 1e-9, 100_000, 1, 0.0, 0.5,
             0.0, 0.0, 0.0, 0)
    results = []
    for engine in (deploy_many, gpu.deploy_many_cuda):
        outputs = (np.full(3, -1.0), np.full(3, -1, np.int8), np.full(3, -1), np.full(3, -1.0), np.full((3, 6), -1.0))
        engine(*tasks, *outputs)
        results.append(outputs)
    (cpu_length, cpu_outcome, cpu_steps, _, _), (length, outcome, steps, _, _) = results
    np.testing.assert_array_equal(outcome, cpu_outcome)
    np.testing.assert_array_equal(steps, cpu_steps)
    assert np.max(np.abs(length - cpu_length)) <= TOLERANCE and (steps > 0).all()


@needs_simulator
def test_sim_sweep_equals_cpu():
    lp0, tension = [1.2, 1.8332], [0.3, 2.1891]
    cpu = sweep(lp0, tension, step_deg=45, keep_maps=True, progress=False, cache=False)
    cuda = sweep(lp0, tension, step_deg=45, keep_maps=True, progress=False, cache=False, engine="cuda")
    assert np.max(np.abs(cuda.final_length - cpu.final_length)) <= TOLERANCE
    np.testing.assert_array_equal(cuda.full_deployment, cpu.full_deployment)
    np.testing.assert_allclose(cuda.average_deployment, cpu.average_deployment, rtol=0, atol=1e-7)
    assert np.any((cpu.full_deployment > 0) & (cpu.full_deployment < 100))  # not a trivial grid


@needs_simulator
def test_sim_cli_engine_cuda_prints_the_cpu_report(capsys):
    command = ["map", "--lp0", "1.8332", "--tension", "2.1891", "--step-deg", "45", "--rtol", "1e-6", "--atol", "1e-9",
               "--json"]
    assert cli.main(command) == 0
    cpu = json.loads(capsys.readouterr().out)
    assert cli.main(command + ["--engine", "cuda"]) == 0
    cuda = json.loads(capsys.readouterr().out)
    assert cuda == cpu and 0 < cpu["full_deployment"] < 100


def _python_function(value):
    """The Python function behind a CUDA device function (real dispatcher or the simulator's)."""
    return getattr(value, "py_func", None) or getattr(value, "fn", None)


def _cpu_dispatchers_reachable(function, seen=None):
    """Names (``function.global``) of CPU numba dispatchers or tetherlib modules that ``function`` can reach.

    Follows every global named in its code (and nested code), its closure cells and, recursively,
    the CUDA device functions it calls.
    """
    seen = set() if seen is None else seen
    if function in seen:
        return []
    seen.add(function)
    names = gpu.global_names(function.__code__)
    values = [(name, function.__globals__[name]) for name in names if name in function.__globals__]
    values += [(f"<closure {i}>", cell.cell_contents) for i, cell in enumerate(function.__closure__ or ())]
    found = []
    for name, value in values:
        where = f"{function.__qualname__}.{name}"
        if isinstance(value, (Kernel, Dispatcher)):
            found.append(where)
        elif isinstance(value, types.ModuleType) and value.__name__.startswith("tetherlib"):
            found.append(where)  # an attribute of it could be a dispatcher
        elif (callee := _python_function(value)) is not None and callee is not function:
            found += _cpu_dispatchers_reachable(callee, seen)
    return found


def test_no_cpu_dispatcher_is_reachable_from_the_cuda_build():
    gpu._kernel()
    kernel = gpu._rebuilt["deploy_many"][0]
    assert _cpu_dispatchers_reachable(kernel) == []
    built = gpu.rebuilt_functions()
    # Everything deploy calls was rebuilt, down to the equations of motion.
    assert {"deploy_one", "deploy", "_f", "rhs", "rhs_cartesian", "rhs_exact", "rhs_massive", "rhs_eccentric", "orbit_phase",
            "rhs_eccentric_exact", "_inverse_cube_excess",
            "cartesian_from_spherical", "initial_step", "_locate", "_crossing", "_dense_state",
            "_event_value", "_dense_coefficients", "_times", "_plus_times", "_rms_norm", "_all_finite", "_start",
            "_attempt", "_step_event", "_event_suspected", "_shrunk_step", "_grown_step", "_step_underflows"} <= set(built)
    # ... and the check sees a CPU dispatcher where there is one: the source kernels themselves.
    assert "deploy._start" in _cpu_dispatchers_reachable(stepper.deploy.py_func)
    assert "_deploy_many_kernel.deploy_one" in _cpu_dispatchers_reachable(gpu._deploy_many_kernel)


def test_rebuilt_functions_share_the_kernel_code():
    """One source: each device function runs the very code object of its CPU kernel."""
    gpu._kernel()
    for kernel, (python, _) in gpu._rebuilt.items():
        if kernel != "deploy_many":
            assert python.__code__ is kernel.py_func.__code__


PTX_SIGNATURE = "f1, f1, f1, i1, f1, f1, f8, f8, f8, i8, i8, f8, f8, f8, f8, f8, i8, f1, f2, f1, int8[::1], i1, f1, f2"


@pytest.mark.skipif(SIMULATOR, reason="the simulator does not compile")
@pytest.mark.slow
def test_ptx_of_the_whole_kernel_compiles():
    """Typing, lowering and NVVM for the CUDA target, in a fresh process (~15 s; no GPU needed)."""
    script = f"""
import types
import numba.cuda.dispatcher
from numba import cuda, types as t
numba.cuda.dispatcher.get_current_device = lambda: types.SimpleNamespace(compute_capability=(9, 0))
from tetherlib.core import cuda as gpu
from tetherlib.core import stepper
from tetherlib.core.grid import reduce_grid
from tetherlib.core.batch import deploy_one
f1, f2, i1, f8, i8, int8 = t.float64[::1], t.float64[:, ::1], t.int64[::1], t.float64, t.int64, t.int8
kernel = gpu.rebuild(gpu._deploy_many_kernel, {{"cuda": cuda, "deploy_one": gpu.device_function(deploy_one)}})
ptx, _ = cuda.compile_ptx(kernel, ({PTX_SIGNATURE}), cc=(9, 0))
print("entry", ".entry" in ptx, "lines", ptx.count(chr(10)))
"""
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=600)
    if "DynamicLibNotFoundError" in out.stderr or "NvvmSupportError" in out.stderr:
        pytest.skip("NVVM/NVRTC libraries not installed (nvidia-cuda-nvcc-cu12, nvidia-cuda-nvrtc-cu12)")
    assert out.returncode == 0, out.stderr[-3000:]
    assert "entry True" in out.stdout


def test_engine_is_validated():
    for bad in ("gpu", None, "CUDA"):
        with pytest.raises(ValueError, match=r"^engine must be one of cpu, cuda, got"):
            deployment_map(1.8, 1.0, step_deg=45, engine=bad)
        with pytest.raises(ValueError, match=r"^engine must be one of cpu, cuda, got"):
            sweep([1.8], [1.0], step_deg=45, engine=bad, progress=False, cache=False)


@pytest.mark.skipif(SIMULATOR, reason="the simulator counts as usable CUDA")
def test_cuda_without_a_gpu_is_a_one_line_error(capsys):
    if numba_cuda.is_available():
        pytest.skip("this machine has a usable CUDA GPU")
    with pytest.raises(ValueError, match="engine='cuda' needs a usable CUDA GPU") as error:
        deployment_map(1.8, 1.0, step_deg=45, engine="cuda")
    assert "\n" not in str(error.value)
    assert cli.main(["map", "--lp0", "1.8", "--tension", "1", "--step-deg", "45", "--engine", "cuda"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a usable CUDA GPU" in err
    with pytest.raises(SystemExit) as exit_code:
        cli.main(["sweep", "--lp0", "1.8", "--tension", "1", "--out", "x.npz", "--engine", "gpu"])
    assert exit_code.value.code == 2
    assert "--engine" in capsys.readouterr().err


def test_the_cpu_engine_never_imports_numba_cuda():
    script = ("import sys, tetherlib; tetherlib.deployment_map(1.8, 1.0, step_deg=45); "
              "tetherlib.sweep([1.8], [1.0], step_deg=45, progress=False, cache=False); "
              "print(sorted(m for m in sys.modules if m.startswith('numba.cuda')))")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "[]"


BENCH = pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "bench_gpu.py"


def _bench_gpu():
    """benchmarks/bench_gpu.py as a module (its ``main(argv)`` prints the figures and returns the exit status)."""
    spec = importlib.util.spec_from_file_location("bench_gpu", BENCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.skipif(SIMULATOR, reason="run from the main test process")
def test_bench_gpu_without_a_gpu_says_so(capsys):
    if numba_cuda.is_available():
        pytest.skip("this machine has a usable CUDA GPU")
    assert _bench_gpu().main([]) == 0
    assert "no GPU to benchmark" in capsys.readouterr().out


@needs_simulator
def test_sim_bench_gpu_checks_run(capsys):
    """The benchmark's own code (kernel timing, both sweeps, the agreement report) on the simulator."""
    assert _bench_gpu().main(["--check-on-simulator", "--size", "2", "--step-deg", "45", "--repeats", "1",
                              "--threads-per-block", "2"]) == 0
    out = capsys.readouterr().out
    assert "2 threads per block" in out and "for 48 trajectories" in out, out
    assert "IPs over 1e-9: 0 of 100" in out and "PFD equal at every pair: True" in out, out
