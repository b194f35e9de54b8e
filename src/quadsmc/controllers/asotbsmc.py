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

Controller state (33): zeta (4), integral of z1 (4), u (4), k_hat (4), the robust exact
differentiator's two states per channel (8; frozen on the channels whose acceleration does
not come from it: all but with ``acceleration_source='estimated'``, the altitude's with
``'accelerometer'``), the integral of eq. (43)'s altitude term that its printed form
needs (1; frozen at 0 unless ``as_printed`` has ``eq43_outside_integral``), and the
extended-state observer's rate and disturbance estimates per channel (8; frozen unless
``acceleration_source='observer'``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import ClassVar

import numpy as np

from quadsmc.controllers import asotbsmc_fields as _fields
from quadsmc.controllers import asotbsmc_law as _law
from quadsmc.controllers.asotbsmc_fields import (
    ACC_SOURCES,
    ADAPTATION_LAWS,
    ADAPTATION_SATURATION,
    C_ALPHA,
    C_BETA,
    C_ETA,
    C_GAMMA,
    CHANNEL_NAMES,
    D_B,
    D_NORM2,
    DIAG_FIELDS,
    N_CSTATE,
    NORM_REGULARISATIONS,
    PARAMS,
    PRINTED_LAW_FORMS,
    ROTOR_RATE_MODELS,
    SINGULARITY_REMEDIES,
    SPECS,
    STATE,
    Z_ESO0,
    Z_K,
    Z_RED0,
    Z_RED1,
    Z_U,
)
from quadsmc.controllers.base import channel_blocks, four_floats
from quadsmc.core.schema import ConfigError
from quadsmc.vehicle.paper_model import drift_and_gain, residual_rotor_speed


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
    zeta_gain : tuple of 4 float
        kappa_i, the weight of zeta_i in the virtual control of eq. (28), mu = -kappa zeta +
        r' - alpha e, 1/s^2. The paper's is 1 (the default), which leaves the error
        dynamics e'' + alpha e' + kappa e = 0 at most 1 rad/s fast (the slow pole of the
        paper's roll alpha = 10 is at -0.10 rad/s); alpha = 2 omega, kappa = omega^2 put
        both poles at -omega (docs/gains.md). Range (0, inf).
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
    adaptation_saturation : str
        What eq. (42) does while the integrated thrust is held at ``thrust_min`` or
        ``thrust_max`` (the anti-windup below): ``integrate`` (the paper's law, which has no
        bounds: k_hat_4 grows with |sigma_4| whatever the rotors can do) or ``freeze``
        (conditional adaptation: k_hat_4' = 0 while u_4 is at a bound and u_4' pushes
        further, like the altitude channel's integrators). No effect with the paper's
        infinite bounds. Default ``integrate``; ``paper-realistic`` uses ``freeze``.
    acceleration_source : str
        Where the controller's channel acceleration x_{2i}' comes from (erratum E8):
        ``measured`` (the plant's true acceleration, assumption A1 read literally),
        ``nominal`` (f + g u of the design model, without Delta f + d) or ``estimated``
        (Levant's first-order robust exact differentiator of the measured rates) or
        ``accelerometer`` (what a real vehicle can measure: the altitude acceleration from
        the accelerometer's specific force, rotated to the world frame with the measured
        roll and pitch, gravity of the design model added back; the angular accelerations,
        which no sensor measures, from the differentiator as ``estimated``; needs
        ``sensors.accelerometer``, see `quadsmc.vehicle.sensors`) or ``observer`` (a
        linear extended-state observer per channel, Han 2009, on the measured rates and
        the commanded input: the design model's f + g u plus the observed lumped
        disturbance, with both observer poles at -``observer_bandwidth``; what a flight
        computer can run, see docs/realistic.md).
    observer_bandwidth : tuple of 4 float
        omega_o of the extended-state observer (``acceleration_source = "observer"``):
        gains 2 omega_o and omega_o^2 (Gao 2003), rad/s. The disturbance estimate lags
        by about 2 / omega_o and the rate noise reaches the acceleration estimate
        amplified by about omega_o. Range (0, inf).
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
    ((10.0, 2.0, 2.0, 3.0), 0.6, 'estimated', 33)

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
    zeta_gain: tuple = (1.0, 1.0, 1.0, 1.0)
    b1: tuple = (1.0, 1.0, 1.0, 1.0)
    b2: tuple = (1.0, 1.0, 1.0, 1.0)
    adaptation_rate: tuple = (0.5, 0.5, 0.5, 0.5)
    initial_gain: tuple = (1.0, 1.0, 1.0, 1.0)
    adaptation_law: str = "paper"
    adaptation_threshold: float = 0.05
    adaptation_floor: float = 0.1
    adaptation_leakage: float = 0.1
    adaptation_saturation: str = "integrate"
    acceleration_source: str = "measured"
    norm_regularisation: str = "additive"
    norm_epsilon: float = 1e-2
    singularity_remedy: str = "band"
    singularity_epsilon: float = 1e-3
    rotor_rate_model: str = "neglect"
    differentiator_lipschitz: tuple = (200.0, 200.0, 200.0, 500.0)
    differentiator_lambda0: float = 1.1
    differentiator_lambda1: float = 1.5
    observer_bandwidth: tuple = (50.0, 50.0, 50.0, 50.0)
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
        z[Z_ESO0 : Z_ESO0 + 4] = x0[6:10]  # the observer starts at the rates, no disturbance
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
            observer_bandwidth=four_floats(self.observer_bandwidth),
            zeta_gain=four_floats(self.zeta_gain),
            acceleration_source=ACC_SOURCES[self.acceleration_source],
            norm_regularisation=NORM_REGULARISATIONS[self.norm_regularisation],
            norm_epsilon=self.norm_epsilon,
            singularity_remedy=SINGULARITY_REMEDIES[self.singularity_remedy],
            singularity_epsilon=self.singularity_epsilon,
            adaptation_law=ADAPTATION_LAWS[self.adaptation_law],
            adaptation_threshold=self.adaptation_threshold,
            adaptation_floor=self.adaptation_floor,
            adaptation_leakage=self.adaptation_leakage,
            adaptation_saturation=ADAPTATION_SATURATION[self.adaptation_saturation],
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


def _sliding_control(ctrl, x0, ref0, model_params) -> np.ndarray:
    """u(0) that puts every channel on sigma = 0 for the undisturbed design model.

    sigma = 0 asks for the acceleration a = mu' - eta z1 - beta phi(s); u follows from
    a = f + g u by a few fixed-point sweeps (f depends on u through Omega only weakly).
    """
    pm = model_params.pack()
    cp = ctrl.pack(model_params)
    u = np.zeros(4)
    u[3] = model_params.mass * model_params.gravity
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
            mudot = -ctrl.zeta_gain[i] * e + r2 - alpha * edot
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


def __getattr__(name: str):
    # The layouts, option codes and specs (asotbsmc_fields) and the compiled law
    # (asotbsmc_law) stay reachable here, as before they had modules of their own.
    for module in (_fields, _law):
        if hasattr(module, name):
            return getattr(module, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
