"""Results in a notebook: a short summary (``_repr_html_``, ``_repr_markdown_``),
``Result.plot()`` and the signals' units (``Result.units``, ``to_pandas().attrs["units"]``),
declared once in `quadsmc.sim.signals`; the comparison and Monte Carlo objects show a table
too."""

from __future__ import annotations

import dataclasses

import pytest

import quadsmc
from quadsmc.sim.signals import signal_unit, signal_units
from quadsmc.vehicle.paper_model import (
    CHANNEL_UNITS,
    CHANNELS,
    INPUT_NAMES,
    INPUT_UNITS,
    STATE_NAMES,
)


@pytest.fixture(scope="module")
def result():
    return quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))


# ------------------------------------------------------------------------------ units
def test_units_of_the_signals(result):
    """Every state, input, reference, disturbance and rotor signal has its SI unit; the
    controllers' internals of mixed units have none (rather than a wrong one)."""
    units = result.units
    for name in STATE_NAMES:
        assert units[name] in ("rad", "m", "rad/s", "m/s"), name
    assert [units[n] for n in INPUT_NAMES] == ["N m", "N m", "N m", "N"]
    assert units["ref_roll_d3"] == "rad/s^3" and units["ref_altitude_d1"] == "m/s"
    assert units["dist_altitude"] == "m/s^2" and units["accel_yaw"] == "rad/s^2"
    assert units["thrust_1"] == "N" and units["rotor_speed_4"] == "rad/s"
    assert units["sigma_altitude"] == "m/s^2" and units["s_roll"] == "rad/s"
    assert units["t"] == "s"
    assert "V2" not in units and signal_unit("V2") is None
    assert set(units) - {"t"} <= set(result.names)
    assert units == {"t": "s"} | signal_units(result.names)


def test_to_pandas_carries_the_units(result):
    df = result.to_pandas()
    assert df.attrs["units"] == result.units
    assert df.attrs["units"]["roll"] == "rad" and df.attrs["units"]["altitude_rate"] == "m/s"
    assert set(df.attrs["units"]) - {"t"} <= set(df.columns)


def test_realistic_signals_have_units():
    """The rigid body's own states and the sampled control's held input."""
    for name, unit in {
        "world_z": "m",
        "world_vx": "m/s",
        "body_q": "rad/s",
        "quat_w": "dimensionless",
        "motor_speed_2": "rad/s",
        "held_thrust": "N",
        "accelerometer_z": "m/s^2",
        "cmd_pitch_d2": "rad/s^2",
        "x_rate": "m/s",
    }.items():
        assert signal_unit(name) == unit, name


def test_the_figures_units_are_the_declared_ones():
    """The reports take the channels' units from the one declaration."""
    from quadsmc.reports.figures import style
    from quadsmc.reports.interactive import INPUT_OF, UNITS

    assert UNITS == CHANNEL_UNITS
    assert {c: INPUT_OF[c][1] for c in CHANNELS} == {
        c: INPUT_UNITS[n] for c, n in zip(CHANNELS, INPUT_NAMES)
    }
    assert style._POS_UNIT == {"roll": "rad", "pitch": "rad", "yaw": "rad", "altitude": "m"}
    assert style._ACC_UNIT["altitude"] == "m/s$^2$"


# ---------------------------------------------------------------------------- summary
def test_summary_names_the_run_and_its_headline_numbers(result):
    """Scenario, controller, status, span, samples, cost, and per channel the RMS and the
    largest error over the run, as `quadsmc.channel_metrics` measures them."""
    rows = dict(result.summary())
    assert rows["scenario"].startswith("paper: Section 5")
    assert rows["controller"].startswith("asotbsmc (")
    assert rows["status"] == "ok" and "message" not in rows
    assert rows["time"] == "0 to 0.5 s"
    assert rows["samples"].startswith(f"{result.t.size} ")
    m = quadsmc.channel_metrics(result)
    for c in CHANNELS:
        unit = CHANNEL_UNITS[c]
        assert f"{c} {m[c]['rmse']:.3g} {unit}" in rows["RMS error"]
        assert f"{c} {m[c]['max_abs_error']:.3g} {unit}" in rows["max |error|"]


