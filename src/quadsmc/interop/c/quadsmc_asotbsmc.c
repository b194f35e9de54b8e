/*
 * quadsmc_asotbsmc.c - see quadsmc_asotbsmc.h. Every block cites the equation it
 * implements and mirrors quadsmc.controllers.asotbsmc_law.derivative with
 * acceleration_source = "observer", rotor_rate_model = "neglect", the corrected law (no
 * printed forms) and the second layer: the same expressions in the same order, in float.
 */
#include "quadsmc_asotbsmc.h"

#include <math.h>
#include <string.h>

static float sgnf(float v) { return v > 0.0f ? 1.0f : (v < 0.0f ? -1.0f : 0.0f); }

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* Rotor speed from f = k w^2, signed so a negative thrust spins backwards. */
static float signed_speed(float thrust, float inv_k)
{
    float w = sqrtf(fabsf(thrust) * inv_k);
    return thrust >= 0.0f ? w : -w;
}

static int positive4(const float v[4])
{
    for (int i = 0; i < 4; i++)
        if (!(v[i] > 0.0f)) return 0;
    return 1;
}

int qsmc_init(qsmc_controller *c, const qsmc_params *p)
{
    if (!positive4(p->alpha) || !positive4(p->eta) || !positive4(p->beta)) return 1;
    for (int i = 0; i < 4; i++) {
        if (!(p->gamma[i] > 0.5f && p->gamma[i] < 1.0f)) return 2;
        if (!(p->adaptation_rate[i] > 0.0f && p->adaptation_rate[i] < 1.0f)) return 3;
        if (!(p->b1[i] >= 0.0f && p->b2[i] >= 0.0f && p->initial_gain[i] >= 0.0f)) return 4;
    }
    if (!positive4(p->observer_bandwidth) || !positive4(p->zeta_gain)) return 5;
    if (!(p->norm_epsilon > 0.0f && p->singularity_epsilon > 0.0f)) return 6;
    if (p->norm_regularisation < 0 || p->norm_regularisation > 1) return 7;
    if (p->singularity_remedy < 0 || p->singularity_remedy > 1) return 8;
    if (p->adaptation_law < 0 || p->adaptation_law > 3) return 9;
    if (!(p->thrust_min < p->thrust_max)) return 10;
    if (!(p->period > 0.0f)) return 11;
    if (!(p->model.inv_mass > 0.0f && p->model.inv_thrust > 0.0f)) return 12;
    memset(c, 0, sizeof *c);
    c->p = *p;
    for (int i = 0; i < 4; i++) {
        /* Zhao-Li-Gao band (erratum E13): phi = r1 s + r2 s|s| inside |s| < eps, C^1 */
        float g = p->gamma[i], eps = p->singularity_epsilon;
        c->band_r1[i] = (2.0f - g) * powf(eps, g - 1.0f);
        c->band_r2[i] = (g - 1.0f) * powf(eps, g - 2.0f);
        c->threshold_slope[i] = g * powf(eps, g - 1.0f);
    }
    return 0;
}

void qsmc_reset(qsmc_controller *c, const qsmc_measurement *m)
{
    memset(&c->x, 0, sizeof c->x);
    memset(&c->d, 0, sizeof c->d);
    for (int i = 0; i < 4; i++) {
        c->x.k_hat[i] = c->p.initial_gain[i];
        c->x.eso_rate[i] = m->rate[i];
    }
    /* u(0): hover thrust at the initial attitude, zero torques (initial_control = hover) */
    c->x.u[3] = c->p.model.gravity / (c->p.model.inv_mass * cosf(m->angle[0]) * cosf(m->angle[1]));
}

/* k_hat' of eq. (42) and its bounded variants (erratum E11). */
static float adaptation(const qsmc_params *p, int i, float khat, float asig)
{
    float v = p->adaptation_rate[i];
    if (!p->use_adaptation) return 0.0f;
    switch (p->adaptation_law) {
    case QSMC_ADAPT_PLESTAN: {
        float dk = v * asig * sgnf(asig - p->adaptation_threshold);
        return (khat <= p->adaptation_floor && dk < 0.0f) ? 0.0f : dk;
    }
    case QSMC_ADAPT_DEADZONE:
        return asig > p->adaptation_threshold ? v * asig : 0.0f;
    case QSMC_ADAPT_LEAKAGE:
        return v * asig - p->adaptation_leakage * (khat - p->adaptation_floor);
    default:
        return v * asig;
    }
}

