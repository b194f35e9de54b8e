"""`quadsmc errata`: the scenario once per printed form of the paper (docs/errata.md), and
once with all of them together, against the corrected controller.

For each form: its status, which claims it shows and which it breaks, and the headline
numbers beside the corrected run's. A form *changes the behaviour* when at least one claim's
measure moves from the corrected run's value by more than that claim's tolerance; the
report's sentences are computed from those numbers.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np

from quadsmc.core.schema import ConfigError
from quadsmc.metrics.formulas import jsonable
from quadsmc.reports.figures import fig_errata, save_figure
from quadsmc.reports.md_format import md_table
from quadsmc.scenario.errata import ERRATA, all_printed, printed_forms
from quadsmc.sim.engine import simulate
from quadsmc.sim.result import atomic_write_text
from quadsmc.studies.claims import NO_WORSE_RTOL, design_scenario, evaluate_claims, reference_runs

__all__ = ["run_errata"]


def _moved(claim, base) -> float:
    """How far ``claim``'s measure moved from the corrected run's (``base``), in units of
    the claim's tolerance; for a bound without one (the adaptation claims), in units of
    `quadsmc.studies.claims.NO_WORSE_RTOL` times the corrected run's value."""
    scale = claim.tolerance if claim.tolerance > 0 else NO_WORSE_RTOL * abs(base.value)
    return abs(claim.value - base.value) / scale if scale > 0 else float("inf")


def _fmt(v) -> str:
    if v is None or not np.isfinite(v):
        return "n/a"
    a = abs(v)
    return f"{v:.3e}" if a != 0 and (a < 1e-3 or a >= 1e4) else f"{v:.4g}"


def run_errata(scenario, out_dir, log=print) -> dict:
    """Run the paper's corrected design of ``scenario`` (`quadsmc.studies.claims.design_scenario`),
    each printed form of `quadsmc.scenario.errata.printed_forms` that applies to it, and all of them
    together; write ``errata.md``, ``errata.json`` and ``figures/errata.png`` into
    ``out_dir``. Returns the JSON data.

    Raises
    ------
    ConfigError
        The scenario's controller is not the paper's (``asotbsmc``).
    """
    if scenario.controller.name != "asotbsmc":
        raise ConfigError(
            f"quadsmc errata runs the paper's controller: the scenario's "
            f"controller.kind is {scenario.controller.name!r}; give a scenario "
            "with controller.kind = 'asotbsmc' (its printed forms are the "
            "paper's equations)"
        )
    out = Path(out_dir)
    t0 = time.perf_counter()
    # every form against the paper's corrected design of this scenario (A1 measured, no
    # ablation): a form's row then differs from the first only by that form
    design = design_scenario(scenario)
    forms: list = [("corrected", [])]
    skipped: list = []
    for name, ov in printed_forms() + [("all printed forms", all_printed())]:
        try:
            design.with_overrides(ov)
        except ConfigError as exc:
            skipped.append((name, str(exc)))
            continue
        forms.append((name, ov))
    ref = reference_runs(design)
    log(f"errata: the corrected design at dt and dt/2 ({time.perf_counter() - t0:.1f} s)")
    rows, runs = [], {}
    base: dict = {}
    for name, ov in forms:
        r = ref.coarse if name == "corrected" else simulate(design.with_overrides(ov))
        runs[name] = r
        claims = evaluate_claims(r, ref) if r.ok else []
        if name == "corrected":
            base = {c.label: c for c in claims}
        moved = {c.label: _moved(c, base[c.label]) for c in claims if c.label in base}
        # what the form breaks: the claims it fails that the corrected run shows
        broken = (
            [
                c.label
                for c in claims
                if not c.holds and base.get(c.label) is not None and base[c.label].holds
            ]
            if r.ok
            else ["all (diverged)"]
        )
        rows.append(
            {
                "form": name,
                "overrides": ov,
                "status": r.status,
                "message": r.message,
                "claims_shown": sum(c.holds for c in claims),
                "claims": len(claims),
                "failed": [c.label for c in claims if not c.holds],
                "broken": broken,
                "measures": {c.label: c.value for c in claims},
                "moved": moved,
                "changes_behaviour": not r.ok or max(moved.values(), default=0.0) > 1.0,
            }
        )
        log(f"  {name}: {r.status}, {rows[-1]['claims_shown']} of {len(claims)} claims")
    data = {
        "scenario": scenario.name,
        "rows": rows,
        "skipped": dict(skipped),
        "provenance": ref.coarse.provenance,
        "errata": {
            k: {
                "equations": e.equations,
                "kind": e.kind,
                "title": e.title,
                "resolution": e.resolution,
                "switches": [name for name, _ in e.switches],
            }
            for k, e in ERRATA.items()
        },
    }
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out / "errata.json", json.dumps(jsonable(data), indent=2, default=str) + "\n")
    save_figure(fig_errata(runs), out / "figures" / "errata.png", provenance=ref.coarse.provenance)
    atomic_write_text(
        out / "errata.md", _markdown(scenario, rows, base, skipped, ref.coarse.provenance)
    )
    log(f"wrote {out / 'errata.md'} ({time.perf_counter() - t0:.1f} s)")
    return data


