"""The interface every controller implements (a structural protocol, no base class needed),
and the compiled pieces the model-based baselines share."""

from __future__ import annotations

from dataclasses import asdict
from typing import Any, Protocol

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.vehicle.paper_model import CHANNELS, N_PLANT_PARAM, drift_and_gain

#: Diagnostics of the first-order sliding-mode baselines (blocks of four, one per channel;
#: written by `store_channel`).
SLIDING_DIAG_FIELDS = ("e", "edot", "sliding", "accel_command")

#: Bounds shared by gain specifications: strictly positive, non-negative.
POSITIVE: dict[str, Any] = dict(low=0.0, low_open=True)
NONNEGATIVE: dict[str, Any] = dict(low=0.0)


def four_floats(v) -> tuple:
    """A per-channel field (roll, pitch, yaw, altitude) as a tuple of four floats."""
    return tuple(float(x) for x in v)


def channel_blocks(diags, fields) -> dict:
    """Name a diagnostics block laid out as consecutive per-channel groups of four:
    ``{f"{field}_{channel}": diags[:, 4 * k + i]}`` for the k-th field and i-th channel."""
    return {
        f"{fname}_{c}": diags[:, 4 * k + i]
        for k, fname in enumerate(fields)
        for i, c in enumerate(CHANNELS)
    }


class Controller(Protocol):
    """A controller is a system: its internal states are advanced by the engine's integrator.

    Attributes
    ----------
    name : str
        Registry name, as written in a scenario's ``controller.kind``.
    title : str
        One line saying what it is (and its source), for listings and reports.
    kernel_id : int
        Branch of `quadsmc.controllers._dispatch` that evaluates it.
    state_labels : tuple of str
        Names of the controller's internal states, in order.
    specs : dict
        Field name -> `quadsmc.core.schema.Spec`, used by scenario validation.
    """

    name: str
    title: str
    kernel_id: int
    state_labels: tuple
    specs: dict

    def pack(self, model_params) -> np.ndarray:
        """Flat float parameters for the kernel; ``model_params`` is the design model."""

    def initial_state(self, x0: np.ndarray, ref0: np.ndarray, model_params) -> np.ndarray:
        """Internal states at the initial time."""

    def diagnostics(self, diags: np.ndarray, signals: dict) -> dict:
        """Named internal signals from the kernel's diagnostics block (samples, n)."""

    def to_dict(self) -> dict:
        """Parameters as given, for provenance and TOML output."""

    def check_design_model(self, model) -> None:
        """Raise `quadsmc.ConfigError` where a field cannot work with the design model
        ``model`` (a `quadsmc.PlantParams`), naming the field, its value and what is
        allowed."""


def gain_layout(name: str, gains: tuple, module: str) -> Layout:
    """The packed parameters of a law whose parameters are per-channel gains: each gain
    field (4 floats, roll, pitch, yaw, altitude), in order, then the design model's
    `quadsmc.vehicle.paper_model.N_PLANT_PARAM` floats (field ``model``). The module's
    ``C_*`` offsets are unpacked from its ``offsets``, so the two cannot disagree."""
    return Layout(name, (*((g, 4) for g in gains), ("model", N_PLANT_PARAM)), module=module)


def diag_layout(name: str, fields: tuple, module: str) -> Layout:
    """A diagnostics block of per-channel groups of four, one per name in ``fields``."""
    return Layout(name, tuple((f, 4) for f in fields), module=module)


