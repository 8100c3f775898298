/* C port of plant/quarter_car.py (QuarterCar, vary_quarter_car, static_equilibrium), same operation order. */
#include "tp_quarter_car.h"

#include "tp_elements.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

int tp_qc_resolve_corner(const TpQuarterCarParams *p, TpArmGeometry *geo, TpStrutDesign *sd, char *msg, size_t len)
{
    tp_arm_geometry(&p->arm, geo);
    return tp_design_corner(&p->arm, &p->strut, tp_qc_wheel_load(p), p->g, -1.0, 0.0, sd, msg, len);
}

static void make_accel(TpQcAccel *k, const TpQuarterCarParams *p, const TpArmGeometry *geo, const TpStrutDesign *sd)
{
    double delta0;
    k->m_T = tp_qc_total_mass(p);
    k->S = tp_arm_first_moment(&p->arm);
    k->I_P = tp_arm_inertia_pivot(&p->arm);
    k->g = p->g;
    k->L_a = p->arm.L_a;
    k->k_t = p->tyre.k_t;
    k->c_t = p->tyre.c_t;
    k->a_lo = p->arm.a_stop_lo;
    k->a_hi = p->arm.a_stop_hi;
    k->k_stop = p->arm.k_stop;
    k->c_stop = p->arm.c_stop;
    delta0 = k->m_T * k->g / k->k_t;
    k->z_c = k->L_a * sin(p->arm.a0) - delta0;
    k->m_T_g = k->m_T * k->g;
    k->S_g = k->S * k->g;
    k->mI = k->m_T * k->I_P;
    k->xi_D = geo->xi_D;
    k->eta_D = geo->eta_D;
    k->x_U = geo->x_U;
    k->z_U = geo->z_U;
    k->V_s = sd->V_s;
    k->A_p = sd->A_p;
    k->l_s = sd->l_s;
    k->p_s = sd->p_s;
    k->n_poly = sd->n_poly;
    k->p_atm = sd->p_atm;
    k->V_min = sd->V_min_frac * sd->V_s;
    k->c1 = sd->c1;
    k->c2_bump = sd->c2_bump;
    k->c2_reb = sd->c2_reb;
    k->sd = *sd;
}

/* _make_accel's accel(y, a, yd, ad, tau, zr, zrd) -> (ydd, add, F_t, p, ln, F_s) */
static int accel(const TpQcAccel *k, double y, double a, double yd, double ad, double tau, double zr, double zrd,
                 double *out, char *msg, size_t len)
{
    double ca = cos(a), sa = sin(a);
    double xd = -k->xi_D * ca - k->eta_D * sa;
    double zd = -k->xi_D * sa + k->eta_D * ca;
    double rx = xd - k->x_U, rz = zd - k->z_U;
    double ln = sqrt(rx * rx + rz * rz);
    double l1 = (rz * xd - rx * zd) / ln;
    double V = k->V_s + k->A_p * (ln - k->l_s), p, ldot, F_s, LCa, defl, F_t, tst, Q1, Q2, Sc, det;
    if (!(V >= k->V_min)) {
        double F, pp, VV;
        tp_gas_state(ln, &k->sd, &F, &pp, &VV, msg, len);
        return -1;
    }
    p = k->p_s * pow(k->V_s / V, k->n_poly);
    ldot = l1 * ad;
    F_s = (p - k->p_atm) * k->A_p - (k->c1 + (ldot > 0.0 ? k->c2_reb : k->c2_bump) * fabs(ldot)) * ldot;
    LCa = k->L_a * ca;
    defl = zr - y + k->L_a * sa - k->z_c;
    if (defl <= 0.0) {
        F_t = 0.0;
    } else {
        F_t = k->k_t * defl + k->c_t * (zrd - yd + LCa * ad);
        if (!(F_t > 0.0)) F_t = 0.0;
    }
    if (a < k->a_lo) tst = k->k_stop * (k->a_lo - a) - (ad < 0.0 ? k->c_stop * ad : 0.0);
    else if (a > k->a_hi) tst = -k->k_stop * (a - k->a_hi) - (ad > 0.0 ? k->c_stop * ad : 0.0);
    else tst = 0.0;
    Q1 = F_t - k->m_T_g - k->S * sa * ad * ad;
    Q2 = k->S_g * ca + F_s * l1 - F_t * LCa + tau + tst;
    Sc = k->S * ca;
    det = k->mI - Sc * Sc;
    out[0] = (k->I_P * Q1 + Sc * Q2) / det;
    out[1] = (k->m_T * Q2 + Sc * Q1) / det;
    out[2] = F_t;
    out[3] = p;
    out[4] = ln;
    out[5] = F_s;
    return 0;
}

