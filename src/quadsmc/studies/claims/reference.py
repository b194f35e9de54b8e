"""What the tracking and chattering claims are held to: the paper's corrected design on the
scenario (`design_scenario`), integrated at the run's step and at half of it, and the same
design switching in u itself (`reference_runs`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, cast

from quadsmc.sim.engine import simulate
from quadsmc.sim.result import Result

if TYPE_CHECKING:
    from quadsmc.controllers import ASOTBSMC
    from quadsmc.scenario.model import Scenario


@dataclass(frozen=True)
class Reference:
    """The corrected design of a scenario at the run's step (``coarse``) and at half of it
    (``fine``), saved at the same instants, and the same design switching in u itself
    (``switching``: ``second_layer = false``, at the run's step); `converged` extrapolates a
    measure of the first two."""

    coarse: Result
    fine: Result
    switching: Result | None = None

    def converged(self, measure) -> float:
        """``measure(result)`` extrapolated to dt -> 0 from the two runs (first order:
        2 m(dt/2) - m(dt))."""
        return 2.0 * measure(self.fine) - measure(self.coarse)


#: What the paper's design fixes, whatever a scenario chooses (`design_scenario`): the
#: acceleration of assumption A1 measured, the full law (no ablation), and the project's
#: remedy where eq. (61)'s printed one is chosen (erratum E13).
DESIGN_FIELDS = {
    "acceleration_source": "measured",
    "use_adaptation": True,
    "second_layer": True,
    "use_norm_term": True,
    "terminal": True,
    "as_printed": (),
}


def design_scenario(scenario: Scenario) -> Scenario:
    """The paper's design, corrected, on ``scenario``: the proposed controller with the
    scenario's gains and numerical options but every printed form (``as_printed``, eq.
    (61)'s remedy; docs/errata.md) replaced by its correction, the acceleration measured
    (A1) and no ablation, on a plant and design model without printed forms; a baseline
    is replaced by the proposed controller with the paper's gains.

    Examples
    --------
    >>> import quadsmc
    >>> s = quadsmc.load_scenario("paper", ["controller.as_printed=['eq40_f']",
    ...                                     "controller.acceleration_source=nominal"])
    >>> d = design_scenario(s).controller
    >>> d.as_printed, d.acceleration_source
    ((), 'measured')
    """
    if scenario.controller.name != "asotbsmc":
        scenario = scenario.with_controller({"kind": "asotbsmc"})
    if is_design(scenario):
        return scenario
    ctrl = cast("ASOTBSMC", scenario.controller)  # the proposed controller by now
    changes = {k: v for k, v in DESIGN_FIELDS.items() if getattr(ctrl, k) != v}
    if ctrl.singularity_remedy == "paper":
        changes["singularity_remedy"] = "band"
    if changes:
        scenario = scenario.replace_controller(
            **{k: list(v) if isinstance(v, tuple) else v for k, v in changes.items()}
        )
    if scenario.plant.as_printed or scenario.model.as_printed:
        scenario = scenario.with_overrides(["plant.as_printed=[]", "model.as_printed=[]"])
    return scenario


def is_design(scenario: Scenario) -> bool:
    """Whether ``scenario`` runs the paper's corrected design itself (`design_scenario`)."""
    ctrl = cast("ASOTBSMC", scenario.controller)  # its fields read once its name says so
    return (
        ctrl.name == "asotbsmc"
        and ctrl.singularity_remedy != "paper"
        and all(getattr(ctrl, k) == v for k, v in DESIGN_FIELDS.items())
        and not scenario.plant.as_printed
        and not scenario.model.as_printed
    )


def reference_runs(
    scenario: Scenario, coarse: Result | None = None, fine: Result | None = None
) -> Reference:
    """The `Reference` of ``scenario``: its `design_scenario` simulated at ``solver.dt`` and
    at half of it (``save_every`` doubled, so both are saved at the same instants), and
    without the second layer at ``solver.dt``. ``coarse``/``fine``: those runs where the
    caller has them already (the run itself when it is the corrected design; the step-size
    study's half-step run)."""
    design = design_scenario(scenario)
    if coarse is None:
        coarse = simulate(design)
    if fine is None:
        sv = design.solver
        fine = simulate(
            design.with_overrides(
                [f"solver.dt={sv.dt / 2!r}", f"solver.save_every={2 * sv.save_every}"]
            )
        )
    switching = simulate(design.replace_controller(second_layer=False))
    return Reference(coarse, fine, switching)
