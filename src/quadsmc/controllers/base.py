"""The interface every controller implements (a structural protocol, no base class needed)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from ..plant import CHANNELS

#: Bounds shared by gain specifications: strictly positive, non-negative.
POSITIVE = dict(low=0.0, low_open=True)
NONNEGATIVE = dict(low=0.0)


def four_floats(v) -> tuple:
    """A per-channel field (roll, pitch, yaw, altitude) as a tuple of four floats."""
    return tuple(float(x) for x in v)


def channel_blocks(diags, fields) -> dict:
    """Name a diagnostics block laid out as consecutive per-channel groups of four:
    ``{f"{field}_{channel}": diags[:, 4 * k + i]}`` for the k-th field and i-th channel."""
    return {f"{fname}_{c}": diags[:, 4 * k + i]
            for k, fname in enumerate(fields) for i, c in enumerate(CHANNELS)}


class Controller(Protocol):
    """A controller is a system: its internal states are advanced by the engine's integrator.

    Attributes
    ----------
    name : str
        Registry name, as written in a scenario's ``controller.kind``.
    kernel_id : int
        Branch of :mod:`quadsmc.controllers._dispatch` that evaluates it.
    state_labels : tuple of str
        Names of the controller's internal states, in order.
    specs : dict
        Field name -> :class:`quadsmc._schema.Spec`, used by scenario validation.
    """

    name: str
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
