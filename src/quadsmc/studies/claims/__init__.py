"""The paper's claims (the captions of Figs. 1-8) as measurable statements about a result,
each with the value expected, where that expectation comes from, and a tolerance.

Two kinds of expectation, both able to fail (docs/derivation.md section 7):

* **The corrected design, converged.** Tracking and chattering claims compare the run with
  the corrected controller of the same scenario (its ``as_printed`` lists cleared; for a
  baseline, the proposed controller with the paper's gains) integrated at ``dt`` and
  ``dt / 2``, extrapolated to ``dt -> 0`` assuming first order (sgn() makes the
  right-hand side discontinuous; the report's step-size study measures the order). A run
  of the proposed controller must reproduce that value within `CONVERGED_RTOL` (both ways:
  a printed form that tracks *better* is not the paper's design either); a baseline is
  held to it as an upper bound.
* **The sliding band of the theory.** With the acceleration measured (A1) the closed loop
  obeys sigma_i' = d/dt(Delta f_i + d_i) - k_hat_i sgn(sigma_i) - b sigma_i/(||sigma||^2 +
  eps) (docs/derivation.md 2.1). Integrated with steps of h, sigma then stays within a band
  of width h (k_hat_i + D_i), D_i the largest rate of the uncertainty, and eq. (42) can add
  at most v_i h (k_hat_i + D_i) per second to k_hat_i. Adaptation claims compare the growth
  of k_hat with that feed.

Windows are half-open, [t0, t1), as everywhere in quadsmc. They come from the scenario
(the altitude disturbance's interval, the roll reference's, the first reference or
disturbance event), so the same claims apply to variants of the paper scenario.

The package: `claim` (`Claim` and the tolerances), `reference` (the corrected design's
runs), `measures` (what is measured, the windows) and `evaluate` (`evaluate_claims`).
Every name the former module defined or used is here.

Examples
--------
>>> import quadsmc
>>> from quadsmc.studies.claims import evaluate_claims
>>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=12"]))
>>> [c.figure for c in evaluate_claims(r)]            # no d_z before 20 s: no Fig. 1, 2
['Fig. 3', 'Fig. 4', 'Fig. 5', 'Fig. 6', 'Fig. 7', 'Fig. 8']
"""

from __future__ import annotations

# Every name of the former module (marked noqa: the package only re-exports them).
from quadsmc.metrics.formulas import HF_CUTOFF_HZ, hf_power, window_mask  # noqa: F401
from quadsmc.sim.engine import simulate  # noqa: F401
from quadsmc.sim.result import Result  # noqa: F401
from quadsmc.studies.claims.claim import (  # noqa: F401
    CHATTER_FRACTION,
    CONVERGED_RTOL,
    NO_WORSE_RTOL,
    Claim,
    _claim,
    _labelled,
)
from quadsmc.studies.claims.evaluate import CLAIM_SIGNALS, evaluate_claims  # noqa: F401
from quadsmc.studies.claims.measures import (  # noqa: F401
    _JUMP_SAMPLES,
    SMOOTHING_S,
    _disturbance_rate,
    _growth,
    _ratio,
    _rms,
    _rmse,
    adaptation_feed,
    calm_start,
    chattering_against,
    chattering_ratio,
    controller_step,
    disturbance_interval,
    rate_error_ratio,
)
from quadsmc.studies.claims.reference import (  # noqa: F401
    DESIGN_FIELDS,
    Reference,
    design_scenario,
    is_design,
    reference_runs,
)
