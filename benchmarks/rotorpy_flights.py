"""Flights of RotorPy's vehicles with quadsmc's controllers: the numbers in docs/rotorpy.md.

Two flights, as in tests/interop/test_rotorpy.py, in RotorPy's own Environment:

* hover: from rest 0.1 m off in x and y and 0.05 m in z at the paper's initial attitude
  (roll = pitch = yaw = 0.1 rad), 6 s; reported: the largest position error after 5 s (m)
  and the largest Euler angle after 5 s (rad);
* circle: RotorPy's ThreeDCircularTraj as it comes (1 m radius, 0.2 Hz in x, y and z)
  from rest at its start, 6 s; reported: the position RMSE after 2 s (m).

Rows: the proposed controller with each tuning and acceleration source, every registered
controller with the ``rotorpy`` tuning, and the Crazyflie. Each row also gives RotorPy's
exit status and the wall time of the two flights.

Usage: ``python benchmarks/rotorpy_flights.py [--rate 100] [--quick]`` (``--quick``: the
first row only).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj
from rotorpy.trajectories.hover_traj import HoverTraj
from scipy.spatial.transform import Rotation

from quadsmc import CONTROLLERS
from quadsmc.interop.rotorpy_adapter import fly, rotorpy_quad_params
from quadsmc.interop.rotorpy_frames import hover_state


def hover(quad_params, rate, **options):
    start = hover_state(quad_params, position=(0.1, -0.1, 0.05), roll=0.1, pitch=0.1, yaw=0.1)
    r = fly(HoverTraj(), start, 6.0, quad_params, rate, **options)
    late = r["time"] >= 5.0
    if not late.any():  # the flight ended (crashed, out of bounds) before 5 s
        return r["exit"].name, float("nan"), float("nan")
    err = np.linalg.norm(r["state"]["x"] - r["flat"]["x"], axis=1)[late]
    angles = np.abs(Rotation.from_quat(r["state"]["q"][late]).as_euler("ZYX"))
    return r["exit"].name, float(err.max()), float(angles.max())


def circle(quad_params, rate, **options):
    r = fly(ThreeDCircularTraj(), None, 6.0, quad_params, rate, **options)
    late = r["time"] >= 2.0
    if not late.any():
        return r["exit"].name, float("nan")
    err = r["state"]["x"][late] - r["flat"]["x"][late]
    return r["exit"].name, float(np.sqrt(np.mean(np.sum(err**2, axis=1))))


def rows(rate, quick, only=None):
    hb = "hummingbird"
    if only == "crazyflie":
        yield "crazyflie", rate, {}
        yield "crazyflie", 500, {}
        yield "crazyflie", 500, {"tuning": "crazyflie"}
        return
    yield hb, rate, {}
    if quick:
        return
    yield hb, rate, {"acceleration": "model"}
    yield hb, rate, {"tuning": "paper"}
    yield hb, rate, {"tuning": "paper", "acceleration": "model"}
    for name in CONTROLLERS:
        if name != "asotbsmc":
            yield hb, rate, {"controller": name}
    yield "crazyflie", rate, {}
    yield "crazyflie", 500, {}
    # docs/gains.md's procedure for its 72 ms motors (the crazyflie-* scenarios' gains)
    yield "crazyflie", 500, {"tuning": "crazyflie"}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=100.0, help="RotorPy sim_rate, Hz")
    ap.add_argument("--quick", action="store_true", help="the default row only")
    ap.add_argument("--crazyflie", action="store_true", help="the Crazyflie rows only")
    args = ap.parse_args(argv)
    print(
        f"{'vehicle':12} {'Hz':>4} {'options':45} {'hover err':>9} {'angle':>7} "
        f"{'circle rmse':>11} {'exits':16} {'wall s':>6}"
    )
    only = "crazyflie" if args.crazyflie else None
    for vehicle, rate, options in rows(args.rate, args.quick, only):
        qp = rotorpy_quad_params(vehicle)
        t0 = time.perf_counter()
        h_exit, h_err, h_ang = hover(qp, rate, **options)
        c_exit, c_rmse = circle(qp, rate, **options)
        wall = time.perf_counter() - t0
        label = ", ".join(f"{k}={v}" for k, v in options.items()) or "defaults"
        print(
            f"{vehicle:12} {rate:4.0f} {label:45} {h_err:9.4f} {h_ang:7.4f} {c_rmse:11.4f} "
            f"{h_exit[:7] + '/' + c_exit[:7]:16} {wall:6.1f}"
        )


if __name__ == "__main__":
    main()
