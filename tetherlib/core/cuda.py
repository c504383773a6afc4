"""The CUDA engine: the CPU kernels recompiled for numba.cuda, one GPU thread per trajectory.

There is one source of the equations and the stepper: the plain Python functions behind the
kernels of :mod:`~tetherlib.core.equations` and :mod:`~tetherlib.core.stepper` (``kernel.py_func``,
:mod:`~tetherlib.core.kernel`).  :func:`device_function` re-creates such a function with the same code
object but a globals dict in which every kernel it names is replaced by that kernel's own CUDA
device function (recursively, memoised), then compiles it with ``numba.cuda.jit(device=True)``.
Thread ``k`` of the kernel of :func:`deploy_many_cuda` runs the rebuilt
:func:`~tetherlib.core.batch.deploy_one`, the loop body of :func:`~tetherlib.core.batch.deploy_range`.

``numba.cuda`` (package ``numba-cuda``) is imported on first use only, so ``import tetherlib``
never needs it.  With ``NUMBA_ENABLE_CUDASIM=1`` (set before numba.cuda is first imported) the
same kernel runs on numba's CUDA simulator, as plain Python on the CPU.
"""

import numpy as np

from .batch import deploy_one
from .kernel import is_kernel, python_function
from .rebuild import global_names, rebuild

THREADS_PER_BLOCK = 128
"""CUDA block size of :func:`deploy_many_cuda` (one thread per trajectory)."""

_rebuilt = {}
"""Memo: CPU kernel (or ``"deploy_many"``, the CUDA kernel) → (rebuilt Python function, CUDA function)."""


class CudaUnavailable(ValueError):
    """``engine="cuda"`` was asked for where no CUDA GPU (nor the simulator) is usable."""


NEEDS_NUMBA_CUDA = "engine='cuda' needs the package numba-cuda: pip install 'tetherlib[cuda]'"


def _numba_cuda():
    """``numba.cuda`` from the package numba-cuda (compiling needs no GPU; launching does, see :func:`check_cuda`).

    Without numba-cuda, numba's own deprecated CUDA target would answer ``from numba import cuda``; the
    engine is not built for it, so that is :class:`CudaUnavailable` too, before anything imports it."""
    import importlib.util

    if importlib.util.find_spec("numba_cuda") is None:
        raise CudaUnavailable(NEEDS_NUMBA_CUDA)
    try:
        from numba import cuda
    except ImportError as error:  # pragma: no cover - numba-cuda is in requirements.txt
        raise CudaUnavailable(f"{NEEDS_NUMBA_CUDA} ({error})") from None
    return cuda


def check_cuda():
    """``numba.cuda`` if the CUDA engine can run here, else :class:`CudaUnavailable` (a one-line ``ValueError``)."""
    cuda = _numba_cuda()
    from numba import config

    if not config.ENABLE_CUDASIM and not cuda.is_available():
        raise CudaUnavailable("engine='cuda' needs a usable CUDA GPU and driver; none was found "
                              "(use engine='cpu', or NUMBA_ENABLE_CUDASIM=1 for numba's simulator)")
    return cuda


def device_function(kernel):
    """The CUDA device function compiled from the Python source of the CPU kernel ``kernel``.

    Every kernel the function names as a global is replaced, recursively, by its own device
    function; the result is memoised, so each kernel function is compiled once per process.
    """
    if kernel in _rebuilt:
        return _rebuilt[kernel][1]
    cuda = _numba_cuda()
    function = python_function(kernel)
    for cell in function.__closure__ or ():
        if is_kernel(cell.cell_contents):
            raise TypeError(f"{function.__qualname__} closes over a kernel; make it a global")
    replacements = {name: device_function(value) for name in global_names(function.__code__)
                    if is_kernel(value := function.__globals__.get(name))}
    python = rebuild(function, replacements)
    # No numba-IR inlining: NVVM inlines every call at -O3 anyway (the PTX calls only libdevice's slow
    # paths), and numba's inlining would make the kernel several times slower to compile.
    compiled = cuda.jit(device=True)(python)
    _rebuilt[kernel] = (python, compiled)
    return compiled


def rebuilt_functions():
    """The rebuilt Python functions compiled so far, by name (for tests: what the GPU code calls)."""
    return {python.__qualname__: python for python, _ in _rebuilt.values()}


cuda = None
"""Placeholder for ``numba.cuda`` in :func:`_deploy_many_kernel`'s source (patched in by :func:`_kernel`)."""


def _deploy_many_kernel(lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol,
                        max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks,
                        no_times, no_states, final_length, outcome, steps, final_time, end_state):
    """Thread ``k`` integrates trajectory ``k``: :func:`tetherlib.core.batch.deploy_one`, ``deploy_many``'s loop body."""
    k = cuda.grid(1)
    if k < task_parameter.shape[0]:
        deploy_one(k, lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length, rtol, atol,
                   max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly, event_checks,
                   no_times, no_states, final_length, outcome, steps, final_time, end_state)


def _kernel():
    """The ``@cuda.jit`` kernel: :func:`_deploy_many_kernel` with ``cuda`` and the device ``deploy_one`` in its globals."""
    if "deploy_many" not in _rebuilt:
        numba_cuda = _numba_cuda()
        python = rebuild(_deploy_many_kernel, {"cuda": numba_cuda, "deploy_one": device_function(deploy_one)})
        _rebuilt["deploy_many"] = (python, numba_cuda.jit(python))
    return _rebuilt["deploy_many"][1]


def _on_device(cuda, array):
    """``array`` itself if it is already a device array, else a copy on the device."""
    return array if hasattr(array, "copy_to_host") else cuda.to_device(np.ascontiguousarray(array))


def deploy_many_cuda(lp0, tension, drag, task_parameter, task_pitch, task_roll, initial_length,
                     rtol, atol, max_steps, model, length_ratio, mass_fraction, tether_mass, eccentricity, anomaly,
                     event_checks, final_length, outcome, steps, final_time, end_state):
    """:func:`tetherlib.core.batch.deploy_many` on the GPU: same arguments, same outputs (filled in place).

    Any array may also be a numba device array: inputs are then not copied, and device outputs are
    written on the device without a copy back (synchronise before reading them; for benchmarks).
    """
    cuda = check_cuda()
    kernel = _kernel()
    count = task_parameter.shape[0]
    if count == 0:
        return
    inputs = [_on_device(cuda, array) for array in (lp0, tension, drag, task_parameter, task_pitch, task_roll)]
    hosts = (final_length, outcome, steps, final_time, end_state)
    outputs = [array if hasattr(array, "copy_to_host") else cuda.device_array(array.shape, array.dtype)
               for array in hosts]
    no_times = cuda.device_array(0, np.float64)
    no_states = cuda.device_array((0, 6), np.float64)
    blocks = (count + THREADS_PER_BLOCK - 1) // THREADS_PER_BLOCK
    kernel[blocks, THREADS_PER_BLOCK](*inputs, float(initial_length), float(rtol), float(atol), int(max_steps),
                                      int(model), float(length_ratio), float(mass_fraction), float(tether_mass),
                                      float(eccentricity), float(anomaly), int(event_checks),
                                      no_times, no_states, *outputs)
    for host, result in zip(hosts, outputs):
        if result is not host:
            result.copy_to_host(host)
