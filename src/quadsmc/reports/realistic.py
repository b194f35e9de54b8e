"""The run report's section on the realistic counterpart: the same manoeuvre on a
realistic vehicle, the numbers that change, the time each rotor spends at its limits, and
sentences computed from them."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from quadsmc.metrics.formulas import channel_metrics, window_mask
from quadsmc.metrics.rotors import thrust_leaves_bounds_after, thrust_variation
from quadsmc.reports.md_format import _fmt, md_table
from quadsmc.reports.run_metrics import clip_windows
from quadsmc.reports.scenario_text import assumptions_from_text, without_section
from quadsmc.studies.claims import CLAIM_SIGNALS, adaptation_feed, disturbance_interval
from quadsmc.vehicle.paper_model import CHANNELS, STATE_NAMES
from quadsmc.vehicle.rigid_body import RB_STATE_NAMES

if TYPE_CHECKING:
    from quadsmc.sim.result import Result


def _ratio_words(a, b, what) -> str:
    """``b`` against ``a`` in words computed from the numbers: "3.2 times", "0.41 times"
    or "equal to"."""
    if not (np.isfinite(a) and np.isfinite(b)) or a == 0:
        return f"{what} {_fmt(b)} against {_fmt(a)}"
    r = b / a
    if abs(r - 1.0) < 0.005:
        return f"{what} equal to the paper model's ({_fmt(b)})"
    return f"{what} {r:.3g} times the paper model's ({_fmt(b)} against {_fmt(a)})"


#: What a realistic counterpart's folder keeps of its run by default (``quadsmc run``,
#: ``report.variant_signals = "compared"``): what the report reads of it (its claims, the
#: rotor thrusts of `saturation`, the sliding variables), the vehicle's state (the Euler view
#: and the rigid body's) and the motor speeds. tests/reports/test_variant_files.py holds it.
REALISTIC_SIGNALS = (
    CLAIM_SIGNALS
    | set(STATE_NAMES)
    | set(RB_STATE_NAMES)
    | {f"sliding_{c}" for c in CHANNELS}
    | {f"{kind}_{j}" for kind in ("thrust", "rotor_speed", "motor_speed") for j in range(1, 5)}
)

#: A rotor's thrust counts as at a limit within this fraction of its range (idle k w_min^2
#: to full k w_max^2) from it: a lagging motor approaches a limit its command sits at
#: exponentially and never reaches it exactly.
SATURATION_BAND = 0.05


def saturation(result: Result, window: tuple[float, float]) -> dict | None:
    """Per rotor, the percentage of the samples of ``window`` at which its recorded thrust
    (averaged over the saved interval) is within `SATURATION_BAND` of its range from the
    idle limit k w_min^2 or from the full limit k w_max^2 of ``[actuators]``:
    ``{"idle": [4], "full": [4]}``; None on a vehicle without rotor limits."""
    s = result.scenario
    act = s.actuators
    if not act.limited:
        return None
    k = s.plant.thrust_factor
    lo, hi = k * act.min_rotor_speed**2, k * act.max_rotor_speed**2
    m = window_mask(result.t, window)
    thr = np.column_stack([result[f"thrust_{j}"][m] for j in range(1, 5)])
    band = SATURATION_BAND * (hi - lo)
    return {
        "idle": (100.0 * np.mean(thr <= lo + band, axis=0)).tolist(),
        "full": (100.0 * np.mean(thr >= hi - band, axis=0)).tolist(),
    }


#: The paper's own choice for each flight-ready option a realistic counterpart may make:
#: controller field -> (the paper's value, what that value is). The report runs the
#: counterpart with each undone alone (`paper_choice_overrides`) and prints what it costs.
PAPER_CHOICES = {
    "acceleration_source": ("measured", "the true channel accelerations of assumption A1"),
    "adaptation_saturation": ("integrate", "eq. (42) integrating at the thrust bounds"),
}


#: The realistic vehicle's aerodynamics options (`quadsmc.vehicle.aerodynamics`) the report
#: turns on one at a time where the counterpart has them off: ``[dynamics]`` field -> the
#: ``[dynamics]`` assignments that turn it on. ASSUMPTION (coefficients): RotorPy's
#: Hummingbird (0.5 kg, the paper's vehicle's class) rotor drag k_d = 1.19e-4 and
#: k_z = 2.32e-4 kg/rad; a disc tilt of 0.01 rad per m/s with hubs 5 cm above the centre of
#: mass.
AERODYNAMICS = {
    "ground_effect": ("ground_effect=true",),
    "rotor_drag": ("rotor_drag=[1.19e-4,2.32e-4]",),
    "blade_flapping": ("blade_flapping=0.01", "hub_height=0.05"),
}


def paper_choice_overrides(scenario) -> dict[str, list[str]]:
    """For each `PAPER_CHOICES` field on which ``scenario``'s controller departs from the
    paper, ``"field = paper value"`` -> the ``--set`` overrides that undo it alone; then
    for each `AERODYNAMICS` option the rigid-body counterpart has off, ``"dynamics.field =
    on"`` -> the override that turns it on alone."""
    c = scenario.controller
    out = {
        f"{field} = {paper}": [f"controller.{field}={paper}"]
        for field, (paper, _) in PAPER_CHOICES.items()
        if getattr(c, field, paper) != paper
    }
    for field, on in AERODYNAMICS.items():
        value = getattr(scenario.dynamics, field)
        if not (any(value) if isinstance(value, tuple) else value):
            label = ", ".join(f"dynamics.{x}".replace("=", " = ") for x in on)
            out[label] = [f"dynamics.{x}" for x in on]
    return out


