"""Assemble ``report.md``: assumptions, metrics, claims, source comparison, step study."""

from __future__ import annotations

import math
import re

import numpy as np

from .claims import evaluate_claims

UNITS = {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "n/a"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        a = abs(v)
        if a != 0 and (a < 1e-3 or a >= 1e5):
            return f"{v:.3e}"
        return f"{v:.4g}"
    return str(v)


def assumptions_from_text(text: str) -> list:
    """The ``# ASSUMPTION:`` comment blocks of a scenario file, each with the lines it
    documents (up to the next blank line or comment block)."""
    out = []
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        line = lines[i].strip()
        m = re.search(r"#\s*ASSUMPTION:?\s*(.*)", line)
        if m and line.startswith("#"):
            words = [m.group(1)]
            i += 1
            while i < len(lines) and lines[i].strip().startswith("#"):
                words.append(lines[i].strip().lstrip("#").strip())
                i += 1
            out.append(" ".join(w for w in words if w))
            continue
        if m:  # trailing comment on a setting line
            out.append(f"`{line.split('#')[0].strip()}`: {m.group(1)}")
        i += 1
    return out


def without_section(text: str, section: str) -> str:
    """``text`` (TOML) without the lines of table ``[section]`` (up to the next table)."""
    out, skipping = [], False
    for line in text.splitlines():
        head = re.match(r"\s*\[\[?\s*([A-Za-z0-9_.]+)\s*\]\]?", line)
        if head:
            skipping = head.group(1) == section
        if not skipping:
            out.append(line)
    return "\n".join(out)


def realistic_section(main, real, folder, text, main_text="") -> list:
    """Markdown lines comparing the run with its realistic counterpart (the same manoeuvre
    on a realistic vehicle), with the numbers that change; ``text`` and ``main_text`` are
    the two scenarios' TOML, so only the counterpart's added assumptions are listed."""
    from .metrics import channel_metrics

    rs = real.scenario
    lines = [f"## The realistic counterpart: `{rs.name}`", "",
             f"{rs.description}. Its full report, figures and data are in "
             f"[`{folder}/`]({folder}/report.md). What it adds to the paper's model:", ""]
    lines += [f"- {a}" for a in assumptions_from_text(without_section(text, "reference"))
              if a not in assumptions_from_text(main_text)]
    lines.append("")
    if not real.ok:
        return lines + [f"It **diverged**: {real.message}.", ""]

    def measure(r):
        m_d = channel_metrics(r, (20.0, 30.0))
        m_r = channel_metrics(r, (10.0, 30.0))
        m_0 = channel_metrics(r, (0.0, 20.0))
        thr = np.column_stack([r[f"thrust_{j}"] for j in range(1, 5)])
        d = (r.t >= 20.0) & (r.t <= 30.0)
        return {
            "altitude RMSE before d_z, 0-20 s (m)": m_0["altitude"]["rmse"],
            "altitude RMSE while d_z acts, 20-30 s (m)": m_d["altitude"]["rmse"],
            "largest altitude error while d_z acts (m)": m_d["altitude"]["max_abs_error"],
            "roll RMSE, 10-30 s (rad)": m_r["roll"]["rmse"],
            "thrust total variation, 10-30 s (N)": m_r["altitude"]["control_tv"],
            "smallest rotor thrust (N)": float(thr.min()),
            "largest rotor thrust (N)": float(thr.max()),
            "time some rotor is at its idle limit while d_z acts (%)":
                100.0 * float(np.mean(thr[d].min(axis=1) <= 1.0001 * thr.min())),
        }
    a, b = measure(main), measure(real)
    lines += ["| measure | paper's model | realistic |", "|---|---|---|"]
    lines += [f"| {k} | {_fmt(a[k])} | {_fmt(b[k])} |" for k in a]
    lift = b["largest altitude error while d_z acts (m)"]
    lines += ["", f"In words: thrust cannot go negative, so the upward half of d_z = 20 sin t "
              f"(twice gravity) cannot be rejected: the rotors sit at idle for "
              f"{b['time some rotor is at its idle limit while d_z acts (%)']:.0f} % of 20-30 s "
              f"and the vehicle is lifted by up to {lift:.3g} m (the paper's model: "
              f"{a['largest altitude error while d_z acts (m)']:.3g} m, with rotor thrusts "
              f"down to {a['smallest rotor thrust (N)']:.3g} N). Attitude tracking survives: "
              f"roll RMSE {b['roll RMSE, 10-30 s (rad)']:.2e} rad against "
              f"{a['roll RMSE, 10-30 s (rad)']:.2e} rad. Before d_z the altitude error is "
              f"{b['altitude RMSE before d_z, 0-20 s (m)']:.2g} m (noise, sampling, lag) "
              f"against {a['altitude RMSE before d_z, 0-20 s (m)']:.2g} m.", ""]
    return lines


def metrics_table(metrics: dict, names=("rmse", "iae", "itae", "max_abs_error",
                                        "settling_time", "overshoot", "control_energy",
                                        "control_tv", "control_rate_tv")) -> str:
    head = "| channel | " + " | ".join(names) + " |"
    sep = "|---" * (len(names) + 1) + "|"
    rows = [f"| {c} ({UNITS.get(c, '')}) | " + " | ".join(_fmt(metrics[c][n]) for n in names)
            + " |" for c in metrics]
    return "\n".join([head, sep, *rows])


def claims_section(result) -> tuple[str, list]:
    claims = evaluate_claims(result)
    rows = ["| figure | claim | measured | value | threshold | shown by this run |",
            "|---|---|---|---|---|---|"]
    for c in claims:
        rows.append(f"| {c.figure} | {c.statement} | {c.measure} | {_fmt(c.value)} | "
                    f"{c.threshold} | {'**yes**' if c.holds else '**no**'} |")
    return "\n".join(rows), claims


def build_report(result, *, metrics, windows, figures, variants=None, step_study=None,
                 cross_check=None, scenario_text="", command="", realistic=None) -> str:
    """Markdown text of the report for ``result`` and its companions."""
    s = result.scenario
    p = result.provenance
    src = getattr(s.controller, "acceleration_source", "n/a")
    lines = [
        f"# quadsmc report: scenario `{s.name}`",
        "",
        s.description,
        "",
        f"- status: **{result.status}** {result.message}",
        f"- controller: `{s.controller.name}`, acceleration source **{src}**",
        f"- integration: {p['method']}, dt = {s.solver.dt:g} s, {p['steps']} steps, "
        f"sgn() {s.solver.sign_evaluation.replace('_', ' ')}, wall time "
        f"{p['wall_time_s'] * 1e3:.1f} ms",
        f"- made by quadsmc {p['version']} at commit `{p['git_commit']}` on "
        f"{p['created_utc']}; seed {s.seed}",
    ]
    if command:
        lines.append(f"- regenerate with: `{command}`")
    lines += ["- full configuration: `scenario.toml`; data: `result.npz`, `result.csv`, "
              "`result.mat`; metrics: `metrics.json`", ""]

    assumptions = assumptions_from_text(scenario_text)
    if assumptions:
        lines += ["## Assumptions (quantities the paper leaves unstated)", "",
                  "Each is a named field of `scenario.toml`; see docs/derivation.md for the "
                  "resolution of every NOTES.md item.", ""]
        lines += [f"- {a}" for a in assumptions]
        lines.append("")

    if result.ok:
        table, claims = claims_section(result)
        held = sum(c.holds for c in claims)
        lines += ["## The paper's claims (NOTES item 19)", "",
                  f"{held} of {len(claims)} claims are shown by this run.", "", table, ""]
    else:
        lines += ["## The paper's claims", "", f"Not evaluated: the run {result.message}.", ""]

    lines += ["## Metrics", ""]
    from .metrics import position_metrics

    for label, (t0, t1) in windows.items():
        lines += [f"### {label}: {t0:g}-{t1:g} s", "", metrics_table(metrics[label]), ""]
        pos = position_metrics(result, (t0, t1)) if result.t.size > 1 else None
        if pos:
            lines += [f"Horizontal position (x, y against their references): RMSE "
                      f"{_fmt(pos['rmse'])} m, largest distance {_fmt(pos['max_abs_error'])} m.",
                      ""]
    lines += ["Errors in rad or m; `control_energy` is the integral of u^2 (torques in N m, "
              "thrust in N, so the altitude channel includes the hover thrust); `control_tv` "
              "and `control_rate_tv` are total variations of u and du/dt over the saved "
              f"samples ({1 / (s.solver.dt * s.solver.save_every):g} Hz).", ""]

    if variants:
        lines += _variants_section(result, variants)
    if realistic:
        lines += realistic_section(result, *realistic, main_text=scenario_text)
    if step_study:
        lines += _step_section(step_study, s.solver.dt)
    if cross_check:
        lines += ["## Cross-check against scipy", "",
                  f"The same compiled right-hand side integrated by scipy's "
                  f"{cross_check['method']} (rtol {cross_check['rtol']:g}, atol "
                  f"{cross_check['atol']:g}, max step {cross_check['max_step']:g} s) over "
                  f"0-{cross_check['t_final']:g} s: {cross_check['nfev']} evaluations in "
                  f"{cross_check['wall_s']:.1f} s (the RK4 path: "
                  f"{cross_check['rk4_wall_s'] * 1e3:.1f} ms).", "",
                  "| signal | max abs difference RK4 vs scipy |", "|---|---|"]
        lines += [f"| {k} | {_fmt(v)} |" for k, v in cross_check["differences"].items()]
        lines.append("")
    if figures:
        lines += ["## Figures", ""]
        for caption, path in figures:
            lines += [f"**{caption}**", "", f"![{caption}]({path})", ""]
    return "\n".join(lines) + "\n"


def _variants_section(main, variants) -> list:
    lines = ["## Acceleration source (NOTES item 8)", "",
             "The controller needs the channel accelerations (eq. 34). `measured` hands it the "
             "plant's true acceleration (assumption A1 read literally, the default here); "
             "`nominal` uses the design model f + g u without the unknown Delta f + d; "
             "`estimated` uses a robust exact differentiator of the measured rates; "
             "`accelerometer` (with `[sensors] accelerometer = true`) reconstructs the "
             "altitude acceleration from the accelerometer's specific force and the "
             "measured attitude, and differentiates the rates for the angles.", "",
             "| source | status | altitude RMSE while d_z acts (m) | roll RMSE (rad) | "
             "max k_hat_4 | claims shown | folder |", "|---|---|---|---|---|---|---|"]
    rows = [("measured" if main.scenario.controller.acceleration_source == "measured"
             else main.scenario.controller.acceleration_source, main, ".")]
    rows += [(name, r, folder) for name, (r, folder) in variants.items()]
    for name, r, folder in rows:
        if r.ok:
            claims = evaluate_claims(r)
            alt = next((c.value for c in claims if c.figure == "Fig. 1"), float("nan"))
            roll = next((c.value for c in claims if c.figure == "Fig. 6"), float("nan"))
            held = f"{sum(c.holds for c in claims)}/{len(claims)}"
        else:
            alt = roll = float("nan")
            held = "n/a"
        kmax = float(r["k_hat_altitude"].max()) if r["k_hat_altitude"].size else float("nan")
        lines.append(f"| {name} | {r.status} | {_fmt(alt)} | {_fmt(roll)} | {_fmt(kmax)} | "
                     f"{held} | `{folder}` |")
    lines.append("")
    return lines


def _step_section(study, dt_default) -> list:
    lines = ["## Step-size study", "",
             "The scenario rerun with RK4 at several steps; each run is compared with the "
             "finest on the coarsest run's output grid (max abs difference).", ""]
    keys = list(next(iter(study["differences"].values())))
    lines += ["| dt (s) | " + " | ".join(keys) + " |", "|---" * (len(keys) + 1) + "|"]
    for dt, diffs in study["differences"].items():
        mark = " (default)" if math.isclose(float(dt), dt_default) else ""
        lines.append(f"| {float(dt):g}{mark} | " + " | ".join(_fmt(diffs[k]) for k in keys)
                     + " |")
    lines += ["", study.get("verdict", ""), ""]
    return lines


__all__ = ["build_report", "assumptions_from_text", "metrics_table"]
