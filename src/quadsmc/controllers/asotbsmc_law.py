"""The proposed controller's compiled law: output u (a state) and the controller's state
derivative, eqs. (25)-(43) with the errata of docs/errata.md as options (the module
docstring of `quadsmc.controllers.asotbsmc` lists the equations). Straight-line kernel code:
one function per equation group, every term beside the equation it implements."""

from __future__ import annotations

import math

from quadsmc.controllers.asotbsmc_fields import (
    C_ACC,
    C_AFLOOR,
    C_ALAW,
    C_ALEAK,
    C_ALPHA,
    C_ASAT,
    C_ATHR,
    C_B1,
    C_B2,
    C_BETA,
    C_ETA,
    C_GAMMA,
    C_LIP,
    C_MODEL,
    C_NEPS,
    C_NREG,
    C_OBW,
    C_ORATE,
    C_PR_F,
    C_PR_MUDDOT,
    C_PR_OUTSIDE,
    C_PR_UNREG,
    C_PR_ZETA,
    C_RED0,
    C_RED1,
    C_SECOND_LAYER,
    C_SEPS,
    C_SING,
    C_TMAX,
    C_TMIN,
    C_USE_ADAPT,
    C_USE_UN,
    C_V,
    C_ZG,
    D_ACC,
    D_B,
    D_E,
    D_EDOT,
    D_F,
    D_FDOT,
    D_G,
    D_GDOT,
    D_MU,
    D_MUDDOT,
    D_MUDOT,
    D_NORM2,
    D_S,
    D_SDOT,
    D_SIGMA,
    D_UDOT,
    D_Z1,
    D_Z2,
    N_DIAG,
    ROTOR_THRUST_FLOOR,
    Z_ESO0,
    Z_ESO1,
    Z_INT,
    Z_K,
    Z_RED0,
    Z_RED1,
    Z_U,
    Z_UN,
    Z_ZETA,
    ZO,
)
from quadsmc.controllers.base import (
    HOLD_READ,
    HOLD_STORE,
    held_sign,
    inputs_for_accelerations,
    sgn,
)
from quadsmc.core.jit import jit
from quadsmc.vehicle.paper_model import (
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
    kz = cp[C_ZG + i]
    e = y[i] - ref[4 * i]
    edot = y[6 + i] - r1
    mu = -kz * y[ZO + Z_ZETA + i] + r1 - alpha * e
    mudot = -kz * e + ref[4 * i + 2] - alpha * edot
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
        dy[ZO + Z_ESO0 + i] = 0.0
        dy[ZO + Z_ESO1 + i] = 0.0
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
    elif src == 4:
        # extended-state observer: the design model's f + g u with the input the plant is
        # commanded (the thrust as held within its bounds), plus the observed lumped
        # disturbance (Delta f + d and every model error)
        u3c = min(max(u3, cp[C_TMIN]), cp[C_TMAX])
        cw[0] = fn0 + gn0 * u0 + y[ZO + Z_ESO1]
        cw[1] = fn1 + gn1 * u1 + y[ZO + Z_ESO1 + 1]
        cw[2] = fn2 + gn2 * u2 + y[ZO + Z_ESO1 + 2]
        cw[3] = fn3 + gn3 * u3c + y[ZO + Z_ESO1 + 3]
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
        if src == 4:
            # Linear extended-state observer of channel i (Han 2009; Gao 2003's bandwidth
            # parameterisation, both observer poles at -observer_bandwidth): the rate
            # estimate follows the model plus the disturbance estimate, corrected by the
            # measured rate; the disturbance estimate integrates what the model misses.
            wo = cp[C_OBW + i]
            err = y[6 + i] - y[ZO + Z_ESO0 + i]
            dy[ZO + Z_ESO0 + i] = cw[i] + 2.0 * wo * err
            dy[ZO + Z_ESO1 + i] = wo * wo * err
        else:
            dy[ZO + Z_ESO0 + i] = 0.0
            dy[ZO + Z_ESO1 + i] = 0.0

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
        kz = cp[C_ZG + i]  # eq. (28)'s weight of zeta (the paper's is 1: zeta_gain)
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
            mu = -kz * zeta + r1 - alpha * e
            mudot = -kz * edot + r2 - alpha * edot
            muddot = -kz * eddot + r3 - alpha * eddot
        else:
            zeta = y[ZO + Z_ZETA + i]
            mu = -kz * zeta + r1 - alpha * e
            mudot = -kz * e + r2 - alpha * edot
            muddot = -kz * edot + r3 - alpha * eddot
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
        if cp[C_ASAT] != 0.0:
            # adaptation_saturation = freeze: eq. (42) integrates |sigma_4| only while the
            # thrust can act on it; held at a bound, |sigma_4| grows with whatever the
            # rotors cannot oppose, and a gain grown on that keeps switching idle <-> full
            # after the disturbance is gone (conditional adaptation, as the conditional
            # integration above; Karason & Annaswamy 1994 for adaptation under input limits)
            dy[ZO + Z_K + 3] = 0.0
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
