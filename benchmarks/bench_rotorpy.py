"""Throughput of quadsmc's compiled batch against RotorPy's batched simulator, in one run.

Both sides hover N vehicles from the same perturbed initial states (position offsets drawn
uniformly in +-0.1 m per axis, roll, pitch and yaw in +-0.1 rad, at rest, rotors at hover
speed; one seeded draw used by both) for the same simulated time T, and every number is
measured in this one run, each side's rows taken in turn for each batch size (RotorPy's in
this process, quadsmc's in a child interpreter per batch size: `THREADING_NOTE`). Each
row also reports its process CPU time, the comparison least disturbed by other work on a
shared machine.

RotorPy (``rotorpy.simulate.simulate_batch``, PyTorch on the CPU, double precision): its
own hummingbird (``BatchedMultirotorParams``, aerodynamics on, 5 ms motor lag, rotor speeds
0..1500 rad/s), its ``BatchedSE3Control``, ``BatchedHoverTraj`` at the origin,
``BatchedNoWind``, ``BatchedImu``, a 20 m world box. The command is held over each
simulation step (one controller call per step, 100 Hz at RotorPy's default ``sim_rate``).
Rows:

* ``rotorpy rk4 100 Hz``: ``integrator='rk4'`` (torchdiffeq's fixed-grid RK4, the 3/8
  rule, one step of 10 ms per simulation step);
* ``rotorpy rk4 1 kHz``: the same at ``sim_rate`` = 1000 Hz (quadsmc's step), only up to
  ``--max-n-1khz`` vehicles (it costs ten times as many steps);
* ``rotorpy dopri5 100 Hz``: RotorPy's default integrator (adaptive Dormand-Prince over
  each 10 ms step), up to ``--max-n-dopri5`` vehicles;
* ``rotorpy bare rk4 100 Hz``: the same vehicle and controller stepped by a plain loop
  (``vehicle.step`` + ``controller.update``), without simulate_batch's IMU, safety and
  collision checks and state history: RotorPy's physics and control alone.

quadsmc (``engine.run_kernel``, the compiled RK4 kernel over the runs in parallel, the
state history kept at 100 Hz as simulate_batch keeps every step; timed in a child
interpreter per batch size, see `THREADING_NOTE`): the paper's controller (``asotbsmc``)
with references and disturbances removed. Rows:

* ``quadsmc paper dt=1e-3``: the paper scenario as it stands (its 12-state model, ideal
  rotors, continuous control, classical RK4 at 1 ms): quadsmc's ideal path;
* ``quadsmc rigid dt=1e-3``: the like-for-like 6-DOF plant: ``dynamics.model =
  rigid_body`` (quaternion rigid body) with RotorPy's hummingbird parameters
  (``quadsmc.interop.rotorpy_frames.plant_params_from_rotorpy``), its 5 ms motor lag and rotor
  range, quadsmc's position loop with the adapter's ``rotorpy`` tuning, and the command
  held at 100 Hz (``[control] rate``) as RotorPy holds it; RK4 at 1 ms;
* ``quadsmc rigid dt=1e-2``: the same with one 10 ms RK4 step per 100 Hz control period:
  RotorPy's step structure exactly (the comparable pair with ``rotorpy rk4 100 Hz``);
* ``... 1 thread``: each quadsmc row again on one thread (RotorPy's rows run on
  ``--torch-threads`` threads, default 1, as RotorPy's own batched examples set;
  quadsmc's otherwise use every core, even for N = 1, where the second thread has no run
  but still joins the parallel loop).

A step is one integrator step of one vehicle; the wall time excludes the one-time work
(numba compilation or its cache load, torch's first calls, building the batch), which is
reported separately. A row's wall time is the median of up to ``--repeat`` runs (fewer
once ``--row-budget`` seconds are spent). Each row also reports how well it hovers at T
(largest position error and Euler angle over the batch) as a check that both sides fly.

Needs PyTorch and RotorPy's batched extras (``pip install torch==2.13.0 torchdiffeq roma
opt-einsum``; ``make bench-rotorpy`` installs them into .venv). Never run by the tests.

Usage: ``python benchmarks/bench_rotorpy.py [--batch 1 100 1000] [--seconds 5]
[--repeat 5] [--json F] [--markdown F] [--quick]``; ``--from-json F`` prints the tables of
an earlier run.
"""