void qsmc_step(qsmc_controller *c, const qsmc_measurement *m, const qsmc_reference *r,
               float u_out[4])
{
    const qsmc_params *p = &c->p;
    const qsmc_model *md = &p->model;
    qsmc_state *x = &c->x;
    qsmc_state dx;
    float acc[4], gn[4], fn[4], sigma[4], bracket_part[4], fdot[4];
    const float sphi = sinf(m->angle[0]), cphi = cosf(m->angle[0]);
    const float sth = sinf(m->angle[1]), cth = cosf(m->angle[1]);
    const float dphi = m->rate[0], dth = m->rate[1], dps = m->rate[2];
    const float u0 = x->u[0], u1 = x->u[1], u2 = x->u[2], u3 = x->u[3];

    /* The input to hold: the integrated control (eq. 39), the thrust within its bounds. */
    u_out[0] = u0;
    u_out[1] = u1;
    u_out[2] = u2;
    u_out[3] = clampf(u3, p->thrust_min, p->thrust_max);

    /* Residual rotor speed of the design model from the commanded u (eq. 18, inverse of
     * the mixer of eq. 10). */
    {
        float a = 0.5f * (u3 + u2 * md->inv_moment), b = 0.5f * (u3 - u2 * md->inv_moment);
        float f1 = 0.5f * (a - u0 * md->inv_arm), f2 = 0.5f * (b + u1 * md->inv_arm);
        float f3 = 0.5f * (a + u0 * md->inv_arm), f4 = 0.5f * (b - u1 * md->inv_arm);
        float omega = signed_speed(f2, md->inv_thrust) + signed_speed(f4, md->inv_thrust) -
                      signed_speed(f1, md->inv_thrust) - signed_speed(f3, md->inv_thrust);
        /* drift f_i and gain g_i of eq. (20) at the measured state */
        fn[0] = dth * dps * md->ratio[0] - md->gyro[0] * dth * omega;
        fn[1] = dphi * dps * md->ratio[1] + md->gyro[1] * dphi * omega;
        fn[2] = dphi * dth * md->ratio[2];
        fn[3] = -md->gravity;
        gn[0] = md->inv_inertia[0];
        gn[1] = md->inv_inertia[1];
        gn[2] = md->inv_inertia[2];
        gn[3] = cth * cphi * md->inv_mass;
        /* extended-state observer: f + g u (the thrust as the rotors are commanded) plus the
         * observed lumped disturbance (Han 2009) */
        acc[0] = fn[0] + gn[0] * u0 + x->eso_disturbance[0];
        acc[1] = fn[1] + gn[1] * u1 + x->eso_disturbance[1];
        acc[2] = fn[2] + gn[2] * u2 + x->eso_disturbance[2];
        acc[3] = fn[3] + gn[3] * u_out[3] + x->eso_disturbance[3];
        for (int i = 0; i < 4; i++) {
            float wo = p->observer_bandwidth[i];
            float err = m->rate[i] - x->eso_rate[i];
            dx.eso_rate[i] = acc[i] + 2.0f * wo * err;
            dx.eso_disturbance[i] = wo * wo * err;
        }
        /* f' of eq. (18) along the motion (erratum E9), Omega held */
        fdot[0] = -((acc[1] * dps + dth * acc[2]) * md->ratio[0] - md->gyro[0] * acc[1] * omega);
        fdot[1] = -((acc[0] * dps + dphi * acc[2]) * md->ratio[1] + md->gyro[1] * acc[0] * omega);
        fdot[2] = -(acc[0] * dth + dphi * acc[1]) * md->ratio[2];
    }

    /* Backstepping errors and the two sliding layers, eqs. (26)-(38). */
    float bsum = 0.0f, norm2 = 0.0f;
    for (int i = 0; i < 4; i++) {
        const float r0 = r->r[i][0], r1 = r->r[i][1], r2 = r->r[i][2], r3 = r->r[i][3];
        const float alpha = p->alpha[i], eta = p->eta[i], beta = p->beta[i], gam = p->gamma[i];
        const float e = m->angle[i] - r0, edot = m->rate[i] - r1, eddot = acc[i] - r2;
        const float zeta = x->zeta[i];
        const float kz = p->zeta_gain[i];
        const float mu = -kz * zeta + r1 - alpha * e;       /* eq. (28), zeta' = e (E6) */
        const float mudot = -kz * e + r2 - alpha * edot;
        const float muddot = -kz * edot + r3 - alpha * eddot;
        const float z1 = m->rate[i] - mu;
        const float z2 = acc[i] - mudot;                    /* eq. (34) */
        const float s = z1 + eta * x->int_z1[i];            /* eq. (32) */
        const float sdot = z2 + eta * z1;                   /* eq. (33) */
        const float abs_s = fabsf(s);
        float phi, dphi_s;
        if (p->singularity_remedy == QSMC_SINGULARITY_BAND && abs_s < p->singularity_epsilon) {
            phi = c->band_r1[i] * s + c->band_r2[i] * s * abs_s;
            dphi_s = c->band_r1[i] + 2.0f * c->band_r2[i] * abs_s;
        } else if (abs_s > 0.0f) {
            float pw = powf(abs_s, gam);
            phi = copysignf(pw, s);
            if (p->singularity_remedy == QSMC_SINGULARITY_THRESHOLD && abs_s < p->singularity_epsilon)
                dphi_s = c->threshold_slope[i];
            else
                dphi_s = gam * pw / abs_s;
        } else {
            phi = 0.0f;
            dphi_s = p->singularity_remedy == QSMC_SINGULARITY_THRESHOLD ? c->threshold_slope[i] : 0.0f;
        }
        sigma[i] = sdot + beta * phi;                       /* eq. (35) */
        /* the bracket of eq. (40) without -f' - g'u and the switching terms (E9: +mu'') */
        bracket_part[i] = muddot - eta * z2 - beta * dphi_s * sdot;
        bsum += p->b1[i] * fabsf(zeta) + p->b2[i] * fabsf(e);   /* eq. (45) */
        norm2 += sigma[i] * sigma[i];
        dx.zeta[i] = e;
        dx.int_z1[i] = z1;
        c->d.sigma[i] = sigma[i];
        c->d.accel[i] = acc[i];
    }
    const float inv_norm = p->norm_regularisation == QSMC_NORM_FLOOR
                               ? 1.0f / fmaxf(norm2, p->norm_epsilon)
                               : 1.0f / (norm2 + p->norm_epsilon);   /* eq. (43), E12 */
    /* -g_4' u_4 with g_4 = c theta c phi / m (g_1..g_3 are constant) */
    const float gdot3 = -(sth * cphi * dth + cth * sphi * dphi) * md->inv_mass;
    fdot[3] = -gdot3 * u3;

    /* u' of eqs. (39)-(43), divided by g inside the integral (E10); k_hat' of eq. (42) */
    for (int i = 0; i < 4; i++) {
        const float sg = sgnf(sigma[i]);
        const float khat = x->k_hat[i];
        const float un = p->use_norm_term ? bsum * sigma[i] * inv_norm : 0.0f;
        dx.u[i] = (fdot[i] + bracket_part[i] - khat * sg - un) / gn[i];
        dx.k_hat[i] = adaptation(p, i, khat, fabsf(sigma[i]));
    }
    /* anti-windup of the thrust: at a bound the integrated thrust and the altitude's
     * integrators stop (conditional integration), and with adaptation_freeze eq. (42) */
    if ((u3 >= p->thrust_max && dx.u[3] > 0.0f) || (u3 <= p->thrust_min && dx.u[3] < 0.0f)) {
        dx.u[3] = 0.0f;
        dx.zeta[3] = 0.0f;
        dx.int_z1[3] = 0.0f;
        if (p->adaptation_freeze) dx.k_hat[3] = 0.0f;
    }

    /* one forward-Euler step over the control period */
    const float T = p->period;
    for (int i = 0; i < 4; i++) {
        x->zeta[i] += T * dx.zeta[i];
        x->int_z1[i] += T * dx.int_z1[i];
        x->u[i] += T * dx.u[i];
        x->k_hat[i] += T * dx.k_hat[i];
        x->eso_rate[i] += T * dx.eso_rate[i];
        x->eso_disturbance[i] += T * dx.eso_disturbance[i];
    }
}

unsigned qsmc_sizeof_params(void) { return (unsigned)sizeof(qsmc_params); }
unsigned qsmc_sizeof_state(void) { return (unsigned)sizeof(qsmc_state); }
unsigned qsmc_sizeof_controller(void) { return (unsigned)sizeof(qsmc_controller); }