def _markdown(scenario, rows, base, skipped, prov) -> str:
    keys = list(rows[0]["measures"])
    lines = [
        f"# The paper as printed: scenario `{scenario.name}`",
        "",
        "Each row runs one equation as the paper prints it (docs/errata.md gives the "
        "printed and the corrected form) in the paper's corrected design of this "
        "scenario (A1 read as a measured acceleration, no ablation); the last row "
        "runs all of them together. `claims shown` counts the paper's claims the run "
        "shows (quadsmc.studies.claims), `claims broken` those it fails that the corrected run "
        "shows; a form changes the behaviour when some claim's measure moves from the "
        "corrected run's by more than that claim's tolerance.",
        "",
        f"- made by quadsmc {prov.get('version')} at commit `{prov.get('git_commit')}`; "
        f"seed {scenario.seed}",
        "",
    ]
    head = ["form", "status", "claims shown", "claims broken"] + keys
    body = [
        [
            row["form"],
            row["status"],
            f"{row['claims_shown']}/{row['claims']}",
            ", ".join(row["broken"]) or "none",
        ]
        + [_fmt(row["measures"].get(k)) for k in keys]
        for row in rows
    ]
    lines += [md_table(head, body), ""]
    lines += [
        "Measures (columns): "
        + "; ".join(f"{k}: {base[k].measure}" for k in keys if k in base)
        + ".",
        "",
    ]
    if skipped:
        lines += [
            "Not run here (the form does not apply to this scenario): "
            + "; ".join(f"{name} ({why})" for name, why in skipped)
            + ".",
            "",
        ]
    lines += ["## What each printed form does", ""]
    for row in rows[1:]:
        if row["status"] != "ok":
            lines.append(f"- **{row['form']}** {row['message']}.")
            continue
        if not row["moved"]:
            lines.append(f"- **{row['form']}**: no claim to compare.")
            continue
        worst = max(row["moved"].items(), key=lambda kv: kv[1])
        if row["changes_behaviour"]:
            what = (
                f"breaks {len(row['broken'])} of {row['claims']} claims "
                f"({', '.join(row['broken'])})"
                if row["broken"]
                else "breaks none of the claims the corrected run shows"
            )
            lines.append(
                f"- **{row['form']}** changes the behaviour and {what}; its "
                f"largest move is {worst[1]:.3g} tolerances ({worst[0]})."
            )
        else:
            lines.append(
                f"- **{row['form']}** leaves every claim's measure within its "
                f"tolerance of the corrected run's (largest move {worst[1]:.2g} "
                f"tolerances, {worst[0]}): in this scenario the printed equation "
                "and the corrected one behave alike."
            )
    lines += ["", "![Tracking errors of each printed form](figures/errata.png)", ""]
    return "\n".join(lines) + "\n"
