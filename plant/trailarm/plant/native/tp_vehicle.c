/* C port of plant/vehicle.py (Vehicle, _vary), same operation order. */
#include "tp_vehicle.h"

#include "tp_elements.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* ------------------------------------------------------------------------------------------------ _vary */
static int vary(const TpVehicleParams *params, const TpVehicleDesign *design, const TpRealism *r,
                TpVehicleParams *p2, TpVehicleDesign *d2, char *msg, size_t len)
{
    double mp = r->payload_mass, ms = tp_vehicle_M_s(params), xc, i_yy, ds = r->damping_scale;
    double gs = r->gas_precharge_scale;
    int k;
    xc = mp != 0.0 ? mp * r->payload_x / (ms + mp) : 0.0;
    i_yy = mp != 0.0 ? (params->I_yy + ms * xc * xc) + mp * pow(r->payload_x - xc, 2.0) : params->I_yy;
    *p2 = *params;
    p2->m_total = params->m_total + mp;
    p2->I_yy = i_yy;
    p2->x_axles[0] = params->x_axles[0] - xc;
    p2->driver_seat[0] = params->driver_seat[0] - xc;
    p2->crew_seat[0] = params->crew_seat[0] - xc;
    p2->tyre.k_t = params->tyre.k_t * r->tyre_stiffness_scale;
    if (tp_tyre_validate(&p2->tyre, msg, len) != 0) return -1;
    p2->rear.c_r_bump = params->rear.c_r_bump * ds;
    p2->rear.c_r_reb = params->rear.c_r_reb * ds;
    if (tp_rear_validate(&p2->rear, msg, len) != 0) return -1;
    if (tp_vehicle_params_validate(p2, msg, len) != 0) return -1;
    *d2 = *design;
    {
        TpStrutDesign *s[2] = {&d2->strut_front, &d2->strut_mid};
        for (k = 0; k < 2; ++k) {
            s[k]->p_s = s[k]->p_s * gs;
            s[k]->c1 = s[k]->c1 * ds;
            s[k]->c2_bump = s[k]->c2_bump * ds;
            s[k]->c2_reb = s[k]->c2_reb * ds;
            if (tp_strut_design_validate(s[k], msg, len) != 0) return -1;
        }
    }
    for (k = 0; k < 2; ++k) d2->pivots[k][0] = design->pivots[k][0] - xc;
    return 0;
}

