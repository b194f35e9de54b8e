"""Benchmark the compiled RK4 engine against scipy's RK45 on the same right-hand side.

One run measures, on this machine:

* kernel compile time on a cold numba cache (in a subprocess with a private cache
  directory) and the load time from the warm cache (a second subprocess);
* the paper scenario (40 s, dt = 1e-3, 40,000 RK4 steps): median of 5 runs after warm-up;
* scipy RK45 (max_step = dt, the scenario's tolerances) on the same compiled right-hand
  side over ``--scipy-seconds`` (default 2 s), extrapolated linearly to 40 s, since a full
  40 s run takes minutes; the ratio RK4 / RK45 is per simulated second;
* a batch of ``--batch`` randomised paper runs (mass +-20 %, d_z amplitude 10..30 m/s^2),
  only the end state kept: closed-loop RK4 steps per second over all cores, with the scalar
  kernel and with the lane kernel (`quadsmc.sim.lanes`, ``solver.kernel = "lanes"``) in the same
  process, the ratio of the two, and the largest difference of their end states; the best
  of ``--repeat`` timings of each (the machine may be shared: the load average is printed).

* the 10,000-run Monte Carlo study of the paper (``--montecarlo``, mass +-20 %, d_z
  amplitude 10..30, the proposed controller, default step and chunk) end to end through
  `quadsmc.studies.montecarlo.run_study` into a temporary folder: the best of ``--mc-repeat``
  timings, every repeat printed.

Then the targets of the issue "Speed for every study" (`speed_targets`): a table of each
target, its value, a reference measured in the same run and PASS, MISS or "not measured";
``quadsmc compile`` (the install's) into an empty cache and the first run after it; a
paper-realistic Monte Carlo study (``--realistic-mc``); the Monte Carlo study in-process
and on Dask LocalClusters of 1 and 2 workers (``--dask-runs``); the cost of a chunk on a
``dask scheduler`` and ``dask worker`` over TCP, the store's write rate, a worker's memory
and the 1,000,000-run plan made of them (``--cluster-chunks``, `cluster_costs`); the CPU
model, the vector width numba targets and the steal time over the run; ``--json`` keeps
them all (`make bench` writes out/bench.json).

Targets (issue "The paper, end to end", 2 cores): paper run <= 50 ms and >= 30x faster than
scipy; batch >= 5e6 steps/s; (issue "At scale") the 10,000-run study <= 30 s. The script
prints each number, its target and the verdict.

Usage: ``python benchmarks/bench_engine.py [--batch 1000] [--repeat 1] [--scipy-seconds 2]
[--montecarlo 10000] [--mc-repeat 3] [--mc-chunk N]
[--json F]``
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

TARGET_SINGLE_S = 0.050
TARGET_SCIPY_RATIO = 30.0
TARGET_BATCH_STEPS = 5e6


#: The step every benchmark pins (the targets' 40,000-step paper run).
BENCH_STEP = ["solver.dt=1e-3", "solver.save_every=2"]


def _compile_probe() -> float:
    import quadsmc

    t0 = time.perf_counter()
    quadsmc.simulate(
        quadsmc.load_scenario("paper", [*BENCH_STEP, "solver.t_final=0.002", "solver.save_every=1"])
    )
    return time.perf_counter() - t0


def _compile_probe_lanes() -> float:
    """Compile (or load) the lane kernel of the paper's option set alone (no scalar kernel,
    no observe)."""
    import quadsmc
    from quadsmc.sim import engine

    scen = quadsmc.load_scenario(
        "paper", [*BENCH_STEP, "solver.t_final=0.002", "solver.kernel=lanes"]
    )
    packs = [engine.pack(scen)] * 8
    t0 = time.perf_counter()
    engine.run_kernel(packs, scen.solver)
    return time.perf_counter() - t0


def _install_compile(cache_dir: str) -> float:
    """``quadsmc compile`` (what ``make install`` ends with) into an empty cache: wall, s."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    exe = os.path.join(os.path.dirname(sys.executable), "quadsmc")
    t0 = time.perf_counter()
    subprocess.run([exe, "compile", "-q"], env=env, check=True, capture_output=True)
    return time.perf_counter() - t0


