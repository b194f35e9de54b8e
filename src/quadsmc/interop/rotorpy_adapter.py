"""Fly RotorPy's multirotor with a quadsmc controller.

`RotorPyController` implements RotorPy's controller interface, ``update(t, state,
flat_output) -> dict``: it wraps one of quadsmc's attitude-and-altitude controllers
(default the proposed ``asotbsmc``) and quadsmc's outer position loop
(`quadsmc.controllers.position`), so that the x, y, z and yaw of any RotorPy trajectory are
followed. The compiled control laws are the engine's, called through
`quadsmc.interop`; frames, units and the rotor allocation are
`quadsmc.interop.rotorpy_frames`.

The discrete rule. RotorPy calls ``update`` once per simulation step and holds the returned
command over the step (zero-order hold). The controller's internal states z (integrals,
the integrated control of eq. 39, adaptive gains) and the position loop's command-filter
states p advance by forward Euler over the time elapsed between calls, h_k = t_k - t_{k-1},
taken from ``t``::

    z_k = z_{k-1} + h_k f(z_{k-1}, x_{k-1}, r_{k-1}, a_{k-1})        (the same for p)
    u_k = output(z_k, x_k, r_k)

(x the measured view, r the reference, a the channel accelerations). This is quadsmc's
own sampled-control law (``[control] rate``, ``quadsmc.sim.scalar._sample``), with each step
taken at the next call because only then is the sample period known. A call at an earlier
time than the last starts a new flight (the states are initialised again); a call at the
same time advances nothing.

The command. The generalised input (three body moments, N m, and the thrust, N) is
allocated to rotor speeds through RotorPy's own rotor geometry, ``k_eta`` and ``k_m``
(`quadsmc.interop.rotorpy_frames.motor_speeds`) and returned as ``cmd_motor_speeds``, for
the Multirotor's default ``control_abstraction='cmd_motor_speeds'``, which sends them to
the rotors with no low-level controller of RotorPy's in between. The same command is also
returned as ``cmd_motor_thrusts`` and as ``cmd_thrust`` + ``cmd_moment``, so
``'cmd_motor_thrusts'`` and ``'cmd_ctbm'`` fly identically (RotorPy's allocation is the
same matrix); the other abstractions would replace quadsmc's attitude control by
RotorPy's and are not served.

The named gain sets, RotorPy's vehicles by name and the controller and position loop made
from names and overrides are `quadsmc.interop.rotorpy_setup` (its names are reachable here
too). RotorPy is an optional dependency (``pip install rotorpy``), imported only to look a
vehicle up by name and by `fly`.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from quadsmc.controllers import CONTROLLERS  # noqa: F401
from quadsmc.controllers.position import (  # noqa: F401
    N_POSITION_STATE,
    POSITION_STATE_NAMES,
    Position,
    position_loop,
)
from quadsmc.core.schema import ConfigError, check_section  # noqa: F401
from quadsmc.inputs.disturbances import pack_disturbances
from quadsmc.interop.python_control import controller_input, controller_rates, plant_derivative
from quadsmc.interop.rotorpy_frames import (
    REF_OFFSET,
    ROTORPY_GRAVITY,
    attitude_quaternion,
    check_quad_params,
    euler_state,
    hover_state,
    motor_speeds,
    plant_params_from_rotorpy,
    reference_vector,
    wrap_angle,
    wrench_matrix,
)
from quadsmc.interop.rotorpy_setup import (  # noqa: F401
    ROTORPY_VEHICLES,
    TUNINGS,
    _check_tuning,
    make_controller,
    make_position,
    require_rotorpy,
    rotorpy_quad_params,
)
from quadsmc.scenario.specs import POSITION_SPECS  # noqa: F401

#: How the controller's channel accelerations (roll'', pitch'', yaw'', z'') are obtained:
#: ``model``, the design model's f + g u at the measured state and the command (what
#: quadsmc.interop hands a controller); ``difference``, the backward difference of the
#: measured Euler rates and climb rate over the last control period (a flight computer
#: differentiating its gyro, one period late; the first call uses ``model``).
ACCELERATION_SOURCES = ("model", "difference")


class RotorPyController:
    """A quadsmc controller with quadsmc's position loop, behind RotorPy's controller
    interface.

    Parameters
    ----------
    quad_params : dict or str
        RotorPy vehicle parameters (``rotorpy.vehicles.hummingbird_params.quad_params``) or
        a vehicle name, ``hummingbird`` or ``crazyflie``. The controller's design model is
        `quadsmc.interop.rotorpy_frames.plant_params_from_rotorpy` of it, and the command is
        allocated to the rotors through its geometry, ``k_eta`` and ``k_m``.
    controller : str or controller instance
        Attitude-and-altitude controller: a registered name (default ``asotbsmc``, the
        paper's) or a controller object.
    gains : dict, optional
        Controller fields to override (e.g. ``{"alpha": [...]}``), validated by name.
    position : Position or dict, optional
        The outer loop: a `quadsmc.controllers.position.Position` as it is, or fields replacing
        the ``tuning``'s (``proportional`` 1/s^2, ``derivative`` 1/s, ``filter_bandwidth``
        rad/s, ``max_tilt`` rad); ``enabled`` is always true.
    tuning : str
        Named gain set of `TUNINGS`: ``rotorpy`` (default) or ``paper``; ``gains`` and
        ``position`` are applied on top of it.
    acceleration : str
        Channel-acceleration source, one of `ACCELERATION_SOURCES`; default
        ``difference`` (the measured acceleration of the paper's assumption A1, as well
        as a sampled controller can have it).
    anti_windup : bool
        For a controller with thrust bounds (``asotbsmc``): set them to what the rotors can
        give, 4 k_eta w_min^2 .. 4 k_eta w_max^2 N, so the integrated thrust does not wind
        up against saturated rotors (the paper's law has no bound). Default true.
    gravity : float
        m/s^2 (RotorPy's vehicle uses 9.81).

    Attributes
    ----------
    model : PlantParams
        The design model.
    controller : object
        The quadsmc controller (its gains as used).
    position : Position
        The position loop.

    Notes
    -----
    Fly it with the Multirotor's default ``control_abstraction='cmd_motor_speeds'`` (or
    ``'cmd_motor_thrusts'``, ``'cmd_ctbm'``: the same rotor commands; see the module
    docstring). The states advance by the module's discrete rule at the rate RotorPy calls
    ``update``.

    Examples
    --------
    A hummingbird released 0.2 m beside the hover point, in RotorPy's own simulation:

    >>> import numpy as np
    >>> from rotorpy.environments import Environment
    >>> from rotorpy.trajectories.hover_traj import HoverTraj
    >>> from rotorpy.vehicles.multirotor import Multirotor
    >>> from quadsmc.interop.rotorpy_adapter import RotorPyController, rotorpy_quad_params
    >>> from quadsmc.interop.rotorpy_frames import hover_state
    >>> qp = rotorpy_quad_params("hummingbird")
    >>> env = Environment(Multirotor(qp, hover_state(qp, position=(0.2, 0.0, 0.0))),
    ...                   RotorPyController(qp), HoverTraj(), sim_rate=100)
    >>> result = env.run(t_final=3.0, terminate=False)
    >>> bool(np.linalg.norm(result["state"]["x"][-1]) < 0.01)  # m from the hover point
    True
    """

    _t: float | None
    _x: np.ndarray
    _z: np.ndarray
    _dz: np.ndarray
    _p: np.ndarray
    _dp: np.ndarray

    def __init__(
        self,
        quad_params="hummingbird",
        controller="asotbsmc",
        gains=None,
        position=None,
        tuning="rotorpy",
        acceleration="difference",
        anti_windup=True,
        gravity=ROTORPY_GRAVITY,
    ):
        if isinstance(quad_params, str):
            quad_params = rotorpy_quad_params(quad_params)
        check_quad_params(quad_params)
        if acceleration not in ACCELERATION_SOURCES:
            raise ConfigError(
                f"acceleration = {acceleration!r}: allowed are {', '.join(ACCELERATION_SOURCES)}"
            )
        self.quad_params = quad_params
        self.model = plant_params_from_rotorpy(quad_params, gravity)
        ctrl: Any = make_controller(controller, gains, tuning)  # a dataclass: replace()d below
        if anti_windup and hasattr(ctrl, "thrust_min"):
            k4 = 4.0 * self.model.thrust_factor
            ctrl = replace(
                ctrl,
                thrust_min=k4 * float(quad_params["rotor_speed_min"]) ** 2,
                thrust_max=k4 * float(quad_params["rotor_speed_max"]) ** 2,
            )
        self.controller = ctrl
        self.position = make_position(position, tuning)
        self.acceleration = acceleration
        self._allocation = np.linalg.inv(wrench_matrix(quad_params))
        self._cp = ctrl.pack(self.model)
        self._pp = self.model.pack()
        self._pos = np.array(self.position.pack())
        self._no_disturbance = pack_disturbances([])
        self.reset()

    def reset(self):
        """Forget the flight: the next ``update`` initialises the states as at a start."""
        self._t = None

    @property
    def states(self) -> dict:
        """The controller's and the position loop's internal states by name (after the
        last update)."""
        if self._t is None:
            return {}
        names = tuple(self.controller.state_labels) + POSITION_STATE_NAMES
        return dict(zip(names, np.concatenate([self._z, self._p])))

    def update(self, t, state, flat_output) -> dict:
        """The command for RotorPy at time ``t`` (s).

        Parameters
        ----------
        t : float
            Time, s.
        state : dict
            RotorPy's vehicle state: ``x`` (m), ``v`` (m/s), ``q`` ([i, j, k, w]), ``w``
            (rad/s, body frame).
        flat_output : dict
            RotorPy's trajectory output: ``x``, ``x_dot``, ``x_ddot``, ``x_dddot`` (m,
            m/s, m/s^2, m/s^3), ``yaw`` (rad), ``yaw_dot`` (rad/s), optional ``yaw_ddot``.

        Returns
        -------
        dict
            ``cmd_motor_speeds`` (rad/s), ``cmd_motor_thrusts`` (N), ``cmd_thrust`` (N),
            ``cmd_moment`` (N m), ``cmd_q`` ([i, j, k, w]).
        """
        t = float(t)
        x = euler_state(state)
        ref = reference_vector(flat_output)
        # The measured yaw is taken on the reference's branch, so a heading that winds past
        # +/- pi is an error of a few rad, not of 2 pi.
        yaw = REF_OFFSET["yaw"]
        x[2] = ref[yaw] + wrap_angle(x[2] - ref[yaw])
        if self._t is None or t < self._t:
            self._start(t, x, ref)
        elif t > self._t:
            h = t - self._t
            self._z = self._z + h * self._dz
            self._p = self._p + h * self._dp
            if self.acceleration == "difference":
                self._acc = (x[6:10] - self._x[6:10]) / h
        dp = np.zeros(N_POSITION_STATE)
        position_loop(x, ref, self._p, 0, self._pos, 0, self.model.gravity, True, dp)
        cid = self.controller.kernel_id
        u = controller_input(cid, t, x, self._z, ref, self._cp)
        if self.acceleration == "model" or self._acc is None:
            acc = plant_derivative(t, x, u, self._pp, self._no_disturbance)[6:10]
        else:
            acc = self._acc
        self._dz = controller_rates(cid, t, x, self._z, ref, self._cp, acc)
        self._dp = dp
        self._t, self._x = t, x
        thrusts, speeds = motor_speeds(u, self.quad_params, self._allocation)
        return {
            "cmd_motor_speeds": speeds,
            "cmd_motor_thrusts": thrusts,
            "cmd_thrust": float(u[3]),
            "cmd_moment": u[0:3].copy(),
            "cmd_q": attitude_quaternion(
                ref[REF_OFFSET["roll"]], ref[REF_OFFSET["pitch"]], ref[yaw]
            ),
        }

    def _start(self, t, x, ref):
        # The filters start at rest at level flight, as the engine starts them.
        self._p = np.zeros(N_POSITION_STATE)
        self._z = np.asarray(self.controller.initial_state(x, ref, self.model), float)
        self._acc = None


def fly(
    trajectory,
    initial_state=None,
    t_final=5.0,
    quad_params="hummingbird",
    sim_rate=100,
    *,
    controller="asotbsmc",
    gains=None,
    position=None,
    tuning="rotorpy",
    acceleration="difference",
    anti_windup=True,
    gravity=ROTORPY_GRAVITY,
) -> dict:
    """Fly a RotorPy trajectory with a `RotorPyController` in RotorPy's Environment.

    Parameters
    ----------
    trajectory : object
        A RotorPy trajectory (``update(t)`` gives the flat output).
    initial_state : dict, optional
        RotorPy's initial vehicle state; default at rest at the trajectory's start, rotors
        at hover speed (`quadsmc.interop.rotorpy_frames.hover_state`).
    t_final : float
        Flight time, s (the flight is not ended early when the trajectory ends).
    quad_params : dict or str
        Vehicle parameters or name, as for `RotorPyController`.
    sim_rate : float
        RotorPy's simulation and control rate, Hz (RotorPy's default 100).
    controller, gains, position, tuning, acceleration, anti_windup
        As for `RotorPyController`.
    gravity : float
        Gravity the controller assumes, m/s^2 (RotorPy's by default).

    Returns
    -------
    dict
        RotorPy's result (``time``, ``state``, ``control``, ``flat``, ``exit``, ...).

    Examples
    --------
    >>> import numpy as np
    >>> from rotorpy.trajectories.hover_traj import HoverTraj
    >>> result = fly(HoverTraj(), t_final=1.0)
    >>> float(np.abs(result["state"]["x"][-1]).max()) < 0.01      # m from the hover point
    True
    """
    require_rotorpy()
    from rotorpy.environments import Environment
    from rotorpy.vehicles.multirotor import Multirotor

    if isinstance(quad_params, str):
        quad_params = rotorpy_quad_params(quad_params)
    if initial_state is None:
        initial_state = hover_state(quad_params, position=trajectory.update(0.0)["x"])
    env = Environment(
        Multirotor(quad_params, initial_state),
        RotorPyController(
            quad_params,
            controller=controller,
            gains=gains,
            position=position,
            tuning=tuning,
            acceleration=acceleration,
            anti_windup=anti_windup,
            gravity=gravity,
        ),
        trajectory,
        sim_rate=sim_rate,
    )
    return env.run(t_final=t_final, terminate=False)


__all__ = [
    "ACCELERATION_SOURCES",
    "ROTORPY_VEHICLES",
    "RotorPyController",
    "TUNINGS",
    "fly",
    "make_controller",
    "make_position",
    "require_rotorpy",
    "rotorpy_quad_params",
]