/* ------------------------------------------------------------------------------------------------ setup */
static void setup_constants(TpVehicle *v)
{
    const TpVehicleParams *p = &v->params;
    const TpVehicleDesign *d = &v->design;
    const TpArm *arm = &p->arm;
    const TpArmGeometry *geo = &d->geometry;
    const double *xs = p->x_axles;
    double g = p->g, grade = v->realism.road_grade, yt = p->half_track, m0, m1, m2;
    int i, j;
    if (grade != 0.0) g = p->g * cos(grade);
    v->g = g;
    v->Ms = tp_vehicle_M_s(p);
    v->Iyy = p->I_yy;
    v->Ixx = p->I_xx;
    v->tau_max = p->tau_max;
    v->hcg_R0 = p->h_cg - p->tyre.R0;
    v->kt = p->tyre.k_t;
    v->ct = p->tyre.c_t;
    for (i = 0; i < 3; ++i) v->delays[i] = (xs[0] - xs[i]) / v->speed; /* axle_delays */
    m0 = arm->m_arm + arm->m_w;
    m1 = tp_arm_first_moment(arm);
    m2 = arm->m_arm * pow(arm->r_arm, 2.0) + arm->m_w * pow(arm->L_a, 2.0);
    for (i = 0; i < 4; ++i) {
        int axle = i / 2, side = i % 2;
        TpArmConst *c = &v->arm_c[i];
        const TpStrutDesign *sd = axle == 0 ? &d->strut_front : &d->strut_mid;
        double y = side == 0 ? yt : -yt, xP = d->pivots[axle][0], zP = d->pivots[axle][1];
        c->xP = xP;
        c->zP = zP;
        c->y = y;
        c->m0 = m0;
        c->m1 = m1;
        c->m2 = m2;
        c->Icg = arm->I_arm_cg;
        c->L = arm->L_a;
        c->xiD = geo->xi_D;
        c->etD = geo->eta_D;
        c->xU = geo->x_U;
        c->zU = geo->z_U;
        c->sd = *sd;
        c->alo = arm->a_stop_lo;
        c->ahi = arm->a_stop_hi;
        c->kst = arm->k_stop;
        c->cst = arm->c_stop;
        c->delay = v->delays[axle];
        c->side = side;
        c->m0xP = m0 * xP;
        c->m1xP = m1 * xP;
        c->m1zP = m1 * zP;
        c->Htt0 = (m0 * (xP * xP + zP * zP) + m2) + arm->I_arm_cg;
        c->Hpp0 = m0 * (y * y + zP * zP);
        c->m0y = m0 * y;
        c->m0g = m0 * g;
        c->gm1 = g * m1;
        c->m2I = m2 + arm->I_arm_cg;
        c->V_s = sd->V_s;
        c->A_p = sd->A_p;
        c->l_s = sd->l_s;
        c->V_min = sd->V_min_frac * sd->V_s;
        c->p_s = sd->p_s;
        c->n_poly = sd->n_poly;
        c->p_atm = sd->p_atm;
        c->c1 = sd->c1;
        c->c2_bump = sd->c2_bump;
        c->c2_reb = sd->c2_reb;
        v->l_s[i] = sd->l_s;
        v->vel_c[i][0] = xs[i / 2];
        v->vel_c[i][1] = i % 2 == 0 ? yt : -yt;
    }
    for (j = 0; j < 2; ++j) {
        TpRearConst *c = &v->rear_c[j];
        c->xW = xs[2];
        c->y = j == 0 ? yt : -yt;
        c->zW0 = d->z_wheel0[2];
        c->m = p->rear.m_r;
        c->Fr0 = d->rear_preload;
        c->kr = p->rear.k_r;
        c->crb = p->rear.c_r_bump;
        c->crr = p->rear.c_r_reb;
        c->slo = p->rear.s_lo;
        c->shi = p->rear.s_hi;
        c->krs = p->rear.k_rstop;
        c->delay = v->delays[2];
        c->side = j;
    }
    for (i = 0; i < 9; ++i) v->q0[i] = (i >= 3 && i <= 6) ? arm->a0 : 0.0;
    v->out_c[0] = p->driver_seat[0];
    v->out_c[1] = p->driver_seat[1];
    v->out_c[2] = p->crew_seat[0];
    v->out_c[3] = p->crew_seat[1];
    v->out_c[4] = xs[1];
    v->out_c[5] = arm->L_a;
    v->out_c[6] = sin(arm->a0);
    v->m_grade = 0.0;
    if (grade != 0.0) {
        const double *zw = d->z_wheel0;
        double lever = (v->Ms * p->h_cg + 2.0 * m0 * ((p->h_cg + zw[0]) + (p->h_cg + zw[1]))) +
                       2.0 * p->rear.m_r * (p->h_cg + zw[2]);
        v->m_grade = -p->g * sin(grade) * lever;
    }
    v->road_cached = 0;
    v->part_valid = 0;
}

/* ------------------------------------------------------------------------------------------------ RHS */
/* road (z, z_dot) under the six wheels at t (one-entry cache); 0: flat road */
static const double (*road_values(TpVehicle *v, double t))[2]
{
    int i;
    if (!v->road) return NULL;
    if (v->road_cached && t == v->road_t) return (const double(*)[2])v->road_vals;
    for (i = 0; i < 4; ++i)
        tp_road_z_zdot(v->road, t, v->arm_c[i].delay, v->arm_c[i].side, &v->road_vals[i][0], &v->road_vals[i][1]);
    for (i = 0; i < 2; ++i)
        tp_road_z_zdot(v->road, t, v->rear_c[i].delay, v->rear_c[i].side, &v->road_vals[4 + i][0],
                       &v->road_vals[4 + i][1]);
    v->road_cached = 1;
    v->road_t = t;
    return (const double(*)[2])v->road_vals;
}

