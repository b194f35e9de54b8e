"""Rotors as actuators: thrust limits from the rotor speed range, first-order motor lag,
rotor-speed quantisation, and allocation of the commanded input under saturation.

The paper's model has none of these (its thrusts are instantaneous and may be negative,
erratum E17); each is an option of the scenario's ``[actuators]`` table, off by default.

Per rotor, the command chain is::

    u (tau_phi, tau_theta, tau_psi, T)  -> f_cmd = mixer^-1(u)           (eq. 10 inverted)
    f_cmd -> allocated into [f_min, f_max] = [k w_min^2, k w_max^2]      (``allocation``)
    w_cmd = sqrt(f_alloc / k), rounded to a multiple of ``speed_quantum``
    w' = (w_cmd - w) / motor_time_constant   (a state per rotor; w = w_cmd when 0)
    f = k w^2  -> the plant

Allocation ``attitude_first`` keeps the torques and moves the collective thrust into the
range that fits them, scaling the torques down only when even that is impossible (the
usual priority of flight stacks: a vehicle that keeps its attitude can recover its
altitude); ``clip`` clips each rotor independently (what a naive implementation does).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from quadsmc.core.jit import jit
from quadsmc.vehicle.paper_model import P_INV_ARM, P_INV_C, P_K

ALLOCATIONS = {"attitude_first": 0, "clip": 1}


@dataclass(frozen=True)
class Actuators:
    """Rotor limits and dynamics. Defaults: the paper's ideal rotors (all off).

    Attributes
    ----------
    max_rotor_speed : float
        w_max, rad/s; ``inf`` means unlimited (and then negative thrust is allowed, as in
        the paper). A finite value also makes thrust non-negative. Range (0, inf].
    min_rotor_speed : float
        w_min, rad/s, the idle speed a spinning rotor cannot go below (with a finite
        ``max_rotor_speed``). Range [0, max_rotor_speed).
    motor_time_constant : float
        tau_m of the first-order lag from commanded to actual rotor speed, s; 0 means
        instantaneous (no rotor states). Range [0, inf).
    speed_quantum : float
        Resolution of the commanded rotor speed (e.g. an ESC's command step), rad/s; 0
        means continuous. Range [0, inf).
    allocation : str
        ``attitude_first`` or ``clip`` (see the module docstring).
    """

    max_rotor_speed: float = math.inf
    min_rotor_speed: float = 0.0
    motor_time_constant: float = 0.0
    speed_quantum: float = 0.0
    allocation: str = "attitude_first"

    @property
    def limited(self) -> bool:
        return math.isfinite(self.max_rotor_speed)

    @property
    def ideal(self) -> bool:
        """True when the rotors are the paper's: no limit, no lag, no quantisation."""
        return not self.limited and self.motor_time_constant == 0 and self.speed_quantum == 0

    def max_thrust(self, plant) -> float:
        """Largest thrust of one rotor, N."""
        return plant.thrust_factor * self.max_rotor_speed**2

    def to_dict(self) -> dict:
        return asdict(self)

    def pack(self) -> list:
        """(limited, w_min, w_max, tau_m, quantum, allocation) for the kernel."""
        return [
            1.0 if self.limited else 0.0,
            self.min_rotor_speed,
            self.max_rotor_speed if self.limited else 0.0,
            self.motor_time_constant,
            self.speed_quantum,
            float(ALLOCATIONS[self.allocation]),
        ]


@jit
def allocate(u0, u1, u2, u3, p, limited, f_min, f_max, alloc, f):
    """Rotor thrusts for the generalised input (u0..u3) within [f_min, f_max], into
    ``f`` (4); without limits the mixer's inverse (possibly negative thrusts)."""
    a = 0.5 * (u3 + u2 * p[P_INV_C])
    b = 0.5 * (u3 - u2 * p[P_INV_C])
    inv_arm = p[P_INV_ARM]
    f[0] = 0.5 * (a - u0 * inv_arm)
    f[1] = 0.5 * (b + u1 * inv_arm)
    f[2] = 0.5 * (a + u0 * inv_arm)
    f[3] = 0.5 * (b - u1 * inv_arm)
    if limited == 0.0:
        return
    if alloc == 1:
        for j in range(4):
            f[j] = min(f_max, max(f_min, f[j]))
        return
    # attitude first: f_j = c + d_j with c = T/4 and d_j the torque part
    c = 0.25 * u3
    dmin = 1e300
    dmax = -1e300
    for j in range(4):
        d = f[j] - c
        dmin = min(dmin, d)
        dmax = max(dmax, d)
    span = dmax - dmin
    room = f_max - f_min
    scale = 1.0
    if span > room:
        scale = room / span
        c = f_min - scale * dmin
    else:
        c = min(f_max - dmax, max(f_min - dmin, c))
    for j in range(4):
        f[j] = c + scale * (f[j] - 0.25 * u3)


@jit
def commanded_speed(thrust, inv_k, quantum):
    """Rotor speed for a thrust (signed when the thrust is negative, as the paper's),
    rounded to the nearest multiple of ``quantum`` when it is positive."""
    w = math.sqrt(abs(thrust) * inv_k)
    if quantum > 0.0:
        w = quantum * math.floor(w / quantum + 0.5)
    return w if thrust >= 0.0 else -w


@jit
def rotor_thrust(w, p):
    """f = k w |w| (N): a rotor spun backwards pushes backwards."""
    return p[P_K] * w * abs(w)


__all__ = ["ALLOCATIONS", "Actuators", "allocate", "commanded_speed", "rotor_thrust"]
