"""The plant and the controller as python-control systems (``control.nlsys``).

`plant_system` is the paper's model of eqs. (16)-(20) with the scenario's
disturbances: inputs the generalised input (``roll_torque``, ..., ``thrust``), states and
outputs the twelve states. `controller_system` is the scenario's controller: inputs
the twelve states, states its internal states, outputs the generalised input; the reference
is its time function. A controller that reads the plant's true accelerations (the proposed
one's ``measured`` source, assumption A1) evaluates them with the scenario's plant model
and its own output, exactly as the engine hands them over; routing them as plant outputs
instead would make python-control see an algebraic loop (they depend on the input). `closed_loop`
connects them with
``control.interconnect``; `linearized_plant` is the plant linearised about an operating
point. Every signal is named (``roll_torque``, ..., ``thrust`` in; ``roll``, ..., ``y_rate``
out), never ``u[0]`` or ``y[0]``. Both evaluate the same compiled functions as the engine, so
``control.input_output_response`` reproduces ``quadsmc.simulate`` and ``control.linearize``
linearises the very model quadsmc integrates.

Only the ideal paper plant (``[dynamics] model = "paper"`` without actuators, sensors,
sampling or wind) is exported: the realistic options live in the engine's kernel.
`controller_input` and `controller_rates` evaluate a controller's output and
state derivative at a reference and channel accelerations the caller gives (the RotorPy
adapter, `quadsmc.interop.rotorpy_adapter`, takes both from RotorPy).

Examples
--------
>>> import quadsmc
>>> from quadsmc.interop import plant_system
>>> sys = plant_system(quadsmc.load_scenario("paper"))
>>> sys.nstates, sys.ninputs, sys.noutputs
(12, 4, 12)
"""

from __future__ import annotations

import numpy as np

from quadsmc.controllers._dispatch import MAX_DIAG, controller_derivative, controller_output
from quadsmc.core.jit import alloc_jit
from quadsmc.inputs.disturbances import disturbance
from quadsmc.inputs.references import N_REF, reference
from quadsmc.sim.engine import pack
from quadsmc.vehicle.paper_model import INPUT_NAMES, N_STATE, STATE_NAMES, attitude_trig, plant_rhs


@alloc_jit
def plant_derivative(t, x, u, pp, dtab):
    """dx/dt (12) of the paper's model with the scenario's disturbances."""
    dx = np.zeros(12)
    trig = np.zeros(4)
    dist = np.zeros(6)
    attitude_trig(x, trig)
    disturbance(t, x, dtab, dist)
    plant_rhs(x, u, dist, pp, trig, dx)
    return dx


@alloc_jit
def _closed_loop_state(x, z):
    """The closed-loop state y = [x (12) | z] the controllers' compiled functions read."""
    y = np.zeros(N_STATE + z.shape[0])
    for j in range(N_STATE):
        y[j] = x[j]
    for j in range(z.shape[0]):
        y[N_STATE + j] = z[j]
    return y


@alloc_jit
def controller_input(cid, t, x, z, ref, cp):
    """u (4) of the controller at plant state x (12), own state z and reference vector
    ``ref`` (quadsmc.inputs.references layout)."""
    y = _closed_loop_state(x, z)
    trig = np.zeros(4)
    u = np.zeros(4)
    attitude_trig(y, trig)
    controller_output(cid, t, y, ref, trig, cp, u, 0, np.zeros(8))
    return u


@alloc_jit
def controller_rates(cid, t, x, z, ref, cp, acc):
    """dz of the controller at plant state x (12), own state z and reference ``ref``, for
    the channel accelerations ``acc`` (roll'', pitch'', yaw'', z''; read only by a
    controller whose acceleration source is ``measured``)."""
    y = _closed_loop_state(x, z)
    dy = np.zeros(y.shape[0])
    trig = np.zeros(4)
    attitude_trig(y, trig)
    for j in range(4):
        dy[6 + j] = acc[j]
    controller_derivative(
        cid, t, y, ref, trig, cp, dy, np.zeros(3), np.zeros(16), 0, np.zeros(8), np.zeros(MAX_DIAG)
    )
    return dy[N_STATE:]


@alloc_jit
def controller_evaluate(cid, t, x, z, cp, rtab, pp, dtab):
    """(u (4), dz) of the controller at plant state x (12) and own state z; the plant's true
    accelerations at (x, u) come from the plant model ``pp``, ``dtab``."""
    ref = np.zeros(N_REF)
    reference(t, rtab, ref)
    u = controller_input(cid, t, x, z, ref, cp)
    dx = plant_derivative(t, x, u, pp, dtab)
    return u, controller_rates(cid, t, x, z, ref, cp, dx[6:10])