from __future__ import annotations

import argparse
import copy
import importlib.metadata
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict

import numpy as np

POSITION_SPREAD = 0.1  # m, per axis
ANGLE_SPREAD = 0.1  # rad, roll, pitch and yaw
OUTPUT_RATE = 100.0  # Hz, quadsmc's saved history (RotorPy keeps every 100 Hz step)

#: Why quadsmc's rows run in a child process (one per batch size, between RotorPy's rows).
THREADING_NOTE = (
    "numba's 'omp' threading layer and torch's intra-op threads share one OpenMP runtime "
    "(torch's bundled libgomp.so.1 and the system's are both loaded) and its thread count: "
    "after a quadsmc batch RotorPy ran on 2 threads (6x slower on the shared 2 cores), and "
    "after torch.set_num_threads(1) quadsmc's batch ran on one; numba's 'workqueue' layer "
    "instead left some batches on one thread. So quadsmc's rows run in a fresh child "
    "interpreter that never imports torch, with numba's default threading layer, as "
    "quadsmc runs anywhere else; RotorPy's run in this process, torch's thread count set "
    "before each row."
)

QUADSMC_ROWS = (
    ("quadsmc paper dt=1e-3", "paper", 1e-3),
    ("quadsmc rigid dt=1e-3", "rigid_body", 1e-3),
    ("quadsmc rigid dt=1e-2", "rigid_body", 1e-2),
)


def require_batched_rotorpy():
    """Import torch, torchdiffeq, roma and RotorPy's batched classes, or exit saying how to
    install them. (RotorPy's vehicles module swallows a missing torch and fails later.)"""
    missing = []
    for mod in ("torch", "torchdiffeq", "roma", "rotorpy"):
        try:
            __import__(mod)
        except ImportError:
            missing.append(mod)
    if missing:
        raise SystemExit(
            f"bench_rotorpy: {', '.join(missing)} not installed. RotorPy's batched simulator "
            "needs PyTorch (the CPU build is enough) and RotorPy's 'batched' extras: "
            "pip install torch==2.13.0 torchdiffeq roma opt-einsum rotorpy "
            "(or: make bench-rotorpy)"
        )
    import torch

    return torch


