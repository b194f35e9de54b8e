"""Disturbance and uncertainty models: accelerations added to eq. (20)'s channels.

Each term is one row of a float table for the compiled kernel::

    [channel, kind, t_start, t_end, amplitude, angular_frequency, phase, period, width]

Channels: 0 roll, 1 pitch, 2 yaw (rad/s^2), 3 altitude, 4 x, 5 y (m/s^2). A term acts on
``t_start <= t < t_end``: the project's one window convention, [t0, t1), shared by
references, disturbances, claims and metrics (eq. 63 prints the open interval 20 < t < 30;
the two differ at the single instant t = 20 s, where the kernel evaluates a stage).
Adding a model means one ``kind`` branch in `disturbance` and one dataclass here.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout

DIST_CHANNELS = ("roll", "pitch", "yaw", "altitude", "x", "y")
#: One term's row of the table, declared once (`DisturbanceTerm.to_row`): channel and kind
#: as codes, the window [t_start, t_end) in s, then the kind's parameters.
DIST_ROW = Layout(
    "DisturbanceRow",
    tuple(
        (f, 1)
        for f in (
            "channel",
            "kind",
            "t_start",
            "t_end",
            "amplitude",
            "angular_frequency",
            "phase",
            "period",
            "width",
        )
    ),
    module=__name__,
)
DR = DIST_ROW.offsets
N_DIST_COLS = DIST_ROW.size
#: The column of the amplitude (runs whose tables differ only there share time factors).
DIST_AMPLITUDE = DR.amplitude
DIST_RATE_SINE, DIST_SINUSOID, DIST_STEP, DIST_PULSE = 0, 1, 2, 3


@jit
def disturbance(t, x, table, out):
    """Fill ``out[0:6]`` with the disturbance accelerations at time t and plant state x."""
    for i in range(6):
        out[i] = 0.0
    for row in range(table.shape[0]):
        t0 = table[row, DR.t_start]
        t1 = table[row, DR.t_end]
        if t < t0 or t >= t1:
            continue
        ch = int(table[row, DR.channel])
        kind = int(table[row, DR.kind])
        amp = table[row, DR.amplitude]
        if kind == DIST_RATE_SINE:
            # Eq. (62): Delta f_i = sin(x_{2i}), the sine of the channel's own rate.
            out[ch] += amp * math.sin(x[6 + ch])
        elif kind == DIST_SINUSOID:
            out[ch] += amp * math.sin(table[row, DR.angular_frequency] * t + table[row, DR.phase])
        elif kind == DIST_STEP:
            out[ch] += amp
        elif kind == DIST_PULSE:
            period = table[row, DR.period]
            if (t - t0) % period < table[row, DR.width]:
                out[ch] += amp


@dataclass(frozen=True)
class DisturbanceTerm:
    """One additive disturbance on one channel.

    Attributes
    ----------
    channel : str
        ``roll``, ``pitch``, ``yaw`` (acceleration in rad/s^2), ``altitude``, ``x``, ``y``
        (m/s^2).
    kind : str
        ``rate_sine``: ``amplitude * sin(rate of the channel)`` (eq. 62, model uncertainty);
        ``sinusoid``: ``amplitude * sin(angular_frequency * t + phase)`` in absolute time
        (eq. 63); ``step``: ``amplitude``; ``pulse``: ``amplitude`` during the first
        ``width`` seconds of every ``period`` counted from ``t_start``.
    amplitude : float
        rad/s^2 or m/s^2.
    t_start, t_end : float
        s; the term acts on [t_start, t_end).
    angular_frequency : float
        rad/s (``sinusoid``).
    phase : float
        rad (``sinusoid``).
    period, width : float
        s (``pulse``).

    Examples
    --------
    >>> from quadsmc.inputs.disturbances import DisturbanceTerm, evaluate_disturbance
    >>> d = DisturbanceTerm("altitude", "sinusoid", 20.0, 20.0, 30.0, angular_frequency=1.0)
    >>> round(float(evaluate_disturbance([d], 25.0)[3]), 3)
    -2.647
    """

    channel: str
    kind: str
    amplitude: float = 0.0
    t_start: float = -math.inf
    t_end: float = math.inf
    angular_frequency: float = 0.0
    phase: float = 0.0
    period: float = 1.0
    width: float = 0.5

    KINDS = {
        "rate_sine": DIST_RATE_SINE,
        "sinusoid": DIST_SINUSOID,
        "step": DIST_STEP,
        "pulse": DIST_PULSE,
    }

    def to_row(self) -> np.ndarray:
        """The term's row (`DIST_ROW`)."""
        return DIST_ROW.pack(
            channel=DIST_CHANNELS.index(self.channel),
            kind=self.KINDS[self.kind],
            t_start=self.t_start,
            t_end=self.t_end,
            amplitude=self.amplitude,
            angular_frequency=self.angular_frequency,
            phase=self.phase,
            period=self.period,
            width=self.width,
        )

    def to_dict(self) -> dict:
        return asdict(self)


def pack_disturbances(terms) -> np.ndarray:
    """Float table (n_terms, 9); a single inert row when there are none."""
    rows = [t.to_row() for t in terms]
    if not rows:
        rows = [DisturbanceTerm("altitude", "step", 0.0).to_row()]
    return np.vstack(rows)


def evaluate_disturbance(terms, t, x=None) -> np.ndarray:
    """Disturbance accelerations (6,) at time t and plant state x (zeros by default)."""
    table = terms if isinstance(terms, np.ndarray) else pack_disturbances(terms)
    state = np.zeros(12) if x is None else np.asarray(x, dtype=np.float64)
    out = np.empty(6)
    disturbance(float(t), state, table, out)
    return out