static int partial(const TpVehicle *v, const double *x, const double (*rv)[2], TpVehPartial *P, char *msg, size_t len)
{
    double g = v->g, z = x[0], th = x[1], ph = x[2], zd = x[9], thd = x[10], phd = x[11];
    double hcg_R0 = v->hcg_R0, kt = v->kt, ct = v->ct, th2p1 = 1.0 + th * th;
    double Ms = v->Ms, A00 = Ms, A11 = v->Iyy, A22 = v->Ixx, A01 = 0.0, A02 = 0.0, A12 = 0.0;
    int i, j;
    for (i = 0; i < 4; ++i) {
        const TpArmConst *k = &v->arm_c[i];
        double a = x[3 + i], ad = x[12 + i], c = cos(a), s = sin(a);
        double cs = c + s * th, sc = s - c * th, Sx = k->m0xP - k->m1 * c, m1zP_m2s = k->m1zP - k->m2 * s;
        double Htt = k->Htt0 - 2.0 * (k->m1xP * c + k->m1zP * s);
        double Hpp = k->Hpp0 - (k->m1zP + m1zP_m2s) * s;
        double bz = -k->m1 * cs;
        double bt = k->m1xP * cs + k->m1zP * sc - k->m2I;
        double bp = k->y * bz - ph * c * m1zP_m2s;
        double mii = k->m2 * (th2p1 + c * c * ph * ph) + k->Icg;
        double ad2 = ad * ad;
        double KZ = sc * ad2 - 2.0 * s * ad * thd;
        double KX = cs * ad2 - 2.0 * c * ad * thd;
        double KY = 2.0 * c * ad * phd - s * ph * ad2;
        double xW = k->xP - k->L * c;
        double ZW = z + k->zP - k->L * s - xW * th + k->y * ph;
        double ZWd = zd - k->L * cs * ad - xW * thd + k->y * phd;
        double zr, zrd, defl, Ft, xD, zD, rx, rz, ln, lp, V, pg, ldot, Fs, tst, Qz, Qt, Qp, Qa0, Qa2, inv, bzi, bti, bpi;
        double *o = P->arm[i];
        if (!rv) {
            zr = 0.0;
            zrd = 0.0;
        } else {
            zr = rv[i][0];
            zrd = rv[i][1];
        }
        defl = zr - (ZW + hcg_R0);
        if (defl <= 0.0) {
            Ft = 0.0;
        } else {
            Ft = kt * defl + ct * (zrd - ZWd);
            if (!(Ft > 0.0)) Ft = 0.0;
        }
        xD = -k->xiD * c - k->etD * s;
        zD = -k->xiD * s + k->etD * c;
        rx = xD - k->xU;
        rz = zD - k->zU;
        ln = sqrt(rx * rx + rz * rz);
        lp = (rz * xD - rx * zD) / ln;
        V = k->V_s + k->A_p * (ln - k->l_s);
        if (!(V >= k->V_min)) {
            double F, pp, VV;
            tp_gas_state(ln, &k->sd, &F, &pp, &VV, msg, len);
            return -1;
        }
        pg = k->p_s * pow(k->V_s / V, k->n_poly);
        ldot = lp * ad;
        Fs = (pg - k->p_atm) * k->A_p - (k->c1 + (ldot > 0.0 ? k->c2_reb : k->c2_bump) * fabs(ldot)) * ldot;
        if (a < k->alo) tst = k->kst * (k->alo - a) - (ad < 0.0 ? k->cst * ad : 0.0);
        else if (a > k->ahi) tst = -k->kst * (a - k->ahi) - (ad > 0.0 ? k->cst * ad : 0.0);
        else tst = 0.0;
        Qz = Ft - k->m0g - k->m1 * KZ;
        Qt = g * Sx - Ft * xW - (k->m1zP * KX - k->m1xP * KZ + k->m2 * (c * KZ - s * KX));
        Qp = Qz * k->y + m1zP_m2s * KY;
        Qa0 = (k->gm1 - Ft * k->L) * cs + Fs * lp;
        Qa2 = k->m2 * (sc * KX - cs * KZ + c * ph * KY);
        inv = 1.0 / mii;
        bzi = bz * inv;
        bti = bt * inv;
        bpi = bp * inv;
        A00 += k->m0 - bz * bzi;
        A01 += -Sx - bz * bti;
        A02 += k->m0y - bz * bpi;
        A11 += Htt - bt * bti;
        A12 += -k->y * Sx - bt * bpi;
        A22 += Hpp - bp * bpi;
        o[0] = Qz; o[1] = Qt; o[2] = Qp; o[3] = Qa0; o[4] = tst; o[5] = Qa2; o[6] = bz; o[7] = bt; o[8] = bp;
        o[9] = inv; o[10] = bzi; o[11] = bti; o[12] = bpi;
        P->Ft[i] = Ft;
        P->zr[i] = zr;
        P->p[i] = pg;
        P->len[i] = ln;
    }
    for (j = 0; j < 2; ++j) {
        const TpRearConst *k = &v->rear_c[j];
        double sj = x[7 + j], sdj = x[16 + j], zk = k->zW0 - sj, m = k->m;
        double bz = -m, bt = m * (k->xW - zk * th), bp = -m * (k->y + zk * ph), mss = m * (th2p1 + ph * ph);
        double kX = -2.0 * sdj * thd, kY = 2.0 * sdj * phd;
        double ZW = z + zk - k->xW * th + k->y * ph, ZWd = zd - sdj - k->xW * thd + k->y * phd;
        double zr, zrd, defl, Ft, Fr, mg, Qz, Qt, Qp, Qs, inv, bzi, bti, bpi, rate;
        double *o = P->rear[j];
        if (!rv) {
            zr = 0.0;
            zrd = 0.0;
        } else {
            zr = rv[4 + j][0];
            zrd = rv[4 + j][1];
        }
        defl = zr - (ZW + hcg_R0);
        rate = zrd - ZWd;
        if (defl <= 0.0) {
            Ft = 0.0;
        } else {
            Ft = kt * defl + ct * rate;
            if (!(Ft > 0.0)) Ft = 0.0;
        }
        Fr = k->Fr0 - k->kr * sj - (sdj > 0.0 ? k->crr : k->crb) * sdj +
             tp_stop_torque(sj, sdj, k->slo, k->shi, k->krs, 0.0);
        mg = m * g;
        Qz = Ft - mg;
        Qt = mg * k->xW - Ft * k->xW - m * zk * kX;
        Qp = (Ft - mg) * k->y + m * zk * kY;
        Qs = mg - Ft + Fr - m * (ph * kY - th * kX);
        inv = 1.0 / mss;
        bzi = bz * inv;
        bti = bt * inv;
        bpi = bp * inv;
        A00 += m - bz * bzi;
        A01 += -m * k->xW - bz * bti;
        A02 += m * k->y - bz * bpi;
        A11 += m * (k->xW * k->xW + zk * zk) - bt * bti;
        A12 += -m * k->xW * k->y - bt * bpi;
        A22 += m * (k->y * k->y + zk * zk) - bp * bpi;
        o[0] = Qz - bz * Qs * inv;
        o[1] = Qt - bt * Qs * inv;
        o[2] = Qp - bp * Qs * inv;
        o[3] = bzi;
        o[4] = bti;
        o[5] = bpi;
        o[6] = Qs * inv;
        P->Ft[4 + j] = Ft;
        P->zr[4 + j] = zr;
    }
    P->C00 = A11 * A22 - A12 * A12;
    P->C01 = A02 * A12 - A01 * A22;
    P->C02 = A01 * A12 - A02 * A11;
    P->C11 = A00 * A22 - A02 * A02;
    P->C12 = A01 * A02 - A00 * A12;
    P->C22 = A00 * A11 - A01 * A01;
    P->idet = 1.0 / (A00 * P->C00 + A01 * P->C01 + A02 * P->C02);
    P->r0 = -Ms * g;
    P->m_grade = v->m_grade;
    return 0;
}