def _flight_row(r: Result, d1: float, t1: float) -> dict:
    """The measures of `choices_section` for one run; d_z ends at d1, the run at t1."""
    after = (min(d1 + 1.0, t1), t1)
    row = {
        "status": r.status,
        "largest k_hat_4": float(np.max(r["k_hat_altitude"]))
        if "k_hat_altitude" in r.signals
        else np.nan,
        f"thrust leaves its bounds after d_z ends at {d1:g} s (s)": thrust_leaves_bounds_after(
            r, d1
        ),
        f"thrust variation over [{after[0]:g}, {after[1]:g}] s (N/s)": thrust_variation(r, after),
    }
    for name, w in (("at 10 m", (10.0, 20.0)), ("back at 0 m", (max(t1 - 3.0, d1), t1))):
        if r.t[-1] >= w[1] - 1e-9 and w[1] > w[0]:
            m = channel_metrics(r, w)
            row[f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"] = m["altitude"]["rmse"]
            row[f"roll RMSE {name} (rad)"] = m["roll"]["rmse"]
        else:
            row[f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"] = np.nan
            row[f"roll RMSE {name} (rad)"] = np.nan
    return row


def choices_section(real: Result, alternatives: Mapping[str, Result]) -> list[str]:
    """Markdown lines on what the counterpart's flight-ready choices change against the
    paper's own (`PAPER_CHOICES`): the counterpart and each alternative (one choice undone,
    ``alternatives``: label -> its run) side by side, and sentences from those numbers."""
    if not alternatives:
        return []
    dz = disturbance_interval(real.scenario)
    t1 = float(real.scenario.solver.t_final)
    d1 = min(dz[1], t1) if dz else t1
    c = real.scenario.controller
    mine = ", ".join(f"{f} = {getattr(c, f)}" for f in PAPER_CHOICES if hasattr(c, f))
    rows = {"as configured": _flight_row(real, d1, t1)}
    rows |= {label: _flight_row(r, d1, t1) for label, r in alternatives.items()}
    keys = list(rows["as configured"])
    lines = [
        "### What the flight-ready choices and the aerodynamics options change",
        "",
        f"The counterpart runs with {mine}. Each column after the first changes one thing "
        "alone: one of those choices undone (the paper's value), or one aerodynamics "
        "option of the vehicle turned on; same seed:",
        "",
        md_table(
            ["measure", *rows],
            [[k, *(v[k] if k == "status" else _fmt(v[k]) for v in rows.values())] for k in keys],
        ),
        "",
    ]
    base = rows["as configured"]
    words = []
    for label, row in list(rows.items())[1:]:
        if row["status"] != "ok":
            words.append(
                f"With {label} the run ends {row['status']} at {alternatives[label].t[-1]:.4g} s"
            )
            continue
        parts = []
        for k in keys[1:]:
            a, b = base[k], row[k]
            if np.isfinite(a) and np.isfinite(b) and a != 0:
                if abs(b / a - 1.0) < 0.005:
                    parts.append(f"{k} the same ({_fmt(b)})")
                else:
                    parts.append(f"{k} {b / a:.3g} times ({_fmt(b)} against {_fmt(a)})")
        words.append(f"With {label}: " + "; ".join(parts))
    lines += ["In numbers: " + ". ".join(words) + ".", ""]
    return lines


def _span(values) -> str:
    lo, hi = min(values), max(values)
    return f"{lo:.0f} %" if round(lo) == round(hi) else f"{lo:.0f}-{hi:.0f} %"


def realistic_section(
    main: Result,
    real: Result,
    folder: str,
    text: str,
    main_text: str = "",
    alternatives: Mapping[str, Result] | None = None,
) -> list[str]:
    """Markdown lines comparing the run with its realistic counterpart (the same manoeuvre
    on a realistic vehicle), with the numbers that change and sentences computed from them;
    ``text`` and ``main_text`` are the two scenarios' TOML, so only the counterpart's added
    assumptions are listed; ``alternatives``: the counterpart with one flight-ready choice
    undone each (`choices_section`)."""
    rs = real.scenario
    lines = [
        f"## The realistic counterpart: `{rs.name}`",
        "",
        f"{rs.description}. Its full report, figures and data are in "
        f"[`{folder}/`]({folder}/report.md). What it adds to the paper's model:",
        "",
    ]
    lines += [
        f"- {a}"
        for a in assumptions_from_text(without_section(text, "reference"))
        if a not in assumptions_from_text(main_text)
    ]
    lines.append("")
    if not real.ok:
        return lines + [f"It **diverged**: {real.message}.", ""]
    t0, t1 = main.scenario.solver.t_start, min(main.scenario.solver.t_final, rs.solver.t_final)
    d0, d1 = (min(x, t1) for x in disturbance_interval(main.scenario) or (t1, t1))
    windows = {"before d_z": (t0, d0), "while d_z acts": (d0, d1), "after d_z": (d1, t1)}
    windows = {k: w for k, w in windows.items() if w[1] - w[0] > 1e-9}
    # a run shorter than d_z's interval: the windows it reaches, cut to its span
    windows = clip_windows(windows, main.t if main.t[-1] <= real.t[-1] else real.t)

    def measure(r):
        row = {}
        for name, w in windows.items():
            m = channel_metrics(r, w)
            row[f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"] = m["altitude"]["rmse"]
            row[f"largest altitude error {name} (m)"] = m["altitude"]["max_abs_error"]
            row[f"roll RMSE {name} (rad)"] = m["roll"]["rmse"]
            if "k_hat_altitude" in r.signals:
                k = r["k_hat_altitude"][window_mask(r.t, w)]
                row[f"growth of k_hat_4 {name}"] = float(k[-1] - k[0])
        thr = np.column_stack([r[f"thrust_{j}"] for j in range(1, 5)])
        row["smallest rotor thrust (N)"] = float(thr.min())
        row["largest rotor thrust (N)"] = float(thr.max())
        return row

    a, b = measure(main), measure(real)
    lines += [
        md_table(
            ["measure", "paper's model", "realistic"], [[k, _fmt(a[k]), _fmt(b[k])] for k in a]
        ),
        "",
    ]
    sat = {name: saturation(real, w) for name, w in windows.items()}
    if any(v is not None for v in sat.values()):
        lines += [
            f"Time each rotor's thrust spends at its limits (within "
            f"{100 * SATURATION_BAND:g} % of its range from idle k w_min^2 or full "
            "k w_max^2), % of the window:",
            "",
        ]
        lines += [
            md_table(
                ["window"]
                + [f"rotor {j} idle (%)" for j in range(1, 5)]
                + [f"rotor {j} full (%)" for j in range(1, 5)],
                [
                    [name] + [f"{x:.1f}" for x in v["idle"]] + [f"{x:.1f}" for x in v["full"]]
                    for name, v in sat.items()
                    if v is not None
                ],
            ),
            "",
        ]
    words = []
    for name, w in windows.items():
        key = f"altitude RMSE {name}, [{w[0]:g}, {w[1]:g}) s (m)"
        words.append(_ratio_words(a[key], b[key], f"{name}, the altitude RMSE is"))
        v = sat.get(name)
        if v is not None:
            if max(v["idle"]) == 0 and max(v["full"]) == 0:
                words.append(f"{name}, no rotor comes near a limit")
            else:
                words.append(
                    f"{name}, the rotors are near idle for {_span(v['idle'])} and "
                    f"near full for {_span(v['full'])} of the time"
                )
        if "k_hat_altitude" in real.signals:
            grow = b[f"growth of k_hat_4 {name}"]
            feed = adaptation_feed(real, "altitude", w)
            if grow > feed:
                times = f"{grow / feed:.3g} times" if feed > 0 else "more than"
                words.append(
                    f"{name}, k_hat_4 grows by {_fmt(grow)}, {times} what sliding "
                    "feeds eq. (42) (sigma_4 is off its sliding band: the gain "
                    "winds up)"
                )
            else:
                words.append(
                    f"{name}, k_hat_4 grows by {_fmt(grow)}, within what sliding "
                    f"feeds eq. (42) ({_fmt(feed)})"
                )
        key = f"roll RMSE {name} (rad)"
        words.append(_ratio_words(a[key], b[key], f"{name}, the roll RMSE is"))
    lines += ["In numbers: " + "; ".join(words) + ".", ""]
    return lines + choices_section(real, alternatives or {})
