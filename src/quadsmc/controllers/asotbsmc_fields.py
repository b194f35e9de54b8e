"""The proposed controller's packed layouts, option codes and field specs (declared once;
`quadsmc.controllers.asotbsmc` holds the dataclass, `quadsmc.controllers.asotbsmc_law` the
compiled law that reads them)."""

from __future__ import annotations

from quadsmc.controllers.base import (
    NONNEGATIVE,
    POSITIVE,
)
from quadsmc.core.layout import Layout
from quadsmc.core.schema import Spec
from quadsmc.vehicle.paper_model import (
    N_PLANT_PARAM,
    N_STATE,
)

# ---- packed-parameter layout, declared once -------------------------------------------
# Per-channel fields (4 floats: roll, pitch, yaw, altitude), the discrete options as their
# codes (the dicts below), flags as 0/1, the printed forms of the law (as_printed,
# docs/errata.md: 1.0 where taken as printed), then the design model's plant parameters.
PARAMS = Layout(
    "ASOTBSMCParams",
    (
        *((f, 4) for f in ("alpha", "eta", "beta", "gamma", "b1", "b2", "adaptation_rate")),
        ("differentiator_lipschitz", 4),
        ("observer_bandwidth", 4),
        ("zeta_gain", 4),
        ("acceleration_source", 1),
        ("norm_regularisation", 1),
        ("norm_epsilon", 1),
        ("singularity_remedy", 1),
        ("singularity_epsilon", 1),
        ("adaptation_law", 1),
        ("adaptation_threshold", 1),
        ("adaptation_floor", 1),
        ("adaptation_leakage", 1),
        ("adaptation_saturation", 1),
        ("rotor_rate_model", 1),
        ("differentiator_lambda0", 1),
        ("differentiator_lambda1", 1),
        ("use_norm_term", 1),
        ("use_adaptation", 1),
        ("second_layer", 1),
        ("thrust_min", 1),
        ("thrust_max", 1),
        ("printed_eq25_zeta", 1),
        ("printed_eq40_f", 1),
        ("printed_eq40_mu_ddot_sign", 1),
        ("printed_eq43_unregularised", 1),
        ("printed_eq43_outside_integral", 1),
        ("model", N_PLANT_PARAM),
    ),
    module=__name__,
)
(
    C_ALPHA, C_ETA, C_BETA, C_GAMMA, C_B1, C_B2, C_V, C_LIP, C_OBW, C_ZG,
    C_ACC, C_NREG, C_NEPS, C_SING, C_SEPS, C_ALAW, C_ATHR, C_AFLOOR, C_ALEAK, C_ASAT,
    C_ORATE, C_RED0, C_RED1, C_USE_UN, C_USE_ADAPT, C_SECOND_LAYER, C_TMIN, C_TMAX,
    C_PR_ZETA, C_PR_F, C_PR_MUDDOT, C_PR_UNREG, C_PR_OUTSIDE,
    C_MODEL,
) = PARAMS.offsets  # fmt: skip
N_CPARAM = PARAMS.size

# ---- state layout (offsets from ZO, where the controller's states start in y) -------
ZO = N_STATE
#: zeta (eq. 25), the integral of z1, u (the integrated control), k_hat (eq. 42), the
#: differentiator's rate and acceleration estimates, the integral of
#: b sigma_4 / ||sigma||^2 that the printed eq. (43) divides by g_4 outside the integral
#: (erratum E10; frozen at 0 otherwise), and the extended-state observer's rate and
#: lumped-disturbance estimates (``acceleration_source = "observer"``; frozen otherwise).
STATE = Layout(
    "ASOTBSMCState",
    (
        *((f, 4) for f in ("zeta", "int_z1", "u", "k_hat", "red_rate", "red_acc")),
        ("int_norm_term_altitude", 1),
        *((f, 4) for f in ("eso_rate", "eso_disturbance")),
    ),
    module=__name__,
)
Z_ZETA, Z_INT, Z_U, Z_K, Z_RED0, Z_RED1, Z_UN, Z_ESO0, Z_ESO1 = STATE.offsets
N_CSTATE = STATE.size

