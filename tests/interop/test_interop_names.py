"""The python-control systems quadsmc builds name every signal: the generalised input
``roll_torque``, ``pitch_torque``, ``yaw_torque``, ``thrust`` and the states ``roll`` ...
``y_rate``, never python-control's ``u[0]``, ``x[0]``, ``y[0]``."""

from __future__ import annotations

import numpy as np
import pytest

import quadsmc
from quadsmc.interop import closed_loop, controller_system, linearized_plant, plant_system
from quadsmc.vehicle.paper_model import INPUT_NAMES, STATE_NAMES

INPUTS = ["roll_torque", "pitch_torque", "yaw_torque", "thrust"]


@pytest.fixture(scope="module")
def scenario():
    return quadsmc.load_scenario("paper", ["solver.t_final=0.2"])


def _no_default_names(labels):
    return not [name for name in labels if name[:2] in ("u[", "x[", "y[")]


def test_the_model_declares_the_input_order():
    """The names used are the model's own, in its order (the plant's input vector)."""
    assert list(INPUT_NAMES) == INPUTS
    assert list(STATE_NAMES[:4]) == ["roll", "pitch", "yaw", "altitude"]


def test_plant_and_controller_signals_are_named(scenario):
    plant = plant_system(scenario)
    assert plant.input_labels == INPUTS
    assert plant.output_labels == list(STATE_NAMES) == plant.state_labels
    ctrl = controller_system(scenario)
    assert ctrl.input_labels == list(STATE_NAMES)
    assert ctrl.output_labels == INPUTS
    assert _no_default_names(ctrl.state_labels)


def test_closed_loop_outputs_are_named(scenario):
    """The interconnection's outputs are the plant's states by name (they were y[0]...)."""
    system, _ = closed_loop(scenario)
    assert system.output_labels == list(STATE_NAMES)
    assert _no_default_names(system.state_labels)


def test_linearized_plant_keeps_the_names(scenario):
    """The linearisation about hover keeps every name, and its B matrix has the model's
    input gains: 1/m on the altitude rate per newton, 1/I_x on the roll rate per N m."""
    lin = linearized_plant(scenario)
    assert lin.input_labels == INPUTS
    assert lin.state_labels == list(STATE_NAMES) == lin.output_labels
    i_alt, i_roll = STATE_NAMES.index("altitude_rate"), STATE_NAMES.index("roll_rate")
    assert lin.B[i_alt, INPUTS.index("thrust")] == pytest.approx(1 / scenario.plant.mass)
    assert lin.B[i_roll, INPUTS.index("roll_torque")] == pytest.approx(
        1 / scenario.plant.inertia_x, rel=1e-6
    )
    np.testing.assert_allclose(lin.C, np.eye(12))
    with pytest.raises(ValueError, match="12 states"):
        linearized_plant(scenario, state=[0.0, 0.0])
