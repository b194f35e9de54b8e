"""`quadsmc errata` and the printed forms as options (docs/errata.md)."""

from __future__ import annotations

import json

import pytest

import quadsmc
from conftest import run_cli
from quadsmc.reports.errata import run_errata
from quadsmc.scenario.errata import ERRATA, all_printed, printed_forms


def test_every_typo_with_a_computation_has_a_switch():
    """Each erratum of kind ``typo`` whose printed form is a computation of its own names a
    switch; the numbering runs E1-E17 and every switch's overrides load."""
    assert list(ERRATA) == [f"E{i}" for i in range(1, 18)]
    assert {e.kind for e in ERRATA.values()} <= {"typo", "gap", "proof", "physics"}
    names = [label for label, _ in printed_forms()]
    assert names == [
        "E3 eq18_gyro_signs",
        "E4 eq20_input_gains",
        "E6 eq25_zeta",
        "E9 eq40_f",
        "E9 eq40_mu_ddot_sign",
        "E10 eq43_outside_integral",
        "E12 eq43_unregularised",
        "E13 eq61_singularity",
    ]
    for _, overrides in printed_forms() + [("all", all_printed())]:
        quadsmc.load_scenario("paper", overrides)


def test_printed_forms_are_validated():
    """The printed forms are named options, validated like any field."""
    with pytest.raises(quadsmc.ConfigError, match="controller.as_printed"):
        quadsmc.load_scenario("paper", ["controller.as_printed=['eq40_nosuch']"])
    with pytest.raises(quadsmc.ConfigError, match="plant.as_printed"):
        quadsmc.load_scenario("paper", ["plant.as_printed=['eq20_input_gains']"])
    with pytest.raises(quadsmc.ConfigError, match="needs dynamics.model = 'paper'"):
        quadsmc.load_scenario(
            "paper", ["dynamics.model=rigid_body", "plant.as_printed=['eq18_gyro_signs']"]
        )
    with pytest.raises(quadsmc.ConfigError, match="second_layer"):
        quadsmc.load_scenario(
            "paper", ["controller.second_layer=false", "controller.as_printed=['eq40_f']"]
        )


@pytest.fixture(scope="module")
def short_errata(tmp_path_factory):
    """The errata of the paper scenario cut to 12 s (no d_z yet: Figs. 1-2 absent)."""
    out = tmp_path_factory.mktemp("errata")
    data = run_errata(
        quadsmc.load_scenario("paper", ["solver.t_final=12"]), out, log=lambda m: None
    )
    return out, data


def test_errata_report_rows_and_files(short_errata):
    """One row per printed form and one for all of them, after the corrected run; the
    Markdown table has as many cells per row as its header; JSON and the figure written."""
    out, data = short_errata
    forms = [r["form"] for r in data["rows"]]
    assert forms == ["corrected"] + [n for n, _ in printed_forms()] + ["all printed forms"]
    text = (out / "errata.md").read_text()
    table = [line for line in text.splitlines() if line.startswith("|")]
    assert len({line.replace("\\\\|", "").count("|") for line in table}) == 1
    assert len(table) == len(forms) + 2
    assert json.loads((out / "errata.json").read_text())["rows"][0]["form"] == "corrected"
    assert (out / "figures" / "errata.png").stat().st_size > 1000


def test_errata_broken_claims_are_the_forms_own(short_errata):
    """A claim the corrected run fails is not counted against a printed form: "claims
    broken" lists only what the corrected run shows and the form does not."""
    _, data = short_errata
    base = data["rows"][0]
    for row in data["rows"][1:]:
        assert set(row["broken"]) <= set(row["failed"])
        assert not set(row["broken"]) & set(base["failed"])
    mu = next(r for r in data["rows"] if r["form"] == "E9 eq40_mu_ddot_sign")
    assert mu["changes_behaviour"] and mu["broken"]


def test_errata_refuses_a_baseline_and_skips_what_does_not_apply(tmp_path):
    """A baseline has no printed forms: one line, exit 2. On the rigid body the printed
    gyroscopic signs (a form of the paper's model) do not apply and are listed as
    skipped, not fatal."""
    toml = tmp_path / "pid.toml"
    toml.write_text('name = "hover"\n[controller]\nkind = "pid"\n[solver]\nt_final = 1.0\n')
    rc, _, err = run_cli(["errata", str(toml), "--out", str(tmp_path / "pid")])
    assert rc == 2 and "asotbsmc" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "pid").exists()
    data = run_errata(
        quadsmc.load_scenario("paper", ["solver.t_final=1", "dynamics.model=rigid_body"]),
        tmp_path / "rb",
        log=lambda m: None,
    )
    assert "E3 eq18_gyro_signs" in data["skipped"]
    assert "E3 eq18_gyro_signs" not in [r["form"] for r in data["rows"]]