# ---- diagnostics layout (per channel blocks of 4, then two scalars) ---------------------
#: Names of the per-channel diagnostics blocks, in layout order (D_E, D_EDOT, ...).
DIAG_FIELDS = (
    "e",
    "edot",
    "z1",
    "z2",
    "s",
    "sdot",
    "sigma",
    "mu",
    "mudot",
    "muddot",
    "accel_used",
    "udot",
    "f",
    "g",
    "fdot",
    "gdot",
)
DIAG = Layout(
    "ASOTBSMCDiag",
    (*((f, 4) for f in DIAG_FIELDS), ("b", 1), ("sigma_norm2", 1)),
    module=__name__,
)
(
    D_E, D_EDOT, D_Z1, D_Z2, D_S, D_SDOT, D_SIGMA, D_MU, D_MUDOT, D_MUDDOT, D_ACC, D_UDOT,
    D_F, D_G, D_FDOT, D_GDOT, D_B, D_NORM2,
) = DIAG.offsets  # fmt: skip
N_DIAG = DIAG.size
CHANNEL_NAMES = ("roll", "pitch", "yaw", "altitude")

ACC_SOURCES = {"measured": 0, "nominal": 1, "estimated": 2, "accelerometer": 3, "observer": 4}
NORM_REGULARISATIONS = {"additive": 0, "floor": 1}
SINGULARITY_REMEDIES = {"band": 0, "threshold": 1, "paper": 2}
ADAPTATION_LAWS = {"paper": 0, "plestan": 1, "deadzone": 2, "leakage": 3}
#: What eq. (42) does while the thrust is held at a bound (`ASOTBSMC.adaptation_saturation`).
ADAPTATION_SATURATION = {"integrate": 0, "freeze": 1}
ROTOR_RATE_MODELS = {"neglect": 0, "exact": 1}
INITIAL_CONTROLS = ("hover", "zero", "sliding")
#: Printed forms of the control law (`ASOTBSMC.as_printed`): name -> (erratum of
#: docs/errata.md, packed flag).
PRINTED_LAW_FORMS = {
    "eq25_zeta": ("E6", C_PR_ZETA),
    "eq40_f": ("E9", C_PR_F),
    "eq40_mu_ddot_sign": ("E9", C_PR_MUDDOT),
    "eq43_unregularised": ("E12", C_PR_UNREG),
    "eq43_outside_integral": ("E10", C_PR_OUTSIDE),
}

#: Rotor thrust below which d(omega)/df is evaluated at this floor (N) in the exact
#: Omega-dot model, because the signed rotor speed has an infinite slope at zero thrust.
ROTOR_THRUST_FLOOR = 1e-3


#: What each field of `ASOTBSMC` may hold (checked by scenario validation).
SPECS = {
    "alpha": Spec("vec4", **POSITIVE),
    "eta": Spec("vec4", **POSITIVE),
    "beta": Spec("vec4", **POSITIVE),
    "gamma": Spec("vec4", low=0.5, high=1.0, low_open=True, high_open=True),
    "b1": Spec("vec4", **NONNEGATIVE),
    "b2": Spec("vec4", **NONNEGATIVE),
    "adaptation_rate": Spec("vec4", low=0.0, high=1.0, low_open=True, high_open=True),
    "initial_gain": Spec("vec4", **NONNEGATIVE),
    "adaptation_law": Spec("str", choices=tuple(ADAPTATION_LAWS)),
    "adaptation_threshold": Spec("float", **POSITIVE),
    "adaptation_floor": Spec("float", **NONNEGATIVE),
    "adaptation_leakage": Spec("float", **NONNEGATIVE),
    "adaptation_saturation": Spec("str", choices=tuple(ADAPTATION_SATURATION)),
    "acceleration_source": Spec("str", choices=tuple(ACC_SOURCES)),
    "norm_regularisation": Spec("str", choices=tuple(NORM_REGULARISATIONS)),
    "norm_epsilon": Spec("float", **POSITIVE),
    "singularity_remedy": Spec("str", choices=tuple(SINGULARITY_REMEDIES)),
    "singularity_epsilon": Spec("float", **POSITIVE),
    "rotor_rate_model": Spec("str", choices=tuple(ROTOR_RATE_MODELS)),
    "differentiator_lipschitz": Spec("vec4", **POSITIVE),
    "observer_bandwidth": Spec("vec4", **POSITIVE),
    "zeta_gain": Spec("vec4", **POSITIVE),
    "differentiator_lambda0": Spec("float", **POSITIVE),
    "differentiator_lambda1": Spec("float", **POSITIVE),
    "initial_control": Spec("str", choices=INITIAL_CONTROLS),
    "use_norm_term": Spec("bool"),
    "use_adaptation": Spec("bool"),
    "second_layer": Spec("bool"),
    "terminal": Spec("bool"),
    "thrust_min": Spec("float", infinite=True),
    "thrust_max": Spec("float", infinite=True),
    "lyapunov_bound": Spec("vec4", **NONNEGATIVE),
    "lyapunov_gamma": Spec("vec4", **POSITIVE),
    "as_printed": Spec("strs", choices=tuple(PRINTED_LAW_FORMS)),
}
