"""A Monte Carlo study's configuration (`Study`): the nominal scenario, the sampled fields,
the runs, the controllers, the seed, the chunk size, the metrics window and the saved-sample
interval, validated when it is made, and the scenario of each run.

Sampled plant fields leave the controllers' design model at the scenario's nominal plant
(robustness to model error).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quadsmc.core import notebook
from quadsmc.core.schema import ConfigError, Spec, check
from quadsmc.scenario.model import Scenario, pin_design_model
from quadsmc.studies import mc_fast
from quadsmc.studies.comparison import controller_table
from quadsmc.studies.montecarlo import sampling
from quadsmc.studies.montecarlo.spec import _nominal

FAILURE = "a run fails when it diverges (a state leaves its limit or becomes non-finite)"
#: The saved-sample interval of a study's runs by default, s: fine enough for the tracking
#: metrics and the high-frequency power above 10 Hz (Nyquist 50 Hz), coarse enough that the
#: metrics stay a small part of a run's cost whatever the step.
SAVE_INTERVAL_S = 0.01
#: Default runs per chunk on the fast path (its record: 0.5 MB per run of the paper).
FAST_CHUNK = 128
#: Default runs per chunk on the general path (each run's trajectory and signals in flight).
GENERAL_CHUNK = 32


@dataclass
class Study:
    """A Monte Carlo study's configuration, validated when it is made: every varied field
    is tried with a drawn value before any run.

    Attributes
    ----------
    scenario : Scenario
        The nominal scenario.
    varies : tuple of Vary
        The sampled fields (`parse_vary`).
    runs : int
        Runs per controller, runs. Range [1, inf).
    controllers : tuple of str
        Comparison entries (`quadsmc.studies.comparison.controller_names`); each sees the same
        samples.
    seed : int
        The study's seed, no unit: run i draws from ``SeedSequence(seed, spawn_key=(i,))``.
    chunk : int or None
        Runs per compiled batch and per Parquet file, runs. Range [1, inf). None (the
        default): `FAST_CHUNK` when every controller takes the fast path
        (`quadsmc.studies.mc_fast`: 0.5 MB per run in flight), else
        `GENERAL_CHUNK` (a trajectory and its derived signals per run in flight).
    window : (float, float) or None
        Metrics window, s (None: the scenario's ``report.metrics_window`` or the run).
    save_every : int or None
        Saved-sample decimation of every run, steps (the metrics use these samples).
        None (the default): every `SAVE_INTERVAL_S` (100 Hz: every 10th step at dt = 1 ms,
        every 40th at the paper scenario's 0.25 ms), which `Study` stores resolved.

    Examples
    --------
    >>> import tempfile, quadsmc
    >>> from quadsmc.studies.montecarlo import Study, parse_vary, run_study
    >>> s = quadsmc.load_scenario("paper", ["solver.t_final=0.5"])
    >>> study = Study(s, (parse_vary("plant.mass=±10%"),), runs=4, controllers=("pid",),
    ...               seed=1, chunk=4)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> out = tmp.name
    >>> run_study(study, out, progress=False)
    {'chunks_run': 1, 'chunks_total': 1}
    >>> study.nominals, sorted(study.tables)
    ({'plant.mass': 0.65}, ['pid'])
    >>> print(study._repr_markdown_().splitlines()[-1])    # what a notebook shows
    | varies | plant.mass within ±10 % of 0.65 |
    >>> tmp.cleanup()
    """

    scenario: Scenario
    varies: tuple
    runs: int
    controllers: tuple
    seed: int
    chunk: int = None  # type: ignore[assignment]  # None: resolved in __post_init__
    window: tuple | None = None
    save_every: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, Scenario):
            raise ConfigError(
                f"Study: scenario must be a quadsmc.Scenario, got {type(self.scenario).__name__}"
            )
        self.scenario.check()
        check("runs", self.runs, Spec("int", low=1))
        check("seed", self.seed, Spec("int", low=0))
        if self.chunk is not None:
            check("chunk", self.chunk, Spec("int", low=1))
        if isinstance(self.controllers, str) or not self.controllers:
            raise ConfigError(
                f"Study: controllers = {self.controllers!r} must be a non-empty list of names"
            )
        fields = [v.field for v in self.varies]
        twice = sorted({f for f in fields if fields.count(f) > 1})
        if twice:
            raise ConfigError(f"--vary {twice[0]} is given twice: give each field once")
        if self.save_every is None:
            self.save_every = max(1, int(round(SAVE_INTERVAL_S / self.scenario.solver.dt)))
        self.nominals = {v.field: _nominal(self.scenario, v.field) for v in self.varies}
        self.tables = {n: controller_table(n, self.scenario)[0] for n in self.controllers}
        # The controllers' design model stays the scenario's nominal plant (a scenario
        # without [model] would otherwise carry every sampled plant field into it).
        raw = pin_design_model(self.scenario.source)

        self.base = Scenario.from_dict(raw).with_overrides([f"solver.save_every={self.save_every}"])
        # every field validates with a drawn value, for every controller, before any run
        drawn = {
            v.field: v.draw(np.random.default_rng(0), self.nominals[v.field]) for v in self.varies
        }
        for c in self.controllers:
            for f, value in drawn.items():
                try:
                    self.scenario_with(c, {f: value})
                except ConfigError as err:
                    raise ConfigError(f"--vary {f} with controller {c}: {err}") from None
        if self.chunk is None:
            self.chunk = FAST_CHUNK if _all_fast(self) else GENERAL_CHUNK

    def _summary(self) -> list:
        """The rows of a notebook's view: what is varied, how often, for whom."""
        vary = {
            "uniform": lambda v: f"{v.field} uniform on [{v.a:g}, {v.b:g}]",
            "relative": lambda v: (
                f"{v.field} within ±{100 * v.a:g} % of {self.nominals[v.field]:g}"
            ),
            "normal": lambda v: f"{v.field} normal, mean {v.a:g}, sd {v.b:g}",
        }
        rows = [
            ("scenario", self.scenario.name),
            ("controllers", ", ".join(self.controllers)),
            ("runs", f"{self.runs} per controller, seed {self.seed}, {self.chunk} per chunk"),
        ]
        rows += [("varies", vary.get(v.kind, lambda v: repr(v))(v)) for v in self.varies]
        if self.window:
            rows.append(("window", f"{self.window[0]:g} to {self.window[1]:g} s"))
        return rows

    def _repr_markdown_(self) -> str:
        return notebook.markdown("quadsmc Monte Carlo study", self._summary())

    def _repr_html_(self) -> str:
        return notebook.html("quadsmc Monte Carlo study", self._summary())

    def config(self) -> dict:
        """The configuration as JSON-ready data: what a resume must match (`run_study`)."""
        return {
            "scenario": self.scenario.to_dict(),
            "vary": [v.__dict__ for v in self.varies],
            "runs": self.runs,
            "controllers": list(self.controllers),
            "seed": self.seed,
            "chunk": self.chunk,
            "window": list(self.window) if self.window else None,
            "save_every": self.save_every,
            "failure": FAILURE,
        }

    def scenario_with(self, controller: str, values: dict) -> Scenario:
        """The scenario of ``controller`` with ``values`` (field -> value) set: the
        controller's table first, so that sampled ``controller.*`` fields apply to it."""
        ctrl = {k: v for k, v in values.items() if k.startswith("controller.")}
        rest = {k: v for k, v in values.items() if k not in ctrl}
        s = self.base.with_overrides([f"{k}={v!r}" for k, v in rest.items()])
        s = s.with_controller(self.tables[controller])
        return s.with_overrides([f"{k}={v!r}" for k, v in ctrl.items()]) if ctrl else s

    def values(self, index: int) -> dict:
        """Field -> the value run ``index`` draws (`quadsmc.studies.montecarlo.samples`),
        the same for every controller."""
        # sampling.samples read at call time: patching montecarlo.samples reaches it (_seams)
        return sampling.samples(self.seed, index, self.varies, self.nominals)

    def run_scenario(self, controller: str, index: int) -> tuple[Scenario, dict]:
        """(scenario, sampled values) of run ``index`` of ``controller``."""
        vals = self.values(index)
        return self.scenario_with(controller, vals), vals


def _all_fast(study) -> bool:
    """Whether every controller of ``study`` takes the fast path
    (`quadsmc.studies.mc_fast`)."""
    return all(mc_fast.plan_for(study, c) is not None for c in study.controllers)
