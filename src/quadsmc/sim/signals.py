"""The named signals of a run, derived from its saved closed-loop states
(`derive_signals`).

What a sample means. States, references, disturbances, accelerations, the controller's
internals (sigma, u', V2, ...) and, on the realistic vehicle, the rotor speeds are their
values at the saved instant t_k (on the paper's plant, whose rotors are the mixer of the
input, the rotor speeds and ``residual_rotor_speed`` are those that produce the recorded
thrusts). The inputs (``roll_torque`` ... ``thrust``, the generalised input the plant, or on the
realistic vehicle the actuators, received) and the rotor thrusts (``thrust_1`` ...) are the
ones the plant integrated over the saved interval [t_k, t_(k+1)): the RK4-weighted average
of every stage's input over the interval's steps (`quadsmc.sim.scalar.integrate_one`). A
switching input (sgn() per RK4 stage) is thus recorded as what it did to the plant, not as
the value its sign happened to have at t_k, and metrics of u (energy, total variation,
power above 10 Hz) are of the input applied. The last sample, which has no interval after
it, and scipy's results (adaptive steps) record the inputs at the instant.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from quadsmc.inputs.disturbances import DIST_CHANNELS
from quadsmc.inputs.references import N_REF, REF_CHANNELS
from quadsmc.sim import scalar as kernel
from quadsmc.vehicle.assembly import E
from quadsmc.vehicle.paper_model import (
    CHANNEL_UNITS,
    CHANNELS,
    INPUT_NAMES,
    INPUT_UNITS,
    STATE_NAMES,
)

if TYPE_CHECKING:
    from quadsmc.scenario.model import Scenario
    from quadsmc.sim.engine import Packed

# ---------------------------------------------------------------------------- units
# The units of the channels and of the inputs are the model's, declared with their names
# (quadsmc.vehicle.paper_model.CHANNEL_UNITS, INPUT_UNITS): a signal of a channel has its
# channel's unit per second to the power of its order of differentiation (`signal_unit`).
#: Units of the signals that are no channel's: rotors, the rigid body's own states, the
#: accelerometer.
OTHER_UNITS = {
    "residual_rotor_speed": "rad/s",
    **{f"thrust_{i}": "N" for i in range(1, 5)},
    **{f"{w}_speed_{i}": "rad/s" for w in ("rotor", "motor") for i in range(1, 5)},
    **{f"world_{a}": "m" for a in "xyz"},
    **{f"world_v{a}": "m/s" for a in "xyz"},
    **{f"body_{a}": "rad/s" for a in "pqr"},
    **{f"quat_{a}": "dimensionless" for a in "wxyz"},
    **{f"accelerometer_{a}": "m/s^2" for a in "xyz"},
}
#: A per-channel signal ``{prefix}{channel}{suffix}`` -> its order of differentiation:
#: states and their rates, references and their derivatives, the position loop's attitude
#: commands, accelerations, disturbances (accelerations, `quadsmc.inputs.disturbances`),
#: tracking errors, and of the controllers' internals those whose unit is the channel's:
#: the sliding surfaces s (eq. 32), sigma (eq. 36) and the adaptive gain k_hat (a jerk,
#: eqs. 40-42), as the figures label them. Other internals (V2, mu, ...) mix units and
#: have none here.
_ORDERS = {
    ("", ""): 0,
    ("", "_rate"): 1,
    **{(p, ""): 0 for p in ("ref_", "cmd_", "e_")},
    **{(p, f"_d{k}"): k for p in ("ref_", "cmd_") for k in (1, 2, 3)},
    ("edot_", ""): 1,
    ("s_", ""): 1,
    ("accel_", ""): 2,
    ("accel_used_", ""): 2,
    ("dist_", ""): 2,
    ("sigma_", ""): 2,
    ("k_hat_", ""): 3,
}
_PER_TIME = ("", "/s", "/s^2", "/s^3")


def signal_unit(name: str) -> str | None:
    """The SI unit of the signal ``name`` (as `quadsmc.Result` names it), or None where
    quadsmc declares none (controller internals of mixed units such as ``V2``).

    Examples
    --------
    >>> signal_unit("roll_rate"), signal_unit("ref_altitude_d2"), signal_unit("thrust")
    ('rad/s', 'm/s^2', 'N')
    >>> signal_unit("held_roll_torque"), signal_unit("k_hat_yaw"), signal_unit("V2")
    ('N m', 'rad/s^3', None)
    """
    if name in INPUT_UNITS:
        return INPUT_UNITS[name]
    if name.startswith("held_") and name[5:] in INPUT_UNITS:  # the sampled control's
        return INPUT_UNITS[name[5:]]
    if name in OTHER_UNITS:
        return OTHER_UNITS[name]
    for (prefix, suffix), order in _ORDERS.items():
        if name.startswith(prefix) and name.endswith(suffix):
            channel = name[len(prefix) : len(name) - len(suffix)]
            if channel in CHANNEL_UNITS:
                return CHANNEL_UNITS[channel] + _PER_TIME[order]
    return None


def signal_units(names) -> dict[str, str]:
    """``{name: unit}`` of those of ``names`` that have a unit (`signal_unit`)."""
    return {n: u for n in names if (u := signal_unit(n)) is not None}


def derive_signals(
    scenario: Scenario,
    packed: Packed,
    t: np.ndarray,
    ys: np.ndarray,
    means: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """All named signals from the saved closed-loop states (re-evaluating the closed loop).

    ``means`` (samples, `quadsmc.sim.scalar.N_MEANS`): the kernel's averages of the input the
    plant integrated over each saved interval (`quadsmc.sim.scalar.integrate_one`), so that the
    input (and the rotor thrusts) recorded at t_k are those applied over [t_k, t_(k+1));
    rows it lacks (NaN, or no ``means`` at all: the last sample, a scipy result,
    `quadsmc.sim.engine.evaluate`) get the values at the instant. Everything else (states,
    accelerations, references, disturbances, the controller's internals, rotor speeds) is
    the value at the instant t_k."""
    n = t.size
    ny = ys.shape[1]
    dys = np.zeros((n, ny))
    refs = np.zeros((n, N_REF))
    dists = np.zeros((n, 6))
    diags = np.zeros((n, kernel.MAX_DIAG))
    views = np.zeros((n, 12))
    dviews = np.zeros((n, 12))
    accels = np.zeros((n, 3))
    means = (
        np.array(means[:n], dtype=np.float64, order="C")
        if means is not None
        else np.full((n, kernel.N_MEANS), np.nan)
    )
    if n:
        kernel.observe(
            t,
            ys,
            packed.cid,
            packed.pp,
            packed.cp,
            packed.rtab,
            packed.dtab,
            dys,
            refs,
            dists,
            diags,
            views,
            dviews,
            accels,
            means,
        )
        if packed.pp[E.ideal] == 1.0:
            kernel.rotor_signals(means, packed.pp)
    us = means[:, kernel.M_INPUT : kernel.M_INPUT + 4]
    thrusts = means[:, kernel.M_THRUST : kernel.M_THRUST + 4]
    speeds = means[:, kernel.M_SPEED : kernel.M_SPEED + 4]
    sig = {}
    # The paper-form state first (the rigid body's Euler-form view), then the plant's own
    # states where they differ, then the controller's.
    for j, name in enumerate(STATE_NAMES):
        sig[name] = views[:, j]
    for j, name in enumerate(packed.labels):
        sig[name] = ys[:, j]
    for j, name in enumerate(INPUT_NAMES):
        # the input applied over the step from t (the plant's; on the realistic vehicle
        # what the actuators were asked for, which the rotors may not follow)
        sig[name] = np.ascontiguousarray(us[:, j])
    for j in range(4):
        sig[f"thrust_{j + 1}"] = np.ascontiguousarray(thrusts[:, j])
        sig[f"rotor_speed_{j + 1}"] = np.ascontiguousarray(speeds[:, j])
    sig["residual_rotor_speed"] = speeds[:, 1] + speeds[:, 3] - speeds[:, 0] - speeds[:, 2]
    if scenario.sensors.accelerometer:
        # the specific force as measured (noise and bias included), body axes, m/s^2
        for j, axis in enumerate("xyz"):
            sig[f"accelerometer_{axis}"] = accels[:, j]
    for i, c in enumerate(CHANNELS):
        for d, suffix in enumerate(("", "_d1", "_d2", "_d3")):
            sig[f"ref_{c}{suffix}"] = refs[:, 4 * i + d]
        sig[f"accel_{c}"] = dviews[:, 6 + i]
    if scenario.position.enabled or any(r.channel in ("x", "y") for r in scenario.reference):
        for i, c in enumerate(REF_CHANNELS[4:], start=4):
            for d, suffix in enumerate(("", "_d1", "_d2", "_d3")):
                sig[f"ref_{c}{suffix}"] = refs[:, 4 * i + d]
    for j, c in enumerate(DIST_CHANNELS):
        sig[f"dist_{c}"] = dists[:, j]
    # The controller names its own diagnostics (each controller has its own internals).
    sig.update(scenario.controller.diagnostics(diags, sig))
    return sig
