"""``make bench-gpu``: the GPU backend (`quadsmc.sim.gpu`) measured on a real GPU.

On a machine with a CUDA GPU and NVIDIA's numba-cuda (``pip install 'quadsmc[gpu]'``)
it measures, in one process:

* the kernel's first launch (compile or cache load), s;
* the paper batch (randomised mass +-20 %, d_z amplitude 10..30 m/s^2, the proposed
  controller, 40 s at dt = 1e-3, end states only) for each batch size of ``--runs`` and
  each ``--threads`` per CUDA block: closed-loop RK4 steps per second (kernel time, the
  transfers excluded and reported beside it), every repeat printed, best and median;
* the reference in the same run: the CPU lane kernel on this machine's cores for
  ``--cpu-runs`` of the same runs (steps per second), and the largest relative difference
  between the GPU's and the scalar CPU kernel's end states of the first runs;
* the target of issue 17: >= 1e9 steps/s on one H100, PASS or MISS.

Without a GPU it prints "not measured" with what was found and writes that (never an
estimate). ``--json FILE`` (default out/bench-gpu.json) keeps every number, the device
name, the load average before and after, the version and the commit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

GOAL = 1e9


def measured_commit() -> str:
    """The commit measured: ``QUADSMC_COMMIT`` when set (a GPU machine gets a copy of the
    working tree without its git history), else `quadsmc.core.provenance.git_commit`'s."""
    from quadsmc.core.provenance import git_commit

    return os.environ.get("QUADSMC_COMMIT") or git_commit()


def _scenarios(n: int, t_final: float | None = None):
    """``n`` randomised paper runs as `bench_engine.batch_overrides` makes them (mass
    +-20 %, d_z amplitude 10..30 m/s^2, seed 1); ``t_final`` shortens them."""
    from bench_engine import batch_overrides

    from quadsmc import load_scenario

    base = load_scenario("paper", [f"solver.t_final={t_final}"] if t_final else [])
    return [base.with_overrides(o) for o in batch_overrides(n)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default="4096,32768", help="batch sizes, comma-separated")
    ap.add_argument("--threads", default="64,128", help="threads per block to try")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cpu-runs", type=int, default=512)
    ap.add_argument("--json", default="out/bench-gpu.json")
    ap.add_argument(
        "--dry-run",
        action="store_true",
        help="under NUMBA_ENABLE_CUDASIM=1: run every step (use tiny --runs and "
        "--cpu-runs); its rates are the simulator's, recorded as not measured",
    )
    args = ap.parse_args(argv)

    import quadsmc
    from quadsmc.sim import engine, gpu

    res: dict = {
        "version": quadsmc.__version__,
        "commit": measured_commit(),
        "load_average_before": os.getloadavg(),
        "target": f"paper batch >= {GOAL:.0e} RK4 steps/s on one GPU",
    }
    ok, found = gpu.availability()
    res["device"] = found
    dry = gpu.simulated() and args.dry_run
    if not ok or (gpu.simulated() and not dry):
        res["verdict"] = "not measured"
        res["why"] = found if not ok else "the CUDA simulator is no GPU"
        print(f"GPU batch >= {GOAL:.0e} steps/s: not measured ({res['why']})")
        _write(args.json, res)
        return 0
    print(f"device: {found}")
    sizes = [int(v) for v in args.runs.split(",")]
    threads = [int(v) for v in args.threads.split(",")]

    # agreement with the scalar CPU kernel on a few short runs
    short = _scenarios(8, t_final=2.0)
    packs = [engine.pack(s) for s in short]
    solver = short[0].solver
    t0 = time.perf_counter()
    g = engine.run_kernel(packs, dataclasses.replace(solver, kernel="gpu"))
    res["first_launch_s"] = time.perf_counter() - t0
    c = engine.run_kernel(packs, solver, choice=("scalar", None))
    scale = np.maximum(np.abs(c[0][:, -1]), 1e-12)
    res["gpu_vs_scalar_max_rel_diff_2s"] = float(np.max(np.abs(g[0][:, -1] - c[0][:, -1]) / scale))
    print(
        f"first launch (compile or load) {res['first_launch_s']:.1f} s; end states after 2 s "
        f"within {res['gpu_vs_scalar_max_rel_diff_2s']:.2e} (relative) of the scalar kernel"
    )

    # the CPU reference: the lane kernel on this machine's cores
    cpu = _scenarios(args.cpu_runs)
    cpacks = [engine.pack(s) for s in cpu]
    csolver = cpu[0].with_overrides(["solver.kernel=lanes"]).solver
    engine.run_kernel(cpacks[:16], csolver, save_every=csolver.n_steps)
    cwalls = [
        engine.run_kernel(cpacks, csolver, save_every=csolver.n_steps)[2]
        for _ in range(args.repeat)
    ]
    cpu_rate = len(cpacks) * csolver.n_steps / min(cwalls)
    res["cpu_lanes"] = {"runs": len(cpacks), "walls_s": cwalls, "best_steps_per_s": cpu_rate}
    print(f"CPU lanes ({os.cpu_count()} cores), {len(cpacks)} runs: best {cpu_rate:.3g} steps/s")

    res["gpu"] = []
    best_rate = 0.0
    gs = cpu[0].with_overrides(["solver.kernel=gpu"]).solver
    for n in sizes:
        # the CPU reference's runs repeated (loading 10^5 scenarios would take minutes)
        gp = (cpacks * (n // len(cpacks) + 1))[:n]
        for th in threads:
            os.environ["QUADSMC_GPU_THREADS"] = str(th)
            walls, totals = [], []
            for _ in range(args.repeat):
                t = time.perf_counter()
                _, _, wall = engine.run_kernel(gp, gs, save_every=gs.n_steps)
                totals.append(time.perf_counter() - t)
                walls.append(wall)
            rate = n * gs.n_steps / min(walls)
            best_rate = max(best_rate, rate)
            row = {
                "runs": n,
                "threads_per_block": th,
                "kernel_walls_s": walls,
                "with_transfers_s": totals,
                "best_steps_per_s": rate,
                "median_steps_per_s": n * gs.n_steps / statistics.median(walls),
            }
            res["gpu"].append(row)
            print(
                f"GPU {n} runs, {th} threads/block: kernel "
                + ", ".join(f"{w:.3f}" for w in walls)
                + f" s; best {rate:.3g}, median {row['median_steps_per_s']:.3g} steps/s "
                f"({rate / cpu_rate:.1f} x the CPU lanes)"
            )
    res["best_steps_per_s"] = best_rate
    res["verdict"] = "PASS" if best_rate >= GOAL else "MISS"
    if dry:
        res["verdict"] = "not measured (simulator dry run)"
    res["load_average_after"] = os.getloadavg()
    print(
        f"GPU batch >= {GOAL:.0e} steps/s: {best_rate:.3g} steps/s, reference CPU lanes "
        f"{cpu_rate:.3g} ({best_rate / cpu_rate:.1f} x): {res['verdict']}"
    )
    print(f"load average: before {res['load_average_before']}, after {res['load_average_after']}")
    _write(args.json, res)
    return 0


def _write(path: str, res: dict) -> None:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(p.suffix + ".tmp")
    tmp.write_text(json.dumps(res, indent=2, default=float) + "\n")
    os.replace(tmp, p)
    print(f"wrote {p}")


if __name__ == "__main__":
    sys.exit(main())
