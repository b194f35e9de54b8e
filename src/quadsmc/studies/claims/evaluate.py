"""The paper's claims checked on a run (`evaluate_claims`): each caption of Figs. 1-8 as a
`Claim`, over windows taken from the scenario, against the corrected design converged or
the sliding band of the theory (the package docstring).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from quadsmc.metrics.formulas import HF_CUTOFF_HZ
from quadsmc.studies.claims.claim import (
    CHATTER_FRACTION,
    CONVERGED_RTOL,
    Claim,
    _claim,
    _labelled,
)
from quadsmc.studies.claims.measures import (
    _growth,
    _ratio,
    _rmse,
    adaptation_feed,
    calm_start,
    chattering_against,
    disturbance_interval,
    rate_error_ratio,
)
from quadsmc.studies.claims.reference import Reference, is_design, reference_runs
from quadsmc.vehicle.paper_model import CHANNELS, INPUT_NAMES

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


#: Every signal `evaluate_claims` reads (tests/studies/test_claim_signals.py holds it true):
#: a result kept with these alone (`quadsmc.sim.result.Result.save`'s ``signals``, as
#: ``quadsmc run`` keeps its acceleration-source variants) has the same claims.
CLAIM_SIGNALS = frozenset(
    {*CHANNELS, *INPUT_NAMES}
    | {f"{kind}_{c}" for kind in ("ref", "e", "k_hat", "dist", "z1") for c in CHANNELS}
)


def evaluate_claims(result: Result, reference: Reference | None = None) -> list[Claim]:
    """Check each caption claim of the paper on ``result`` (see the module docstring).

    Parameters
    ----------
    result : Result
        A finished run.
    reference : Reference, optional
        The corrected design's runs (`reference_runs`); computed when not given (two runs
        of the scenario).

    Returns
    -------
    list of Claim
        In figure order. Claims about internals a controller does not have (k_hat, the
        virtual control mu) are left out, so a baseline is judged on those that apply.
    """
    s = result.scenario
    if reference is None:
        reference = reference_runs(s, coarse=result if is_design(s) else None)
    proposed = s.controller.name == "asotbsmc"
    adaptive = "k_hat_altitude" in result.signals
    backstepping = "z1_pitch" in result.signals
    t_end = s.solver.t_final
    claims = []
    dist = disturbance_interval(s)
    roll_ref = [r for r in s.reference if r.channel == "roll" and r.kind == "sinusoid"]
    calm = (calm_start(s), t_end)
    tracking = "==" if proposed else "<="
    conv = (
        "the corrected design converged (dt and dt/2, first order)"
        if proposed
        else "the proposed (corrected) design converged, as an upper bound"
    )

    def converged_claim(figure, statement, measure, fn):
        expected = reference.converged(fn)
        claims.append(
            _claim(
                figure,
                statement,
                measure,
                fn(result),
                expected,
                CONVERGED_RTOL * abs(expected),
                tracking,
                conv,
            )
        )

    if dist and dist[1] <= t_end:
        converged_claim(
            "Fig. 1",
            "altitude tracking is robust to the disturbance d_z",
            f"altitude RMSE over [{dist[0]:g}, {dist[1]:g}) s, m",
            lambda r: _rmse(r, "altitude", "ref_altitude", dist),
        )
        if adaptive:
            feed = adaptation_feed(result, "altitude", dist)
            claims.append(
                _claim(
                    "Fig. 2",
                    "k_hat_4 grows while the disturbance acts, by more than sliding "
                    "alone feeds eq. (42)",
                    f"growth of k_hat_4 over [{dist[0]:g}, {dist[1]:g}) s",
                    _growth(result, "altitude", dist),
                    feed,
                    0.0,
                    ">",
                    "the sliding band's feed v_4 h (k_hat_4 + D_4) T",
                )
            )
            before = (calm[0], dist[0])
            if before[1] > before[0]:
                feed = adaptation_feed(result, "altitude", before)
                claims.append(
                    _claim(
                        "Fig. 2",
                        "k_hat_4 grows when the disturbance appears, and not before "
                        "(sigma_4 stays in its sliding band)",
                        f"growth of k_hat_4 over [{before[0]:g}, {before[1]:g}) s",
                        _growth(result, "altitude", before),
                        feed,
                        0.0,
                        "<=",
                        "the sliding band's feed v_4 h (k_hat_4 + D_4) T",
                    )
                )
    # chattering where the switching works hardest: while d_z acts, past its onset's jump
    busy = (dist[0] + 0.5, dist[1]) if dist and dist[1] <= t_end else calm
    for fig, channels in (
        ("Fig. 3", ("roll_torque", "pitch_torque", "yaw_torque")),
        ("Fig. 4", ("thrust",)),
    ):
        claims.append(
            _claim(
                fig,
                "the control input is free of chattering",
                f"largest power above {HF_CUTOFF_HZ:g} Hz of {', '.join(channels)} over "
                f"[{busy[0]:g}, {busy[1]:g}) s relative to the same design switching in u",
                chattering_against(result, reference.switching, channels, busy),  # type: ignore[arg-type]  # reference_runs makes it
                CHATTER_FRACTION,
                0.0,
                "<=",
                "the same design switching in u (second_layer = false), at this step",
            )
        )
    converged_claim(
        "Fig. 5",
        "pitch and yaw converge and track their references",
        f"largest RMSE of pitch, yaw over [{calm[0]:g}, {calm[1]:g}) s, rad",
        lambda r: max(_rmse(r, c, f"ref_{c}", calm) for c in ("pitch", "yaw")),
    )
    if roll_ref:
        w = (roll_ref[0].t_start + 3.0, min(roll_ref[0].t_end, t_end))
        if w[1] > w[0]:
            converged_claim(
                "Fig. 6",
                "roll tracks its sinusoidal reference",
                f"roll RMSE over [{w[0]:g}, {w[1]:g}) s, rad",
                lambda r: _rmse(r, "roll", "ref_roll", w),
            )
    if adaptive:
        ratios = [
            _ratio(_growth(result, c, calm), adaptation_feed(result, c, calm))
            for c in ("roll", "pitch", "yaw")
        ]
        claims.append(
            _claim(
                "Fig. 7",
                "k_hat_1..3 settle: once sliding, they grow only by what the band feeds eq. (42)",
                f"largest growth of k_hat_1..3 over [{calm[0]:g}, {calm[1]:g}) s"
                " relative to its band's feed",
                max(ratios),
                1.0,
                0.0,
                "<=",
                "the sliding band's feed v_i h (k_hat_i + D_i) T",
            )
        )
    if backstepping and proposed:
        quiet = (calm[0], dist[0]) if dist and dist[0] > calm[0] else calm
        claims.append(
            _claim(
                "Fig. 8",
                "pitch and yaw rates track their desired values mu (eq. 28) as the "
                "sliding band allows",
                f"largest RMS of rate - mu for pitch, yaw over "
                f"[{quiet[0]:g}, {quiet[1]:g}) s relative to 2 h (k_hat + D) / eta",
                max(rate_error_ratio(result, c, quiet) for c in ("pitch", "yaw")),
                1.0,
                0.0,
                "<=",
                "the first layer driven by the sliding band: z1' = -eta z1 + s'",
            )
        )
    return _labelled(claims)