# ------------------------------------------------------------------ shared set-up
def initial_conditions(n, seed=0):
    """Positions (n, 3) in RotorPy's world frame (m) and Z-Y-X Euler angles (n, 3) (rad)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-POSITION_SPREAD, POSITION_SPREAD, (n, 3))
    ang = rng.uniform(-ANGLE_SPREAD, ANGLE_SPREAD, (n, 3))
    return pos, ang


def hummingbird():
    from rotorpy.vehicles.hummingbird_params import quad_params

    return dict(quad_params)


def machine(torch=None):
    cpu, flags = "unknown", []
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name") and cpu == "unknown":
                    cpu = line.split(":", 1)[1].strip()
                elif line.startswith("flags") and not flags:
                    have = set(line.split(":", 1)[1].split())
                    flags = [f for f in ("avx2", "fma", "avx512f") if f in have]
    except OSError:
        pass
    import numba

    import quadsmc

    def version(dist):
        try:
            return importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            return None

    try:
        commit = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            cwd=os.path.dirname(os.path.abspath(__file__)),
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    out = {
        "cpu": cpu,
        "cpu_vector_flags": flags,
        "cpus": os.cpu_count(),
        "cpus_usable": len(os.sched_getaffinity(0)),
        "platform": platform.platform(),
        "python": sys.version.split()[0],
        "numpy": np.__version__,
        "numba": numba.__version__,
        "quadsmc": quadsmc.__version__,
        "quadsmc_commit": commit,
        "numba_threads": numba.config.NUMBA_NUM_THREADS,
        "torch": None,
        "torch_threads": None,
        "rotorpy": version("rotorpy"),
        "torchdiffeq": version("torchdiffeq"),
        "roma": version("roma"),
        "date": time.strftime("%Y-%m-%d %H:%M %Z"),
    }
    if torch is not None:
        out["torch"] = torch.__version__
        out["torch_threads"] = torch.get_num_threads()
    return out


def _euler_max(quat_xyzw):
    from scipy.spatial.transform import Rotation

    return float(np.abs(Rotation.from_quat(quat_xyzw).as_euler("ZYX")).max())


# ------------------------------------------------------------------ quadsmc
def quadsmc_raw(model, dt, seconds, quad_params):
    """Raw scenario (as from TOML) of the hover: the paper scenario without references and
    disturbances; ``rigid_body``: on RotorPy's vehicle, with its rotors and a 100 Hz
    held command."""
    from quadsmc.interop.rotorpy_adapter import TUNINGS
    from quadsmc.interop.rotorpy_frames import plant_params_from_rotorpy
    from quadsmc.scenario.model import read_scenario_file

    raw = read_scenario_file("paper")
    raw.pop("report", None)
    raw["name"] = f"hover-{model}"
    raw["reference"] = []
    raw["disturbance"] = []
    n_steps = int(round(seconds / dt))
    every = max(1, int(round(1.0 / (OUTPUT_RATE * dt))))
    raw["solver"].update(
        t_final=float(seconds), dt=float(dt), save_every=every if n_steps % every == 0 else n_steps
    )
    if model == "rigid_body":
        qp = quad_params
        raw["plant"] = asdict(plant_params_from_rotorpy(qp))
        raw["dynamics"] = {"model": "rigid_body"}
        raw["actuators"] = {
            "max_rotor_speed": float(qp["rotor_speed_max"]),
            "min_rotor_speed": float(qp["rotor_speed_min"]),
            "motor_time_constant": float(qp["tau_m"]),
        }
        tuning = TUNINGS["rotorpy"]
        raw["position"] = {"enabled": True} | {
            k: list(v) if isinstance(v, tuple) else v for k, v in tuning["position"].items()
        }
        raw["controller"].update({k: list(v) for k, v in tuning["controller"]["asotbsmc"].items()})
        # the adapter's anti-windup: the integrated thrust within what the rotors give
        raw["controller"]["thrust_min"] = 4 * qp["k_eta"] * qp["rotor_speed_min"] ** 2
        raw["controller"]["thrust_max"] = 4 * qp["k_eta"] * qp["rotor_speed_max"] ** 2
        raw["control"] = {"rate": 100.0}
    return raw


def quadsmc_batch(model, dt, seconds, pos, ang, quad_params):
    """Packed runs of the hover batch (one scenario per vehicle, its initial state)."""
    from quadsmc.interop.rotorpy_frames import euler_state, hover_state
    from quadsmc.scenario.model import Scenario
    from quadsmc.sim import engine
    from quadsmc.vehicle.paper_model import STATE_NAMES

    raw = quadsmc_raw(model, dt, seconds, quad_params)
    packs, first = [], None
    for p, a in zip(pos, ang):
        x12 = euler_state(hover_state(quad_params, position=p, roll=a[0], pitch=a[1], yaw=a[2]))
        r = dict(raw)
        r["initial"] = dict(zip(STATE_NAMES, x12.tolist()))
        s = Scenario.from_dict(r)
        first = first or s
        packs.append(engine.pack(s))
    return first, packs


def quadsmc_hover_check(model, packs, final):
    """(largest position error in m, largest |Euler angle| in rad) over the batch at T."""
    labels = packs[0].labels
    if model == "rigid_body":
        i = labels.index("world_x")
        q = labels.index("quat_w")
        err = np.linalg.norm(final[:, i : i + 3], axis=1)
        quat = final[:, [q + 1, q + 2, q + 3, q]]
        return float(err.max()), _euler_max(quat)
    # the paper's model: attitude and altitude are controlled; x and y are not
    return (
        float(np.abs(final[:, labels.index("altitude")]).max()),
        float(np.abs(final[:, 0:3]).max()),
    )


def time_quadsmc(label, model, dt, seconds, pos, ang, quad_params, repeat, budget, threads=None):
    import numba

    from quadsmc.sim import engine

    t0 = time.perf_counter()
    scen, packs = quadsmc_batch(model, dt, seconds, pos, ang, quad_params)
    setup = time.perf_counter() - t0
    solver = scen.solver
    t0 = time.perf_counter()
    engine._warm_up(packs, solver.sign_evaluation == "held", packs[0].cid)
    warm = time.perf_counter() - t0
    full = numba.get_num_threads()
    if threads:
        numba.set_num_threads(threads)
    try:
        walls, cpus, (saved, info, _) = _repeat(
            lambda: engine.run_kernel(packs, solver, solver.save_every),
            repeat,
            budget,
            wall_of=lambda out: out[2],
        )
    finally:
        numba.set_num_threads(full)
    n = len(packs)
    err, angle = quadsmc_hover_check(model, packs, saved[:, -1, :])
    return _row(
        "quadsmc",
        label,
        n,
        seconds,
        dt,
        solver.n_steps,
        walls,
        cpus,
        setup,
        warm,
        err,
        angle,
        diverged=int(np.sum(info[:, 0] != 0)),
        threads=threads or full,
        integrator="RK4 (classical), compiled",
        evaluations_per_step=4,
    )


# ------------------------------------------------------------------ RotorPy
def rotorpy_objects(n, rate, integrator, pos, ang, quad_params):
    import torch
    from rotorpy.controllers.quadrotor_control import BatchedSE3Control
    from rotorpy.sensors.imu import BatchedImu
    from rotorpy.trajectories.hover_traj import BatchedHoverTraj
    from rotorpy.vehicles.multirotor import BatchedMultirotor, BatchedMultirotorParams
    from rotorpy.wind.default_winds import BatchedNoWind
    from rotorpy.world import World

    from quadsmc.interop.rotorpy_frames import hover_state

    dev = torch.device("cpu")
    states = [
        hover_state(quad_params, position=p, roll=a[0], pitch=a[1], yaw=a[2])
        for p, a in zip(pos, ang)
    ]
    x0 = {
        k: torch.from_numpy(np.stack([s[k] for s in states]).astype(np.float64))
        for k in ("x", "v", "q", "w", "wind", "rotor_speeds")
    }
    params = BatchedMultirotorParams([dict(quad_params) for _ in range(n)], n, dev)
    vehicle = BatchedMultirotor(params, n, x0, dev, integrator=integrator)
    controller = BatchedSE3Control(params, n, dev)
    return {
        "x0": x0,
        "vehicle": vehicle,
        "controller": controller,
        "traj": BatchedHoverTraj(n),
        "wind": BatchedNoWind(n),
        "imu": BatchedImu(n, sampling_rate=int(rate)),
        "world": World({"bounds": {"extents": [-10, 10, -10, 10, -10, 10]}, "blocks": []}),
    }


def _count_evaluations(vehicle):
    """Count the right-hand-side evaluations (each of the whole batch)."""
    inner = vehicle._s_dot_fn
    counter = [0]

    def counted(*a, **k):
        counter[0] += 1
        return inner(*a, **k)

    vehicle._s_dot_fn = counted
    return counter


def rotorpy_simulate(o, n, seconds, dt):
    from rotorpy.simulate import simulate_batch

    res = simulate_batch(
        o["world"],
        o["x0"],
        o["vehicle"],
        o["controller"],
        o["traj"],
        o["wind"],
        o["imu"],
        np.full(n, float(seconds)),
        dt,
        0.25,
        terminate=False,
    )
    state, exit_steps = res[1], res[7]
    return state["x"][-1], state["q"][-1], int(np.sum(exit_steps - 1)), res[6]


def rotorpy_bare(o, n, seconds, dt):
    """RotorPy's vehicle and controller stepped by a plain loop, as simulate_batch steps
    them (the same index array of running vehicles), nothing else."""
    steps = int(round(seconds / dt))
    idxs = np.arange(n)
    state = copy.deepcopy(o["x0"])
    flat = o["traj"].update(0.0)
    control = o["controller"].update(0.0, state, flat, idxs=idxs)
    for k in range(1, steps + 1):
        state = o["vehicle"].step(state, control, dt, idxs=idxs)
        flat = o["traj"].update(k * dt)
        control = o["controller"].update(k * dt, state, flat, idxs=idxs)
    return state["x"].numpy(), state["q"].numpy(), steps * n, None


def time_rotorpy(
    label, how, n, rate, integrator, seconds, pos, ang, quad_params, repeat, budget, threads=1
):
    import torch

    torch.set_num_threads(threads)  # again: see THREADING_NOTE
    run = rotorpy_simulate if how == "simulate_batch" else rotorpy_bare
    dt = 1.0 / rate
    t0 = time.perf_counter()
    o = rotorpy_objects(n, rate, integrator, pos, ang, quad_params)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    run(o, n, 3 * dt, dt)  # torch's first calls at this batch size
    warm = time.perf_counter() - t0
    counter = _count_evaluations(o["vehicle"])
    before = counter[0]
    walls, cpus, out = _repeat(lambda: run(o, n, seconds, dt), repeat, budget)
    x, q, steps, exits = out
    per_run = steps / n
    evals = (counter[0] - before) / len(walls) / (per_run or 1)
    err = float(np.linalg.norm(x, axis=1).max())
    bad = 0 if exits is None else int(sum(e is None or e.name != "TIMEOUT" for e in exits))
    return _row(
        "rotorpy",
        label,
        n,
        seconds,
        dt,
        int(round(per_run)),
        walls,
        cpus,
        setup,
        warm,
        err,
        _euler_max(q),
        diverged=bad,
        threads=torch.get_num_threads(),
        integrator={
            "rk4": "RK4 (3/8 rule), torchdiffeq",
            "dopri5": "dopri5 (adaptive), torchdiffeq",
        }[integrator],
        evaluations_per_step=round(evals, 2),
    )


# ------------------------------------------------------------------ common
def _repeat(fn, repeat, budget, wall_of=None):
    """Run ``fn`` up to ``repeat`` times (at least once; no new run once ``budget`` s of
    timed wall are spent). Returns (walls, CPU times of the process, the last output);
    ``wall_of(output)`` gives a run's wall time where ``fn`` measures its own (run_kernel:
    the kernel call alone)."""
    walls, cpus, out = [], [], None
    while len(walls) < repeat and (not walls or sum(walls) < budget):
        c0, t0 = time.process_time(), time.perf_counter()
        out = fn()
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        walls.append(wall_of(out) if wall_of else wall)
        cpus.append(cpu)
    return walls, cpus, out


def _row(
    side,
    label,
    n,
    seconds,
    dt,
    steps_per_run,
    walls,
    cpus,
    setup,
    warm,
    err,
    angle,
    diverged,
    threads,
    integrator,
    evaluations_per_step,
):
    wall, cpu = statistics.median(walls), statistics.median(cpus)
    return {
        "side": side,
        "label": label,
        "n": n,
        "seconds": seconds,
        "dt": dt,
        "integrator": integrator,
        "steps_per_run": steps_per_run,
        "evaluations_per_step": evaluations_per_step,
        "threads": threads,
        "wall_s": wall,
        "walls_s": walls,
        "wall_min_s": min(walls),
        "runs_per_s": n / wall,
        "steps_per_s": n * steps_per_run / wall,
        "sim_s_per_wall_s": n * seconds / wall,
        "cpu_s": cpu,
        "cpus_s": cpus,
        "steps_per_cpu_s": n * steps_per_run / cpu,
        "cpu_per_wall": cpu / wall,
        "setup_s": setup,
        "warmup_s": warm,
        "hover_position_error_m": err,
        "hover_max_angle_rad": angle,
        "not_ok": diverged,
        "load_1min": os.getloadavg()[0],
    }


def _compile_probe() -> float:
    import quadsmc

    t0 = time.perf_counter()
    quadsmc.simulate(
        quadsmc.load_scenario("paper", ["solver.t_final=0.002", "solver.save_every=1"])
    )
    return time.perf_counter() - t0


def _subprocess_compile(cache_dir: str) -> float:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    code = (
        "import sys; sys.path.insert(0, %r); import bench_rotorpy as b; print(b._compile_probe())"
    )
    out = subprocess.run(
        [sys.executable, "-c", code % os.path.dirname(__file__)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    return float(out.stdout.strip().splitlines()[-1])


def ratios(rows):
    """quadsmc / RotorPy for every pair of rows of the same batch size: runs/s (= simulated
    seconds per wall second, both sides flying the same N for the same T), steps/s, and
    steps per CPU second of the process (less sensitive to other work on the machine)."""
    out = []
    for q in rows:
        if q["side"] != "quadsmc":
            continue
        for r in rows:
            if r["side"] == "rotorpy" and r["n"] == q["n"]:
                out.append(
                    {
                        "n": q["n"],
                        "quadsmc": q["label"],
                        "rotorpy": r["label"],
                        "runs_per_s": q["runs_per_s"] / r["runs_per_s"],
                        "steps_per_s": q["steps_per_s"] / r["steps_per_s"],
                        "steps_per_cpu_s": q["steps_per_cpu_s"] / r["steps_per_cpu_s"],
                    }
                )
    return out


def quadsmc_child(n, seconds, repeat, budget, one_thread):
    """quadsmc's rows of one batch size, timed in a child interpreter (THREADING_NOTE)."""
    cmd = [
        sys.executable,
        os.path.abspath(__file__),
        "--quadsmc-child",
        str(n),
        "--seconds",
        repr(seconds),
        "--repeat",
        str(repeat),
        "--row-budget",
        repr(budget),
    ]
    if one_thread:
        cmd.append("--one-thread")
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"bench_rotorpy: the quadsmc child failed:\n{out.stderr}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _quadsmc_child_main(args) -> int:
    import numba

    assert "torch" not in sys.modules
    n, qp = args.quadsmc_child, hummingbird()
    pos, ang = initial_conditions(n)
    rows = []
    for label, model, dt in QUADSMC_ROWS:
        rows.append(
            time_quadsmc(label, model, dt, args.seconds, pos, ang, qp, args.repeat, args.row_budget)
        )
    if args.one_thread:
        for label, model, dt in QUADSMC_ROWS:
            rows.append(
                time_quadsmc(
                    label + " 1 thread",
                    model,
                    dt,
                    args.seconds,
                    pos,
                    ang,
                    qp,
                    args.repeat,
                    args.row_budget,
                    threads=1,
                )
            )
    for r in rows:
        r["numba_threading_layer"] = numba.threading_layer()
    print(json.dumps(rows))
    return 0