int tp_qc_vary(const TpQuarterCarParams *p, const TpRealism *r, TpQuarterCarParams *out, char *msg, size_t len)
{
    TpArmGeometry geo;
    TpStrutDesign sd;
    double ds = r->damping_scale;
    if (tp_qc_resolve_corner(p, &geo, &sd, msg, len) != 0) return -1;
    *out = *p;
    out->strut.A_p = sd.A_p;
    out->strut.n_poly = sd.n_poly;
    out->strut.p_atm = sd.p_atm;
    out->strut.k_w_target = p->strut.k_w_target;
    out->strut.c1 = sd.c1 * ds;
    out->strut.c2_bump = sd.c2_bump * ds;
    out->strut.c2_reb = sd.c2_reb * ds;
    out->strut.design_mode = 0;
    out->strut.p_s = sd.p_s * r->gas_precharge_scale;
    out->strut.V_s = sd.V_s;
    out->strut.V_min_frac = sd.V_min_frac;
    if (tp_strut_validate(&out->strut, msg, len) != 0) return -1;
    out->M_q = p->M_q + r->payload_mass;
    out->tyre.k_t = p->tyre.k_t * r->tyre_stiffness_scale;
    if (tp_tyre_validate(&out->tyre, msg, len) != 0) return -1;
    out->g = r->road_grade != 0.0 ? p->g * cos(r->road_grade) : p->g;
    return tp_quarter_car_params_validate(out, msg, len);
}

/* _residual: +inf when the gas column is exhausted */
static double residual(const TpQuarterCarParams *p, const TpArmGeometry *geo, const TpStrutDesign *sd, double a,
                       double tau0)
{
    double r;
    const TpArm *arm = &p->arm;
    if (tp_static_strut_moment(geo, sd, a, tp_qc_wheel_load(p), tp_arm_first_moment(arm), p->g, &r, NULL, 0) != 0)
        return INFINITY;
    return r + tau0 + tp_stop_torque(a, 0.0, arm->a_stop_lo, arm->a_stop_hi, arm->k_stop, 0.0);
}

#define EQ_N 400

