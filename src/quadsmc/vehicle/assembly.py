"""The plant the engine integrates: the paper's model or the rigid body, behind actuators.

``[dynamics] model`` chooses the equations (``paper``: eqs. 16-20, the default; ``rigid_body``:
`quadsmc.vehicle.rigid_body`), ``[actuators]`` the rotors (`quadsmc.vehicle.actuators`). The
packed vehicle parameters are the plant's 21 (`quadsmc.vehicle.params.PLANT_LAYOUT`) followed
by the `VEHICLE` layout below (offsets ``E.<field>``). The plant's states come first in the
closed-loop state: the model's (12 or 13), then one rotor speed per rotor when the motors
lag.

Every consumer of the plant (controllers, references, disturbances, metrics) sees the
12-entry *view* of `quadsmc.vehicle.paper_model.STATE_NAMES`: the state itself for the paper's
model, the Euler-form state for the rigid body.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.vehicle.actuators import allocate, commanded_speed, rotor_thrust
from quadsmc.vehicle.aerodynamics import (
    body_airspeed,
    body_rotation,
    ground_effect_gain,
    rotor_drag_wrench,
)
from quadsmc.vehicle.paper_model import (
    N_PLANT_PARAM,
    P_ARM,
    P_INV_IX,
    P_INV_IY,
    P_INV_IZ,
    P_INV_K,
    P_INV_MASS,
    STATE_NAMES,
    attitude_trig,
    plant_rhs_with_residual,
)
from quadsmc.vehicle.rigid_body import (
    N_RB,
    RB_STATE_NAMES,
    euler_accelerations,
    euler_view,
    rigid_body_rhs,
)
from quadsmc.vehicle.sensors import N_SENSOR_PARAM, Sensors
from quadsmc.vehicle.wind import N_WIND_PARAM, Wind, wind_velocity

#: The packed vehicle vector after the plant's `N_PLANT_PARAM`, declared once: the model
#: (`MODELS`), whether the plant is the ideal paper plant, the linear drag per axis, the
#: rotor aerodynamics (`quadsmc.vehicle.aerodynamics`: ground effect and its geometry,
#: whether rotor drag or blade flapping acts, k_d, k_z, A_flap, the hubs' height), the
#: rotors (`quadsmc.vehicle.actuators.Actuators.pack`: limited, w_min, w_max, tau_m,
#: quantum, allocation), the plant's state count; the sensors
#: (`quadsmc.vehicle.sensors`), the noise seed, the start time and whether any sensor is
#: not ideal; sampled control (plant steps per control sample, 0: continuous; the delay in
#: plant steps; where the held input starts in the plant's states); the wind (whether there
#: is any, then `quadsmc.vehicle.wind`'s parameters). The position loop's parameters
#: follow the vehicle's (`quadsmc.controllers.position.POSITION_PARAMS`, which starts at
#: `N_VEHICLE_PARAM`): the outer loop is a controller, declared in its own layer.
VEHICLE = Layout(
    "Vehicle",
    (
        ("kind", 1),
        ("ideal", 1),
        ("drag_x", 1),
        ("drag_y", 1),
        ("drag_z", 1),
        ("ground_effect", 1),
        ("rotor_radius", 1),
        ("rotor_height", 1),
        ("rotor_aero", 1),
        ("rotor_drag_inplane", 1),
        ("rotor_drag_axial", 1),
        ("blade_flapping", 1),
        ("hub_height", 1),
        ("limited", 1),
        ("wmin", 1),
        ("wmax", 1),
        ("tau", 1),
        ("quant", 1),
        ("alloc", 1),
        ("nplant", 1),
        ("sensors", N_SENSOR_PARAM),
        ("seed", 1),
        ("t0", 1),
        ("noisy", 1),
        ("ctrl_every", 1),
        ("delay", 1),
        ("held", 1),
        ("windy", 1),
        ("wind", N_WIND_PARAM),
    ),
    start=N_PLANT_PARAM,
    module=__name__,
)
VehicleOffsets = VEHICLE.offsets_type
#: Offsets of the vehicle's fields in the packed vector: ``pp[E.tau]`` (compiled code reads
#: them as constants).
E = VEHICLE.offsets
N_VEHICLE_PARAM = VEHICLE.end


def __getattr__(name: str):
    # the 0.x names of the offsets (E_TAU for E.tau, ...)
    if name.startswith("E_") and name[2:].lower() in E._fields:
        return getattr(E, name[2:].lower())
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


MODELS = {"paper": 0, "rigid_body": 1}
MOTOR_NAMES = tuple(f"motor_speed_{j}" for j in range(1, 5))


@dataclass(frozen=True)
class Dynamics:
    """Which equations of motion the plant integrates.

    Attributes
    ----------
    model : str
        ``paper`` (eqs. 16-20, small-angle Euler model; the default) or ``rigid_body``
        (Newton-Euler with a quaternion, `quadsmc.vehicle.rigid_body`).
    linear_drag : tuple of 3 float
        Linear drag D per axis (x, y, z), N s/m: a force -D v on the vehicle's velocity
        relative to the air, through which wind acts (`quadsmc.vehicle.wind`). Range [0, inf).
    ground_effect : bool
        Rotor thrust in ground effect (Cheeseman & Bennett 1955): each rotor's thrust is
        its out-of-ground-effect thrust times 1 / (1 - (R / (4 h))^2), h the rotor's height
        above the ground at z = 0 (``rotor_height`` + altitude), taken no lower than R / 2
        (where the formula gives 4/3; it is not valid closer). The paper's flight starts on
        the ground (z = 0). Default false.
    rotor_radius : float
        R of the ground-effect model, m. Range (0, inf).
    rotor_height : float
        Height of the rotor discs above the ground when the vehicle is at altitude 0, m.
        Range (0, inf).
    rotor_drag : tuple of 2 float
        (k_d, k_z) of each rotor's drag (`quadsmc.vehicle.aerodynamics`; Mahony, Kumar &
        Corke 2012): rotor j at speed w_j gets the in-plane force -k_d w_j (v_x, v_y) and
        the thrust change -k_z w_j v_z for the vehicle's body-frame velocity v relative
        to the air; N per (m/s) per (rad/s), i.e. kg/rad. Default (0, 0): none. Range
        [0, inf) each.
    blade_flapping : float
        A_flap of the rotor discs' tilt away from the in-plane airspeed (Hoffmann et al.
        2007), rad per m/s: each thrust f_j gets the in-plane component
        -f_j A_flap (v_x, v_y). Default 0: none. Range [0, inf).
    hub_height : float
        Height of the rotor hubs above the centre of mass, m: the lever of the rotors'
        in-plane forces (rotor drag, blade flapping), which pitch the vehicle away from
        its motion through it. Default 0. Range [0, inf).

    Examples
    --------
    A scenario's ``[dynamics]`` table fills these fields:

    >>> import quadsmc
    >>> d = quadsmc.load_scenario("paper-realistic", ["dynamics.rotor_drag=[1e-4,2e-4]"]).dynamics
    >>> d.model, d.rotor_drag, d.rotor_aerodynamics
    ('rigid_body', (0.0001, 0.0002), True)
    """

    model: str = "paper"
    linear_drag: tuple = (0.0, 0.0, 0.0)
    ground_effect: bool = False
    rotor_radius: float = 0.1
    rotor_height: float = 0.1
    rotor_drag: tuple = (0.0, 0.0)
    blade_flapping: float = 0.0
    hub_height: float = 0.0

    @property
    def rotor_aerodynamics(self) -> bool:
        """Whether rotor drag or blade flapping acts."""
        return bool(any(self.rotor_drag) or self.blade_flapping)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class Control:
    """How the controller runs: continuously (the paper) or as a flight computer would.

    Attributes
    ----------
    rate : float
        Controller sample rate, Hz; 0 (the default) means continuous time, the controller's
        states advanced by the same RK4 as the plant. With a rate, at each sample the
        sensors are read, the control law is evaluated and its states advanced by one
        forward-Euler step of the sample period (the integrated control of eq. 39
        included: u_{k+1} = u_k + T u'_k), and the input is held (zero-order hold) while
        the plant is integrated at ``solver.dt``; the rate must divide 1/solver.dt.
        Range [0, 1/solver.dt].
    delay : float
        Computation delay between a sample and the moment its input is applied, s: a
        multiple of solver.dt, at most one sample period. Range [0, 1/rate].
    """

    rate: float = 0.0
    delay: float = 0.0

    def to_dict(self) -> dict:
        return asdict(self)

    def steps(self, dt: float) -> tuple:
        """(plant steps per sample, delay in plant steps); (0, 0) when continuous."""
        if self.rate <= 0:
            return 0, 0
        return int(round(1.0 / (self.rate * dt))), int(round(self.delay / dt))


HELD_NAMES = ("held_roll_torque", "held_pitch_torque", "held_yaw_torque", "held_thrust")


def n_model_states(dynamics) -> int:
    return N_RB if dynamics.model == "rigid_body" else len(STATE_NAMES)


def plant_labels(dynamics, actuators, control=Control()) -> tuple:
    base = RB_STATE_NAMES if dynamics.model == "rigid_body" else STATE_NAMES
    return (
        base
        + (MOTOR_NAMES if actuators.motor_time_constant > 0 else ())
        + (HELD_NAMES if control.rate > 0 else ())
    )


def pack_vehicle(
    plant,
    dynamics,
    actuators,
    sensors=Sensors(),
    seed=0,
    t0=0.0,
    dt=1e-3,
    control=Control(),
    wind=Wind(),
    position=None,
) -> np.ndarray:
    """Packed parameters of plant + dynamics + actuators + sensors + control + wind for the
    kernel (``dt``: the RK4 step, the default noise sample period), then, when
    ``position`` (a `quadsmc.controllers.position.Position`) is given, the position loop's
    (`quadsmc.controllers.position.POSITION_PARAMS`), which the kernel reads: the engine
    always gives it."""
    outer_loop = position is not None and position.enabled
    ideal = (
        dynamics.model == "paper"
        and actuators.ideal
        and sensors.ideal
        and control.rate <= 0
        and not any(dynamics.linear_drag)
        and not dynamics.ground_effect
        and not dynamics.rotor_aerodynamics
        and wind.calm
        and not outer_loop
    )
    held = n_model_states(dynamics) + (4 if actuators.motor_time_constant > 0 else 0)
    n = held + (4 if control.rate > 0 else 0)
    every, delay = control.steps(dt)
    limited, wmin, wmax, tau, quant, alloc = actuators.pack()
    drag_x, drag_y, drag_z = (float(d) for d in dynamics.linear_drag)
    rest = VEHICLE.pack(
        kind=float(MODELS[dynamics.model]),
        ideal=1.0 if ideal else 0.0,
        drag_x=drag_x,
        drag_y=drag_y,
        drag_z=drag_z,
        ground_effect=1.0 if dynamics.ground_effect else 0.0,
        rotor_radius=float(dynamics.rotor_radius),
        rotor_height=float(dynamics.rotor_height),
        rotor_aero=1.0 if dynamics.rotor_aerodynamics else 0.0,
        rotor_drag_inplane=float(dynamics.rotor_drag[0]),
        rotor_drag_axial=float(dynamics.rotor_drag[1]),
        blade_flapping=float(dynamics.blade_flapping),
        hub_height=float(dynamics.hub_height),
        limited=limited,
        wmin=wmin,
        wmax=wmax,
        tau=tau,
        quant=quant,
        alloc=alloc,
        nplant=float(n),
        sensors=sensors.pack(dt),
        seed=float(seed),
        t0=float(t0),
        noisy=0.0 if sensors.ideal else 1.0,
        ctrl_every=float(every),
        delay=float(delay),
        held=float(held),
        windy=0.0 if wind.calm else 1.0,
        wind=wind.pack(seed),
    )
    loop = [] if position is None else position.pack()
    return np.concatenate([plant.pack(), rest, loop])


def initial_plant_state(x12, plant, dynamics, actuators, control=Control()) -> np.ndarray:
    """Plant state whose view is the scenario's initial state ``x12``; lagging motors start
    at the speed that holds hover thrust (within their limits); a held input starts at 0 and
    takes the controller's first output at the first sample, before the first step."""
    from quadsmc.vehicle.rigid_body import rigid_state_from_euler

    base = rigid_state_from_euler(x12) if dynamics.model == "rigid_body" else np.array(x12)
    if actuators.motor_time_constant > 0:
        w = math.sqrt(plant.hover_thrust / (4 * plant.thrust_factor))
        if actuators.limited:
            w = min(max(w, actuators.min_rotor_speed), actuators.max_rotor_speed)
        base = np.concatenate([base, np.full(4, w)])
    if control.rate > 0:
        base = np.concatenate([base, np.zeros(4)])
    return base


@jit
def vehicle_rhs(y, u, dist, pp, trig, f, w, cv, cdv, wind, dy):
    """Plant derivative ``dy[0:n_plant]`` for the commanded input ``u``; leaves the rotor
    thrusts and speeds actually produced in ``f`` and ``w`` and the derivative of the view
    ``cv[0:12]`` (the true view, already filled by `view`) in ``cdv[0:12]``; ``wind`` is
    the wind velocity (paper axes, m/s) the rotors' drag sees."""
    allocate(
        u[0],
        u[1],
        u[2],
        u[3],
        pp,
        pp[E.limited],
        pp[E.wmin] ** 2 / pp[P_INV_K],
        pp[E.wmax] ** 2 / pp[P_INV_K],
        pp[E.alloc],
        f,
    )
    nm = 12 if pp[E.kind] == 0.0 else N_RB
    tau = pp[E.tau]
    for j in range(4):
        wc = commanded_speed(f[j], pp[P_INV_K], pp[E.quant])
        if pp[E.limited] != 0.0:  # a rounded command stays within the rotor's range
            wc = min(pp[E.wmax], max(pp[E.wmin], wc))
        if tau > 0.0:
            w[j] = y[nm + j]
            dy[nm + j] = (wc - w[j]) / tau
        else:
            w[j] = wc
        f[j] = rotor_thrust(w[j], pp)
    if pp[E.ground_effect] != 0.0:
        # in ground effect each rotor gives more thrust for its speed, at the rotors'
        # height above the ground at z = 0 (the view's altitude cv[3])
        gain = ground_effect_gain(cv[3], pp[E.rotor_radius], pp[E.rotor_height])
        for j in range(4):
            f[j] *= gain
    aero = pp[E.rotor_aero] != 0.0
    fx = fy = mx = my = mz = 0.0
    rot = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    if aero:
        # rotor drag and blade flapping: the axial part changes the thrusts f, the
        # in-plane force and its moment are added to the body's below
        rot = body_rotation(cv)
        air = body_airspeed(cv, wind, rot)
        fx, fy, mx, my, mz = rotor_drag_wrench(
            f,
            w,
            air,
            pp[P_ARM],
            pp[E.rotor_drag_inplane],
            pp[E.rotor_drag_axial],
            pp[E.blade_flapping],
            pp[E.hub_height],
        )
    # the in-plane force in the world frame (x, y along minus the paper's, z up)
    gx = rot[0] * fx + rot[1] * fy
    gy = rot[3] * fx + rot[4] * fy
    gz = rot[6] * fx + rot[7] * fy
    omega = w[1] + w[3] - w[0] - w[2]
    if pp[E.kind] == 0.0:
        plant_rhs_with_residual(y, f, omega, dist, pp, trig, dy)
        # linear drag on the paper's x, y and altitude (the model of eq. 16 has none)
        dy[9] -= pp[E.drag_z] * pp[P_INV_MASS] * y[9]
        dy[10] -= pp[E.drag_x] * pp[P_INV_MASS] * y[10]
        dy[11] -= pp[E.drag_y] * pp[P_INV_MASS] * y[11]
        if aero:
            dy[6] += mx * pp[P_INV_IX]
            dy[7] += my * pp[P_INV_IY]
            dy[8] += mz * pp[P_INV_IZ]
            dy[9] += gz * pp[P_INV_MASS]
            dy[10] -= gx * pp[P_INV_MASS]
            dy[11] -= gy * pp[P_INV_MASS]
        for j in range(12):
            cdv[j] = dy[j]
    else:
        rigid_body_rhs(
            y,
            0,
            f[0],
            f[1],
            f[2],
            f[3],
            omega,
            dist,
            pp,
            pp[E.drag_x],
            pp[E.drag_y],
            pp[E.drag_z],
            dy,
        )
        if aero:
            dy[3] += gx * pp[P_INV_MASS]
            dy[4] += gy * pp[P_INV_MASS]
            dy[5] += gz * pp[P_INV_MASS]
            dy[10] += mx * pp[P_INV_IX]
            dy[11] += my * pp[P_INV_IY]
            dy[12] += mz * pp[P_INV_IZ]
        euler_accelerations(y, 0, dy, cv, cdv)


@jit
def wind_now(t, pp):
    """The wind velocity (x, y, up in the paper's axes, m/s) at time t."""
    return (
        wind_velocity(t, pp, E.wind, 0),
        wind_velocity(t, pp, E.wind, 1),
        wind_velocity(t, pp, E.wind, 2),
    )


@jit
def add_wind_drag(pp, v, dist, wx, wy, wz):
    """The accelerations of the wind (wx, wy, wz) through the linear drag (see
    `quadsmc.vehicle.wind`) added to ``dist``; ``v`` is the true view (its x, y rates give
    the air-relative velocity of the torque)."""
    inv_m = pp[P_INV_MASS]
    h = pp[E.wind + 8]
    dist[4] += pp[E.drag_x] * wx * inv_m
    dist[5] += pp[E.drag_y] * wy * inv_m
    dist[3] += pp[E.drag_z] * wz * inv_m
    # Torque h e_z x F of the drag on the air-relative velocity; body x and y point along
    # -x and -y of the paper's axes, hence the signs.
    dist[0] += h * pp[E.drag_y] * (wy - v[11]) * pp[P_INV_IX]
    dist[1] += -h * pp[E.drag_x] * (wx - v[10]) * pp[P_INV_IY]


@jit
def add_wind(t, pp, v, dist):
    """The wind's accelerations at time t through the linear drag added to ``dist``
    (`wind_now`, then `add_wind_drag`)."""
    wx, wy, wz = wind_now(t, pp)
    add_wind_drag(pp, v, dist, wx, wy, wz)


@jit
def view(y, pp, cv, trig):
    """The 12-entry view of the plant state into ``cv[0:12]`` and its attitude trig."""
    if pp[E.kind] == 0.0:
        for j in range(12):
            cv[j] = y[j]
        attitude_trig(y, trig)
        return
    sphi, cphi, stheta, ctheta = euler_view(y, 0, cv)
    trig[0] = sphi
    trig[1] = cphi
    trig[2] = stheta
    trig[3] = ctheta


__all__ = [
    "Dynamics",
    "MODELS",
    "add_wind",
    "add_wind_drag",
    "N_VEHICLE_PARAM",
    "initial_plant_state",
    "pack_vehicle",
    "plant_labels",
    "vehicle_rhs",
    "view",
    "wind_now",
]
