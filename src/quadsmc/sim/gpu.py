"""The GPU backend (``solver.kernel = "gpu"``): the scalar kernel's own source on a CUDA GPU,
one thread per run.

`GpuBackend` launches a CUDA kernel whose every thread calls
`quadsmc.sim.scalar.integrate_one` on its run: numba's CUDA target compiles that function
(and everything it calls: every controller, the ideal plant and the realistic vehicle) as
device code from the same Python source the CPU compiles, so there is no GPU twin of the
closed loop to keep equal by hand. Chosen over JAX because it reuses that source as it is
(JAX would need the loop rewritten in its array style); what it costs on a real GPU is what
``make bench-gpu`` measures (`benchmarks/bench_gpu.py`), and "not measured" where no GPU
was available.

Memory layout: the per-run inputs and work space are stored run-minor (a Fortran-ordered
(entries, runs) array, one column per run), so that the threads of a warp, which read the
same entry of consecutive runs, read consecutive addresses (coalesced); the saved
trajectories keep the engine's (runs, samples, states) layout.

Where it runs: numba's CUDA target with a CUDA driver and GPU (``pip install
'quadsmc[gpu]'`` brings NVIDIA's numba-cuda), or numba's CUDA simulator
(``NUMBA_ENABLE_CUDASIM=1``, no GPU), in which the kernel runs as Python threads and each
thread calls the CPU-compiled `integrate_one` (the simulator's arrays are unwrapped to
NumPy's at the call): there the tests check the backend's layout, launch and gathering
against the scalar kernel, not the device code. ``make gpu-check`` compiles the device code
for a Hopper GPU without one (PTX, and the registers per thread when ``ptxas`` is there).
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np

from quadsmc.core.jit import function_copy
from quadsmc.core.schema import ConfigError
from quadsmc.sim.scalar import N_MEANS
from quadsmc.sim.scalar.integrate import N_SCRATCH, integrate_one

#: Threads per CUDA block: a warp-multiple small enough for the closed loop's registers
#: (the kernel is large; ``make gpu-check`` reports its registers per thread).
#: ``QUADSMC_GPU_THREADS`` overrides it (`benchmarks/bench_gpu.py` sweeps it).
THREADS_PER_BLOCK = 64

_KERNEL: dict = {}
_COMPILE: dict = {}


def simulated() -> bool:
    """Whether numba's CUDA simulator is on (``NUMBA_ENABLE_CUDASIM=1``, read at numba's
    import)."""
    import numba

    return bool(numba.config.ENABLE_CUDASIM)  # type: ignore[attr-defined]


def availability() -> tuple[bool, str]:
    """(whether a batch can run on the GPU backend here, what was found): a CUDA GPU
    through numba's CUDA target, or the simulator."""
    try:
        from numba import cuda
    except ImportError as e:  # pragma: no cover - numba ships its CUDA target
        return False, f"numba's CUDA target is not importable ({e})"
    if simulated():
        return True, "numba's CUDA simulator (NUMBA_ENABLE_CUDASIM=1)"
    try:
        if cuda.is_available():
            dev = cuda.get_current_device()
            name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
            return True, f"{name} (compute capability {dev.compute_capability})"
    except Exception as e:  # a driver that fails to initialise says why
        return False, f"no usable CUDA GPU ({str(e).strip().splitlines()[0]})"
    return False, "no CUDA GPU or driver found"


def require() -> None:
    """Raise a one-line `ConfigError` unless the GPU backend can run here."""
    ok, found = availability()
    if not ok:
        raise ConfigError(
            f"solver.kernel = 'gpu' needs a CUDA GPU (pip install 'quadsmc[gpu]') or numba's "
            f"CUDA simulator (NUMBA_ENABLE_CUDASIM=1): {found}; "
            "allowed here: 'auto', 'scalar', 'lanes'"
        )


def _unwrap(a):
    """The simulator's in-kernel array as the NumPy array it wraps (`integrate_one` is a
    CPU function there); anything else as it is."""
    inner = getattr(a, "_item", None)
    return getattr(inner, "_ary", a) if inner is not None else a


def _threads() -> int:
    return int(os.environ.get("QUADSMC_GPU_THREADS", THREADS_PER_BLOCK))


def integrate_runs(
    y0, cid, pp, cp, rtab, dtab, t0, dt, n_steps, save_every, held, limits, saved, means,
    info, work,
):  # fmt: skip
    """Thread r integrates run r (column r of the run-minor arrays, row r of the others)
    with `integrate_one` (``_step_one``: a global of the compiled copy, see `kernel`)."""
    r = _cuda.grid(1)
    if r < y0.shape[1]:
        _step_one(
            y0[:, r], cid, pp[:, r], cp[:, r], rtab[r], dtab[r], t0, dt, n_steps,
            save_every, held, limits, saved[r], means[r], info[r], work[:, r],
        )  # fmt: skip


