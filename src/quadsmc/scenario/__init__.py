"""Scenarios: the validated description of one simulation (`quadsmc.scenario.model`, whose
names ``quadsmc.scenario.X`` also reach), the paper's printed forms as options
(`quadsmc.scenario.errata`) and the built-in TOML files (``quadsmc/scenario/builtin``)."""

from quadsmc.core._lazy import forwarding

__getattr__ = forwarding(__name__, "quadsmc.scenario.model")
