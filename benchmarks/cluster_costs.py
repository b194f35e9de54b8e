"""What a study costs beside its simulations on a Dask cluster, measured on this machine:
a ``dask scheduler`` and a ``dask worker`` started by their own commands (TCP between
separate processes, as between machines; docs/cluster.md), then

* the cost of a chunk beside its runs: a study of ``chunks`` chunks of one 50-step run each
  (its simulation negligible), on that worker and in this process, wall time per chunk;
* the store's write rate: one 128-run chunk of the paper study (40 s runs) written by
  `quadsmc.studies.montecarlo.store` (Parquet and its SHA-256), time and size per run;
* a worker's memory: its peak resident size after running that 128-run chunk on its one
  thread;
* what one 40 s paper run costs a core on the fast path (that chunk's wall time on the
  worker's one thread, divided by its runs).

`plan` turns these into the throughput model of docs/cluster.md and a 1,000,000-run study
planned on N nodes. ``python benchmarks/cluster_costs.py [--chunks 200] [--nodes 10
--cores 32]`` prints both; `bench_engine` (``make bench``) runs it with its own rows.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BENCH_STEP = ["solver.dt=1e-3", "solver.save_every=2"]
TINY = ["solver.t_final=0.05", "report.metrics_window=[0.0, 0.05]"]


def _dask_command() -> list[str]:
    exe = Path(sys.executable).parent / "dask"
    if not exe.exists():
        found = shutil.which("dask")
        if found is None:
            raise FileNotFoundError("the dask command is not installed")
        exe = Path(found)
    return [str(exe)]


def _wait_for(path: Path, seconds: float) -> None:
    deadline = time.time() + seconds
    while not path.exists():
        if time.time() > deadline:
            raise TimeoutError(f"{path} was not written in {seconds:.0f} s")
        time.sleep(0.1)


def _cpu_s(pid: int) -> float:
    """CPU time (user + system, s) of process ``pid`` and its children (``dask worker``
    runs its worker under a nanny process)."""
    import psutil

    proc = psutil.Process(pid)
    total = 0.0
    for p in [proc, *proc.children(recursive=True)]:
        t = p.cpu_times()
        total += t.user + t.system
    return total


def _own_cpu_s() -> float:
    t = os.times()
    return t.user + t.system


def cluster_costs(chunks: int = 200) -> dict:
    """Measure the costs above (module docstring); every number in the returned dict is
    a measurement of this run."""
    from distributed import Client

    import quadsmc
    from quadsmc.studies.montecarlo import Study, parse_vary, run_study, store

    varies = (parse_vary("plant.mass=±20%"), parse_vary("disturbance.3.amplitude=10..30"))
    paper = quadsmc.load_scenario("paper", BENCH_STEP)
    tiny = quadsmc.load_scenario("paper", BENCH_STEP + TINY)
    out: dict = {"chunks": chunks}
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        sched = d / "scheduler.json"
        log = open(d / "dask.log", "w")  # noqa: SIM115 - closed below
        procs = []

        def start(*argv):  # a dask command of the recipe, in its own process group
            procs.append(
                subprocess.Popen(
                    [*_dask_command(), *argv, "--scheduler-file", str(sched), "--no-dashboard"],
                    stdout=log,
                    stderr=subprocess.STDOUT,
                    start_new_session=True,
                )
            )

        try:
            t0 = time.perf_counter()
            start("scheduler", "--port", "0")
            _wait_for(sched, 60)
            start("worker", "--nthreads", "1")
            with Client(scheduler_file=str(sched), timeout=30) as client:
                client.wait_for_workers(1, timeout=120)
                out["cluster_start_s"] = time.perf_counter() - t0
                # the worker loads the kernels (compiled at install) and the metrics
                t0 = time.perf_counter()
                run_study(
                    Study(tiny, varies, 2, ("asotbsmc",), seed=1, chunk=1),
                    d / "w0",
                    progress=False,
                    client=client,
                )
                out["worker_first_chunk_s"] = time.perf_counter() - t0
                study = Study(tiny, varies, chunks, ("asotbsmc",), seed=0, chunk=1)
                cpu0 = [_cpu_s(p.pid) for p in procs] + [_own_cpu_s()]
                t0 = time.perf_counter()
                run_study(study, d / "tiny-dask", progress=False, client=client)
                out["dask_per_chunk_s"] = (time.perf_counter() - t0) / chunks
                cpu1 = [_cpu_s(p.pid) for p in procs] + [_own_cpu_s()]
                busy = [(b - a) / chunks for a, b in zip(cpu0, cpu1)]
                out["scheduler_cpu_per_chunk_s"] = busy[0]
                out["worker_cpu_per_chunk_s"] = busy[1]
                out["client_cpu_per_chunk_s"] = busy[2]
                big = Study(paper, varies, 128, ("asotbsmc",), seed=0, chunk=128)
                t0 = time.perf_counter()
                run_study(big, d / "big-dask", progress=False, client=client)
                out["dask_chunk128_s"] = time.perf_counter() - t0
                # (a function of this file would not unpickle on the worker: not a module)
                usage = client.run(resource.getrusage, resource.RUSAGE_SELF).values()
                out["worker_peak_rss_mb"] = max(u.ru_maxrss for u in usage) / 1024.0
        finally:
            for p in procs[::-1]:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=30)
            log.close()
        run_study(Study(tiny, varies, 2, ("asotbsmc",), seed=1, chunk=1), d / "h0", progress=False)
        t0 = time.perf_counter()
        run_study(study, d / "tiny-here", progress=False)
        out["in_process_per_chunk_s"] = (time.perf_counter() - t0) / chunks
        # the client's part of a chunk: its file written again from its own columns
        path = next((d / "big-dask" / "runs" / "asotbsmc").glob("chunk-*.parquet"))
        import pyarrow.parquet as pq

        columns = pq.read_table(path).to_pydict()
        walls = []
        for k in range(5):
            t0 = time.perf_counter()
            store._write_parquet(d / f"again-{k}.parquet", columns)
            walls.append(time.perf_counter() - t0)
        out["write_chunk128_s"] = min(walls)
        one = pq.read_table(next((d / "tiny-here" / "runs" / "asotbsmc").glob("*.parquet")))
        one = one.to_pydict()
        walls1 = []
        for k in range(5):
            t0 = time.perf_counter()
            store._write_parquet(d / f"one-{k}.parquet", one)
            walls1.append(time.perf_counter() - t0)
        out["write_chunk1_s"] = min(walls1)
        out["write_chunk128_repeats_s"] = walls
        out["store_bytes_per_run"] = path.stat().st_size / 128
        out["store_columns"] = len(columns)
    out["run_core_s"] = out["dask_chunk128_s"] / 128
    return out


def plan(
    costs: dict,
    runs: int = 1_000_000,
    nodes: int = 10,
    cores: int = 32,
    chunk: int = 128,
    run_core_s: float | None = None,
) -> dict:
    """The throughput model of docs/cluster.md applied to ``runs`` paper runs on ``nodes``
    machines of ``cores`` cores (one single-thread worker per core), from measured
    ``costs``: every entry is arithmetic on them, labelled as such by docs/cluster.md."""
    t_run = run_core_s if run_core_s is not None else costs["run_core_s"]
    n_chunks = -(-runs // chunk)
    workers = nodes * cores
    # The client and the scheduler handle every chunk one after another: what each spends
    # per chunk of one run was measured (CPU), plus, for the client, writing a chunk of
    # ``chunk`` runs instead of one (the write measured at 1 and 128 runs, linear between).
    w1, w128 = costs["write_chunk1_s"], costs["write_chunk128_s"]
    write = w1 + (w128 - w1) * (chunk - 1) / 127
    per_chunk_client = costs["client_cpu_per_chunk_s"] - w1 + write
    serial = max(per_chunk_client, costs["scheduler_cpu_per_chunk_s"])
    client = n_chunks * serial
    # the workers: the runs, plus each chunk's own set-up (the tiny chunk's worker CPU)
    compute = (runs * t_run + n_chunks * costs["worker_cpu_per_chunk_s"]) / workers
    return {
        "runs": runs,
        "nodes": nodes,
        "cores_per_node": cores,
        "chunk": chunk,
        "chunks": n_chunks,
        "run_core_s": t_run,
        "core_hours": runs * t_run / 3600.0,
        "compute_s": compute,
        "client_s": client,
        "wall_s": max(compute, client) + costs["worker_first_chunk_s"],
        "bound": "compute" if compute >= client else "client",
        "client_per_chunk_s": per_chunk_client,
        "workers_client_keeps_up_with": int(
            (chunk * t_run + costs["worker_cpu_per_chunk_s"]) / serial
        ),
        "memory_per_node_gb": cores * costs["worker_peak_rss_mb"] / 1024.0,
        "store_gb": runs * costs["store_bytes_per_run"] / 1e9,
    }


def describe(costs: dict, p: dict) -> list[str]:
    """Lines that say the measured costs and the plan, each from its numbers."""
    return [
        f"cluster (dask scheduler + 1 worker of 1 thread over TCP) up in "
        f"{costs['cluster_start_s']:.1f} s; the worker's first chunk "
        f"{costs['worker_first_chunk_s']:.1f} s",
        f"a chunk beside its runs ({costs['chunks']} chunks of one 50-step run): "
        f"{costs['dask_per_chunk_s'] * 1e3:.1f} ms wall on the worker (CPU: client "
        f"{costs['client_cpu_per_chunk_s'] * 1e3:.1f} ms, scheduler "
        f"{costs['scheduler_cpu_per_chunk_s'] * 1e3:.1f} ms, worker "
        f"{costs['worker_cpu_per_chunk_s'] * 1e3:.1f} ms), "
        f"{costs['in_process_per_chunk_s'] * 1e3:.1f} ms wall in this process",
        f"a 128-run chunk of 40 s paper runs on the worker's thread: "
        f"{costs['dask_chunk128_s']:.2f} s "
        f"({costs['run_core_s'] * 1e3:.1f} ms per run and core); the worker's peak memory "
        f"{costs['worker_peak_rss_mb']:.0f} MB",
        f"the store: a 128-run chunk written in {costs['write_chunk128_s'] * 1e3:.1f} ms "
        "(best of 5: "
        + ", ".join(f"{w * 1e3:.1f}" for w in costs["write_chunk128_repeats_s"])
        + f" ms; one run: {costs['write_chunk1_s'] * 1e3:.1f} ms), "
        f"{costs['store_bytes_per_run']:.0f} bytes per run ({costs['store_columns']} columns)",
        f"plan: {p['runs']:,} runs on {p['nodes']} nodes x {p['cores_per_node']} cores, "
        f"chunks of {p['chunk']}: {p['core_hours']:.1f} core-hours, simulation "
        f"{p['compute_s']:.0f} s, the client's share {p['client_s']:.0f} s ({p['bound']} "
        f"bound; the client keeps up with {p['workers_client_keeps_up_with']:,} workers), "
        f"about {p['wall_s'] / 60:.1f} min; memory {p['memory_per_node_gb']:.1f} GB per node; "
        f"store {p['store_gb']:.2f} GB on the client",
    ]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--chunks", type=int, default=200, help="chunks of the per-chunk study")
    ap.add_argument("--nodes", type=int, default=10)
    ap.add_argument("--cores", type=int, default=32)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    costs = cluster_costs(args.chunks)
    p = plan(costs, nodes=args.nodes, cores=args.cores)
    for line in describe(costs, p):
        print(line)
    print(f"load average: {', '.join(f'{v:.2f}' for v in os.getloadavg())}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"costs": costs, "plan": p}, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