static void finish(const TpVehPartial *P, const double *tau, double *acc)
{
    double r0 = P->r0, r1 = 0.0, r2 = 0.0, q[6], zdd, thdd, phdd;
    int i;
    for (i = 0; i < 4; ++i) {
        const double *a = P->arm[i];
        double Qa = a[3] + tau[i] + a[4] - a[5];
        r0 += a[0] - a[6] * Qa * a[9];
        if (i == 0) {
            r1 = P->m_grade + (a[1] - a[7] * Qa * a[9]);
            r2 = 0.0 + (a[2] - a[8] * Qa * a[9]);
        } else {
            r1 += a[1] - a[7] * Qa * a[9];
            r2 += a[2] - a[8] * Qa * a[9];
        }
        q[i] = Qa * a[9];
    }
    for (i = 0; i < 2; ++i) {
        const double *e = P->rear[i];
        r0 += e[0];
        r1 += e[1];
        r2 += e[2];
        q[4 + i] = e[6];
    }
    zdd = (P->C00 * r0 + P->C01 * r1 + P->C02 * r2) * P->idet;
    thdd = (P->C01 * r0 + P->C11 * r1 + P->C12 * r2) * P->idet;
    phdd = (P->C02 * r0 + P->C12 * r1 + P->C22 * r2) * P->idet;
    acc[0] = zdd;
    acc[1] = thdd;
    acc[2] = phdd;
    for (i = 0; i < 4; ++i)
        acc[3 + i] = q[i] - (P->arm[i][10] * zdd + P->arm[i][11] * thdd + P->arm[i][12] * phdd);
    for (i = 0; i < 2; ++i)
        acc[7 + i] = q[4 + i] - (P->rear[i][3] * zdd + P->rear[i][4] * thdd + P->rear[i][5] * phdd);
}