def _subprocess_compile(cache_dir: str, probe: str = "_compile_probe") -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    here = os.path.dirname(__file__)
    code = f"import sys; sys.path.insert(0, {here!r}); import bench_engine as b; print(b.{probe}())"
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    return float(out.stdout.strip().splitlines()[-1])


def machine_info() -> dict:
    """CPU model (with its family and model numbers: a virtual machine may name only the
    vendor, and AMD's family 23 models below 0x30, Zen and Zen+, execute every 256-bit
    instruction as two 128-bit halves), the vector width numba's LLVM targets on it, the
    core count."""
    model, ident = "unknown", {}
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                key, _, value = line.partition(":")
                key = key.strip()
                if key in ("model name", "cpu family", "model") and key not in ident:
                    ident[key] = value.strip()
                if not line.strip():
                    break  # the first processor's entry is enough
        model = ident.get("model name", model)
        if "cpu family" in ident:
            model += f" (family {ident['cpu family']}, model {ident.get('model', '?')})"
    except OSError:
        pass
    try:
        import llvmlite.binding as llvm

        features = llvm.get_host_cpu_features()
        width = 512 if features.get("avx512f") else 256 if features.get("avx2") else 128
    except Exception:  # noqa: BLE001 - an old llvmlite: report it unknown
        width = 0
    return {
        "cpu_model": model,
        "vector_bits": width,
        "doubles_per_vector": width // 64,
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
    }


