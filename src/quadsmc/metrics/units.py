"""The unit of every metric and the values that carry a meaning of their own, declared once
for the tables of every report.

A channel's metrics are in the units of its output ``y`` (rad for roll, pitch and yaw, m for
the altitude) and of its input ``u`` (N m for a torque, N for the thrust): `METRIC_UNITS`
writes them as templates of ``{y}`` and ``{u}``, `metric_unit` fills them in.

Some values are not numbers of the metric but statements: a settling time of 0 s says the
error never left the settling band, NaN that it is still outside at the window's end
(`tracking_metrics`); a reaching time of NaN says the sliding variable has not come back
(`reaching_times`). `value_words` gives those words, so no table prints an ambiguous
``0`` or ``nan``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable

from quadsmc.vehicle.paper_model import CHANNELS

#: Unit of each channel's output y.
OUTPUT_UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}
#: Unit of each channel's input u (a torque or the total thrust).
INPUT_UNITS = {"roll": "N m", "pitch": "N m", "yaw": "N m", "altitude": "N"}

#: Unit of each metric of `quadsmc.metrics.channel_metrics` and
#: `quadsmc.metrics.vehicle_metrics`: ``{y}`` the channel's output unit, ``{u}`` its input
#: unit, ``-`` a dimensionless number.
METRIC_UNITS = {
    "rmse": "{y}",
    "iae": "{y} s",
    "ise": "{y}^2 s",
    "itae": "{y} s^2",
    "max_abs_error": "{y}",
    "settling_time": "s",
    "overshoot": "%",
    "control_energy": "{u}^2 s",
    "control_tv": "{u}",
    "control_rate_tv": "{u}/s",
    "hf_power": "{u}^2",
    "hf_power_fraction": "-",
    "udot_sign_changes_per_s": "1/s",
    "reaching_time": "s",
    "peak_rotor_thrust": "N",
    "min_rotor_thrust": "N",
}

_PLACEHOLDER = re.compile(r"\{(y|u)\}(\^\d+)?")


def _split(metric: str) -> tuple[str | None, str]:
    channel, _, name = metric.rpartition(".")
    return (channel or None), name


def metric_unit(metric: str, channels: str | Iterable[str] | None = None) -> str:
    """The unit of ``metric`` on ``channels``.

    Parameters
    ----------
    metric : str
        A key of `METRIC_UNITS` (``"rmse"``) or a flat column (``"altitude.rmse"``,
        ``"vehicle.peak_rotor_thrust"``, whose channel is then used).
    channels : str or iterable of str, optional
        The channel(s) the value is of; by default the metric's own channel, else all four.
        Channels with different units give them joined by ``or``.

    Returns
    -------
    str
        The unit (``"(N m)^2 s"``, ``"rad or m"``, ``"%"``).

    Raises
    ------
    KeyError
        A metric with no declared unit.

    Examples
    --------
    >>> metric_unit("altitude.rmse"), metric_unit("settling_time")
    ('m', 's')
    >>> metric_unit("control_energy", "roll"), metric_unit("itae")
    ('(N m)^2 s', 'rad s^2 or m s^2')
    """
    own, name = _split(metric)
    template = METRIC_UNITS[name]
    if channels is None:
        channels = [own] if own in OUTPUT_UNITS else list(CHANNELS)
    elif isinstance(channels, str):
        channels = [channels]

    def fill(channel: str) -> str:
        def one(m: re.Match) -> str:
            unit = (OUTPUT_UNITS if m.group(1) == "y" else INPUT_UNITS)[channel]
            power = m.group(2) or ""
            return f"({unit}){power}" if power and " " in unit else unit + power

        return _PLACEHOLDER.sub(one, template)

    units = list(dict.fromkeys(fill(c) for c in channels))
    return " or ".join(units)


def metric_header(metric: str, channels: str | Iterable[str] | None = None) -> str:
    """A table column's title: ``metric`` and its `metric_unit` in parentheses.

    Parameters
    ----------
    metric : str
        As for `metric_unit`.
    channels : str or iterable of str, optional
        As for `metric_unit`.

    Returns
    -------
    str

    Examples
    --------
    >>> metric_header("overshoot"), metric_header("roll.control_tv")
    ('overshoot (%)', 'roll.control_tv (N m)')
    """
    return f"{metric} ({metric_unit(metric, channels)})"


#: Words for the values of a metric that are statements rather than amounts:
#: metric -> (words for 0, words for NaN); None where the value is an ordinary number.
VALUE_WORDS: dict[str, tuple[str | None, str | None]] = {
    # tracking_metrics: 0 when no sample is outside the band, NaN when the last one is
    "settling_time": ("never left the band", "not settled"),
    # reaching_times: 0 when |sliding| never leaves the band, NaN when still outside at
    # the next transient or the window's end (or no sliding variable, no transient)
    "reaching_time": ("never left the band", "not reached"),
    # tracking_metrics: NaN for a reference that turns back, or no step to overshoot
    "overshoot": (None, "undefined"),
}


def value_words(metric: str, value: object) -> str | None:
    """What a value of ``metric`` says when it is not an amount (`VALUE_WORDS`), else None.

    Parameters
    ----------
    metric : str
        A metric name (``"settling_time"``) or a flat column (``"altitude.settling_time"``).
    value : object
        The value, in the metric's unit; None or NaN reads as "no value".

    Returns
    -------
    str or None

    Examples
    --------
    >>> value_words("settling_time", 0.0), value_words("altitude.settling_time", float("nan"))
    ('never left the band', 'not settled')
    >>> value_words("reaching_time", float("nan")), value_words("rmse", 0.0)
    ('not reached', None)
    """
    zero, nan = VALUE_WORDS.get(_split(metric)[1], (None, None))
    if value is None:
        return nan
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    if math.isnan(v):
        return nan
    if v == 0.0:
        return zero
    return None


__all__ = [
    "INPUT_UNITS",
    "METRIC_UNITS",
    "OUTPUT_UNITS",
    "VALUE_WORDS",
    "metric_header",
    "metric_unit",
    "value_words",
]