static int same_rv(const double (*a)[2], const double (*b)[2])
{
    int i;
    if (!a || !b) return a == b;
    for (i = 0; i < 6; ++i)
        if (!(a[i][0] == b[i][0] && a[i][1] == b[i][1])) return 0;
    return 1;
}

static int rk4(TpVehicle *v, double t, double h, const double *x, const double *tau, int first, double *out,
               char *msg, size_t len)
{
    double hh = 0.5 * h, h6, d1[18], d2[18], d3[18], d4[18], x2[18], x3[18], x4[18];
    const double(*rv)[2];
    TpVehPartial P;
    const TpVehPartial *p1;
    int i;
    rv = road_values(v, t);
    if (first && v->part_valid && same_rv(rv, v->road ? (const double(*)[2])v->part_rv : NULL)) {
        p1 = &v->part;
    } else {
        if (partial(v, x, rv, &P, msg, len) != 0) return -1;
        p1 = &P;
    }
    for (i = 0; i < 9; ++i) d1[i] = x[9 + i];
    finish(p1, tau, d1 + 9);
    for (i = 0; i < 18; ++i) x2[i] = x[i] + hh * d1[i];
    rv = road_values(v, t + hh);
    if (partial(v, x2, rv, &P, msg, len) != 0) return -1;
    for (i = 0; i < 9; ++i) d2[i] = x2[9 + i];
    finish(&P, tau, d2 + 9);
    for (i = 0; i < 18; ++i) x3[i] = x[i] + hh * d2[i];
    if (partial(v, x3, rv, &P, msg, len) != 0) return -1;
    for (i = 0; i < 9; ++i) d3[i] = x3[9 + i];
    finish(&P, tau, d3 + 9);
    for (i = 0; i < 18; ++i) x4[i] = x[i] + h * d3[i];
    rv = road_values(v, t + h);
    if (partial(v, x4, rv, &P, msg, len) != 0) return -1;
    for (i = 0; i < 9; ++i) d4[i] = x4[9 + i];
    finish(&P, tau, d4 + 9);
    h6 = h / 6.0;
    for (i = 0; i < 18; ++i) out[i] = x[i] + h6 * (d1[i] + 2.0 * (d2[i] + d3[i]) + d4[i]);
    return 0;
}