def test_notebook_reprs(result):
    """Markdown and HTML of the same rows; HTML escapes the message."""
    md = result._repr_markdown_()
    assert md.splitlines()[0] == "**quadsmc Result: paper, asotbsmc, ok**"
    assert "| status | ok |" in md and "max \\|error\\|" in md
    bad = dataclasses.replace(result, status="diverged", message="diverged: |roll| <x> & more")
    html = bad._repr_html_()
    assert "diverged: |roll| &lt;x&gt; &amp; more" in html and "<x>" not in html
    assert html.count("<tr>") == len(bad.summary())
    assert "| message | diverged: \\|roll\\| <x> & more |" in bad._repr_markdown_()
    assert "(of 0 to 0.5 s)" in dict(bad.summary())["time"]


# ------------------------------------------------------------------------------- plot
def test_plot_draws_channels_references_and_inputs(result):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    before = plt.get_fignums()
    fig = result.plot()
    assert isinstance(fig, Figure)
    assert plt.get_fignums() == before  # not through pyplot: a notebook shows it once
    axes = fig.axes
    assert len(axes) == 8
    assert [axes[2 * i].get_ylabel() for i in range(4)] == [
        "roll (rad)",
        "pitch (rad)",
        "yaw (rad)",
        "altitude (m)",
    ]
    assert axes[7].get_ylabel() == "thrust (N)"
    assert [line.get_label() for line in axes[0].lines] == ["roll", "reference"]
    assert axes[6].get_xlabel() == "time (s)"
    one = result.plot(["k_hat_altitude", "V2"], inputs=False)
    assert [ax.get_ylabel() for ax in one.axes] == ["k_hat_altitude (m/s^3)", "V2"]
    with pytest.raises(KeyError, match="no signal 'nosuch'"):
        result.plot(["nosuch"])


# ------------------------------------------------------------- studies in a notebook
def test_comparison_shows_a_table(result):
    from quadsmc.studies.comparison import Comparison

    rows = [
        {"controller": "asotbsmc", "sweep_value": None, "status": "ok", "message": ""}
        | {f"{c}.rmse": 0.01 * (i + 1) for i, c in enumerate(CHANNELS)},
        {"controller": "smc", "sweep_value": None, "status": "diverged", "message": "at 1 s"},
    ]
    comp = Comparison(result.scenario, ("asotbsmc", "smc"), None, (0.0, 0.5), rows=rows)
    md = comp._repr_markdown_().splitlines()
    assert md[0] == "**quadsmc Comparison: paper, 2 controllers, window 0 to 0.5 s**"
    assert md[2].startswith("| controller | status | roll RMSE (rad) |")
    assert md[4] == "| asotbsmc | ok | 0.01 | 0.02 | 0.03 | 0.04 |"
    assert md[5] == "| smc | diverged: at 1 s | - | - | - | - |"
    assert comp._repr_html_().count("<tr>") == 3


def test_monte_carlo_study_shows_its_configuration(result):
    from quadsmc.studies.montecarlo import Study, parse_vary

    study = Study(
        result.scenario,
        (parse_vary("plant.mass=±10%"), parse_vary("initial.roll=0..0.2")),
        runs=8,
        controllers=("pid",),
        seed=3,
        chunk=4,
    )
    md = study._repr_markdown_()
    assert "| runs | 8 per controller, seed 3, 4 per chunk |" in md
    assert "| varies | plant.mass within ±10 % of 0.65 |" in md
    assert "| varies | initial.roll uniform on [0, 0.2] |" in md
    assert "<th style='text-align:left'>controllers</th>" in study._repr_html_()
