"""The issue's "Done when": the paper's Section 5 reproduced end to end.

The claims (quadsmc.studies.claims) hold for the corrected controller and fail for the printed
forms of the paper that change its behaviour (docs/errata.md); the full ``quadsmc run
paper`` output is checked once (three acceleration sources, the realistic counterpart,
the step-size study and the scipy cross-check).
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

import quadsmc
from conftest import paper, run_cli, window
from quadsmc.reports.figures import PAPER_FIGURES
from quadsmc.scenario.errata import all_printed, printed_forms
from quadsmc.studies.claims import CLAIM_SIGNALS, CONVERGED_RTOL, evaluate_claims, reference_runs

SOURCES = ("measured", "nominal", "estimated")


@pytest.fixture(scope="module")
def by_source(paper_result):
    """The paper scenario under each acceleration source (erratum E8), in one batch."""
    others = [paper(f"controller.acceleration_source={s}") for s in SOURCES[1:]]
    return {"measured": paper_result} | dict(zip(SOURCES[1:], quadsmc.simulate_batch(others)))


# ------------------------------------------------------------------------- 20. numbers
@pytest.fixture(scope="module")
def reference(paper_result):
    """The corrected design of the paper scenario at dt and dt/2 (the claims' reference)."""
    return reference_runs(paper_result.scenario, coarse=paper_result)


def test_altitude_robust_to_dz(paper_result, reference):
    """Fig. 1 / eq. (63): with the measured acceleration the altitude RMSE over the d_z
    interval [20, 30) s is within 2 % of the corrected design's converged value (about
    6.8 mm, although d_z reaches 20 m/s^2, about 2 g)."""
    assert paper_result.scenario.controller.acceleration_source == "measured"
    m = quadsmc.channel_metrics(paper_result, (20.0, 30.0))["altitude"]["rmse"]
    conv = reference.converged(
        lambda r: quadsmc.channel_metrics(r, (20.0, 30.0))["altitude"]["rmse"]
    )
    assert abs(m - conv) <= CONVERGED_RTOL * conv
    assert 0.005 < conv < 0.008
    assert np.max(np.abs(paper_result["dist_altitude"])) > 19.0, "d_z did not act"


def test_roll_tracks_sinusoid(paper_result):
    """Fig. 6: roll RMSE over [10, 30) s (after the fade-in and the first periods) is about
    2.2e-4 rad against a 0.2 rad sinusoid: the error left by the slow pole -0.101 of the
    design (derivation 4c), decaying from the initial 0.1 rad."""
    m = quadsmc.channel_metrics(paper_result, (10.0, 30.0))
    assert 2.0e-4 < m["roll"]["rmse"] < 2.5e-4
    assert np.ptp(paper_result["ref_roll"][window(paper_result, 10.0, 30.0)]) > 0.39


def test_altitude_reaches_10m_and_returns(paper_result):
    """Section 5 scenario: the vehicle climbs to 10 m after 7 s and returns to 0 m; the
    altitude is within 5 cm of the reference at 18 s (10 m) and at 40 s (0 m)."""
    r = paper_result
    for t_check, level in ((18.0, 10.0), (40.0, 0.0)):
        k = int(np.argmin(np.abs(r.t - t_check)))
        assert r["ref_altitude"][k] == pytest.approx(level, abs=1e-9)
        assert abs(r["altitude"][k] - level) <= 0.05


def test_k_hat_4_grows_while_dz_acts(paper_result):
    """Fig. 2: k_hat_4 grows while d_z acts, and the growth is caused by d_z: over
    20-30 s it exceeds 10 times the growth of the same run without d_z (derivation §6.4:
    the jumps of d_z put jumps into sigma_4 that eq. (42) integrates)."""
    quiet = quadsmc.simulate(paper("disturbance.3.amplitude=0"))
    assert quiet.ok

    def growth(r):
        m = window(r, 20.0, 30.0)
        k = r["k_hat_altitude"][m]
        return float(k[-1] - k[0])

    g, g0 = growth(paper_result), growth(quiet)
    assert g > 0
    assert g > 10 * max(g0, 1e-12), (g, g0)


@pytest.mark.parametrize("source", SOURCES)
def test_status_ok_for_every_source(by_source, source):
    """erratum E8: the paper scenario runs to 40 s without divergence under each
    acceleration source, and the result says which source it used."""
    r = by_source[source]
    assert r.status == "ok", r.message
    assert r.t[-1] == pytest.approx(40.0)
    assert r.scenario.controller.acceleration_source == source
    assert np.all(np.isfinite(r["altitude"]))


def test_all_claims_hold_with_measured_acceleration(paper_result, reference):
    """Every caption claim of Figs. 1-8 is shown by the measured-acceleration run
    (claims.evaluate_claims): 9 of 9, each with its expected value and tolerance."""
    claims = evaluate_claims(paper_result, reference)
    assert {c.figure for c in claims} == {f"Fig. {i}" for i in range(1, 9)}
    assert len(claims) == 9
    failing = [
        f"{c.label}: {c.statement} ({c.value:g} vs {c.threshold})" for c in claims if not c.holds
    ]
    assert not failing, failing
    for c in claims:
        assert np.isfinite(c.value) and np.isfinite(c.expected) and c.reference


#: The printed forms that change the paper run's behaviour, and the claims each breaks
#: (docs/errata.md, "What the printed forms do"): broken whatever the last bits, measured
#: with the plant mass moved by -2, -1, 0, +1 and +2 ulp (the five runs break these).
BREAKS = {
    "E4 eq20_input_gains": {"Fig. 5", "Fig. 7"},
    "E6 eq25_zeta": {"Fig. 1", "Fig. 5", "Fig. 6"},
    "E9 eq40_f": {"Fig. 1"},
    "E9 eq40_mu_ddot_sign": {"Fig. 1", "Fig. 2b", "Fig. 5", "Fig. 6", "Fig. 7"},
    "E12 eq43_unregularised": {"Fig. 2b", "Fig. 3", "Fig. 5", "Fig. 7"},
    "E13 eq61_singularity": {"Fig. 1"},
    "all printed forms": {"Fig. 1", "Fig. 5", "Fig. 6", "Fig. 7"},
}

#: Claims that a printed form breaks in some of those five runs and not in others: the
#: singular forms (E12, E13, and all together) amplify rounding until a measure crosses its
#: tolerance or not (E12's Fig. 8 measure: 0.18 to 2.5 against 1; E13's Fig. 2b: 0.0049
#: to 0.0105 against 0.0038-0.013). Which way they fall depends on the last bits of the
#: arithmetic (the CPU, the compiler's fused multiply-adds), so neither is asserted.
FRAGILE = {
    "E12 eq43_unregularised": {"Fig. 8"},
    "E13 eq61_singularity": {"Fig. 2b"},
    "all printed forms": {"Fig. 2b", "Fig. 3"},
}


@pytest.mark.parametrize("form", [name for name, _ in printed_forms()] + ["all printed forms"])
def test_printed_forms_break_claims(paper_result, reference, form):
    """Each printed form of the paper that changes the behaviour breaks the claims listed in
    `BREAKS`, and no others but the rounding-sensitive ones of `FRAGILE`; E3 (gyroscopic
    signs) and E10 (g_4^-1 outside eq. 43's integral) change nothing measurable in this
    scenario and show all nine. The claims' reference is the corrected design either way."""
    overrides = dict(printed_forms()).get(form) or all_printed()
    r = quadsmc.simulate(paper(*overrides))
    assert r.ok, r.message
    claims = evaluate_claims(r, reference)
    broken = {c.label for c in claims if not c.holds}
    robust = BREAKS.get(form, set())
    assert robust <= broken <= robust | FRAGILE.get(form, set()), broken


# ---------------------------------------------------------------- 21. full quadsmc run
@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    """`quadsmc run paper --out DIR`, everything included."""
    out = tmp_path_factory.mktemp("full") / "paper"
    rc, stdout, err = run_cli(["run", "paper", "--out", str(out), "--format", "npz,csv,mat"])
    return rc, err, out


@pytest.mark.slow
def test_full_run_succeeds(full_run):
    """Issue "Done when": the full run of Section 5 exits 0 and logs each stage on stderr
    (no error line)."""
    rc, err, _ = full_run
    assert rc == 0, err
    assert "quadsmc: error" not in err


RESULT_FILES = ("result.npz", "result.csv", "result.mat", "scenario.toml", "provenance.json")


@pytest.mark.slow
def test_full_run_writes_every_file(full_run):
    """Result data, metrics.json, report.md, the 8 paper figures, and one subfolder per
    other acceleration source with its own result and figures; no temporary file left."""
    _, _, out = full_run
    for name in RESULT_FILES + ("metrics.json", "report.md"):
        assert (out / name).is_file(), name
    stems = [stem for key, (_, stem, _) in PAPER_FIGURES.items() if key.startswith("fig")]
    assert len(stems) == 8
    for stem in stems:
        png = out / "figures" / f"{stem}.png"
        assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
    for src in ("nominal", "estimated"):
        sub = out / f"acceleration-{src}"
        for name in RESULT_FILES + ("metrics.json",):
            assert (sub / name).is_file(), (src, name)
        # a variant keeps what the report reads of it, as float32, and no figure set
        assert not (sub / "figures").exists(), src
        back = quadsmc.Result.load(sub)
        assert back.scenario.controller.acceleration_source == src
        assert set(back.signals) == set(CLAIM_SIGNALS) & set(back.signals)
        assert back.provenance["saved_precision"] == "float32"
        assert back["roll"].dtype == np.float64  # loaded as float64
    main = quadsmc.Result.load(out)
    assert main.provenance["saved_precision"] == "float64"
    assert main.provenance["saved_signals"] == "all"
    assert not list(out.rglob("*.part"))


@pytest.mark.slow
def test_full_run_is_lean(full_run):
    """Issue 18: out/paper about 30 MB. Without the CSV and MAT files this run also wrote
    (the default writes NPZ only), the folder holds at most 40 MB: the run in float64 (15 MB),
    two self-contained report pages, the figures, the thin variants and the counterpart."""
    _, _, out = full_run
    size = sum(
        p.stat().st_size for p in out.rglob("*") if p.is_file() and p.suffix not in (".csv", ".mat")
    )
    assert size < 40e6, f"{size / 1e6:.1f} MB"


@pytest.mark.slow
def test_full_run_metrics_json_provenance(full_run):
    """Issue "Done when": metrics.json carries the provenance (package version, git commit,
    scenario name, seed) and the metrics per window, consistent with the saved result."""
    _, _, out = full_run
    data = json.loads((out / "metrics.json").read_text())
    prov = data["provenance"]
    assert prov["version"] == quadsmc.__version__
    assert isinstance(prov["git_commit"], str) and prov["git_commit"]
    assert prov["scenario"] == "paper" and prov["seed"] == 0
    assert data["status"] == "ok"
    result = quadsmc.Result.load(out)
    for label, (t0, t1) in data["windows"].items():
        expect = quadsmc.channel_metrics(result, (t0, t1))
        got = data["metrics"][label]
        assert got["altitude"]["rmse"] == pytest.approx(expect["altitude"]["rmse"], rel=1e-12)
    assert data["windows"]["while d_z acts"] == [20.0, 30.0]


@pytest.mark.slow
def test_full_run_report_tables(full_run):
    """Issue "Done when": report.md states the claims table (one row per claim of
    claims.evaluate_claims, with its measured value, expected value and tolerance, where
    the expectation comes from, and the count shown: 9 of 9) and the acceleration-source
    table (one row per source)."""
    _, _, out = full_run
    text = (out / "report.md").read_text()
    claims = evaluate_claims(quadsmc.Result.load(out))
    assert (
        "| figure | claim | measured | value | expected | expected from | shown by this run |"
    ) in text
    m = re.search(r"(\d+) of (\d+) claims are shown by this run", text)
    assert m and int(m.group(2)) == len(claims) == 9
    assert int(m.group(1)) == sum(c.holds for c in claims) == 9
    for c in claims:
        assert f"| {c.label} | {c.statement} |" in text
        assert c.threshold in text
    section = text.split("## Acceleration source", 1)[1].split("\n## ", 1)[0]
    rows = [
        line
        for line in section.splitlines()
        if line.startswith("| ") and not line.startswith("| source") and not line.startswith("|---")
    ]
    assert [row.split("|")[1].strip() for row in rows] == list(SOURCES)
    for row in rows:
        assert row.split("|")[2].strip() == "ok"
    for heading in (
        "## Step-size study",
        "## Cross-check against scipy",
        "## Figures",
        "## Assumptions",
    ):
        assert heading in text


@pytest.mark.slow
def test_full_run_reports_its_realistic_counterpart(full_run):
    """The paper report compares the run with its realistic counterpart (paper-realistic)
    in numbers: a table of the measures on both vehicles, the time each rotor spends at its
    limits, and sentences computed from those numbers; the counterpart's own report and
    figures are in realistic/."""
    _, _, out = full_run
    text = (out / "report.md").read_text()
    section = text.split("## The realistic counterpart: `paper-realistic`", 1)[1]
    section = section.split("\n## ", 1)[0]
    assert "| measure | paper's model | realistic |" in section
    assert "Time each rotor's thrust spends at its limits" in section
    assert "In numbers: " in section and "realistic/report.md" in section
    assert (out / "realistic" / "report.md").is_file()
    assert (out / "realistic" / "figures" / "fig01_altitude.png").is_file()
