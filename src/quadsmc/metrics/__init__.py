"""Metrics of a result over a window: the formulas (`quadsmc.metrics.formulas`, whose names
``quadsmc.metrics.X`` also reach) and their compiled twin for batches
(`quadsmc.metrics.compiled`)."""

from quadsmc.core._lazy import forwarding

__getattr__ = forwarding(__name__, "quadsmc.metrics.formulas")