def print_ratios(pairs):
    """Per batch size, a table: quadsmc rows down, RotorPy rows across, each cell
    'runs/s ratio (steps/s ratio)'."""
    print(
        "\nquadsmc / RotorPy: runs/s ratio = simulated s per wall s ratio "
        "(steps/s ratio; steps per CPU second ratio)"
    )
    for n in sorted({p["n"] for p in pairs}):
        here = [p for p in pairs if p["n"] == n]
        cols = list(dict.fromkeys(p["rotorpy"] for p in here))
        print(f"N = {n}: " + " | ".join(c.replace("rotorpy ", "") for c in cols))
        for q in dict.fromkeys(p["quadsmc"] for p in here):
            cells = {p["rotorpy"]: p for p in here if p["quadsmc"] == q}
            print(
                f"  {q:32} "
                + " | ".join(
                    f"{cells[c]['runs_per_s']:7.0f} ({cells[c]['steps_per_s']:.0f}; "
                    f"{cells[c]['steps_per_cpu_s']:.0f})"
                    for c in cols
                )
            )


#: The pairs the docs table shows: (quadsmc row, RotorPy row, what the pair compares).
PAIRS = (
    (
        "quadsmc rigid dt=1e-2",
        "rotorpy rk4 100 Hz",
        "like for like: 6-DOF plant, 10 ms RK4 step per held 100 Hz command",
    ),
    (
        "quadsmc rigid dt=1e-2",
        "rotorpy bare rk4 100 Hz",
        "the same, RotorPy without simulate_batch's IMU, checks and history",
    ),
    ("quadsmc rigid dt=1e-3", "rotorpy rk4 1 kHz", "6-DOF plant, 1 ms steps on both sides"),
    (
        "quadsmc paper dt=1e-3",
        "rotorpy rk4 100 Hz",
        "quadsmc's ideal path against RotorPy's fastest integrator",
    ),
    ("quadsmc paper dt=1e-3", "rotorpy dopri5 100 Hz", "... against RotorPy's default integrator"),
)


