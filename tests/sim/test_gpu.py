"""The GPU backend (`quadsmc.sim.gpu`, ``solver.kernel = "gpu"``).

Without a GPU the backend runs in numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``, read
when numba is imported, so in a child process): its kernel's threads call the CPU-compiled
`integrate_one` on the run-minor device arrays, so what these tests hold is the backend's
layout, launch geometry, bounds guard and gathering: every run's saved states, interval
means and info row equal the scalar kernel's bit for bit, for the proposed controller, a
baseline, the realistic vehicle, sgn() held, a batch wider than one CUDA block, and a run
that diverges. The device code itself is checked by ``make gpu-check`` (compiled for a
Hopper GPU) and measured by ``make bench-gpu`` where a GPU is there.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import run_cli
from quadsmc import load_scenario
from quadsmc.core.schema import ConfigError
from quadsmc.sim import gpu
from quadsmc.sim.engine import simulate_batch

#: What the child process checks; prints one line per case, "CASE ok" or what differed.
AGREEMENT = r"""
import dataclasses
import numpy as np
from quadsmc import load_scenario
from quadsmc.sim.engine import pack, run_kernel
from quadsmc.sim.scalar import N_MEANS

def check(case, scenarios):
    packs = [pack(s) for s in scenarios]
    solver = scenarios[0].solver
    n_save = solver.n_steps // solver.save_every + 1
    mref = np.full((len(packs), n_save, N_MEANS), np.nan)
    mgpu = mref.copy()
    ref = run_kernel(packs, solver, choice=("scalar", None), means=mref)
    gpu = dataclasses.replace(solver, kernel="gpu")
    got = run_kernel(packs, gpu, means=mgpu)
    same = (
        np.array_equal(ref[0], got[0], equal_nan=True)
        and np.array_equal(mref, mgpu, equal_nan=True)
        and np.array_equal(ref[1], got[1], equal_nan=True)
    )
    statuses = sorted({int(s) for s in got[1][:, 0]})
    print(case, "ok" if same else "DIFFERS", statuses, flush=True)

def runs(name, masses, *extra):
    return [load_scenario(name, ["solver.t_final=0.04", *extra, f"plant.mass={m}"])
            for m in masses]

masses = [0.55 + 0.01 * k for k in range(70)]  # 70 runs: two blocks of 64 threads
check("paper", runs("paper", masses))
check("held", runs("paper", masses[:3], "solver.sign_evaluation=held"))
check("pid", runs("tuning", masses[:3]))
check("realistic", runs("paper-realistic", masses[:3]))
# u_altitude passes 7 N for the two heavier vehicles: they stop, the first flies on
check("diverged", runs("paper", (0.6, 0.75, 0.8), "solver.divergence_limit=7"))
"""


def _child(env_extra):
    env = dict(os.environ, **env_extra)
    return subprocess.run(
        [sys.executable, "-c", AGREEMENT], capture_output=True, text=True, env=env, timeout=900
    )


def test_gpu_backend_in_the_simulator_equals_the_scalar_kernel():
    proc = _child({"NUMBA_ENABLE_CUDASIM": "1"})
    lines = proc.stdout.splitlines()
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert [ln.split()[0] for ln in lines] == ["paper", "held", "pid", "realistic", "diverged"]
    for ln in lines:
        assert ln.split()[1] == "ok", ln
    # the divergence case has a run that ends ok and runs that stop at the limit
    assert lines[-1] == "diverged ok [0, 2]", lines[-1]


@pytest.mark.skipif(gpu.availability()[0], reason="a GPU (or the simulator) is available here")
def test_gpu_kernel_without_a_gpu_is_refused_in_one_line_before_any_work(tmp_path):
    s = load_scenario("paper", ["solver.t_final=0.01", "solver.kernel=gpu"])
    with pytest.raises(ConfigError) as e:
        simulate_batch([s])
    msg = str(e.value)
    assert "\n" not in msg and "solver.kernel = 'gpu'" in msg and "NUMBA_ENABLE_CUDASIM" in msg
    out = tmp_path / "out"
    code, _, err = run_cli(["run", "paper", "--set", "solver.kernel=gpu", "--out", str(out)])
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "solver.kernel" in err, err
    assert not out.exists()
