"""The cost a tuning study minimises: a trial's tracking (ITAE), control energy and control
total variation per channel, each over the baseline gains' on the same scenario; a run
that diverges costs a finite penalty (the package docstring has the formula).
"""

from __future__ import annotations

import math

from quadsmc.core.schema import ConfigError
from quadsmc.metrics.formulas import channel_metrics
from quadsmc.vehicle.paper_model import CHANNELS

#: Default weight of the control-energy term: a tie-breaker. Ten times smaller than the
#: tracking term, so gains are bought for tracking, but a solution that spends twice the
#: torque energy for a 5 % lower ITAE does not win.
ENERGY_WEIGHT = 0.1
#: Default weight of the control total-variation (chattering) term: as small, for the same
#: reason; it keeps sliding-mode gains from buying ITAE with switching of the input.
CHATTERING_WEIGHT = 0.1
#: Cost of a run that stays bounded is capped here; diverged runs cost 1-2 times this.
DIVERGED_COST = 1e6
#: Floor of the baseline's normalisers (a channel the baseline tracks exactly).
NORM_FLOOR = 1e-12
#: Metric of `quadsmc.metrics.channel_metrics` behind each cost term.
_TERMS = (("tracking", "itae"), ("energy", "control_energy"), ("chattering", "control_tv"))


def cost_definition(
    energy_weight: float = ENERGY_WEIGHT, chattering_weight: float = CHATTERING_WEIGHT
) -> str:
    """The cost as one line of text (written into the gains file)."""
    return (
        f"J = 1/4 sum over roll, pitch, yaw, altitude of [ITAE/ITAE0 + {energy_weight:g} "
        f"energy/energy0 + {chattering_weight:g} TV(u)/TV0(u)], 0 = baseline gains on "
        f"the same scenario (baseline J = {1 + energy_weight + chattering_weight:g}); "
        f"diverged: {DIVERGED_COST:g} * (2 - fraction of the horizon survived)"
    )


class _Cost:
    """Normalised cost of results on one scenario, against the baseline's metrics."""

    def __init__(self, baseline, energy_weight: float, chattering_weight: float):
        self.weights = {
            "tracking": 1.0,
            "energy": float(energy_weight),
            "chattering": float(chattering_weight),
        }
        if not baseline.ok:
            raise ConfigError(
                f"the baseline gains of {baseline.scenario.controller.name} "
                f"diverge on scenario {baseline.scenario.name!r} "
                f"({baseline.message}): the cost cannot be normalised; use "
                "another scenario or start from gains that hold"
            )
        m = channel_metrics(baseline)
        # A channel whose baseline metric is zero (e.g. an idle yaw on a short horizon)
        # cannot normalise that term; it is left out of the term's mean, so the baseline
        # still scores exactly 1 + w_e + w_c.
        self.norm = {
            c: {
                metric: float(m[c][metric])
                for _, metric in _TERMS
                if float(m[c][metric]) > NORM_FLOOR
            }
            for c in CHANNELS
        }

    def __call__(self, result) -> tuple:
        """(cost, user attributes) of one result."""
        if result.ok:
            m = channel_metrics(result)
            terms = {}
            for term, metric in _TERMS:
                used = [c for c in CHANNELS if metric in self.norm[c]]
                terms[term] = (
                    sum(float(m[c][metric]) / self.norm[c][metric] for c in used) / len(used)
                    if used
                    else 0.0
                )
            cost = sum(self.weights[k] * v for k, v in terms.items())
            if math.isfinite(cost):
                return min(cost, DIVERGED_COST), {"status": "ok", **terms}
            message = "metrics are not finite"
        else:
            message = result.message
        sv = result.scenario.solver
        done = result.provenance.get("steps", 0) if not result.ok else sv.n_steps
        frac = min(max(float(done) / sv.n_steps, 0.0), 1.0)
        return DIVERGED_COST * (2.0 - frac), {"status": "diverged", "message": message}