def _fmt(x):
    """Three significant digits, thousands written out (1,234 rather than 1.23e+03)."""
    return f"{x:.3g}" if x < 100 else f"{float(f'{x:.3g}'):,.0f}"


def markdown(res) -> str:
    """The measured tables of docs/performance.md's "Against RotorPy" section."""
    m = res["machine"]
    out = [
        f"{m['cpu']} ({', '.join(m['cpu_vector_flags'])}), {m['cpus']} cores; "
        f"{m['platform']}; Python {m['python']}, numpy {m['numpy']}, numba {m['numba']} "
        f"({m['numba_threading_layer']} threading layer), quadsmc {m['quadsmc']} "
        f"({m['quadsmc_commit']}), torch {m['torch']} ({m['torch_threads']} thread(s)), "
        f"torchdiffeq {m['torchdiffeq']}, roma {m['roma']}, RotorPy {m['rotorpy']}; "
        f"{m['date']}. Load average (1, 5, 15 min) "
        + ", ".join(f"{x:.2f}" for x in res["load_start"])
        + " at the start, "
        + ", ".join(f"{x:.2f}" for x in res["load_end"])
        + " at the end.",
        "",
        "| N | row | step | wall (s) | runs/s | steps/s | sim. s per wall s | CPU (s) "
        "| steps per CPU s | hover error at T (m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in res["rows"]:
        step = f"{r['dt'] * 1e3:g} ms"
        out.append(
            f"| {r['n']} | `{r['label']}` | {step} | {r['wall_s']:.3g} "
            f"| {_fmt(r['runs_per_s'])} | {_fmt(r['steps_per_s'])} "
            f"| {_fmt(r['sim_s_per_wall_s'])} | {r['cpu_s']:.3g} "
            f"| {_fmt(r['steps_per_cpu_s'])} | {r['hover_position_error_m']:.2g} |"
        )
    out += [
        "",
        "| N | quadsmc row | RotorPy row | runs/s ratio (= sim. s per wall s) "
        "| steps/s ratio | steps per CPU s ratio |",
        "|---|---|---|---|---|---|",
    ]
    by = {(p["n"], p["quadsmc"], p["rotorpy"]): p for p in res["ratios"]}
    for n in sorted({p["n"] for p in res["ratios"]}):
        for q, r, _ in PAIRS:
            for qq in (q, q + " 1 thread"):
                p = by.get((n, qq, r))
                if p is not None:
                    out.append(
                        f"| {n} | `{qq}` | `{r}` | {_fmt(p['runs_per_s'])} "
                        f"| {_fmt(p['steps_per_s'])} | {_fmt(p['steps_per_cpu_s'])} |"
                    )
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--batch",
        type=int,
        nargs="+",
        default=[1, 100, 1000],
        help="batch sizes N (default 1 100 1000)",
    )
    ap.add_argument("--seconds", type=float, default=5.0, help="simulated time T, s")
    ap.add_argument("--repeat", type=int, default=5, help="timed runs per row (median)")
    ap.add_argument(
        "--row-budget",
        type=float,
        default=20.0,
        help="no further repeat of a row once its runs took this long, s",
    )
    ap.add_argument(
        "--max-n-1khz", type=int, default=100, help="largest N of the RotorPy 1 kHz rows"
    )
    ap.add_argument(
        "--max-n-dopri5", type=int, default=100, help="largest N of the RotorPy dopri5 rows"
    )
    ap.add_argument(
        "--torch-threads",
        type=int,
        default=1,
        help="torch.set_num_threads for RotorPy (RotorPy's examples use 1)",
    )
    ap.add_argument(
        "--skip-compile",
        action="store_true",
        help="do not measure quadsmc's cold-cache compile in a subprocess",
    )
    ap.add_argument(
        "--quick",
        action="store_true",
        help="N = 1 and 10, T = 1 s, one repeat, no compile subprocess",
    )
    ap.add_argument("--json", help="also write the numbers to this file")
    ap.add_argument(
        "--markdown",
        metavar="FILE",
        help="also write the tables of docs/performance.md's section to FILE",
    )
    ap.add_argument(
        "--from-json",
        metavar="FILE",
        help="measure nothing: print the tables of an earlier --json FILE",
    )
    ap.add_argument("--quadsmc-child", type=int, metavar="N", help=argparse.SUPPRESS)
    ap.add_argument("--one-thread", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.quadsmc_child:
        return _quadsmc_child_main(args)
    if args.from_json:
        with open(args.from_json) as fh:
            print(markdown(json.load(fh)), end="")
        return 0
    if args.quick:
        args.batch, args.seconds, args.repeat, args.skip_compile = [1, 10], 1.0, 1, True

    t0 = time.perf_counter()
    torch = require_batched_rotorpy()
    from rotorpy.simulate import simulate_batch  # noqa: F401  (import cost measured here)

    import_rotorpy = time.perf_counter() - t0
    torch.set_num_threads(args.torch_threads)
    t0 = time.perf_counter()
    import quadsmc  # noqa: F401
    from quadsmc.sim import engine  # noqa: F401

    import_quadsmc = time.perf_counter() - t0

    res = {
        "machine": machine(torch),
        "load_start": list(os.getloadavg()),
        "settings": {k: v for k, v in vars(args).items() if k != "json"},
        "import_s": {"torch_and_rotorpy": import_rotorpy, "quadsmc": import_quadsmc},
    }
    if not args.skip_compile:
        with tempfile.TemporaryDirectory() as cache:
            res["quadsmc_compile_cold_s"] = _subprocess_compile(cache)
            res["quadsmc_load_cached_s"] = _subprocess_compile(cache)

    qp = hummingbird()
    T, rep, bud, tt = args.seconds, args.repeat, args.row_budget, args.torch_threads
    rows = []

    def add(row):
        rows.append(row)
        print(
            f"{row['label']:34} N={row['n']:<5} {row['wall_s']:9.3f} s "
            f"{row['runs_per_s']:10.2f} runs/s {row['steps_per_s']:11.4g} steps/s "
            f"{row['sim_s_per_wall_s']:10.1f} sim-s/s  cpu {row['cpu_s']:8.3f} s "
            f"({row['threads']} thr)  "
            f"err {row['hover_position_error_m']:.3g} m  (x{len(row['walls_s'])}, "
            f"load {row['load_1min']:.2f})",
            flush=True,
        )

    for n in sorted(args.batch):
        pos, ang = initial_conditions(n)
        for row in quadsmc_child(n, T, rep, bud, one_thread=True):
            add(row)
        add(
            time_rotorpy(
                "rotorpy rk4 100 Hz",
                "simulate_batch",
                n,
                100.0,
                "rk4",
                T,
                pos,
                ang,
                qp,
                rep,
                bud,
                tt,
            )
        )
        add(
            time_rotorpy(
                "rotorpy bare rk4 100 Hz", "bare", n, 100.0, "rk4", T, pos, ang, qp, rep, bud, tt
            )
        )
        if n <= args.max_n_1khz:
            add(
                time_rotorpy(
                    "rotorpy rk4 1 kHz",
                    "simulate_batch",
                    n,
                    1000.0,
                    "rk4",
                    T,
                    pos,
                    ang,
                    qp,
                    rep,
                    bud,
                    tt,
                )
            )
        if n <= args.max_n_dopri5:
            add(
                time_rotorpy(
                    "rotorpy dopri5 100 Hz",
                    "simulate_batch",
                    n,
                    100.0,
                    "dopri5",
                    T,
                    pos,
                    ang,
                    qp,
                    rep,
                    bud,
                    tt,
                )
            )

    res["machine"]["numba_threading_layer"] = rows[0]["numba_threading_layer"]
    res["threading_note"] = THREADING_NOTE
    res["rows"] = rows
    res["ratios"] = ratios(rows)
    res["load_end"] = list(os.getloadavg())
    m = res["machine"]
    print(
        f"\n{m['cpu']}, {m['cpus']} cores; Python {m['python']}, numpy {m['numpy']}, "
        f"numba {m['numba']}, torch {m['torch']} ({m['torch_threads']} threads), "
        f"rotorpy {m['rotorpy']}; load average {res['load_start'][0]:.2f} at the start, "
        f"{res['load_end'][0]:.2f} at the end"
    )
    print(
        f"imports: torch + rotorpy {import_rotorpy:.2f} s, quadsmc {import_quadsmc:.2f} s; "
        f"numba threading layer {m['numba_threading_layer']}"
    )
    if "quadsmc_compile_cold_s" in res:
        print(
            f"quadsmc kernel compile (cold cache) {res['quadsmc_compile_cold_s']:.1f} s; "
            f"load (cached) {res['quadsmc_load_cached_s']:.2f} s"
        )
    print_ratios(res["ratios"])
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(res, fh, indent=2)
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(markdown(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