int tp_qc_static_equilibrium(const TpQuarterCarParams *p, double tau0, double *a_out, double *y_out, char *msg,
                             size_t len)
{
    TpArmGeometry geo;
    TpStrutDesign sd;
    const TpArm *arm = &p->arm;
    double lo, hi, c, grid[EQ_N + 1], res[EQ_N + 1], x0 = 0.0, x1 = 0.0, best = INFINITY, f0, f1, a;
    int k, found = 0, it;
    char b[32];
    if (!isfinite(tau0)) {
        snprintf(msg, len, "static_equilibrium: tau0 must be finite (got %s)", tp_repr(tau0, b));
        return -1;
    }
    if (tp_qc_resolve_corner(p, &geo, &sd, msg, len) != 0) return -1;
    lo = arm->a_stop_lo - 0.1;
    c = -0.5 * TP_PI + 0.05;
    if (c > lo) lo = c;
    hi = arm->a_stop_hi + 0.1;
    c = 0.5 * TP_PI - 0.05;
    if (c < hi) hi = c;
    for (k = 0; k <= EQ_N; ++k) {
        grid[k] = lo + (hi - lo) * (double)k / (double)EQ_N;
        res[k] = residual(p, &geo, &sd, grid[k], tau0);
    }
    for (k = 0; k < EQ_N; ++k) {
        double b0, b1, key;
        if (res[k] == 0.0 && (k == 0 || res[k - 1] > 0.0)) {
            b0 = b1 = grid[k];
        } else if (res[k] > 0.0 && res[k + 1] < 0.0) {
            b0 = grid[k];
            b1 = grid[k + 1];
        } else {
            continue;
        }
        key = fabs(0.5 * (b0 + b1) - arm->a0);
        if (!found || key < best) {
            best = key;
            x0 = b0;
            x1 = b1;
            found = 1;
        }
    }
    if (!found) {
        snprintf(msg, len, "static_equilibrium: no stable static arm angle in [%.3f, %.3f] rad for tau0 = %s N m", lo,
                 hi, tp_repr(tau0, b));
        return -1;
    }
    f0 = residual(p, &geo, &sd, x0, tau0);
    for (it = 0; it < 200; ++it) {
        double xm = 0.5 * (x0 + x1), fm;
        if (xm <= x0 || xm >= x1) break;
        fm = residual(p, &geo, &sd, xm, tau0);
        if (fm == 0.0) {
            x0 = x1 = xm;
            break;
        }
        if ((fm > 0.0) == (f0 > 0.0)) {
            x0 = xm;
            f0 = fm;
        } else {
            x1 = xm;
        }
    }
    f1 = residual(p, &geo, &sd, x1, tau0);
    a = fabs(f0) <= fabs(f1) ? x0 : x1;
    *a_out = a;
    *y_out = arm->L_a * (sin(a) - sin(arm->a0));
    return 0;
}

static int outputs(TpQuarterCar *qc, double tau, double zr, double zrd, char *msg, size_t len)
{
    double r[6], sa;
    if (accel(&qc->k, qc->y, qc->a, qc->yd, qc->ad, tau, zr, zrd, r, msg, len) != 0) return -1;
    qc->cache_valid = 1;
    qc->cache_tau = tau;
    qc->cache_zr = zr;
    qc->cache_zd = zrd;
    qc->cache_ydd = r[0];
    qc->cache_add = r[1];
    sa = sin(qc->a);
    qc->arm_angle = qc->a;
    qc->arm_rate = qc->ad;
    qc->arm_acc = r[1];
    qc->acc_body = r[0];
    qc->body_z = qc->y;
    qc->body_zdot = qc->yd;
    qc->tyre_force = r[2];
    qc->strut_pressure = r[3];
    qc->strut_length = r[4];
    qc->strut_force = r[5];
    qc->tau_applied = tau;
    qc->road_z_used = zr;
    qc->road_zdot_used = zrd;
    qc->wheel_z = qc->y - qc->L_a * (sa - qc->sin_a0);
    qc->suspension_deflection = qc->L_a * (qc->sin_a0 - sa);
    qc->contact = r[2] > 0.0;
    if (!qc->has_sensors) {
        qc->arm_angle_meas = qc->a;
        qc->acc_body_meas = r[0];
    } else {
        double v = r[0];
        qc->arm_angle_meas = tp_sensors_angle(&qc->sens, qc->a);
        tp_sensors_accelerations(&qc->sens, &v, 1, 0.0);
        qc->acc_body_meas = v;
    }
    return 0;
}

static void road_at(const TpQuarterCar *qc, double t, double *z, double *zd)
{
    if (!qc->road) {
        *z = 0.0;
        *zd = 0.0;
        return;
    }
    tp_road_z_zdot(qc->road, t, 0.0, 0, z, zd);
}