def _check(scenario):
    from quadsmc.vehicle.assembly import E

    p = pack(scenario)
    if p.pp[E.ideal] != 1.0:
        raise ValueError(
            f"scenario {scenario.name!r}: only the ideal paper plant is exported "
            "to python-control (no rigid body, actuators, sensors, sampled "
            "control, drag, wind or position loop)"
        )
    return p


def plant_system(scenario, name="plant"):
    """The plant as a ``control.nlsys`` (inputs u, states and outputs x).

    Parameters
    ----------
    scenario : Scenario
        Its plant parameters and disturbances are exported; it must use the ideal paper
        plant.
    name : str
        The system's name in ``control.interconnect``.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs ``roll_torque``, ``pitch_torque``, ``yaw_torque`` (N m) and ``thrust`` (N);
        states and outputs the twelve states of ``quadsmc.vehicle.paper_model.STATE_NAMES`` (rad, m,
        rad/s, m/s).

    Raises
    ------
    ValueError
        A scenario with realistic options (rigid body, actuators, sensors, sampled
        control, drag, wind, position loop).

    Examples
    --------
    >>> import numpy as np, quadsmc
    >>> from quadsmc.interop import plant_system
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> plant = plant_system(s, name="quad")
    >>> plant.name, plant.input_labels
    ('quad', ['roll_torque', 'pitch_torque', 'yaw_torque', 'thrust'])

    At rest and level, the hover thrust m g balances gravity (before any disturbance):

    >>> m_g = s.plant.hover_thrust
    >>> dx = plant.dynamics(0.0, np.zeros(12), [0.0, 0.0, 0.0, m_g])
    >>> round(float(np.abs(dx).max()), 12)
    0.0
    """
    import control

    p = _check(scenario)
    pp, dtab = p.pp, p.dtab

    def upd(t, x, u, params):
        return plant_derivative(
            float(t), np.ascontiguousarray(x, float), np.ascontiguousarray(u, float), pp, dtab
        )

    return control.nlsys(
        upd,
        None,
        inputs=list(INPUT_NAMES),
        states=list(STATE_NAMES),
        outputs=list(STATE_NAMES),
        name=name,
    )


def controller_system(scenario, name="controller"):
    """The scenario's controller as a ``control.nlsys`` (inputs x, states its internals,
    outputs u).

    Parameters
    ----------
    scenario : Scenario
        Its controller, design model and reference are exported (the ideal paper plant
        only, as `plant_system`).
    name : str
        The system's name in ``control.interconnect``.

    Returns
    -------
    control.NonlinearIOSystem
        Inputs the twelve states, states the controller's ``state_labels``, outputs
        ``roll_torque``, ``pitch_torque``, ``yaw_torque`` (N m) and ``thrust`` (N).

    Raises
    ------
    ValueError
        A scenario with realistic options.

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.interop import controller_system
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> ctrl = controller_system(s)
    >>> ctrl.nstates, ctrl.ninputs, ctrl.output_labels
    (33, 12, ['roll_torque', 'pitch_torque', 'yaw_torque', 'thrust'])
    >>> controller_system(s.with_controller({"kind": "pid"})).state_labels
    ['zeta_roll', 'zeta_pitch', 'zeta_yaw', 'zeta_altitude']
    """
    import control

    p = _check(scenario)
    cid, cp, rtab, pp, dtab = p.cid, p.cp, p.rtab, p.pp, p.dtab
    labels = list(scenario.controller.state_labels)

    def ev(t, z, x):
        return controller_evaluate(
            cid,
            float(t),
            np.ascontiguousarray(x, float),
            np.ascontiguousarray(z, float),
            cp,
            rtab,
            pp,
            dtab,
        )

    return control.nlsys(
        lambda t, z, x, params: ev(t, z, x)[1],
        lambda t, z, x, params: ev(t, z, x)[0],
        inputs=list(STATE_NAMES),
        states=labels or 0,
        outputs=list(INPUT_NAMES),
        name=name,
    )