static int update_outputs(TpVehicle *v, char *msg, size_t len)
{
    const double *x = v->x, *tau = v->tau;
    const double(*rv)[2] = road_values(v, v->t);
    double *o = v->out, *acc = v->acc, zdd, thdd, phdd, z, th, ph, zd, thd, phd, acc_d, acc_m;
    double xd = v->out_c[0], yd = v->out_c[1], xc = v->out_c[2], yc = v->out_c[3], x_mid = v->out_c[4];
    double L = v->out_c[5], s0 = v->out_c[6], meas[6];
    TpVehPartial P;
    int i;
    if (partial(v, x, rv, &P, msg, len) != 0) return -1;
    v->part = P;
    v->part_valid = 1;
    if (rv) memcpy(v->part_rv, rv, sizeof(v->part_rv));
    finish(&P, tau, acc);
    for (i = 0; i < 9; ++i)
        if (!isfinite(acc[i])) { /* a finite but runaway state: no output is a number (vehicle.py, same text) */
            char b[32];
            snprintf(msg, len, "FloatingPointError: Vehicle: the accelerations became non-finite at t = %s s; the "
                     "state has left the model's range (an unstable loop or an unlimited torque)", tp_repr(v->t, b));
            return -1;
        }
    zdd = acc[0];
    thdd = acc[1];
    phdd = acc[2];
    z = x[0];
    th = x[1];
    ph = x[2];
    zd = x[9];
    thd = x[10];
    phd = x[11];
    acc_d = zdd - xd * thdd;
    acc_m = zdd - x_mid * thdd;
    if (!v->has_sensors) {
        for (i = 0; i < 4; ++i) meas[i] = x[3 + i];
        meas[4] = acc_d;
        meas[5] = acc_m;
    } else {
        double am[2];
        am[0] = acc_d;
        am[1] = acc_m;
        tp_sensors_accelerations(&v->sens, am, 2, th);
        for (i = 0; i < 4; ++i) meas[i] = tp_sensors_angle(&v->sens, x[3 + i]);
        meas[4] = am[0];
        meas[5] = am[1];
    }
    for (i = 0; i < 4; ++i) {
        o[TV_a_FL + i] = x[3 + i];
        o[TV_adot_FL + i] = x[12 + i];
        o[TV_defl_FL + i] = L * (s0 - sin(x[3 + i]));
        o[TV_p_FL + i] = P.p[i];
        o[TV_stroke_FL + i] = v->l_s[i] - P.len[i];
        o[TV_tau_app_FL + i] = tau[i];
        o[TV_power_FL + i] = tau[i] * x[12 + i];
        o[TV_vel_body_FL + i] = zd - v->vel_c[i][0] * thd + v->vel_c[i][1] * phd;
        o[TV_a_meas_FL + i] = meas[i];
    }
    o[TV_acc_driver] = acc_d;
    o[TV_acc_driver_full] = zdd - xd * thdd + yd * phdd;
    o[TV_acc_hull_mid] = acc_m;
    o[TV_acc_heave] = zdd;
    o[TV_acc_crew] = zdd - xc * thdd + yc * phdd;
    o[TV_acc_pitch] = thdd;
    o[TV_acc_roll] = phdd;
    o[TV_heave] = z;
    o[TV_pitch] = th;
    o[TV_roll] = ph;
    o[TV_defl_FL + 4] = -x[7];
    o[TV_defl_FL + 5] = -x[8];
    for (i = 0; i < 6; ++i) {
        o[TV_tyre_FL + i] = P.Ft[i];
        o[TV_contact_FL + i] = P.Ft[i] > 0.0 ? 1.0 : 0.0;
        o[TV_road_FL + i] = P.zr[i];
    }
    o[TV_driver_z] = z - xd * th + yd * ph;
    o[TV_crew_z] = z - xc * th + yc * ph;
    o[TV_acc_meas_driver] = meas[4];
    o[TV_acc_meas_hull_mid] = meas[5];
    return 0;
}