int tp_qc_reset(TpQuarterCar *qc, int has_start, double start_angle, double t, char *msg, size_t len)
{
    const TpArm *arm = &qc->params.arm;
    double a, y, zr, zrd;
    char b1[32], b2[32], b3[32];
    if (!has_start) {
        a = qc->static_a;
        y = qc->static_y;
    } else {
        if (!isfinite(start_angle)) {
            snprintf(msg, len, "QuarterCar.reset: start_angle must be a finite angle in rad (got %s)",
                     tp_repr(start_angle, b1));
            return -1;
        }
        if (!(arm->a_stop_lo <= start_angle && start_angle <= arm->a_stop_hi)) {
            snprintf(msg, len, "QuarterCar.reset: start_angle = %s rad must lie within the stops "
                     "[ArmParams.a_stop_lo, ArmParams.a_stop_hi] = [%s, %s]", tp_repr(start_angle, b1),
                     tp_repr(arm->a_stop_lo, b2), tp_repr(arm->a_stop_hi, b3));
            return -1;
        }
        a = start_angle;
        y = qc->L_a * (sin(a) - qc->sin_a0);
    }
    qc->y = y;
    qc->a = a;
    qc->yd = 0.0;
    qc->ad = 0.0;
    qc->cache_valid = 0;
    if (qc->has_actuator) tp_actuator_reset(&qc->act);
    if (qc->has_sensors) tp_sensors_reset(&qc->sens);
    road_at(qc, t, &zr, &zrd);
    return outputs(qc, 0.0, zr, zrd, msg, len);
}

int tp_qc_init(TpQuarterCar *qc, const TpQuarterCarParams *params, const TpRoad *road, int n_sub, int has_start,
               double start_angle, const TpRealism *realism, char *msg, size_t len)
{
    char b[32];
    memset(qc, 0, sizeof(*qc));
    if (tp_quarter_car_params_validate(params, msg, len) != 0) return -1;
    if (tp_realism_validate(realism, msg, len) != 0) return -1;
    qc->nominal = *params;
    qc->params = *params;
    qc->realism = *realism;
    if (!tp_realism_nominal_plant(realism) && tp_qc_vary(params, realism, &qc->params, msg, len) != 0) return -1;
    qc->has_actuator = !tp_realism_ideal_actuator(realism);
    if (qc->has_actuator) tp_actuator_init(&qc->act, 1, realism);
    qc->has_sensors = !tp_realism_ideal_sensors(realism);
    if (qc->has_sensors) tp_sensors_init(&qc->sens, realism, qc->nominal.g);
    if (n_sub < 1) {
        snprintf(msg, len, "QuarterCar.n_sub must be an integer >= 1 (got %d)", n_sub);
        return -1;
    }
    qc->road = road;
    qc->n_sub = n_sub;
    if (tp_qc_resolve_corner(&qc->params, &qc->geo, &qc->sd, msg, len) != 0) return -1;
    make_accel(&qc->k, &qc->params, &qc->geo, &qc->sd);
    qc->L_a = qc->params.arm.L_a;
    qc->sin_a0 = sin(qc->params.arm.a0);
    qc->tau_max = qc->params.tau_max;
    if (!qc->params.strut.design_mode) {
        if (tp_qc_static_equilibrium(&qc->params, 0.0, &qc->static_a, &qc->static_y, msg, len) != 0) return -1;
    } else {
        qc->static_a = qc->params.arm.a0;
        qc->static_y = 0.0;
    }
    (void)b;
    return tp_qc_reset(qc, has_start, start_angle, 0.0, msg, len);
}

