"""The C flight code (quadsmc/interop/c) held to the Python law, and flown in the loop.

Tolerances (docs/flight.md): one control step from the same state and measurement gives the
same input to float32 rounding (relative 2e-7) and the same next state to 1e-6 of each
state's scale, except the integrated control u, whose one-step increment T u' carries
float32 rounding of a bracket of large cancelling terms (1e-4 of its scale) and, at the rare
samples where sigma_i is within rounding of 0, a flipped sgn(sigma_i) (at most
2 T k_hat_i / g_i). In quadsmc's sampled loop the C controller flies paper-realistic and
figure-eight with the Python controller's tracking to 10 %.
"""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

import quadsmc
from quadsmc.controllers.asotbsmc_fields import Z_K, Z_U
from quadsmc.interop import flight_c
from quadsmc.interop.flight_c import C_STATE_BLOCKS, compiler, fly_in_the_loop

if compiler() is None and not os.environ.get("QUADSMC_REQUIRE_CC"):
    pytest.skip("no C compiler (cc, gcc, clang or $CC) on this machine", allow_module_level=True)

pytestmark = pytest.mark.xdist_group("flight_c")


@pytest.fixture(scope="module")
def realistic():
    return quadsmc.load_scenario("paper-realistic")


@pytest.fixture(scope="module")
def synced(realistic):
    run = fly_in_the_loop(realistic, "python", sync=True)
    assert run.status == "ok"
    return run


@pytest.fixture(scope="module")
def in_the_loop(realistic):
    return fly_in_the_loop(realistic, "c"), fly_in_the_loop(realistic, "python")


def test_one_step_agrees_to_float32_rounding(synced, realistic):
    """Along the whole paper-realistic flight, each sample's C step from the Python state."""
    py, c = synced.python_input, synced.c_input
    assert np.all(np.abs(c - py) <= 2e-7 * np.abs(py) + 1e-9)
    for name, at in C_STATE_BLOCKS:
        a, b = synced.c_state[:, at : at + 4], synced.python_state[:, at : at + 4]
        scale = np.max(np.abs(b), axis=0)
        if name != "u":
            assert np.all(np.abs(a - b) <= 1e-6 * scale), name
    ctrl = realistic.controller
    g = np.array(
        [
            1 / realistic.model.inertia_x,
            1 / realistic.model.inertia_y,
            1 / realistic.model.inertia_z,
        ]
    )
    T = 1.0 / realistic.control.rate
    du = np.abs(synced.c_state[:, Z_U : Z_U + 4] - synced.python_state[:, Z_U : Z_U + 4])
    k_hat = synced.python_state[:, Z_K : Z_K + 4]
    scale = np.max(np.abs(synced.python_state[:, Z_U : Z_U + 4]), axis=0)
    flipped = du > 1e-4 * scale
    # a flipped sign moves u_i by at most 2 T k_hat_i / g_i (g_4 = c theta c phi / m >= 0.9 / m)
    g4 = 0.9 / realistic.model.mass
    bound = 2 * T * k_hat / np.append(g, g4) + 1e-4 * scale
    assert np.all(du <= bound)
    assert flipped.mean() < 1e-3  # rare: sigma within float32 rounding of zero
    assert ctrl.acceleration_source == "observer"


def test_the_loop_is_quadsmcs_own(realistic):
    """With the Python controller's input held, the loop is quadsmc.simulate's: the same
    vehicle state at every sample, to the last bit, until the reference starts moving at
    7 s (after which last-bit differences of the kernel's inlined evaluation grow in the
    sliding mode), and the same tracking to 5 % over the flight."""
    run = fly_in_the_loop(realistic, "python")
    r = quadsmc.simulate(realistic)
    n = run.t.size
    np.testing.assert_array_equal(run.t, r.t[:n])
    early = run.t < 7.0
    for j, name in enumerate(("roll", "pitch", "yaw", "altitude")):
        np.testing.assert_array_equal(run.view[early, j], r[name][:n][early])
    for j, name in enumerate(("roll", "altitude")):
        m = (run.t >= 10) & (run.t < 20)
        ours = np.sqrt(np.mean(run.error(j if name == "roll" else 3)[m] ** 2))
        theirs = np.sqrt(np.mean((r[name] - r[f"ref_{name}"])[:n][m] ** 2))
        assert ours == pytest.approx(theirs, rel=0.05), name