class ChannelGainController:
    """Mixin for the baselines whose parameters are per-channel gains only.

    A subclass (a frozen dataclass) names its packed parameters once, ``params_layout =
    gain_layout(...)`` over its gain fields (the module's ``C_*`` offsets come from the
    same layout). ``n_state`` internal states start at zero; the diagnostics block is
    ``diag_fields`` groups of four.

    A law written against 0.x may give ``packed_offsets = {"slope": C_SLOPE, ...}`` and
    ``model_offset`` instead of a layout; they still pack.
    """

    kernel_id: int = -1  # set by quadsmc.controllers.registry
    params_layout: Layout | None = None
    packed_offsets: dict = {}
    model_offset: int = 0
    diag_fields: tuple = ()
    n_state: int = 0

    def to_dict(self) -> dict:
        return asdict(self)  # the subclasses are dataclasses

    def check_design_model(self, model) -> None:
        """Per-channel gains work with any design model."""

    def pack(self, model_params) -> np.ndarray:
        layout = self.params_layout
        if layout is not None:
            gains = {f: four_floats(getattr(self, f)) for f, _ in layout.fields[:-1]}
            return layout.pack(**gains, model=model_params.pack())
        cp = np.zeros(self.model_offset + N_PLANT_PARAM)
        for name, off in self.packed_offsets.items():
            cp[off : off + 4] = four_floats(getattr(self, name))
        cp[self.model_offset :] = model_params.pack()
        return cp

    def initial_state(self, x0, ref0, model_params) -> np.ndarray:
        return np.zeros(self.n_state)

    def diagnostics(self, diags, signals) -> dict:
        """The diagnostics block named per channel: ``{field}_{channel}``."""
        return channel_blocks(diags, self.diag_fields)


# ---- compiled helpers shared by the controllers -------------------------------------------
@jit
def sgn(v):
    """sign(v) with sign(0) = 0."""
    if v > 0.0:
        return 1.0
    if v < 0.0:
        return -1.0
    return 0.0


#: How a law evaluates sgn() (its ``hold`` argument): afresh at this evaluation; afresh
#: and stored in ``sbuf`` (an RK4 step's first stage); or read back from ``sbuf`` (the
#: step's later stages, so sgn is held over the step).
HOLD_FRESH, HOLD_STORE, HOLD_READ = 0, 1, 2


@jit
def held_sign(v, hold, sbuf, k):
    """sgn(v) as the integrator asks for it: `HOLD_READ` reuses ``sbuf[k]`` (the sign held
    over an RK4 step); otherwise it is evaluated and stored in ``sbuf[k]``, so a
    controller's ``derivative`` sees the sign its ``output`` used at the same stage."""
    if hold == HOLD_READ:
        return sbuf[k]
    s = sgn(v)
    sbuf[k] = s
    return s


@jit
def saturation(v):
    """sat(v) = v clipped to [-1, 1] (the boundary-layer replacement of sgn)."""
    return min(1.0, max(-1.0, v))


@jit
def inputs_for_accelerations(y, trig, cp, m, a0, a1, a2, a3, u):
    """Plant input u that gives the channel accelerations (a0..a3) on the design model
    ``cp[m:]``: u_i = (a_i - f_i) / g_i with f, g of eq. (20).

    The gyroscopic term's residual rotor speed Omega is taken as 0 (its value at hover):
    Omega depends on u itself, and first-order baselines have no control state to take it
    from, so its effect is left to their robustness like any other model error.
    """
    f0, f1, f2, f3, g0, g1, g2, g3 = drift_and_gain(y, 0.0, trig[1], trig[3], cp, m)
    u[0] = (a0 - f0) / g0
    u[1] = (a1 - f1) / g1
    u[2] = (a2 - f2) / g2
    u[3] = (a3 - f3) / g3


@jit
def linear_surface(y, ref, slope, i):
    """First-order sliding surface of channel i: (e, e', s = e' + slope e, a_eq) where
    a_eq = r'' - slope e' is the acceleration that holds s' = 0 (the equivalent control)."""
    e = y[i] - ref[4 * i]
    edot = y[6 + i] - ref[4 * i + 1]
    return e, edot, edot + slope * e, ref[4 * i + 2] - slope * edot


@jit
def store_channel(diag, i, e, edot, third, accel):
    """Diagnostics of channel i in the baselines' layout: e, e', a third signal (the
    sliding variable or rate error), the commanded acceleration; blocks of four."""
    diag[i] = e
    diag[4 + i] = edot
    diag[8 + i] = third
    diag[12 + i] = accel
