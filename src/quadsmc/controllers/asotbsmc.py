"""Adaptive second-order terminal backstepping sliding-mode controller (the paper's, Section 4).

Per channel i (roll, pitch, yaw, altitude), with the reference r and its derivatives
r', r'', r''' and the channel acceleration a_i (from the chosen acceleration source)::

    e      = y - r                              error, eq. (26)
    zeta'  = e                                  integral state (erratum E6)
    mu     = -zeta + r' - alpha e               virtual control, eq. (28)
    z1     = x_{2i} - mu                        virtual-control error
    z2     = a - mu'                            eq. (34)
    s      = z1 + eta * integral(z1)            first layer, eq. (32)
    s'     = z2 + eta z1                        eq. (33)
    sigma  = s' + beta phi(s)                   second layer, eq. (35); phi(s) = |s|^gamma sgn s
    g u'   = -f' - g' u + mu'' - eta z2 - beta phi'(s) s'
             - k_hat sgn(sigma) - b sigma / (||sigma||^2 + eps)      eqs. (39)-(43)
    k_hat' = v |sigma|                          eq. (42)

with the sign of mu'' and f' corrected (erratum E9) and everything divided by g at the
current time inside the integral (erratum E10). The control u itself is a state, so the
plant input is a function of the state and the measured acceleration needs no algebraic loop.
See docs/derivation.md for the derivation and every option.

Controller state (25): zeta (4), integral of z1 (4), u (4), k_hat (4), the robust exact
differentiator's two states per channel (8; frozen on the channels whose acceleration does
not come from it: all but with ``acceleration_source='estimated'``, the altitude's with
``'accelerometer'``), and the integral of eq. (43)'s altitude term that its printed form
needs (1; frozen at 0 unless ``as_printed`` has ``eq43_outside_integral``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np

from quadsmc.controllers.base import (
    HOLD_READ,
    HOLD_STORE,
    NONNEGATIVE,
    POSITIVE,
    channel_blocks,
    four_floats,
    held_sign,
    inputs_for_accelerations,
    sgn,
)
from quadsmc.core.jit import jit
from quadsmc.core.layout import Layout
from quadsmc.core.schema import ConfigError, Spec
from quadsmc.vehicle.paper_model import (
    N_PLANT_PARAM,
    N_STATE,
    P_G,
    P_GYRO_X,
    P_GYRO_Y,
    P_INV_ARM,
    P_INV_C,
    P_INV_K,
    P_INV_MASS,
    P_RATIO_X,
    P_RATIO_Y,
    P_RATIO_Z,
    drift_and_gain,
    residual_of,
    thrusts_of,
)
from quadsmc.vehicle.sensors import vertical_acceleration

# ---- packed-parameter layout, declared once -------------------------------------------
# Per-channel fields (4 floats: roll, pitch, yaw, altitude), the discrete options as their
# codes (the dicts below), flags as 0/1, the printed forms of the law (as_printed,
# docs/errata.md: 1.0 where taken as printed), then the design model's plant parameters.
PARAMS = Layout(
    "ASOTBSMCParams",
    (
        *((f, 4) for f in ("alpha", "eta", "beta", "gamma", "b1", "b2", "adaptation_rate")),
        ("differentiator_lipschitz", 4),
        ("acceleration_source", 1),
        ("norm_regularisation", 1),
        ("norm_epsilon", 1),
        ("singularity_remedy", 1),
        ("singularity_epsilon", 1),
        ("adaptation_law", 1),
        ("adaptation_threshold", 1),
        ("adaptation_floor", 1),
        ("adaptation_leakage", 1),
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
    C_ALPHA, C_ETA, C_BETA, C_GAMMA, C_B1, C_B2, C_V, C_LIP,
    C_ACC, C_NREG, C_NEPS, C_SING, C_SEPS, C_ALAW, C_ATHR, C_AFLOOR, C_ALEAK,
    C_ORATE, C_RED0, C_RED1, C_USE_UN, C_USE_ADAPT, C_SECOND_LAYER, C_TMIN, C_TMAX,
    C_PR_ZETA, C_PR_F, C_PR_MUDDOT, C_PR_UNREG, C_PR_OUTSIDE,
    C_MODEL,
) = PARAMS.offsets  # fmt: skip
N_CPARAM = PARAMS.size

# ---- state layout (offsets from ZO, where the controller's states start in y) -------
ZO = N_STATE
#: zeta (eq. 25), the integral of z1, u (the integrated control), k_hat (eq. 42), the
#: differentiator's rate and acceleration estimates, and the integral of
#: b sigma_4 / ||sigma||^2 that the printed eq. (43) divides by g_4 outside the integral
#: (erratum E10; frozen at 0 otherwise).
STATE = Layout(
    "ASOTBSMCState",
    (
        *((f, 4) for f in ("zeta", "int_z1", "u", "k_hat", "red_rate", "red_acc")),
        ("int_norm_term_altitude", 1),
    ),
    module=__name__,
)
Z_ZETA, Z_INT, Z_U, Z_K, Z_RED0, Z_RED1, Z_UN = STATE.offsets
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

ACC_SOURCES = {"measured": 0, "nominal": 1, "estimated": 2, "accelerometer": 3}
NORM_REGULARISATIONS = {"additive": 0, "floor": 1}
SINGULARITY_REMEDIES = {"band": 0, "threshold": 1, "paper": 2}
ADAPTATION_LAWS = {"paper": 0, "plestan": 1, "deadzone": 2, "leakage": 3}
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
    "acceleration_source": Spec("str", choices=tuple(ACC_SOURCES)),
    "norm_regularisation": Spec("str", choices=tuple(NORM_REGULARISATIONS)),
    "norm_epsilon": Spec("float", **POSITIVE),
    "singularity_remedy": Spec("str", choices=tuple(SINGULARITY_REMEDIES)),
    "singularity_epsilon": Spec("float", **POSITIVE),
    "rotor_rate_model": Spec("str", choices=tuple(ROTOR_RATE_MODELS)),
    "differentiator_lipschitz": Spec("vec4", **POSITIVE),
    "differentiator_lambda0": Spec("float", **POSITIVE),
    "differentiator_lambda1": Spec("float", **POSITIVE),
    "initial_control": Spec("str", choices=INITIAL_CONTROLS),
    "use_norm_term": Spec("bool"),
    "use_adaptation": Spec("bool"),
    "second_layer": Spec("bool"),
    "terminal": Spec("bool"),
    "thrust_min": Spec("float"),
    "thrust_max": Spec("float"),
    "lyapunov_bound": Spec("vec4", **NONNEGATIVE),
    "lyapunov_gamma": Spec("vec4", **POSITIVE),
    "as_printed": Spec("strs", choices=tuple(PRINTED_LAW_FORMS)),
}


@dataclass(frozen=True)
class ASOTBSMC:
    """Gains and options of the proposed controller. Channel order: roll, pitch, yaw, altitude.

    Attributes
    ----------
    alpha : tuple of 4 float
        Backstepping gains alpha_i of the virtual control, eq. (28), 1/s. Range (0, inf).
    eta : tuple of 4 float
        First-layer sliding gains eta_i, eq. (32), 1/s. Range (0, inf).
    beta : tuple of 4 float
        Terminal gains beta_i, eq. (35), (unit of s)^(1-gamma)/s. Range (0, inf).
    gamma : tuple of 4 float
        Terminal exponents gamma_i, eq. (35), dimensionless. Range (0.5, 1).
    b1, b2 : tuple of 4 float
        Weights of |zeta_i| and |e_i| in b, eq. (45), 1/s^3 per unit. Range [0, inf).
    adaptation_rate : tuple of 4 float
        v_i of eq. (42), dimensionless rate of k_hat. Range (0, 1) as the paper requires.
    initial_gain : tuple of 4 float
        k_hat_i(0) of eq. (42) (not given by the paper), unit of sigma/s. Range [0, inf).
    adaptation_law : str
        ``paper`` (eq. 42, k_hat only grows), ``plestan`` (Plestan et al. 2010:
        k_hat' = v|sigma| sgn(|sigma| - adaptation_threshold), never below
        ``adaptation_floor``), ``deadzone`` (eq. 42 only while |sigma| >
        adaptation_threshold) or ``leakage`` (eq. 42 minus
        adaptation_leakage * (k_hat - adaptation_floor)).
    adaptation_threshold : float
        epsilon of the bounded laws, unit of sigma. Range (0, inf).
    adaptation_floor : float
        Lower bound (plestan) or rest value (leakage) of k_hat, unit of sigma/s (as
        initial_gain). Range [0, inf).
    adaptation_leakage : float
        Leakage rate, 1/s. Range [0, inf).
    acceleration_source : str
        Where the controller's channel acceleration x_{2i}' comes from (erratum E8):
        ``measured`` (the plant's true acceleration, assumption A1 read literally),
        ``nominal`` (f + g u of the design model, without Delta f + d) or ``estimated``
        (Levant's first-order robust exact differentiator of the measured rates) or
        ``accelerometer`` (what a real vehicle can measure: the altitude acceleration from
        the accelerometer's specific force, rotated to the world frame with the measured
        roll and pitch, gravity of the design model added back; the angular accelerations,
        which no sensor measures, from the differentiator as ``estimated``; needs
        ``sensors.accelerometer``, see `quadsmc.vehicle.sensors`).
    norm_regularisation : str
        Regularisation of 1/||sigma||^2 in eq. (43) (erratum E12): ``additive``
        (1/(||sigma||^2 + norm_epsilon)) or ``floor`` (1/max(||sigma||^2, norm_epsilon)).
    norm_epsilon : float
        epsilon of the regularisation, unit of sigma^2. Range (0, inf).
    singularity_remedy : str
        Remedy for |s|^(gamma-1) s' (erratum E13): ``band`` (inside |s| <
        singularity_epsilon, phi(s) = |s|^gamma sgn s is replaced by the C^1 polynomial
        r1 s + r2 s|s| of Zhao, Li & Gao 2009, in sigma and in its derivative alike),
        ``threshold`` (|s| floored at singularity_epsilon in |s|^(gamma-1) only), or
        ``paper`` (eq. 61 literally: switches only where s is exactly zero).
    singularity_epsilon : float
        Band half-width, unit of s. Range (0, inf).
    rotor_rate_model : str
        How f' treats the residual rotor speed Omega of the gyroscopic term: ``neglect``
        (Omega' = 0; its effect is lumped into the bounded uncertainty of A2) or ``exact``
        (Omega' from u' through the mixer, solved in closed form; singular where a rotor
        thrust crosses zero, so evaluated with |f_j| floored at ROTOR_THRUST_FLOOR).
    differentiator_lipschitz : tuple of 4 float
        L_i of the robust exact differentiator: a bound on |d^2 x_{2i}/dt^2|, unit/s^3.
        Range (0, inf).
    differentiator_lambda0, differentiator_lambda1 : float
        Differentiator coefficients, dimensionless (Levant 1998: 1.1 and 1.5). Range
        (0, inf).
    initial_control : str
        u(0): ``hover`` (torques 0, thrust m g / (cos theta0 cos phi0)), ``zero``, or
        ``sliding`` (chosen so sigma(0) = 0 on every channel when the plant is the design
        model, no disturbance acts at t0 and the acceleration is measured or nominal; for
        reaching-time checks).
    use_norm_term : bool
        Keep the term u_n = -g^-1 integral(b sigma / ||sigma||^2) of eq. (43); for ablations.
    use_adaptation : bool
        Keep the adaptation of eq. (42) (false: k_hat stays at initial_gain); for ablations.
    second_layer : bool
        Keep the second (terminal) sliding layer sigma of eq. (35) and the integrated
        control of eq. (39) (default true). False is the ablation "first-order backstepping
        sliding mode": the switching acts on s itself and in u, u = g^-1 (-f + mu' - eta z1
        - k_hat sgn(s) - b s / (||s||^2 + eps)) on the design model (with Omega = 0, as the
        first-order baselines), k_hat' = v |s|; sigma then denotes s in the diagnostics.
    terminal : bool
        Keep the terminal exponent gamma of eq. (35) (default true). False is the ablation
        gamma = 1 (a linear, non-terminal second layer sigma = s' + beta s); ``gamma`` is
        then ignored.
    thrust_min, thrust_max : float
        Anti-windup of the integrated thrust (not in the paper, whose thrust is unlimited):
        the thrust output is held within the bounds, and while u_4 is at or beyond a bound
        and u_4' pushes further, u_4' = 0 and the altitude channel's integrators zeta_4 and
        int z1_4 stop too (conditional integration), so nothing winds up against rotors
        that cannot follow (e.g. negative thrust). Defaults -inf and inf: the paper's law.
        N.
    lyapunov_bound : tuple of 4 float
        k_i of k_tilde = k_hat - k in V2 (eq. 47): the bound the analysis assumes.
    lyapunov_gamma : tuple of 4 float
        Gamma_i of V2 (eq. 47), which appears only in the proof. Range (0, inf).
    as_printed : tuple of str
        Equations of the law taken as the paper prints them instead of as corrected
        (docs/errata.md, which shows what each does to the paper's run; ``quadsmc errata``
        runs them), no unit: ``eq25_zeta`` (E6: the integral variable zeta = e itself
        rather than zeta' = e), ``eq40_f`` (E9: -f_i in eq. 40 where the derivation needs
        -f_i'; the ``fdot_*`` signals then record the f the law used, and the exact
        rotor-rate term is not added), ``eq40_mu_ddot_sign`` (E9: -mu_i'' in eq. 40 where
        cancelling it needs +mu_i''), ``eq43_unregularised`` (E12: b sigma / ||sigma||^2
        without ``norm_epsilon``), ``eq43_outside_integral`` (E10: g_i^-1 outside the
        integral of eq. 43, which for the time-varying g_4 adds I g_4' / g_4^2 to u_4', I
        the integral of eq. 43's b sigma_4 / (||sigma||^2 + eps), a state). Needs
        ``second_layer``. Default (): the corrected law.

    Examples
    --------
    >>> import quadsmc
    >>> c = quadsmc.ASOTBSMC(acceleration_source="estimated")
    >>> c.alpha, c.gamma[0], c.acceleration_source, len(c.state_labels)
    ((10.0, 2.0, 2.0, 3.0), 0.6, 'estimated', 25)

    The paper scenario runs it with the paper's gains:

    >>> r = quadsmc.simulate(quadsmc.load_scenario("paper", ["solver.t_final=0.5"]))
    >>> r.status, round(float(r["roll"][-1]), 4)      # roll(0) = 0.1 rad, after 0.5 s
    ('ok', 0.0695)
    >>> r.channel("k_hat")[-1].round(3).tolist()      # k_hat(0) = 1: grown on the attitude
    [6.333, 1.234, 1.234, 1.0]
    """

    alpha: tuple = (10.0, 2.0, 2.0, 3.0)
    eta: tuple = (20.0, 2.0, 2.0, 20.0)
    beta: tuple = (2.0, 2.0, 2.0, 20.0)
    gamma: tuple = (0.6, 0.6, 0.6, 0.6)
    b1: tuple = (1.0, 1.0, 1.0, 1.0)
    b2: tuple = (1.0, 1.0, 1.0, 1.0)
    adaptation_rate: tuple = (0.5, 0.5, 0.5, 0.5)
    initial_gain: tuple = (1.0, 1.0, 1.0, 1.0)
    adaptation_law: str = "paper"
    adaptation_threshold: float = 0.05
    adaptation_floor: float = 0.1
    adaptation_leakage: float = 0.1
    acceleration_source: str = "measured"
    norm_regularisation: str = "additive"
    norm_epsilon: float = 1e-2
    singularity_remedy: str = "band"
    singularity_epsilon: float = 1e-3
    rotor_rate_model: str = "neglect"
    differentiator_lipschitz: tuple = (200.0, 200.0, 200.0, 500.0)
    differentiator_lambda0: float = 1.1
    differentiator_lambda1: float = 1.5
    initial_control: str = "hover"
    use_norm_term: bool = True
    use_adaptation: bool = True
    second_layer: bool = True
    terminal: bool = True
    thrust_min: float = -math.inf
    thrust_max: float = math.inf
    lyapunov_bound: tuple = (0.0, 0.0, 0.0, 0.0)
    lyapunov_gamma: tuple = (1.0, 1.0, 1.0, 1.0)
    as_printed: tuple = ()

    name = "asotbsmc"
    title = "adaptive second-order terminal backstepping sliding mode (the paper)"
    kernel_id: ClassVar[int] = -1  # set by quadsmc.controllers.registry
    # set below the class (they need the module's constants)
    state_labels: ClassVar[tuple] = ()
    specs: ClassVar[dict] = {}

    def __post_init__(self):
        if self.as_printed and not self.second_layer:
            raise ConfigError(
                f"controller.as_printed = {list(self.as_printed)!r} needs "
                "controller.second_layer = true: the printed equations are "
                "those of the second-layer law (eqs. 25-43)"
            )

    def to_dict(self) -> dict:
        return asdict(self)

    def check_design_model(self, model) -> None:
        """The thrust bounds (``thrust_min``, ``thrust_max``) must bracket the design
        model's hover thrust."""
        if not (self.thrust_min < model.hover_thrust < self.thrust_max):
            raise ConfigError(
                f"controller.thrust_min = {self.thrust_min:g} N and "
                f"controller.thrust_max = {self.thrust_max:g} N must "
                f"bracket the design model's hover thrust m g = "
                f"{model.hover_thrust:.4g} N"
            )

    def initial_state(self, x0, ref0, model_params) -> np.ndarray:
        """Controller state at t0 for plant state ``x0`` and reference ``ref0`` (16,)."""
        z = np.zeros(N_CSTATE)
        z[Z_K : Z_K + 4] = four_floats(self.initial_gain)
        z[Z_RED0 : Z_RED0 + 4] = x0[6:10]
        p = model_params
        if self.initial_control == "hover":
            z[Z_U + 3] = p.mass * p.gravity / (math.cos(x0[0]) * math.cos(x0[1]))
        elif self.initial_control == "sliding":
            z[Z_U : Z_U + 4] = _sliding_control(self, x0, ref0, model_params)
        # The differentiator starts from the design model's acceleration at t0.
        z[Z_RED1 : Z_RED1 + 4] = _nominal_acceleration(x0, z[Z_U : Z_U + 4], model_params)
        return z

    def diagnostics(self, diags, signals) -> dict:
        """Named internals from the kernel's diagnostics block ``diags`` (samples, N_DIAG)
        and the already named ``signals`` (states): per channel e, s, sigma, mu, ... (layout
        D_*), b of eq. (45), and the Lyapunov functions V1 (eq. 27), V3 and V2 (eq. 47)."""
        out = channel_blocks(diags, DIAG_FIELDS)
        out["b"] = diags[:, D_B]
        out["sigma_norm2"] = diags[:, D_NORM2]

        def stack(name, source):
            return np.column_stack([source[f"{name}_{c}"] for c in CHANNEL_NAMES])

        ktil = stack("k_hat", signals) - np.asarray(self.lyapunov_bound)
        out["V1"] = 0.5 * np.sum(stack("zeta", signals) ** 2 + stack("e", out) ** 2, axis=1)
        out["V3"] = 0.5 * np.sum(
            stack("sigma", out) ** 2 + ktil**2 / np.asarray(self.lyapunov_gamma), axis=1
        )
        out["V2"] = out["V1"] + out["V3"]
        for c in CHANNEL_NAMES:
            # The variable the switching acts on (what metrics call the sliding variable).
            out[f"sliding_{c}"] = out[f"sigma_{c}"]
            if not self.second_layer:
                del out[f"udot_{c}"]  # u is not integrated: metrics differentiate u instead
        return out

    def pack(self, model_params) -> np.ndarray:
        """Flat parameter vector for the kernel; ``model_params`` is the design-model plant."""
        gammas = four_floats(self.gamma) if self.terminal else (1.0, 1.0, 1.0, 1.0)
        cp = PARAMS.pack(
            alpha=four_floats(self.alpha),
            eta=four_floats(self.eta),
            beta=four_floats(self.beta),
            gamma=gammas,
            b1=four_floats(self.b1),
            b2=four_floats(self.b2),
            adaptation_rate=four_floats(self.adaptation_rate),
            differentiator_lipschitz=four_floats(self.differentiator_lipschitz),
            acceleration_source=ACC_SOURCES[self.acceleration_source],
            norm_regularisation=NORM_REGULARISATIONS[self.norm_regularisation],
            norm_epsilon=self.norm_epsilon,
            singularity_remedy=SINGULARITY_REMEDIES[self.singularity_remedy],
            singularity_epsilon=self.singularity_epsilon,
            adaptation_law=ADAPTATION_LAWS[self.adaptation_law],
            adaptation_threshold=self.adaptation_threshold,
            adaptation_floor=self.adaptation_floor,
            adaptation_leakage=self.adaptation_leakage,
            rotor_rate_model=ROTOR_RATE_MODELS[self.rotor_rate_model],
            differentiator_lambda0=self.differentiator_lambda0,
            differentiator_lambda1=self.differentiator_lambda1,
            use_norm_term=1.0 if self.use_norm_term else 0.0,
            use_adaptation=1.0 if self.use_adaptation else 0.0,
            second_layer=1.0 if self.second_layer else 0.0,
            thrust_min=self.thrust_min,
            thrust_max=self.thrust_max,
            **{f"printed_{form}": 0.0 for form in PRINTED_LAW_FORMS},
            model=model_params.pack(),
        )
        for form in self.as_printed:
            cp[PRINTED_LAW_FORMS[form][1]] = 1.0
        return cp


@jit
def _adaptation(cp, i, khat, asig):
    """k_hat' of eq. (42) and its bounded variants (erratum E11) for |sigma| = asig."""
    v = cp[C_V + i]
    law = int(cp[C_ALAW])
    if cp[C_USE_ADAPT] == 0.0:
        return 0.0
    if law == 0:
        return v * asig
    if law == 1:
        dk = v * asig * sgn(asig - cp[C_ATHR])
        return 0.0 if khat <= cp[C_AFLOOR] and dk < 0.0 else dk
    if law == 2:
        return v * asig if asig > cp[C_ATHR] else 0.0
    return v * asig - cp[C_ALEAK] * (khat - cp[C_AFLOOR])


@jit
def _first_layer(y, ref, cp, i):
    """(e, e', mu, mu', z1, s) of eqs. (26)-(32): everything that needs no acceleration."""
    r1 = ref[4 * i + 1]
    alpha = cp[C_ALPHA + i]
    e = y[i] - ref[4 * i]
    edot = y[6 + i] - r1
    mu = -y[ZO + Z_ZETA + i] + r1 - alpha * e
    mudot = -e + ref[4 * i + 2] - alpha * edot
    z1 = y[6 + i] - mu
    return e, edot, mu, mudot, z1, z1 + cp[C_ETA + i] * y[ZO + Z_INT + i]


@jit
def _first_order_acceleration(y, ref, cp, i, bsum, inv_norm, hold, sbuf):
    """Ablation without the second layer: the channel acceleration that gives
    s' = -k_hat sgn(s) - b s / ||s||^2 (eq. 43's structure one derivative lower)."""
    e, edot, mu, mudot, z1, s = _first_layer(y, ref, cp, i)
    return (
        mudot
        - cp[C_ETA + i] * z1
        - y[ZO + Z_K + i] * held_sign(s, hold, sbuf, i)
        - cp[C_USE_UN] * bsum * s * inv_norm
    )


@jit
def _first_order_norms(y, ref, cp):
    """b of eq. (45) and the regularised 1/||s||^2 for the first-order ablation."""
    bsum = 0.0
    norm2 = 0.0
    for i in range(4):
        e, edot, mu, mudot, z1, s = _first_layer(y, ref, cp, i)
        bsum += cp[C_B1 + i] * abs(y[ZO + Z_ZETA + i]) + cp[C_B2 + i] * abs(e)
        norm2 += s * s
    if int(cp[C_NREG]) == 0:
        return bsum, norm2, 1.0 / (norm2 + cp[C_NEPS])
    return bsum, norm2, 1.0 / max(norm2, cp[C_NEPS])


@jit
def output(t, y, ref, trig, cp, u, hold, sbuf):
    """The plant input is the integrated control state (eq. 39): no feed-through. (In the
    first-order ablation it is computed from the state instead.)"""
    if cp[C_SECOND_LAYER] == 0.0:
        bsum, norm2, inv = _first_order_norms(y, ref, cp)
        inputs_for_accelerations(
            y,
            trig,
            cp,
            C_MODEL,
            _first_order_acceleration(y, ref, cp, 0, bsum, inv, hold, sbuf),
            _first_order_acceleration(y, ref, cp, 1, bsum, inv, hold, sbuf),
            _first_order_acceleration(y, ref, cp, 2, bsum, inv, hold, sbuf),
            _first_order_acceleration(y, ref, cp, 3, bsum, inv, hold, sbuf),
            u,
        )
        return
    for i in range(4):
        u[i] = y[ZO + Z_U + i]
    # the thrust bounds of the anti-windup hold the output too (a sampled update may step
    # past a bound by one sample's increment)
    u[3] = min(max(u[3], cp[C_TMIN]), cp[C_TMAX])


@jit
def _first_order_derivative(y, ref, cp, dy, diag):
    """States of the first-order ablation: zeta, int z1 and k_hat move; u and the
    differentiator are unused."""
    bsum, norm2, inv = _first_order_norms(y, ref, cp)
    for i in range(4):
        e, edot, mu, mudot, z1, s = _first_layer(y, ref, cp, i)
        dy[ZO + Z_ZETA + i] = e
        dy[ZO + Z_INT + i] = z1
        dy[ZO + Z_U + i] = 0.0
        dy[ZO + Z_RED0 + i] = 0.0
        dy[ZO + Z_RED1 + i] = 0.0
        dy[ZO + Z_K + i] = _adaptation(cp, i, y[ZO + Z_K + i], abs(s))
        dy[ZO + Z_UN] = 0.0
        for k in range(N_DIAG // 4):
            diag[4 * k + i] = 0.0
        diag[D_E + i] = e
        diag[D_EDOT + i] = edot
        diag[D_Z1 + i] = z1
        diag[D_S + i] = s
        diag[D_SIGMA + i] = s
        diag[D_MU + i] = mu
        diag[D_MUDOT + i] = mudot
        diag[D_ACC + i] = dy[6 + i]
    diag[D_B] = bsum
    diag[D_NORM2] = norm2


@jit
def derivative(t, y, ref, trig, cp, dy, accel, cw, hold, sbuf, diag):
    """Controller state derivative, written to ``dy[ZO:ZO+N_CSTATE]``; fills ``diag``.

    ``y``/``dy`` are the whole closed-loop state and its derivative: ``dy[6:10]`` already
    holds the plant's true channel accelerations at this instant (used when
    acceleration_source is measured); ``accel`` is the accelerometer's reading (read only
    when acceleration_source is accelerometer). ``trig`` = (s phi, c phi, s theta, c theta)
    of the measured attitude. ``hold``: `HOLD_FRESH` evaluates sgn() here, `HOLD_STORE`
    evaluates and stores it in ``sbuf``, `HOLD_READ` reuses ``sbuf`` (sgn held over an RK4
    step). ``cw`` is a 16-entry work array.
    """
    if cp[C_SECOND_LAYER] == 0.0:
        _first_order_derivative(y, ref, cp, dy, diag)
        return
    m = C_MODEL
    jp_ix = cp[m + P_GYRO_X]
    jp_iy = cp[m + P_GYRO_Y]
    inv_k = cp[m + P_INV_K]
    u0 = y[ZO + Z_U]
    u1 = y[ZO + Z_U + 1]
    u2 = y[ZO + Z_U + 2]
    u3 = y[ZO + Z_U + 3]

    # Residual rotor speed of the design model, from the commanded u (a state).
    f1, f2, f3, f4 = thrusts_of(u0, u1, u2, u3, cp, m)
    omega = residual_of(f1, f2, f3, f4, inv_k)
    fn0, fn1, fn2, fn3, gn0, gn1, gn2, gn3 = drift_and_gain(y, omega, trig[1], trig[3], cp, m)

    # Channel accelerations seen by the controller (erratum E8), kept in cw[0:4].
    src = int(cp[C_ACC])
    if src == 0:
        for i in range(4):
            cw[i] = dy[6 + i]
    elif src == 1:
        cw[0] = fn0 + gn0 * u0
        cw[1] = fn1 + gn1 * u1
        cw[2] = fn2 + gn2 * u2
        cw[3] = fn3 + gn3 * u3
    else:
        for i in range(4):
            cw[i] = y[ZO + Z_RED1 + i]
    if src == 3:
        # the altitude's is measured, through the specific force; nothing measures an
        # angular acceleration, so those stay the differentiator's
        cw[3] = vertical_acceleration(accel[0], accel[1], accel[2], trig, cp[m + P_G])
    cw[4] = gn0
    cw[5] = gn1
    cw[6] = gn2
    cw[7] = gn3
    diag[D_F] = fn0
    diag[D_F + 1] = fn1
    diag[D_F + 2] = fn2
    diag[D_F + 3] = fn3

    # Robust exact differentiator (Levant 1998) of the measured rates, on the channels
    # whose acceleration comes from it.
    lam0 = cp[C_RED0]
    lam1 = cp[C_RED1]
    for i in range(4):
        if src == 2 or (src == 3 and i < 3):
            err = y[ZO + Z_RED0 + i] - y[6 + i]
            if hold == HOLD_READ:
                sg = sbuf[4 + i]
            else:
                sg = sgn(err)
                if hold == HOLD_STORE:
                    sbuf[4 + i] = sg
            lip = cp[C_LIP + i]
            dy[ZO + Z_RED0 + i] = -lam1 * math.sqrt(lip * abs(err)) * sg + y[ZO + Z_RED1 + i]
            dy[ZO + Z_RED1 + i] = -lam0 * lip * sg
        else:
            dy[ZO + Z_RED0 + i] = 0.0
            dy[ZO + Z_RED1 + i] = 0.0

    # Backstepping errors and the two sliding layers, eqs. (26)-(38).
    sing = int(cp[C_SING])
    eps_s = cp[C_SEPS]
    zeta_is_e = cp[C_PR_ZETA] != 0.0
    muddot_sign = -1.0 if cp[C_PR_MUDDOT] != 0.0 else 1.0
    bsum = 0.0
    norm2 = 0.0
    for i in range(4):
        r0 = ref[4 * i]
        r1 = ref[4 * i + 1]
        r2 = ref[4 * i + 2]
        r3 = ref[4 * i + 3]
        alpha = cp[C_ALPHA + i]
        eta = cp[C_ETA + i]
        beta = cp[C_BETA + i]
        gam = cp[C_GAMMA + i]
        acc = cw[i]
        e = y[i] - r0
        edot = y[6 + i] - r1
        eddot = acc - r2
        if zeta_is_e:
            # erratum E6 as printed: "zeta_i = e_i", the error itself, so zeta' = e'
            zeta = e
            mu = -zeta + r1 - alpha * e
            mudot = -edot + r2 - alpha * edot
            muddot = -eddot + r3 - alpha * eddot
        else:
            zeta = y[ZO + Z_ZETA + i]
            mu = -zeta + r1 - alpha * e
            mudot = -e + r2 - alpha * edot
            muddot = -edot + r3 - alpha * eddot
        z1 = y[6 + i] - mu
        z2 = acc - mudot
        s = z1 + eta * y[ZO + Z_INT + i]
        sdot = z2 + eta * z1
        abs_s = abs(s)
        if sing == 0 and abs_s < eps_s:
            # Zhao-Li-Gao band: phi = r1 s + r2 s|s|, C^1 at |s| = eps_s.
            r1c = (2.0 - gam) * eps_s ** (gam - 1.0)
            r2c = (gam - 1.0) * eps_s ** (gam - 2.0)
            phi = r1c * s + r2c * s * abs_s
            dphi = r1c + 2.0 * r2c * abs_s
        elif abs_s > 0.0:
            pw = abs_s**gam
            phi = math.copysign(pw, s)
            if sing == 1 and abs_s < eps_s:
                dphi = gam * eps_s ** (gam - 1.0)
            else:
                dphi = gam * pw / abs_s
        else:
            phi = 0.0
            dphi = gam * eps_s ** (gam - 1.0) if sing == 1 else 0.0
        sigma = sdot + beta * phi
        if sing == 2 and abs_s == 0.0 and sdot != 0.0 and sigma != 0.0:
            # Eq. (61) literally: |sigma|^(gamma-1) replaces |s|^(gamma-1) at s = 0.
            dphi = gam * abs(sigma) ** (gam - 1.0)
        diag[D_E + i] = e
        diag[D_EDOT + i] = edot
        diag[D_Z1 + i] = z1
        diag[D_Z2 + i] = z2
        diag[D_S + i] = s
        diag[D_SDOT + i] = sdot
        diag[D_SIGMA + i] = sigma
        diag[D_MU + i] = mu
        diag[D_MUDOT + i] = mudot
        diag[D_MUDDOT + i] = muddot
        diag[D_ACC + i] = acc
        # The bracket of eq. (40) without -f' - g'u and the switching terms (erratum E9:
        # the paper prints -mu'', which adds -2 mu'' to sigma').
        cw[12 + i] = muddot_sign * muddot - eta * z2 - beta * dphi * sdot
        bsum += cp[C_B1 + i] * abs(zeta) + cp[C_B2 + i] * abs(e)
        norm2 += sigma * sigma
        dy[ZO + Z_ZETA + i] = e
        dy[ZO + Z_INT + i] = z1
    diag[D_B] = bsum
    diag[D_NORM2] = norm2

    if cp[C_PR_UNREG] != 0.0:
        inv_norm = 1.0 / norm2  # erratum E12 as printed: unbounded as sigma -> 0
    elif int(cp[C_NREG]) == 0:
        inv_norm = 1.0 / (norm2 + cp[C_NEPS])
    else:
        inv_norm = 1.0 / max(norm2, cp[C_NEPS])
    use_un = cp[C_USE_UN]

    # f' of eq. (18) along the motion (erratum E9), Omega held (Omega' handled below).
    dphi_ = y[6]
    dth = y[7]
    dps = y[8]
    a0 = cw[0]
    a1 = cw[1]
    a2 = cw[2]
    cw[8] = -((a1 * dps + dth * a2) * cp[m + P_RATIO_X] - jp_ix * a1 * omega)
    cw[9] = -((a0 * dps + dphi_ * a2) * cp[m + P_RATIO_Y] + jp_iy * a0 * omega)
    cw[10] = -(a0 * dth + dphi_ * a1) * cp[m + P_RATIO_Z]
    # -g_4' u_4 with g_4 = c theta c phi / m; g_1..g_3 are constant (remark under eq. 40).
    gdot3 = -(trig[2] * trig[1] * dth + trig[3] * trig[0] * dphi_) * cp[m + P_INV_MASS]
    cw[11] = -gdot3 * u3
    if cp[C_PR_F] != 0.0:
        # erratum E9 as printed: -f_i in eq. (40) where the derivation has -f_i'
        cw[8] = -fn0
        cw[9] = -fn1
        cw[10] = -fn2
        cw[11] = -fn3 - gdot3 * u3

    for i in range(4):
        sigma = diag[D_SIGMA + i]
        if hold == HOLD_READ:
            sg = sbuf[i]
        else:
            sg = sgn(sigma)
            if hold == HOLD_STORE:
                sbuf[i] = sg
        khat = y[ZO + Z_K + i]
        bracket = cw[8 + i] + cw[12 + i] - khat * sg - use_un * bsum * sigma * inv_norm
        dy[ZO + Z_U + i] = bracket / cw[4 + i]
        dy[ZO + Z_K + i] = _adaptation(cp, i, khat, abs(sigma))
    dy[ZO + Z_UN] = 0.0
    if cp[C_PR_OUTSIDE] != 0.0:
        # erratum E10 as printed: u_n4 = -(1/g_4) I with I' = b sigma_4 / ||sigma||^2, so
        # u_4' gains I g_4' / g_4^2 beside -I' / g_4 (inside the integral it has not)
        dy[ZO + Z_UN] = use_un * bsum * diag[D_SIGMA + 3] * inv_norm
        dy[ZO + Z_U + 3] += y[ZO + Z_UN] * gdot3 / (cw[7] * cw[7])

    omega_dot = 0.0
    if int(cp[C_ORATE]) == 1 and cp[C_PR_F] == 0.0:  # (eq. 40 as printed has no f' at all)
        # Omega' = w . u' with w from the mixer; g1 u1' and g2 u2' contain +/- Jp Omega'
        # terms, so u' = u0' + q Omega' and Omega' = w.u0' / (1 - w.q) (Sherman-Morrison).
        fl = ROTOR_THRUST_FLOOR
        sk = 0.5 * math.sqrt(inv_k)  # d w_j / d f_j = 1 / (2 sqrt(k |f_j|))
        d1 = sk / math.sqrt(max(abs(f1), fl))
        d2 = sk / math.sqrt(max(abs(f2), fl))
        d3 = sk / math.sqrt(max(abs(f3), fl))
        d4 = sk / math.sqrt(max(abs(f4), fl))
        inv2l = 0.5 * cp[m + P_INV_ARM]
        inv4c = 0.25 * cp[m + P_INV_C]
        # Omega = -w1 + w2 - w3 + w4; columns of df/du for u = (tau_phi, tau_theta, tau_psi, T).
        w_phi = d1 * inv2l - d3 * inv2l
        w_th = d2 * inv2l - d4 * inv2l
        w_psi = -(d1 + d2 + d3 + d4) * inv4c
        w_t = 0.25 * (-d1 + d2 - d3 + d4)
        q0 = jp_ix * dth / gn0
        q1 = -jp_iy * dphi_ / gn1
        wu0 = (
            w_phi * dy[ZO + Z_U]
            + w_th * dy[ZO + Z_U + 1]
            + w_psi * dy[ZO + Z_U + 2]
            + w_t * dy[ZO + Z_U + 3]
        )
        den = 1.0 - (w_phi * q0 + w_th * q1)
        if abs(den) > 1e-9:
            omega_dot = wu0 / den
            dy[ZO + Z_U] += q0 * omega_dot
            dy[ZO + Z_U + 1] += q1 * omega_dot
    # Anti-windup of the thrust (thrust_min/thrust_max; inactive with the paper's infinite
    # bounds): at a bound the integrated thrust stops, and so do the altitude channel's
    # integrators (conditional integration), which would otherwise wind up on the error
    # the saturated rotors cannot remove.
    du3 = dy[ZO + Z_U + 3]
    if (u3 >= cp[C_TMAX] and du3 > 0.0) or (u3 <= cp[C_TMIN] and du3 < 0.0):
        dy[ZO + Z_U + 3] = 0.0
        dy[ZO + Z_ZETA + 3] = 0.0
        dy[ZO + Z_INT + 3] = 0.0
    for i in range(4):
        diag[D_UDOT + i] = dy[ZO + Z_U + i]
        diag[D_G + i] = cw[4 + i]
        diag[D_GDOT + i] = 0.0
    # f' and g' as used above (Omega' included when rotor_rate_model is exact).
    diag[D_FDOT] = -cw[8] - jp_ix * dth * omega_dot
    diag[D_FDOT + 1] = -cw[9] + jp_iy * dphi_ * omega_dot
    diag[D_FDOT + 2] = -cw[10]
    diag[D_FDOT + 3] = 0.0
    diag[D_GDOT + 3] = gdot3


def _sliding_control(ctrl, x0, ref0, model_params) -> np.ndarray:
    """u(0) that puts every channel on sigma = 0 for the undisturbed design model.

    sigma = 0 asks for the acceleration a = mu' - eta z1 - beta phi(s); u follows from
    a = f + g u by a few fixed-point sweeps (f depends on u through Omega only weakly).
    """
    pm = model_params.pack()
    cp = ctrl.pack(model_params)
    u = np.zeros(4)
    u[3] = model_params.mass * model_params.gravity
    from quadsmc.vehicle.paper_model import residual_rotor_speed

    for _ in range(20):
        omega = residual_rotor_speed(u[0], u[1], u[2], u[3], pm, 0)
        fg = drift_and_gain(x0, omega, math.cos(x0[0]), math.cos(x0[1]), pm, 0)
        fbuf, gbuf = fg[:4], fg[4:]
        for i in range(4):
            r0, r1, r2 = ref0[4 * i], ref0[4 * i + 1], ref0[4 * i + 2]
            alpha, eta, beta, gam = (
                cp[C_ALPHA + i],
                cp[C_ETA + i],
                cp[C_BETA + i],
                cp[C_GAMMA + i],
            )
            e = x0[i] - r0
            edot = x0[6 + i] - r1
            mu = r1 - alpha * e  # zeta(0) = 0
            mudot = -e + r2 - alpha * edot
            z1 = x0[6 + i] - mu
            s = z1  # integral of z1 starts at 0
            target = mudot - eta * z1 - beta * _phi(s, gam, ctrl)
            u[i] = (target - fbuf[i]) / gbuf[i]
    return u


def _phi(s, gam, ctrl):
    """phi(s) as the kernel evaluates it (band polynomial inside the band)."""
    eps = ctrl.singularity_epsilon
    if ctrl.singularity_remedy == "band" and abs(s) < eps:
        return (2.0 - gam) * eps ** (gam - 1.0) * s + (gam - 1.0) * eps ** (gam - 2.0) * s * abs(s)
    return math.copysign(abs(s) ** gam, s)


def _nominal_acceleration(x0, u, model_params) -> np.ndarray:
    """f + g u of the design model (eq. 20 without Delta f + d)."""
    from quadsmc.vehicle.paper_model import residual_rotor_speed

    pm = model_params.pack()
    omega = residual_rotor_speed(u[0], u[1], u[2], u[3], pm, 0)
    fg = drift_and_gain(x0, omega, math.cos(x0[0]), math.cos(x0[1]), pm, 0)
    return np.array([fg[i] + fg[4 + i] * u[i] for i in range(4)])


STATE_LABELS = tuple(
    f"{name}_{c}" if width == 4 else name
    for name, width in STATE.fields
    for c in (CHANNEL_NAMES if width == 4 else ("",))
)

ASOTBSMC.state_labels = STATE_LABELS
ASOTBSMC.specs = SPECS

#: The classes of this law (`quadsmc.controllers.registry`).
CONTROLLER_CLASSES = (ASOTBSMC,)
