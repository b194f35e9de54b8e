"""The paper's errata and gaps, numbered E1-E17 (docs/errata.md), and the switches that
restore each printed equation.

Every equation the paper prints differently from what quadsmc implements is an erratum
here with the override that runs it as printed (``controller.as_printed``,
``plant.as_printed`` / ``model.as_printed``, or an existing option); the gaps (quantities
the paper does not give) and the typos of the proof, which change no computation, are
listed with where the project resolves them. `quadsmc errata SCENARIO` runs each printed
form (`printed_forms`) and all of them together against the corrected controller
(`quadsmc.reports.errata`).

Examples
--------
>>> from quadsmc.scenario.errata import ERRATA, printed_forms
>>> ERRATA["E9"].equations
'(40)'
>>> [name for name, _ in printed_forms()][:3]
['E3 eq18_gyro_signs', 'E4 eq20_input_gains', 'E6 eq25_zeta']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

__all__ = ["Erratum", "ERRATA", "printed_forms", "all_printed", "overrides"]


@dataclass(frozen=True)
class Erratum:
    """One erratum or gap of the paper.

    Attributes
    ----------
    number : str
        ``E1`` ... ``E17``, the number docs/errata.md and the project cite.
    equations : str
        The paper's equations (or section) it touches, e.g. ``(40)``.
    kind : str
        ``typo`` (a printed equation differs from the one implemented), ``gap`` (the
        paper leaves a quantity or a choice open), ``proof`` (a slip in the stability
        proof that changes no computation) or ``physics`` (what the paper's model allows
        and a vehicle cannot do).
    title : str
        One line saying what it is.
    switches : tuple of (str, tuple of (str, object))
        For a typo: (name, settings) pairs, each running one printed equation; settings
        are (scenario field, value) pairs (`overrides` writes them as ``--set``
        strings). Empty where the printed form is not a computation of its own.
    resolution : str
        What quadsmc does instead, and where.
    """

    number: str
    equations: str
    kind: str
    title: str
    switches: tuple = ()
    resolution: str = ""


def _law(form):
    return (form, (("controller.as_printed", (form,)),))


ERRATA = {
    e.number: e
    for e in (
        Erratum(
            "E1",
            "(4)",
            "typo",
            "the rotation matrix is garbled (it is not orthogonal)",
            (),
            "only its third column, the thrust direction (-s theta, c theta s phi, "
            "c theta c phi) of eq. (16), enters the model, and eq. (16) prints it "
            "correctly: no computation uses the printed matrix",
        ),
        Erratum(
            "E2",
            "(5)-(9)",
            "typo",
            "the torque equations lose the yaw torque and eq. (7)",
            (),
            "eq. (10) prints the complete mixer and is the one used (quadsmc.vehicle.paper_model)",
        ),
        Erratum(
            "E3",
            "(18)",
            "typo",
            "l_x, l_y, l_z, l_p stand for I_x, I_y, I_z, J_p, and the "
            "gyroscopic terms of roll and pitch are printed with the same sign",
            (
                (
                    "eq18_gyro_signs",
                    (
                        ("plant.as_printed", ("eq18_gyro_signs",)),
                        ("model.as_printed", ("eq18_gyro_signs",)),
                    ),
                ),
            ),
            "opposite signs, -(J_p/I_x) theta' Omega in roll and +(J_p/I_y) phi' Omega in "
            "pitch: a gyroscopic torque does no work (docs/derivation.md 1.2)",
        ),
        Erratum(
            "E4",
            "(19)-(20)",
            "typo",
            "the input gains are printed as l/I_x, l/I_y, l/I_z "
            "(eq. 19 garbled) for inputs that are torques",
            (("eq20_input_gains", (("model.as_printed", ("eq20_input_gains",)),)),),
            "g = (1/I_x, 1/I_y, 1/I_z, c theta c phi / m): the inputs are the torques of "
            "eq. (10), whose yaw row has c, not l (docs/derivation.md 1.1)",
        ),
        Erratum(
            "E5",
            "(16), Remark 2",
            "gap",
            "x and y follow the attitude and drift; position control is left to the reader",
            (),
            "an optional outer position loop ([position], quadsmc.controllers.position)",
        ),
        Erratum(
            "E6",
            "(25)",
            "typo",
            "the integral variable is printed as zeta_i = e_i",
            (_law("eq25_zeta"),),
            "zeta_i' = e_i, an integral state (docs/derivation.md 2, step 2)",
        ),
        Erratum(
            "E7",
            "(29)",
            "proof",
            "the sum of V1' runs to 1 where it means 4",
            (),
            "no computation depends on it",
        ),
        Erratum(
            "E8",
            "(34), A1",
            "gap",
            "z_2i needs the channel acceleration, which contains the unknown disturbance",
            (),
            "controller.acceleration_source: measured (A1 read literally, the default), "
            "nominal, estimated (robust exact differentiator) or accelerometer",
        ),
        Erratum(
            "E9",
            "(40)",
            "typo",
            "the equivalent control has -f_i where the derivation "
            "needs -f_i', and -mu_i'' where cancelling mu_i'' needs +mu_i''",
            (_law("eq40_f"), _law("eq40_mu_ddot_sign")),
            "u_i' = g_i^-1 (-f_i' - g_i' u_i + mu_i'' - eta z_2i - ...) (docs/derivation.md "
            "2, steps 10-12; compare eq. 52)",
        ),
        Erratum(
            "E10",
            "(41), (43)",
            "typo",
            "g_i^-1 is printed inside the integral of eq. (41) "
            "and outside that of eq. (43), which differ for the time-varying g_4",
            (_law("eq43_outside_integral"),),
            "everything divided by g_i at the current time, inside the integral, as the "
            "proof (eqs. 52-53) needs",
        ),
        Erratum(
            "E11",
            "(42)",
            "gap",
            "k_hat_i(0) and v_i are not given, and the law lets k_hat only grow",
            (),
            "controller.initial_gain, adaptation_rate (ASSUMPTIONs of "
            "paper.toml); bounded laws as options (adaptation_law)",
        ),
        Erratum(
            "E12",
            "(43)",
            "typo",
            "b sigma_i / ||sigma||^2 is unbounded as sigma -> 0",
            (_law("eq43_unregularised"),),
            "1/(||sigma||^2 + eps), controller.norm_regularisation and norm_epsilon",
        ),
        Erratum(
            "E13",
            "(35), (37), (61)",
            "typo",
            "|s_i|^(gamma-1) s_i' is singular at s_i = 0, "
            "and eq. (61) switches only where s_i is exactly zero, which floating point "
            "never reaches",
            (("eq61_singularity", (("controller.singularity_remedy", "paper"),)),),
            "controller.singularity_remedy = band (Zhao, Li and Gao 2009; default) or "
            "threshold (docs/derivation.md 6.1)",
        ),
        Erratum(
            "E14",
            "(36), (46)-(60)",
            "proof",
            "the proof says sum sigma_i b sigma_i / "
            "||sigma||^2 = 1 (it is b), writes c_i for alpha_i, and Gamma_i appears only "
            "in it",
            (),
            "V2 restated in docs/derivation.md 4(d); eqs. (36) and (46) are "
            "checked as claims and tests",
        ),
        Erratum(
            "E15",
            "Section 5",
            "gap",
            "the roll amplitude and frequency, the shape of the "
            "altitude transitions, the final time, v_i, k_hat_i(0) and the solver "
            "tolerances are not given",
            (),
            "every one an ASSUMPTION comment of the scenario file paper.toml",
        ),
        Erratum(
            "E16",
            "(63)",
            "physics",
            "d_z switches on and off with a jump (20 sin 20 = 18.3 "
            "m/s^2), so its derivative is unbounded there and assumption A2 fails",
            (),
            "expected transients at 20 s and 30 s (docs/derivation.md 6.4)",
        ),
        Erratum(
            "E17",
            "(63), Section 5",
            "physics",
            "rejecting an upward d_z of up to 2 g asks "
            "for negative total thrust, which fixed-pitch rotors cannot give",
            (),
            "the paper scenario keeps unsaturated inputs; paper-realistic flies the same "
            "manoeuvre with rotor limits",
        ),
    )
}


def overrides(settings) -> list:
    """(field, value) settings as ``FIELD=VALUE`` strings (`quadsmc.load_scenario`'s
    overrides; a tuple becomes a TOML array of strings)."""

    def toml(v):
        if isinstance(v, tuple):
            return "[" + ", ".join(f'"{x}"' for x in v) + "]"
        return f'"{v}"' if isinstance(v, str) else repr(v)

    return [f"{field}={toml(value)}" for field, value in settings]


def printed_forms() -> list:
    """``[(label, overrides)]``: each printed equation of the errata that is a computation
    of its own, in erratum order; ``label`` is ``"E<n> <switch>"``."""
    return [
        (f"{e.number} {name}", overrides(settings))
        for e in ERRATA.values()
        for name, settings in e.switches
    ]


def all_printed() -> list:
    """The overrides of every printed form at once (the ``as_printed`` lists merged): the
    paper implemented literally, as far as it is a computation.

    Examples
    --------
    >>> all_printed()[0]
    'plant.as_printed=["eq18_gyro_signs"]'
    """
    merged: dict[str, Any] = {}
    for e in ERRATA.values():
        for _, settings in e.switches:
            for field, value in settings:
                merged[field] = merged.get(field, ()) + value if isinstance(value, tuple) else value
    return overrides(merged.items())