int tp_qc_step(TpQuarterCar *qc, double t, double dt, double tau_cmd, int external, double road_z, double road_zdot,
               char *msg, size_t len)
{
    const TpQcAccel *K = &qc->k;
    const TpRoad *road = qc->road;
    double tau, zr0, zr1, zr2, zd0, zd1, zd2, y, a, yd, ad, h, h2, h6, r[6];
    double py, pa, pyd, pad;
    int n, k;
    char b[32];
    if (!(dt > 0.0 && isfinite(dt))) {
        snprintf(msg, len, "QuarterCar.step: dt must be a finite step > 0 s (got %s)", tp_repr(dt, b));
        return -1;
    }
    if (tau_cmd != tau_cmd) {
        snprintf(msg, len, "tau_cmd is NaN; the actuator torque command must be a number");
        return -1;
    }
    tau = tp_saturate(tau_cmd, qc->tau_max);
    if (!isfinite(tau)) {
        snprintf(msg, len, "QuarterCar.step: applied torque %s is not finite; pass a finite tau_cmd or set a finite "
                 "QuarterCarParams.tau_max", tp_repr(tau, b));
        return -1;
    }
    if (qc->has_actuator) {
        double u = tau;
        if (tp_actuator_apply(&qc->act, &u, dt, &tau, msg, len) != 0) return -1;
    }
    if (external) {
        zr0 = zr1 = zr2 = road_z;
        zd0 = zd1 = zd2 = road_zdot;
        if (!(isfinite(zr0) && isfinite(zd0))) {
            char b2[32];
            snprintf(msg, len, "QuarterCar.step: road_z/road_zdot must be finite (got %s, %s)", tp_repr(road_z, b),
                     tp_repr(road_zdot, b2));
            return -1;
        }
        road = NULL;
    } else if (!road) {
        zr0 = zr1 = zr2 = zd0 = zd1 = zd2 = 0.0;
    } else {
        tp_road_z_zdot(road, t, 0.0, 0, &zr0, &zd0);
        zr1 = zr2 = zd1 = zd2 = 0.0;
    }
    y = qc->y;
    a = qc->a;
    yd = qc->yd;
    ad = qc->ad;
    n = qc->n_sub;
    h = dt / (double)n;
    h2 = 0.5 * h;
    h6 = h / 6.0;
    for (k = 0; k < n; ++k) {
        double ydd1, add1, ydd2, add2, ydd3, add3, yd2, ad2, yd3, ad3, yd4, ad4;
        if (road) {
            tp_road_z_zdot(road, t + ((double)k + 0.5) * h, 0.0, 0, &zr1, &zd1);
            tp_road_z_zdot(road, t + (double)(k + 1) * h, 0.0, 0, &zr2, &zd2);
        }
        if (k == 0 && qc->cache_valid && qc->cache_tau == tau && qc->cache_zr == zr0 && qc->cache_zd == zd0) {
            ydd1 = qc->cache_ydd;
            add1 = qc->cache_add;
        } else {
            if (accel(K, y, a, yd, ad, tau, zr0, zd0, r, msg, len) != 0) return -1;
            ydd1 = r[0];
            add1 = r[1];
        }
        yd2 = yd + h2 * ydd1;
        ad2 = ad + h2 * add1;
        if (accel(K, y + h2 * yd, a + h2 * ad, yd2, ad2, tau, zr1, zd1, r, msg, len) != 0) return -1;
        ydd2 = r[0];
        add2 = r[1];
        yd3 = yd + h2 * ydd2;
        ad3 = ad + h2 * add2;
        if (accel(K, y + h2 * yd2, a + h2 * ad2, yd3, ad3, tau, zr1, zd1, r, msg, len) != 0) return -1;
        ydd3 = r[0];
        add3 = r[1];
        yd4 = yd + h * ydd3;
        ad4 = ad + h * add3;
        if (accel(K, y + h * yd3, a + h * ad3, yd4, ad4, tau, zr2, zd2, r, msg, len) != 0) return -1;
        y = y + h6 * (yd + 2.0 * (yd2 + yd3) + yd4);
        a = a + h6 * (ad + 2.0 * (ad2 + ad3) + ad4);
        yd = yd + h6 * (ydd1 + 2.0 * (ydd2 + ydd3) + r[0]);
        ad = ad + h6 * (add1 + 2.0 * (add2 + add3) + r[1]);
        zr0 = zr2;
        zd0 = zd2;
    }
    if (!(isfinite(y) && isfinite(a) && isfinite(yd) && isfinite(ad))) {
        snprintf(msg, len, "RuntimeError: QuarterCar.step: non-finite state at t = %s s; reduce dt or increase n_sub",
                 tp_repr(t + dt, b));
        return -1;
    }
    py = qc->y;
    pa = qc->a;
    pyd = qc->yd;
    pad = qc->ad;
    qc->y = y;
    qc->a = a;
    qc->yd = yd;
    qc->ad = ad;
    if (outputs(qc, tau, zr0, zd0, msg, len) != 0) {
        qc->y = py;
        qc->a = pa;
        qc->yd = pyd;
        qc->ad = pad;
        return -1;
    }
    return 0;
}