def cpu_times() -> list[int]:
    """The aggregate jiffies of /proc/stat's ``cpu`` line (user ... steal), or []."""
    try:
        with open("/proc/stat") as fh:
            return [int(v) for v in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return []


def steal_percent(before: list[int], after: list[int]) -> float:
    """Time stolen by the hypervisor between two `cpu_times`, % of all CPU time."""
    if len(before) < 8 or len(after) < 8:
        return float("nan")
    d = [b - a for a, b in zip(before, after)]
    return 100.0 * d[7] / max(1, sum(d))


def batch_throughput(scenarios, kernel: str, repeat: int = 1) -> tuple[float, str]:
    """(RK4 steps per second, the kernel that ran) of one batch of scenarios, end states
    only, the best of ``repeat`` timings (the first call compiles or loads)."""
    from quadsmc.sim import engine

    packs = [engine.pack(s) for s in scenarios]
    solver = scenarios[0].with_overrides([f"solver.kernel={kernel}"]).solver
    ran = engine.choose_kernel(packs, solver)[0]
    engine.run_kernel(packs[:2], solver, save_every=solver.n_steps)  # warm-up
    best = math.inf
    for _ in range(max(1, repeat)):
        _, _, wall = engine.run_kernel(packs, solver, save_every=solver.n_steps)
        best = min(best, wall)
    return len(packs) * solver.n_steps / best, ran


def speed_targets(res: dict, args) -> list[tuple]:
    """The targets of the issue "Speed for every study", measured in this run: rows of
    (target, measured, reference measured in the same run, verdict: PASS, MISS or "not
    measured")."""
    import quadsmc
    from quadsmc import CONTROLLERS
    from quadsmc.studies.comparison import shipped_gains
    from quadsmc.studies.tuning import load_gains

    avx512 = res["machine"]["vector_bits"] >= 512
    batch_goal = 3e7 if avx512 else 1.5e7
    rows = []
    lanes, scalar = res["batch_steps_per_s"], res["batch_scalar_steps_per_s"]
    rows.append(
        (
            f"paper batch >= {batch_goal:.1e} RK4 steps/s (2 cores; half on AVX2)",
            f"{lanes:.3g} steps/s (lanes)",
            f"scalar kernel {scalar:.3g} steps/s ({lanes / scalar:.2f} x)",
            "PASS" if lanes >= batch_goal else "MISS",
        )
    )
    real = quadsmc.load_scenario("paper-realistic")
    n = args.realistic_batch
    rate, ran = batch_throughput([real.with_overrides([f"seed={k}"]) for k in range(n)], "auto")
    res["realistic_batch_steps_per_s"], res["realistic_batch_kernel"] = rate, ran
    real_goal = 1e7 if avx512 else 5e6
    rows.append(
        (
            f"paper-realistic batch >= {real_goal:.0e} steps/s (half on AVX2)",
            f"{rate:.3g} steps/s ({ran} kernel, {n} runs)",
            f"paper batch {lanes:.3g} steps/s ({rate / lanes:.2f} x)",
            "PASS" if rate >= real_goal else "MISS",
        )
    )
    # the batch targets are for AVX-512, half of them on AVX2-only machines
    base_goal = 5.0 if avx512 else 2.5
    paper = quadsmc.load_scenario("paper", BENCH_STEP)
    overrides = batch_overrides(args.baseline_batch)
    res["baselines"] = {}
    for name in CONTROLLERS:
        if name == "asotbsmc":
            continue
        # the shipped gains, as `quadsmc compare` flies them
        try:
            table = load_gains(shipped_gains(name))
        except (FileNotFoundError, KeyError, ValueError):
            table = {"kind": name}
        base = paper.with_controller(table)
        runs = [base.with_overrides(o) for o in overrides]
        auto, ran = batch_throughput(runs, "auto", repeat=3)  # best of 3 (a few s in all)
        ref, _ = batch_throughput(runs, "scalar", repeat=3)
        res["baselines"][name] = {"auto_steps_per_s": auto, "kernel": ran, "scalar": ref}
        rows.append(
            (
                f"{name} batch >= {base_goal:g} x its scalar kernel (5 x; half on AVX2)",
                f"{auto:.3g} steps/s ({ran} kernel)",
                f"scalar kernel {ref:.3g} steps/s ({auto / ref:.2f} x)",
                "PASS" if auto >= base_goal * ref else "MISS",
            )
        )
    single = res["paper_rk4_s"]
    rows.append(
        (
            "single paper run (40,000 steps) <= 10 ms",
            f"{single * 1e3:.1f} ms",
            f"the paper batch's per-run time {res['paper_steps'] / lanes * 1e3:.2f} ms",
            "PASS" if single <= 0.010 else "MISS",
        )
    )
    if "compile_cold_s" in res:
        rows.append(
            (
                "first run's compile (cold cache) <= 10 s",
                f"{res['compile_cold_s']:.1f} s",
                f"the lane kernel alone {res['compile_cold_lanes_s']:.1f} s",
                "PASS" if res["compile_cold_s"] <= 10.0 else "MISS",
            )
        )
        if "install_compile_s" in res:
            after = res["first_run_after_install_s"]
            rows.append(
                (
                    "first run after the install's `quadsmc compile` <= 10 s compiling",
                    f"{after:.2f} s in all (a load: the warm cache's {res['load_cached_s']:.2f} s)",
                    f"the install's compile {res['install_compile_s']:.0f} s, once per version",
                    "PASS" if after <= 10.0 else "MISS",
                )
            )
        rows.append(
            (
                "first run's load (warm cache) <= 0.5 s",
                f"{res['load_cached_s']:.2f} s",
                f"the paper run itself {single:.3f} s",
                "PASS" if res["load_cached_s"] <= 0.5 else "MISS",
            )
        )
    if args.montecarlo == 10000:
        wall = res["montecarlo_wall_s"]
        rows.append(
            (
                "Monte Carlo 10,000 paper runs <= 12 s",
                f"{wall:.1f} s (best of {len(res['montecarlo_repeats_wall_s'])})",
                f"the paper batch alone {10000 * res['paper_steps'] / lanes:.1f} s",
                "PASS" if wall <= 12.0 else "MISS",
            )
        )
    else:
        rows.append(("Monte Carlo 10,000 paper runs <= 12 s", "-", "-", "not measured"))
    if "realistic_mc" not in res:
        rows.append(
            (
                "Monte Carlo 10,000 paper-realistic runs <= 60 s",
                "-",
                f"its batch at {rate:.3g} steps/s would take "
                f"{10000 * real.solver.n_steps / rate:.0f} s without the study",
                "not measured",
            )
        )
    if "realistic_mc" in res:
        r = res["realistic_mc"]
        at_rate = 10000 * r["wall_s"] / r["runs"]
        rows.append(
            (
                "Monte Carlo 10,000 paper-realistic runs <= 60 s",
                f"{r['runs']} runs in {r['wall_s']:.1f} s ({r['runs'] / r['wall_s']:.1f} runs/s; "
                f"10,000 at that rate: {at_rate:.0f} s)",
                f"its batch at {rate:.3g} steps/s: "
                f"{10000 * real.solver.n_steps / rate:.0f} s for 10,000 without the study",
                "PASS" if at_rate <= 60.0 else "MISS",
            )
        )
    if "cluster" in res:
        from cluster_costs import describe, plan

        c = res["cluster"]
        p = res["cluster_plan"] = plan(c)
        rows.append(
            (
                "Dask per-chunk cost, dask scheduler + dask worker over TCP",
                f"{c['dask_per_chunk_s'] * 1e3:.1f} ms per chunk of one 50-step run (CPU: "
                f"client {c['client_cpu_per_chunk_s'] * 1e3:.1f}, scheduler "
                f"{c['scheduler_cpu_per_chunk_s'] * 1e3:.1f}, worker "
                f"{c['worker_cpu_per_chunk_s'] * 1e3:.1f} ms)",
                f"in-process {c['in_process_per_chunk_s'] * 1e3:.1f} ms per chunk; a 128-run "
                f"chunk of 40 s runs {c['dask_chunk128_s']:.2f} s on the worker",
                "measured",
            )
        )
        rows.append(
            (
                "store write rate (the client)",
                f"{c['write_chunk128_s'] * 1e3:.1f} ms per 128-run chunk, "
                f"{c['store_bytes_per_run']:.0f} B per run",
                f"one run's chunk {c['write_chunk1_s'] * 1e3:.1f} ms",
                "measured",
            )
        )
        rows.append(
            (
                f"plan: 1,000,000 paper runs on {p['nodes']} nodes x {p['cores_per_node']} cores",
                f"{p['wall_s'] / 60:.1f} min ({p['bound']} bound), "
                f"{p['memory_per_node_gb']:.1f} GB per node, store {p['store_gb']:.2f} GB",
                f"model of docs/cluster.md on this run's costs: {p['core_hours']:.1f} "
                f"core-hours; the client keeps up with {p['workers_client_keeps_up_with']} "
                "workers",
                "measured",
            )
        )
        res["cluster_lines"] = describe(c, p)
    if "dask" in res:
        d = res["dask"]
        base = d["in_process_wall_s"]
        for n in (1, 2):
            wall = d[f"local_cluster_{n}_wall_s"]
            rows.append(
                (
                    f"Dask LocalCluster of {n} worker{'s' * (n > 1)}, {d['runs']} paper runs",
                    f"{wall:.1f} s, {d['runs'] / wall:.0f} runs/s",
                    f"in-process (2 chunk threads) {base:.1f} s ({base / wall:.2f} x)",
                    "measured",
                )
            )
    else:
        rows.append(("Dask LocalCluster, 1 and 2 workers", "-", "-", "not measured"))
    rows.append(gpu_row())
    return rows


def gpu_row() -> tuple:
    """The GPU target's row: measured by ``make bench-gpu`` (`bench_gpu.py`, its own
    interpreter with numba-cuda), read from out/bench-gpu.json when it ran on this commit,
    else "not measured"."""
    from quadsmc.sim import gpu

    goal = "GPU batch >= 1e9 steps/s (one H100)"
    path = os.path.join("out", "bench-gpu.json")
    try:
        with open(path) as fh:
            got = json.load(fh)
    except (OSError, ValueError):
        got = {}
    from bench_gpu import measured_commit

    if got.get("verdict") in ("PASS", "MISS") and got.get("commit") == measured_commit():
        ref = got["cpu_lanes"]["best_steps_per_s"]
        return (
            goal,
            f"{got['best_steps_per_s']:.3g} steps/s on {got['device']}",
            f"CPU lanes on its host {ref:.3g} steps/s",
            got["verdict"],
        )
    ok, found = gpu.availability()
    why = "make bench-gpu measures it" if ok else f"no GPU here: {found}"
    return goal, "-", why, "not measured"


def dask_scaling(paper, runs: int) -> dict:
    """The same Monte Carlo study (``runs`` paper runs, mass +-20 %, d_z amplitude 10..30)
    in this process, then on a Dask ``LocalCluster`` of 1 and of 2 worker processes (one
    thread each), each after a warm-up study on the same cluster (its workers load the
    compiled kernels once): the wall time of each, s."""
    from distributed import Client, LocalCluster

    from quadsmc.studies.montecarlo import Study, parse_vary, run_study

    varies = (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30"))
    study = Study(paper, varies, runs, ("asotbsmc",), seed=0)
    warm = Study(paper, varies, 64, ("asotbsmc",), seed=1, chunk=16)
    out = {"runs": runs, "chunk": study.chunk}
    with tempfile.TemporaryDirectory() as d:
        run_study(warm, os.path.join(d, "warm"), progress=False)
        t0 = time.perf_counter()
        run_study(study, os.path.join(d, "in-process"), progress=False)
        out["in_process_wall_s"] = time.perf_counter() - t0
        for n in (1, 2):
            cluster = LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
            )
            with cluster, Client(cluster) as client:
                run_study(warm, os.path.join(d, f"warm-{n}"), progress=False, client=client)
                t0 = time.perf_counter()
                run_study(study, os.path.join(d, f"cluster-{n}"), progress=False, client=client)
                out[f"local_cluster_{n}_wall_s"] = time.perf_counter() - t0
    return out


def realistic_study(runs: int) -> dict:
    """A Monte Carlo study of ``runs`` paper-realistic runs (mass +-20 %, d_z amplitude
    10..30), end to end in this process after a warm-up study: wall time, s."""
    import quadsmc
    from quadsmc.studies.montecarlo import Study, parse_vary, run_study

    real = quadsmc.load_scenario("paper-realistic")
    varies = (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30"))
    study = Study(real, varies, runs, ("asotbsmc",), seed=0)
    with tempfile.TemporaryDirectory() as d:
        short = real.with_overrides(["solver.t_final=1.0", "report.metrics_window=[0.0, 1.0]"])
        run_study(Study(short, varies, 2, ("asotbsmc",), seed=1, chunk=1), d + "/w", progress=False)
        t0 = time.perf_counter()
        run_study(study, os.path.join(d, "study"), progress=False)
        wall = time.perf_counter() - t0
    return {"runs": runs, "chunk": study.chunk, "wall_s": wall}


def batch_overrides(n, seed=1):
    """Overrides of the randomised batch: mass +-20 %, d_z amplitude in [10, 30] m/s^2."""
    rng = np.random.default_rng(seed)
    masses = 0.65 * (1.0 + 0.2 * (2.0 * rng.random(n) - 1.0))
    amps = 10.0 + 20.0 * rng.random(n)
    return [
        [f"plant.mass={m!r}", f"disturbance.3.amplitude={a!r}"]
        for m, a in zip(masses.tolist(), amps.tolist())
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="time each kernel's batch this many times, keep the best",
    )
    ap.add_argument("--scipy-seconds", type=float, default=2.0)
    ap.add_argument(
        "--skip-compile", action="store_true", help="do not measure the cold-cache compile time"
    )
    ap.add_argument("--json", help="also write the numbers to this file")
    ap.add_argument(
        "--realistic-batch", type=int, default=32, metavar="N", help="paper-realistic runs timed"
    )
    ap.add_argument(
        "--baseline-batch", type=int, default=64, metavar="N", help="runs per baseline batch"
    )
    ap.add_argument(
        "--dask-runs",
        type=int,
        default=2000,
        metavar="N",
        help="paper runs of the study timed in-process and on LocalClusters of 1 and 2 "
        "workers (0 skips it)",
    )
    ap.add_argument(
        "--realistic-mc",
        type=int,
        default=64,
        metavar="N",
        help="paper-realistic runs of a Monte Carlo study timed end to end (0 skips it)",
    )
    ap.add_argument(
        "--cluster-chunks",
        type=int,
        default=200,
        metavar="N",
        help="chunks of the per-chunk cost study on a dask scheduler and worker over TCP "
        "(benchmarks/cluster_costs.py; 0 skips it)",
    )
    ap.add_argument(
        "--montecarlo",
        type=int,
        default=10000,
        metavar="N",
        help="runs of the Monte Carlo study timed end to end (0 skips it; the "
        "target is for 10,000)",
    )
    ap.add_argument(
        "--mc-chunk",
        type=int,
        default=None,
        metavar="RUNS",
        help="runs per chunk of the Monte Carlo study (default: the study's, 128 on the fast path)",
    )
    ap.add_argument(
        "--mc-repeat",
        type=int,
        default=3,
        metavar="K",
        help="time the Monte Carlo study K times, keep the best (default 3: a "
        "shared machine's speed moves by 20 %% from minute to minute)",
    )
    args = ap.parse_args(argv)

    import quadsmc
    from quadsmc.sim import engine

    res = {"machine": machine_info()}
    ticks = cpu_times()
    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as cache:
            res["compile_cold_s"] = _subprocess_compile(cache)
            res["load_cached_s"] = _subprocess_compile(cache)
        with tempfile.TemporaryDirectory() as cache:
            res["compile_cold_lanes_s"] = _subprocess_compile(cache, "_compile_probe_lanes")
        # the install's compile, then the first run in a process of its own
        with tempfile.TemporaryDirectory() as cache:
            res["install_compile_s"] = _install_compile(cache)
            res["first_run_after_install_s"] = _subprocess_compile(cache)

    # The targets were set for the paper's 40 s at dt = 1 ms (40,000 steps); the paper
    # scenario itself now runs at 0.25 ms (its headline numbers within 2 % of dt -> 0), so
    # the step is pinned here to keep the numbers comparable across rounds.
    paper = quadsmc.load_scenario("paper", BENCH_STEP)
    quadsmc.simulate(paper)  # warm-up (compiles or loads in this process)
    packs = [engine.pack(paper)]
    walls = []
    for _ in range(5):
        _, _, wall = engine.run_kernel(packs, paper.solver)
        walls.append(wall)
    single = float(np.median(walls))
    res["paper_rk4_s"] = single
    res["paper_steps"] = paper.solver.n_steps

    short = paper.with_overrides([f"solver.t_final={args.scipy_seconds!r}"])
    t0 = time.perf_counter()
    ref = quadsmc.simulate(short, method="RK45")
    scipy_wall = time.perf_counter() - t0
    per_second = scipy_wall / args.scipy_seconds
    res["scipy_rk45_s_measured"] = scipy_wall
    res["scipy_rk45_horizon_s"] = args.scipy_seconds
    res["scipy_rk45_nfev"] = ref.provenance.get("nfev")
    res["scipy_rk45_s_per_40s_extrapolated"] = per_second * 40.0
    res["ratio_scipy_over_rk4"] = (
        per_second * (paper.solver.t_final - paper.solver.t_start) / single
    )

    scen = [paper.with_overrides(o) for o in batch_overrides(args.batch)]
    bpacks = [engine.pack(s) for s in scen]
    steps = args.batch * paper.solver.n_steps
    res["load_average_before"] = os.getloadavg()
    ends, walls = {}, {}
    for _ in range(max(1, args.repeat)):
        for which in ("scalar", "lanes"):
            solver = paper.with_overrides([f"solver.kernel={which}"]).solver
            assert engine.choose_kernel(bpacks, solver)[0] == which
            saved, info, wall = engine.run_kernel(bpacks, solver, save_every=solver.n_steps)
            walls[which] = min(wall, walls.get(which, np.inf))
            ends[which] = (saved[:, -1], info)
    res["load_average_after"] = os.getloadavg()
    info = ends["lanes"][1]
    res["batch_runs"] = args.batch
    res["batch_wall_s"] = walls["lanes"]
    res["batch_steps_per_s"] = steps / walls["lanes"]
    res["batch_scalar_wall_s"] = walls["scalar"]
    res["batch_scalar_steps_per_s"] = steps / walls["scalar"]
    res["batch_ratio_lanes_over_scalar"] = walls["scalar"] / walls["lanes"]
    res["batch_diverged"] = int(np.sum(info[:, 0] != 0))
    a, b = ends["lanes"][0], ends["scalar"][0]
    big = np.abs(b) > 1e-6
    res["batch_end_state_max_rel_diff"] = float(np.max(np.abs(a - b)[big] / np.abs(b)[big]))
    res["batch_info_equal"] = bool(
        np.array_equal(ends["lanes"][1], ends["scalar"][1], equal_nan=True)
    )

    if args.montecarlo:
        from quadsmc.studies import mc_fast as mcfast
        from quadsmc.studies import montecarlo
        from quadsmc.studies.montecarlo import Study, parse_vary, run_study

        varies = (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30"))
        study = Study(paper, varies, args.montecarlo, ("asotbsmc",), seed=0, chunk=args.mc_chunk)
        res["montecarlo_fast_path"] = mcfast.plan_for(study, "asotbsmc") is not None
        with tempfile.TemporaryDirectory() as d:
            # compiles (or loads) the record-mode kernel and the metrics once, both the
            # parallel and the serial twins (two chunks per thread: run in threads)
            n_warm = 32 * max(1, montecarlo._chunk_threads(study))
            run_study(
                Study(paper, varies, n_warm, ("asotbsmc",), seed=1, chunk=16),
                os.path.join(d, "warm-up"),
                progress=False,
            )
            run_study(
                Study(paper, varies, 16, ("asotbsmc",), seed=1, chunk=16),
                os.path.join(d, "warm-up-1"),
                progress=False,
            )
            best = (math.inf, math.inf)
            walls_mc = []
            for k in range(max(1, args.mc_repeat)):
                c0 = os.times()
                t0 = time.perf_counter()
                run_study(study, os.path.join(d, f"study-{k}"), progress=False)
                wall = time.perf_counter() - t0
                c1 = os.times()
                best = min(best, (wall, c1.user - c0.user + c1.system - c0.system))
                walls_mc.append(wall)
        res["montecarlo_runs"] = args.montecarlo
        res["montecarlo_chunk"] = study.chunk
        res["montecarlo_chunk_threads"] = montecarlo._chunk_threads(study)
        res["montecarlo_repeats_wall_s"] = walls_mc
        res["montecarlo_wall_s"], res["montecarlo_cpu_s"] = best
        res["montecarlo_runs_per_s"] = args.montecarlo / best[0]
        res["montecarlo_steps_per_s"] = args.montecarlo * paper.solver.n_steps / best[0]

    if args.realistic_mc:
        res["realistic_mc"] = realistic_study(args.realistic_mc)
    if args.dask_runs:
        res["dask"] = dask_scaling(paper, args.dask_runs)
    if args.cluster_chunks:
        from cluster_costs import cluster_costs

        res["cluster"] = cluster_costs(args.cluster_chunks)
    targets = speed_targets(res, args)
    res["steal_percent"] = steal_percent(ticks, cpu_times())
    res["targets"] = [dict(zip(("target", "measured", "reference", "verdict"), r)) for r in targets]
    verdict = {
        "paper run <= 50 ms": single <= TARGET_SINGLE_S,
        "paper run >= 30x scipy RK45": res["ratio_scipy_over_rk4"] >= TARGET_SCIPY_RATIO,
        "batch >= 5e6 steps/s (lane kernel)": res["batch_steps_per_s"] >= TARGET_BATCH_STEPS,
    }
    if args.montecarlo == 10000:
        verdict["Monte Carlo 10,000 runs <= 30 s"] = res["montecarlo_wall_s"] <= 30.0
    res["verdict"] = verdict
    m = res["machine"]
    print(
        f"quadsmc {quadsmc.__version__} on {m['cpus']} cores of {m['cpu_model']}; vectors of "
        f"{m['vector_bits']} bits ({m['doubles_per_vector']} doubles) for the lane kernel; "
        f"steal time {res['steal_percent']:.1f} % over the benchmark"
    )
    if "compile_cold_s" in res:
        print(
            f"compile (cold cache)            {res['compile_cold_s']:8.2f} s;"
            f" load (cached) {res['load_cached_s']:.2f} s;"
            f" lane kernel alone {res['compile_cold_lanes_s']:.2f} s"
        )
    print(
        f"paper run, {paper.solver.n_steps} RK4 steps    {single * 1e3:8.1f} ms   "
        f"(target <= {TARGET_SINGLE_S * 1e3:.0f} ms)"
    )
    print(
        f"scipy RK45 over {args.scipy_seconds:g} s             {scipy_wall:8.2f} s   "
        f"-> {res['scipy_rk45_s_per_40s_extrapolated']:.0f} s per 40 s (extrapolated)"
    )
    print(
        f"ratio scipy / RK4                {res['ratio_scipy_over_rk4']:8.0f} x   "
        f"(target >= {TARGET_SCIPY_RATIO:.0f} x)"
    )
    print(
        f"batch {args.batch} runs x 40 s, scalar    {walls['scalar']:8.2f} s   "
        f"{res['batch_scalar_steps_per_s'] / 1e6:.2f}e6 steps/s"
    )
    print(
        f"batch {args.batch} runs x 40 s, lanes     {walls['lanes']:8.2f} s   "
        f"{res['batch_steps_per_s'] / 1e6:.2f}e6 steps/s (target >= "
        f"{TARGET_BATCH_STEPS / 1e6:.0f}e6); {res['batch_diverged']} diverged"
    )
    print(
        f"ratio lanes / scalar             {res['batch_ratio_lanes_over_scalar']:8.2f} x   "
        f"end states differ by <= {res['batch_end_state_max_rel_diff']:.1e} (relative); "
        f"status equal: {res['batch_info_equal']}"
    )
    print(
        "load average before / after the batches: "
        + " / ".join(
            ", ".join(f"{v:.2f}" for v in res[k])
            for k in ("load_average_before", "load_average_after")
        )
    )
    if args.montecarlo:
        print(
            f"Monte Carlo study, {args.montecarlo} runs {res['montecarlo_wall_s']:8.2f} s   "
            f"{res['montecarlo_runs_per_s']:.0f} runs/s, "
            f"{res['montecarlo_steps_per_s'] / 1e6:.1f}e6 steps/s end to end (sampling, "
            f"simulation, metrics, Parquet; chunks of {res['montecarlo_chunk']}; CPU "
            f"{res['montecarlo_cpu_s']:.1f} s; fast path: {res['montecarlo_fast_path']}, "
            f"{res['montecarlo_chunk_threads']} chunk threads; every repeat: "
            + ", ".join(f"{w:.1f}" for w in res["montecarlo_repeats_wall_s"])
            + " s); 10,000 runs in <= 30 s needs 333 runs/s"
        )
    for k, ok in verdict.items():
        print(f"  {'PASS' if ok else 'MISS'}  {k}")
    print("\nSpeed for every study: each target, measured, against a reference of this run")
    print("| target | measured | reference (same run) | verdict |\n|---|---|---|---|")
    for row in targets:
        print("| " + " | ".join(row) + " |")
    for line in res.get("cluster_lines", ()):
        print(line)
    print(f"load average at the end: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