int tp_vehicle_reset(TpVehicle *v, double t, char *msg, size_t len)
{
    int i;
    for (i = 0; i < 9; ++i) {
        v->x[i] = v->q0[i];
        v->x[9 + i] = 0.0;
    }
    v->t = t;
    for (i = 0; i < 4; ++i) v->tau[i] = 0.0;
    if (v->has_actuator) tp_actuator_reset(&v->act);
    if (v->has_sensors) tp_sensors_reset(&v->sens);
    v->part_valid = 0;
    return update_outputs(v, msg, len);
}

int tp_vehicle_step(TpVehicle *v, double t, double dt, const double tau_cmd[4], char *msg, size_t len)
{
    double tau[4], xn[18], xt[18];
    char b[32];
    int i, n = v->n_sub, k;
    if (!(dt > 0.0 && isfinite(dt))) {
        snprintf(msg, len, "ValueError: Vehicle.step: dt must be a finite step > 0 s (got %s)", tp_repr(dt, b));
        return -1;
    }
    for (i = 0; i < 4; ++i) {
        if (tau_cmd[i] != tau_cmd[i]) {
            snprintf(msg, len, "ValueError: tau_cmd is NaN; the actuator torque command must be a number");
            return -1;
        }
        tau[i] = tp_saturate(tau_cmd[i], v->tau_max);
    }
    if (v->has_actuator) {
        double u[4];
        memcpy(u, tau, sizeof(u));
        if (tp_actuator_apply(&v->act, u, dt, tau, msg, len) != 0) {
            char m2[TP_MSG_LEN];
            snprintf(m2, sizeof m2, "ValueError: %s", msg);
            snprintf(msg, len, "%s", m2);
            return -1;
        }
    }
    if (n == 1) {
        if (rk4(v, t, dt, v->x, tau, 1, xn, msg, len) != 0) return -1;
    } else {
        double h = dt / (double)n;
        memcpy(xt, v->x, sizeof(xt));
        for (k = 0; k < n; ++k) {
            if (rk4(v, t + (double)k * h, h, xt, tau, k == 0, xn, msg, len) != 0) return -1;
            memcpy(xt, xn, sizeof(xt));
        }
    }
    for (i = 0; i < 18; ++i)
        if (!isfinite(xn[i])) {
            snprintf(msg, len, "FloatingPointError: Vehicle.step: the state became non-finite at t = %s s",
                     tp_repr(t + dt, b));
            return -1;
        }
    memcpy(v->x, xn, sizeof(xn));
    v->t = t + dt;
    memcpy(v->tau, tau, sizeof(tau));
    return update_outputs(v, msg, len);
}

/* _static_equilibrium: Newton with a central-difference Jacobian; the linear solve is Gaussian elimination with
 * partial pivoting (numpy.linalg.solve is LAPACK's: the equilibrium agrees to rounding, not bit for bit) */