def test_c_controller_flies_paper_realistic(in_the_loop):
    """The C controller's input held: the vehicle is kept through 40 s, k_hat_4 stays below
    the bound of tests/vehicle/test_realistic_flight.py, the thrust leaves its bounds within
    0.1 s of d_z ending, and the tracking at 10 m (10-20 s) is the Python controller's to
    10 %."""
    c, py = in_the_loop
    assert c.status == "ok" and c.t[-1] == pytest.approx(40.0)
    assert c.c_state[:, Z_K + 3].max() < 400.0
    thrust = c.c_input[:, 3]
    lo, hi = 0.313, 25.35
    after = np.flatnonzero((c.t >= 30.0) & (thrust > lo + 1e-6) & (thrust < hi - 1e-6))
    assert c.t[after[0]] - 30.0 < 0.1
    m = (c.t >= 10) & (c.t < 20)
    for ch in range(4):
        ours = np.sqrt(np.mean(c.error(ch)[m] ** 2))
        theirs = np.sqrt(np.mean(py.error(ch)[m] ** 2))
        assert ours == pytest.approx(theirs, rel=0.10), ch


def test_c_controller_flies_the_figure_eight():
    """Under the position loop: horizontal tracking and attitude errors within 10 % of the
    Python controller's."""
    s = quadsmc.load_scenario("figure-eight")
    c, py = fly_in_the_loop(s, "c"), fly_in_the_loop(s, "python")
    assert c.status == py.status == "ok"
    m = c.t > 5.0
    for ch in range(4):
        ours = np.sqrt(np.mean(c.error(ch)[m] ** 2))
        theirs = np.sqrt(np.mean(py.error(ch)[m] ** 2))
        assert ours == pytest.approx(theirs, rel=0.10), ch
    path_c = np.hypot(*(c.view[m, 4:6] - py.view[m, 4:6]).T)
    assert path_c.max() < 0.05  # the two flights' paths within 5 cm


@pytest.mark.parametrize(
    "overrides, match",
    [
        (
            ["controller.acceleration_source=estimated"],
            r"controller.acceleration_source = 'estimated' is not in the C flight code; "
            r"allowed: 'observer'",
        ),
        (["control.rate=0", "control.delay=0"], r"control.rate = 0 Hz \(continuous control\)"),
        (['controller.as_printed=["eq40_f"]'], r"controller.as_printed = \['eq40_f'\]"),
        (["controller.singularity_remedy=paper"], r"controller.singularity_remedy = 'paper'"),
    ],
)
def test_what_the_c_code_lacks_is_named(overrides, match):
    with pytest.raises(quadsmc.ConfigError, match=match):
        flight_c.c_params(quadsmc.load_scenario("paper-realistic", overrides))


def test_other_controllers_are_refused():
    with pytest.raises(quadsmc.ConfigError, match="controller.kind = 'pid'"):
        flight_c.c_params(quadsmc.load_scenario("paper-realistic", ["controller.kind=pid"]))