def kernel():
    """The CUDA kernel `integrate_runs`, compiled at first use (cached on disk by numba
    where the CUDA target caches). The callee is a global of the compiled copy, not a
    closure variable: numba keys its cache on closure variables, and a dispatcher pickles
    differently in every process."""
    fn = _KERNEL.get("rk4")
    if fn is not None:
        return fn
    from numba import cuda

    sim = simulated()
    fn = _KERNEL["rk4"] = cuda.jit(cache=not sim)(kernel_body(sim))
    return fn


def kernel_body(sim: bool = False):
    """`integrate_runs` with its globals bound: the Python function `kernel` compiles
    (``tools/gpu_check.py`` compiles it to PTX without a GPU)."""
    from numba import cuda

    step = _simulated_integrate_one if sim else integrate_one
    return function_copy(integrate_runs, _step_one=step, _cuda=cuda)


def kernel_signature():
    """The argument types `launch` passes (float64 throughout), for ahead-of-time
    compilation (``tools/gpu_check.py``)."""
    from numba import types

    col = types.Array(types.float64, 2, "F")
    row = types.Array(types.float64, 2, "C")
    tab = types.Array(types.float64, 3, "C")
    return (
        col, types.int64, col, col, tab, tab, types.float64, types.float64, types.int64,
        types.int64, types.boolean, types.Array(types.float64, 1, "C"), tab, tab, row, col,
    )  # fmt: skip


def _simulated_integrate_one(*args):
    """`integrate_one` called from the simulator's Python threads."""
    integrate_one(*[_unwrap(a) for a in args])


def launch(
    y0, cid, pp, cp, rtab, dtab, t0, dt, n_steps, save_every, held, limits, saved, means, info
):
    """Integrate the stacked runs (``y0``, ``pp``, ``cp``: (runs, entries)) on the GPU
    into the host arrays ``saved``, ``means`` and ``info`` as
    `quadsmc.sim.scalar.integrate_batch` does; the kernel's wall time, s (transfers
    excluded, synchronised)."""
    from numba import cuda

    n, ny = y0.shape
    col = np.asfortranarray  # run-minor: one column per run
    d = {
        "y0": cuda.to_device(col(y0.T)),
        "pp": cuda.to_device(col(pp.T)),
        "cp": cuda.to_device(col(cp.T)),
        "rtab": cuda.to_device(np.ascontiguousarray(rtab)),
        "dtab": cuda.to_device(np.ascontiguousarray(dtab)),
        "limits": cuda.to_device(np.ascontiguousarray(limits)),
        "saved": cuda.to_device(saved),
        "means": cuda.to_device(means),
        "info": cuda.to_device(info),
        "work": cuda.to_device(np.zeros((6 * ny + N_SCRATCH, n), order="F")),
    }
    threads = _threads()
    blocks = (n + threads - 1) // threads
    fn = kernel()
    cuda.synchronize()
    t = time.perf_counter()
    fn[blocks, threads](
        d["y0"], int(cid), d["pp"], d["cp"], d["rtab"], d["dtab"], float(t0), float(dt),
        int(n_steps), int(save_every), bool(held), d["limits"], d["saved"], d["means"],
        d["info"], d["work"],
    )  # fmt: skip
    cuda.synchronize()
    wall = time.perf_counter() - t
    d["saved"].copy_to_host(saved)
    d["means"].copy_to_host(means)
    d["info"].copy_to_host(info)
    return wall


class GpuBackend:
    """`launch`: the scalar kernel's source on the GPU, one thread per run; every
    controller and every vehicle option (what `quadsmc.sim.backends.ScalarBackend`
    runs), sgn() per stage or held."""

    name = "gpu"
    saves = frozenset({"trajectory"})

    def option_key(self, packs, solver) -> Any:
        return ("gpu", packs[0].cid, solver.sign_evaluation == "held")

    def warm_up(self, packs, solver, key) -> float:
        """Compile (or load) the kernel by a one-step run of one packed run, once per
        process; the seconds."""
        if key in _COMPILE:
            return _COMPILE[key]
        require()
        p = packs[0]
        t0 = time.perf_counter()
        launch(
            p.y0[None], p.cid, p.pp[None], p.cp[None], p.rtab[None], p.dtab[None], 0.0,
            1e-6, 1, 1, key[2], p.limits, np.zeros((1, 2, p.y0.size)),
            np.zeros((1, 2, N_MEANS)), np.zeros((1, 4)),
        )  # fmt: skip
        _COMPILE[key] = time.perf_counter() - t0
        return _COMPILE[key]

    def run(self, packs, solver, key, rtab, dtab, save_every, saved, means, info) -> float:
        key = key or self.option_key(packs, solver)
        self.warm_up(packs, solver, key)
        return launch(
            np.stack([p.y0 for p in packs]), packs[0].cid, np.stack([p.pp for p in packs]),
            np.stack([p.cp for p in packs]), rtab, dtab, solver.t_start, solver.dt,
            solver.n_steps, save_every, key[2], packs[0].limits, saved, means, info,
        )  # fmt: skip