def closed_loop(scenario):
    """Plant and controller connected by name (``control.interconnect``), no external input;
    returns (system, initial state) with the initial state as ``quadsmc.simulate`` uses it.

    Parameters
    ----------
    scenario : Scenario
        The closed loop to export (the ideal paper plant only, as `plant_system`).

    Returns
    -------
    system : control.InterconnectedSystem
        States: the plant's twelve, then the controller's (``plant_roll``, ...,
        ``controller_zeta_roll``, ...); outputs the twelve plant states, named as
        ``quadsmc.vehicle.paper_model.STATE_NAMES`` (``roll``, ..., ``y_rate``).
    y0 : ndarray
        The initial closed-loop state.

    Examples
    --------
    ``control.input_output_response`` reproduces ``quadsmc.simulate``:

    >>> import numpy as np, control, quadsmc
    >>> from quadsmc.interop import closed_loop
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.2"])
    >>> system, y0 = closed_loop(s)
    >>> system.nstates, system.ninputs, y0.shape
    (45, 0, (45,))
    >>> system.output_labels[:4]
    ['roll', 'pitch', 'yaw', 'altitude']
    >>> resp = control.input_output_response(system, np.linspace(0.0, 0.2, 21), 0, y0)
    >>> r = quadsmc.simulate(s)
    >>> roll = float(resp.outputs[0, -1])
    >>> round(roll, 4), abs(roll - float(r["roll"][-1])) < 1e-6
    (0.0919, True)
    """
    import control

    plant = plant_system(scenario)
    ctrl = controller_system(scenario)
    sys = control.interconnect(
        [plant, ctrl],
        inplist=[],
        outlist=list(STATE_NAMES),
        outputs=list(STATE_NAMES),  # named as the plant's, not y[0] ... y[11]
        name="closed_loop",
    )
    return sys, pack(scenario).y0


def linearized_plant(scenario, state=None, inputs=None, t=0.0, name="plant_linearized"):
    """The plant linearised about an operating point, as a ``control.StateSpace`` whose
    inputs, states and outputs keep their names (``control.linearize`` of `plant_system`
    names them ``u[0]``, ``x[0]``, ``y[0]`` unless given ``copy_names=True``).

    Parameters
    ----------
    scenario : Scenario
        Its plant parameters and disturbances are linearised (the ideal paper plant only,
        as `plant_system`).
    state : array_like of 12 float, optional
        The operating state in the order of ``quadsmc.vehicle.paper_model.STATE_NAMES``
        (rad, m, rad/s, m/s); default level and at rest at the origin.
    inputs : array_like of 4 float, optional
        The operating input: ``roll_torque``, ``pitch_torque``, ``yaw_torque`` (N m) and
        ``thrust`` (N); default no torque and the hover thrust m g.
    t : float
        Time of the operating point, s (the disturbances' time functions are read there).
    name : str
        The system's name.

    Returns
    -------
    control.StateSpace
        A, B, C = I, D = 0 with inputs ``roll_torque`` ... ``thrust`` and states and
        outputs ``roll`` ... ``y_rate``.

    Raises
    ------
    ValueError
        A scenario with realistic options, or an operating point of the wrong length.

    Examples
    --------
    >>> import quadsmc
    >>> from quadsmc.interop.python_control import linearized_plant
    >>> lin = linearized_plant(quadsmc.load_scenario("paper"))
    >>> lin.input_labels, lin.output_labels[:4]
    (['roll_torque', 'pitch_torque', 'yaw_torque', 'thrust'], ['roll', 'pitch', 'yaw', 'altitude'])
    >>> round(float(lin.B[9, 3]), 4)          # altitude acceleration per newton: 1/m
    1.5385
    """
    plant = plant_system(scenario)
    x0 = np.zeros(N_STATE) if state is None else np.asarray(state, dtype=float)
    u0 = (
        np.array([0.0, 0.0, 0.0, scenario.plant.hover_thrust])
        if inputs is None
        else np.asarray(inputs, dtype=float)
    )
    if x0.shape != (N_STATE,) or u0.shape != (len(INPUT_NAMES),):
        raise ValueError(
            f"linearized_plant: state has shape {x0.shape} and inputs {u0.shape}; give "
            f"{N_STATE} states ({', '.join(STATE_NAMES)}) and {len(INPUT_NAMES)} inputs "
            f"({', '.join(INPUT_NAMES)})"
        )
    return plant.linearize(x0, u0, t=float(t), copy_names=True, name=name)


__all__ = [
    "closed_loop",
    "controller_input",
    "controller_rates",
    "controller_system",
    "linearized_plant",
    "plant_system",
]