def test_exported_gains_compile_and_step_as_the_binding(tmp_path, realistic):
    """quadsmc_gains.h with a 10-line main: the first step from reset at the initial
    measurement gives the input CController gives."""
    for name, text in flight_c.c_sources().items():
        (tmp_path / name).write_text(text)
    (tmp_path / "quadsmc_gains.h").write_text(flight_c.gains_header(realistic))
    (tmp_path / "main.c").write_text(
        '#include <stdio.h>\n#include "quadsmc_gains.h"\n'
        "int main(void) {\n"
        "    qsmc_controller c; qsmc_measurement m = {{0.1f, 0.1f, 0.1f, 0.0f}, {0, 0, 0, 0}};\n"
        "    qsmc_reference r = {{{0}}}; float u[4];\n"
        "    if (qsmc_init(&c, &QSMC_GAINS)) return 1;\n"
        "    qsmc_reset(&c, &m); qsmc_step(&c, &m, &r, u); qsmc_step(&c, &m, &r, u);\n"
        '    printf("%.9g %.9g %.9g %.9g\\n", u[0], u[1], u[2], u[3]);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "main"
    subprocess.run(
        [compiler(), *flight_c.C_FLAGS, "-o", str(exe), str(tmp_path / "main.c"),
         str(tmp_path / "quadsmc_asotbsmc.c"), "-lm"],
        check=True,
    )  # fmt: skip
    out = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout
    c = flight_c.CController(realistic)
    c.reset([0.1, 0.1, 0.1, 0.0], [0, 0, 0, 0])
    c.step([0.1, 0.1, 0.1, 0.0], [0, 0, 0, 0], np.zeros(16))
    u = c.step([0.1, 0.1, 0.1, 0.0], [0, 0, 0, 0], np.zeros(16))
    np.testing.assert_allclose([float(v) for v in out.split()], u, rtol=1e-7)


def test_crazyflie_adapter_compiles_and_flies_a_hover_step(tmp_path, realistic):
    """export-c's Crazyflie app (controller_quadsmc.c), compiled against stand-ins of the
    firmware's headers (tests/interop/crazyflie_stubs, only the fields it reads): it
    passes its self-test (the exported period is the attitude loop's), outputs force and
    torque only at the 500 Hz ticks, and commands hover thrust at rest at 1 m with the
    setpoint there."""
    from quadsmc.interop.flight_c import export_c

    export_c(realistic, tmp_path)
    stubs = os.path.join(os.path.dirname(__file__), "crazyflie_stubs")
    src = tmp_path / "crazyflie" / "src"
    (src / "main.c").write_text(
        '#include <stdio.h>\n#include "controller.h"\n'
        "int main(void) {\n"
        "    control_t c = {0}; setpoint_t sp = {0}; sensorData_t s = {0}; state_t st = {0};\n"
        "    sp.mode.z = modeAbs; sp.position.z = 1.0f; st.position.z = 1.0f;\n"
        "    controllerOutOfTreeInit();\n"
        "    if (!controllerOutOfTreeTest()) return 3;\n"
        "    controllerOutOfTree(&c, &sp, &s, &st, 1);  /* not a 500 Hz tick */\n"
        "    if (c.thrustSi != 0.0f) return 4;\n"
        "    controllerOutOfTree(&c, &sp, &s, &st, 2);\n"
        '    printf("%d %.6g %.6g\\n", (int)c.controlMode, c.thrustSi, c.torqueX);\n'
        "    return 0;\n}\n"
    )
    exe = tmp_path / "cf"
    subprocess.run(
        # the firmware builds as gnu11 (its control_t has anonymous unions)
        [compiler(), "-std=gnu11", "-O2", "-Wall", "-Wextra", "-Werror", "-I", stubs, "-I",
         str(src), "-o", str(exe),
         str(src / "main.c"), str(src / "controller_quadsmc.c"),
         str(src / "quadsmc_asotbsmc.c"), "-lm"],
        check=True,
    )  # fmt: skip
    mode, thrust, torque = subprocess.run(
        [str(exe)], capture_output=True, text=True, check=True
    ).stdout.split()
    assert int(mode) == 1  # controlModeForceTorque
    hover = realistic.model.mass * realistic.model.gravity
    assert float(thrust) == pytest.approx(hover, rel=1e-5)
    assert float(torque) == 0.0
