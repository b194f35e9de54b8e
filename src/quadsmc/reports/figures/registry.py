"""`PAPER_FIGURES`, the single-result figures in presentation order with their file
stems and captions, and which of them a result can have."""

from __future__ import annotations

from collections import OrderedDict
from typing import TYPE_CHECKING

from quadsmc.reports.figures.extra import (
    fig_lyapunov,
    fig_position,
    fig_rotor_thrusts,
    fig_second_layer,
    fig_sliding_surfaces,
    fig_tracking_errors,
)
from quadsmc.reports.figures.paper import (
    fig_altitude,
    fig_angular_rates,
    fig_attitude_torques,
    fig_k_hat_altitude,
    fig_k_hat_attitude,
    fig_pitch_yaw,
    fig_roll,
    fig_thrust,
)
from quadsmc.reports.figures.signals import _has

if TYPE_CHECKING:
    from quadsmc.sim.result import Result

PAPER_FIGURES = OrderedDict(
    [
        (
            "fig1",
            (
                fig_altitude,
                "fig01_altitude",
                "Fig. 1: Time responses of quadrotor height trajectory tracking "
                "(disturbance interval shaded; lower panel: tracking error).",
            ),
        ),
        (
            "fig2",
            (
                fig_k_hat_altitude,
                "fig02_k_hat_altitude",
                "Fig. 2: Time response of k_4 estimation (k_hat_4 of eq. 42, with d_z of "
                "eq. 63 on the right axis).",
            ),
        ),
        (
            "fig3",
            (
                fig_attitude_torques,
                "fig03_attitude_inputs",
                "Fig. 3: The control inputs for attitude control (roll, pitch, yaw torques).",
            ),
        ),
        (
            "fig4",
            (
                fig_thrust,
                "fig04_thrust",
                "Fig. 4: Control signal for height control (total thrust; dashed: m g).",
            ),
        ),
        (
            "fig5",
            (
                fig_pitch_yaw,
                "fig05_pitch_yaw",
                "Fig. 5: Time response of the Pitch and Yaw angle (with references).",
            ),
        ),
        (
            "fig6",
            (
                fig_roll,
                "fig06_roll",
                "Fig. 6: Time response of the Roll angle (with reference; lower panel: "
                "tracking error).",
            ),
        ),
        (
            "fig7",
            (
                fig_k_hat_attitude,
                "fig07_k_hat_attitude",
                "Fig. 7: The estimated parameters k_hat_1, k_hat_2 and k_hat_3 (eq. 42).",
            ),
        ),
        (
            "fig8",
            (
                fig_angular_rates,
                "fig08_angular_rates",
                "Fig. 8: Time response of the angular velocities for Yaw and Pitch angles "
                "(desired value: virtual control mu of eq. 28; dashed: reference rate).",
            ),
        ),
        (
            "sliding_surfaces",
            (
                fig_sliding_surfaces,
                "extra_sliding_surfaces",
                "Extra: first-layer sliding surfaces s_i (eq. 32) per channel.",
            ),
        ),
        (
            "second_layer",
            (
                fig_second_layer,
                "extra_second_layer",
                "Extra: second-layer terminal sliding surfaces sigma_i (eq. 35), "
                "symmetric-log scale.",
            ),
        ),
        (
            "lyapunov",
            (
                fig_lyapunov,
                "extra_lyapunov",
                "Extra: Lyapunov function V2 = V1 + V3 (eq. 47), log scale; where the "
                "disturbance d_z switches on or off V2 rises (labelled: by how much) until "
                "k_hat adapts (eq. 42).",
            ),
        ),
        (
            "tracking_errors",
            (
                fig_tracking_errors,
                "extra_tracking_errors",
                "Extra: tracking errors e_i (eq. 26) per channel.",
            ),
        ),
        (
            "position",
            (
                fig_position,
                "extra_position",
                "Extra: horizontal position, the path seen from above and x, y against "
                "time (the paper has no position loop: without one the vehicle drifts).",
            ),
        ),
        (
            "rotor_thrusts",
            (
                fig_rotor_thrusts,
                "extra_rotor_thrusts",
                "Extra: per-rotor thrusts f_1..f_4 with the fraction of time any is "
                "negative (erratum E17).",
            ),
        ),
    ]
)
"""key -> (function(result) -> Figure, filename stem, caption): the paper's eight figures
(``fig1`` ... ``fig8``) then the single-result extras, in presentation order."""

#: Figures that show a controller's internals: key -> a signal they need. A controller
#: without it (a baseline has no k_hat, no sigma, no V2) gets no such figure.
REQUIRED_SIGNALS = {
    "fig2": "k_hat_altitude",
    "fig7": "k_hat_roll",
    "fig8": "mu_pitch",
    "sliding_surfaces": "s_roll",
    "second_layer": "sigma_roll",
    "lyapunov": "V2",
    "position": "x",
}


def available_figures(result: Result) -> list[str]:
    """Keys of `PAPER_FIGURES` whose signals ``result`` has, in presentation order."""
    return [
        k for k in PAPER_FIGURES if k not in REQUIRED_SIGNALS or _has(result, REQUIRED_SIGNALS[k])
    ]
