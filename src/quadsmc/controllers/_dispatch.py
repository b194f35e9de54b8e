"""Compiled dispatch from a controller's ``kernel_id`` to its law's output and derivative,
generated from the registry (`quadsmc.controllers.registry.LAWS`): a new law adds a line
there, never a branch here. Signatures are shared by every law:

* ``output(t, y, ref, trig, cp, u, hold, sbuf)``: plant input u from the closed-loop state
  y and the reference (no feed-through of the acceleration, so the closed loop has no
  algebraic loop); a controller that switches in u takes sgn() through
  `quadsmc.controllers.base.held_sign`;
* ``derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag)``: writes the
  controller's part of dy (its states start at y[12]); dy[6:10] already holds the plant's
  accelerations; ``accel`` (`quadsmc.vehicle.sensors.N_ACCEL`) is the accelerometer's
  specific force where ``sensors.accelerometer`` models one (else not read);
* ``hold`` is one of `quadsmc.controllers.base`'s ``HOLD_*`` modes for sgn().

Whole arrays and offsets are passed rather than slices, because every slice costs a
reference count in the hot loop (measured: about half the step time).

The two dispatchers are an if-chain on the id, written out as source and compiled like the
rest of the kernel, so each law is inlined as a hand-written chain would be. They are not
cached themselves (their source lives in no file); the kernels that call them are, in a
cache directory keyed by every controller module's source (`quadsmc.core.jit`), the
registry included.
"""

from __future__ import annotations

import numba

from quadsmc.controllers.registry import law_modules
from quadsmc.core.jit import FASTMATH

_MODULES = law_modules()

#: Largest controller state and diagnostics block over all controllers.
MAX_CSTATE = max(m.N_CSTATE for m in _MODULES)
MAX_DIAG = max(m.N_DIAG for m in _MODULES)

_OUTPUT_ARGS = "t, y, ref, trig, cp, u, hold, sbuf"
_DERIVATIVE_ARGS = "t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag"


def dispatch_source(name: str, function: str, args: str, n_laws: int) -> str:
    """The source of dispatcher ``name``: ``if cid == i: law_i.function(args)`` for each
    law (its functions bound as ``_law{i}``)."""
    lines = [f"def {name}(cid, {args}):"]
    for i in range(n_laws):
        lines += [f"    {'if' if i == 0 else 'elif'} cid == {i}:", f"        _law{i}({args})"]
    return "\n".join(lines) + "\n"


def _dispatcher(name: str, function: str, args: str):
    ns = {f"_law{i}": getattr(m, function) for i, m in enumerate(_MODULES)}
    src = dispatch_source(name, function, args, len(_MODULES))
    exec(compile(src, f"<quadsmc.controllers._dispatch.{name}>", "exec"), ns)
    # the kernel's options (quadsmc.core.jit.jit) without the cache: the source has no file
    return numba.njit(error_model="numpy", fastmath=FASTMATH, _nrt=False)(ns[name])


controller_output = _dispatcher("controller_output", "output", _OUTPUT_ARGS)
controller_derivative = _dispatcher("controller_derivative", "derivative", _DERIVATIVE_ARGS)
