"""Compiled dispatch from a controller's ``kernel_id`` to its output and derivative.

A new controller adds one branch to each function here (and its id to the registry); the
engine never changes. Signatures are shared by every controller:

* ``output(t, y, ref, trig, cp, u)``: plant input u from the closed-loop state y (no
  feed-through of the acceleration, so the closed loop has no algebraic loop);
* ``derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)``: writes the controller's
  part of dy (its states start at y[12]); dy[6:10] already holds the plant's accelerations.

Whole arrays and offsets are passed rather than slices, because every slice costs a
reference count in the hot loop (measured: about half the step time).
"""

from .._jit import jit
from . import asotbsmc, pid

#: Largest controller state, parameter vector and diagnostics block over all controllers.
MAX_CSTATE = max(asotbsmc.N_CSTATE, pid.N_CSTATE)
MAX_DIAG = max(asotbsmc.N_DIAG, pid.N_DIAG)


@jit
def controller_output(cid, t, y, ref, trig, cp, u):
    if cid == 0:
        asotbsmc.output(t, y, ref, trig, cp, u)
    elif cid == 1:
        pid.output(t, y, ref, trig, cp, u)


@jit
def controller_derivative(cid, t, y, ref, trig, cp, dy, cw, hold, sbuf, diag):
    if cid == 0:
        asotbsmc.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
    elif cid == 1:
        pid.derivative(t, y, ref, trig, cp, dy, cw, hold, sbuf, diag)