static int static_equilibrium(TpVehicle *v, double *q_out, char *msg, size_t len)
{
    static const double tau0[4] = {0.0, 0.0, 0.0, 0.0};
    double q[9], r[9], xx[18], jac[9][10], acc[9], fp[9], fm[9], rmax;
    TpVehPartial P;
    int it, k, i, j;
    memset(xx, 0, sizeof(xx));
#define F_EVAL(qv, outv)                                                                                             \
    do {                                                                                                             \
        for (i = 0; i < 9; ++i) xx[i] = (qv)[i];                                                                     \
        if (partial(v, xx, NULL, &P, msg, len) != 0) return -1;                                                      \
        finish(&P, tau0, outv);                                                                                      \
    } while (0)
    for (i = 0; i < 9; ++i) q[i] = v->q0[i];
    F_EVAL(q, r);
    for (it = 0; it < 50; ++it) {
        rmax = 0.0;
        for (i = 0; i < 9; ++i) rmax = fmax(rmax, fabs(r[i]));
        if (rmax < 1e-10) break;
        for (k = 0; k < 9; ++k) {
            double qp[9], qm[9];
            for (i = 0; i < 9; ++i) {
                qp[i] = q[i] + (i == k ? 1e-7 : 0.0);
                qm[i] = q[i] - (i == k ? 1e-7 : 0.0);
            }
            F_EVAL(qp, fp);
            F_EVAL(qm, fm);
            for (i = 0; i < 9; ++i) jac[i][k] = (fp[i] - fm[i]) / 2e-7;
        }
        for (i = 0; i < 9; ++i) jac[i][9] = r[i];
        for (k = 0; k < 9; ++k) { /* elimination with partial pivoting */
            int piv = k;
            for (i = k + 1; i < 9; ++i)
                if (fabs(jac[i][k]) > fabs(jac[piv][k])) piv = i;
            if (jac[piv][k] == 0.0) {
                snprintf(msg, len, "Vehicle: no static equilibrium found for the varied plant (singular Jacobian)");
                return -1;
            }
            if (piv != k)
                for (j = 0; j < 10; ++j) {
                    double tmp = jac[k][j];
                    jac[k][j] = jac[piv][j];
                    jac[piv][j] = tmp;
                }
            for (i = k + 1; i < 9; ++i) {
                double f = jac[i][k] / jac[k][k];
                for (j = k; j < 10; ++j) jac[i][j] -= f * jac[k][j];
            }
        }
        for (k = 8; k >= 0; --k) {
            double s = jac[k][9];
            for (j = k + 1; j < 9; ++j) s -= jac[k][j] * acc[j];
            acc[k] = s / jac[k][k];
        }
        for (i = 0; i < 9; ++i) q[i] = q[i] - acc[i];
        F_EVAL(q, r);
    }
    if (it == 50) {
        rmax = 0.0;
        for (i = 0; i < 9; ++i) rmax = fmax(rmax, fabs(r[i]));
        snprintf(msg, len, "Vehicle: no static equilibrium found for the varied plant (residual %.3g)", rmax);
        return -1;
    }
#undef F_EVAL
    for (i = 0; i < 9; ++i) q_out[i] = q[i];
    return 0;
}

int tp_vehicle_init(TpVehicle *v, const TpVehicleParams *params, const TpRoad *road, int n_sub, double speed,
                    const TpRealism *realism, char *msg, size_t len)
{
    char b[32];
    memset(v, 0, sizeof(*v));
    if (tp_vehicle_params_validate(params, msg, len) != 0) return -1;
    if (tp_realism_validate(realism, msg, len) != 0) return -1;
    if (n_sub < 1) {
        snprintf(msg, len, "Vehicle.n_sub must be an integer >= 1 (got %d)", n_sub);
        return -1;
    }
    if (!(isfinite(speed) && speed > 0.0)) {
        snprintf(msg, len, "Vehicle.speed must be a finite speed > 0 m/s (got %s)", tp_repr(speed, b));
        return -1;
    }
    v->params = *params;
    v->nominal = *params;
    v->realism = *realism;
    v->n_sub = n_sub;
    v->road = road;
    v->speed = speed;
    if (tp_design_vehicle(params, &v->design, msg, len) != 0) return -1;
    if (!tp_realism_nominal_plant(realism)) {
        TpVehicleParams p2;
        TpVehicleDesign d2;
        if (vary(params, &v->design, realism, &p2, &d2, msg, len) != 0) return -1;
        v->params = p2;
        v->design = d2;
    }
    v->has_actuator = !tp_realism_ideal_actuator(realism);
    if (v->has_actuator) tp_actuator_init(&v->act, 4, realism);
    v->has_sensors = !tp_realism_ideal_sensors(realism);
    if (v->has_sensors) tp_sensors_init(&v->sens, realism, params->g);
    setup_constants(v);
    if (!tp_realism_nominal_plant(realism)) {
        double q[9];
        int i;
        if (static_equilibrium(v, q, msg, len) != 0) return -1;
        for (i = 0; i < 9; ++i) v->q0[i] = q[i];
    }
    return tp_vehicle_reset(v, 0.0, msg, len);
}
