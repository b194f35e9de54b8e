"""Compiled dispatch from a controller's ``kernel_id`` to its output and derivative.

A new controller adds one branch to each function here (and its class to the registry);
the engine never changes. Signatures are shared by every controller:

* ``output(t, y, ref, trig, cp, u, hold, sbuf)``: plant input u from the closed-loop state
  y and the reference (no feed-through of the acceleration, so the closed loop has no
  algebraic loop); a controller that switches in u takes sgn() through
  `quadsmc.controllers.base.held_sign`;
* ``derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)``: writes the controller's
  part of dy (its states start at y[12]); dy[6:10] already holds the plant's accelerations
  and, on the general path with ``sensors.accelerometer``, dy's last
  `quadsmc.vehicle.sensors.N_ACCEL` entries the accelerometer's specific force.

Whole arrays and offsets are passed rather than slices, because every slice costs a
reference count in the hot loop (measured: about half the step time).
"""

from quadsmc.controllers import adaptive_smc, asotbsmc, backstepping, pid, smc, supertwisting
from quadsmc.core.jit import jit

_MODULES = (asotbsmc, pid, backstepping, smc, supertwisting, adaptive_smc)

#: Largest controller state and diagnostics block over all controllers.
MAX_CSTATE = max(m.N_CSTATE for m in _MODULES)
MAX_DIAG = max(m.N_DIAG for m in _MODULES)


@jit
def controller_output(cid, t, y, ref, trig, cp, u, hold, sbuf):
    if cid == 0:
        asotbsmc.output(t, y, ref, trig, cp, u, hold, sbuf)
    elif cid == 1:
        pid.output(t, y, ref, trig, cp, u, hold, sbuf)
    elif cid == 2:
        backstepping.output(t, y, ref, trig, cp, u, hold, sbuf)
    elif cid == 3:
        smc.output(t, y, ref, trig, cp, u, hold, sbuf)
    elif cid == 4:
        supertwisting.output(t, y, ref, trig, cp, u, hold, sbuf)
    elif cid == 5:
        adaptive_smc.output(t, y, ref, trig, cp, u, hold, sbuf)


@jit
def controller_derivative(cid, t, y, ref, trig, cp, dy, cw, hold, sbuf, diag):
    if cid == 0:
        asotbsmc.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 1:
        pid.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 2:
        backstepping.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 3:
        smc.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 4:
        supertwisting.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 5:
        adaptive_smc.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
