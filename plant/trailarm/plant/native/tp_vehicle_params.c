/* C port of plant/vehicle_params.py (same operation order). */
#include "tp_vehicle_params.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

void tp_rear_default(TpRearCorner *r)
{
    r->m_r = 380.0;
    r->k_r = 125.0e3;
    r->c_r_bump = 6.0e3;
    r->c_r_reb = 14.0e3;
    r->s_lo = -0.14;
    r->s_hi = 0.17;
    r->k_rstop = 2.0e6;
}

void tp_vehicle_params_default(TpVehicleParams *p)
{
    memset(p, 0, sizeof(*p));
    p->m_total = 16000.0;
    p->I_yy = 6.0e4;
    p->I_xx = 2.0e4;
    p->h_cg = 1.25;
    p->x_axles[0] = 2.20;
    p->x_axles[1] = -0.40;
    p->x_axles[2] = -1.80;
    p->half_track = 1.15;
    p->driver_seat[0] = 2.55;
    p->driver_seat[1] = 0.55;
    p->driver_seat[2] = 0.30;
    p->crew_seat[0] = -1.60;
    p->crew_seat[1] = -0.55;
    p->crew_seat[2] = 0.20;
    tp_arm_default(&p->arm);
    tp_strut_default(&p->strut);
    tp_tyre_default(&p->tyre);
    tp_rear_default(&p->rear);
    p->tau_max = 5.0e3;
    p->g = 9.81;
}

static int chk(const char *cls, const char *name, double v, const char *unit, int kind, char *msg, size_t len)
{
    /* kind 0 finite, 1 positive, 2 non-negative (plant/params.py _finite/_positive/_nonneg) */
    char r[32];
    if (!isfinite(v)) {
        snprintf(msg, len, "%s.%s must be finite (got %s)", cls, name, tp_repr(v, r));
        return -1;
    }
    if (kind == 1 && v <= 0.0) {
        snprintf(msg, len, "%s.%s must be > 0%s%s (got %s)", cls, name, unit[0] ? " " : "", unit, tp_repr(v, r));
        return -1;
    }
    if (kind == 2 && v < 0.0) {
        snprintf(msg, len, "%s.%s must be >= 0%s%s (got %s)", cls, name, unit[0] ? " " : "", unit, tp_repr(v, r));
        return -1;
    }
    return 0;
}

int tp_rear_validate(const TpRearCorner *r, char *msg, size_t len)
{
    const char *c = "RearCornerParams";
    char b1[32], b2[32];
    if (chk(c, "m_r", r->m_r, "kg", 1, msg, len) || chk(c, "k_r", r->k_r, "N/m", 2, msg, len) ||
        chk(c, "c_r_bump", r->c_r_bump, "N s/m", 2, msg, len) || chk(c, "c_r_reb", r->c_r_reb, "N s/m", 2, msg, len) ||
        chk(c, "s_lo", r->s_lo, "m", 0, msg, len) || chk(c, "s_hi", r->s_hi, "m", 0, msg, len) ||
        chk(c, "k_rstop", r->k_rstop, "N/m", 2, msg, len))
        return -1;
    if (!(r->s_lo < 0.0 && 0.0 < r->s_hi)) {
        snprintf(msg, len, "RearCornerParams.s_lo < 0 < RearCornerParams.s_hi required: the static point s = 0 must "
                 "lie between the stops (got s_lo=%s, s_hi=%s)", tp_repr(r->s_lo, b1), tp_repr(r->s_hi, b2));
        return -1;
    }
    return 0;
}

double tp_vehicle_M_s(const TpVehicleParams *p)
{
    return (p->m_total - 4.0 * (p->arm.m_arm + p->arm.m_w)) - 2.0 * p->rear.m_r;
}

void tp_static_wheel_loads(const TpVehicleParams *p, double loads[3])
{
    const TpArm *arm = &p->arm;
    double g = p->g;
    const double *xs = p->x_axles;
    double dx_cg = (arm->L_a - arm->r_arm) * cos(arm->a0);
    double moment = 0.0, x_mean, sxx = 0.0, per_side, lam, alpha;
    int k;
    for (k = 0; k < 2; ++k) moment += arm->m_w * xs[k] + arm->m_arm * (xs[k] + dx_cg);
    moment += p->rear.m_r * xs[2];
    x_mean = ((xs[0] + xs[1]) + xs[2]) / 3.0;
    for (k = 0; k < 3; ++k) sxx += pow(xs[k] - x_mean, 2.0);
    per_side = 0.5 * p->m_total * g;
    lam = (g * moment - per_side * x_mean) / sxx;
    alpha = per_side / 3.0 - lam * x_mean;
    for (k = 0; k < 3; ++k) loads[k] = alpha + lam * xs[k];
}

static void triple_repr(const double *t, char *out)
{
    char a[32], b[32], c[32];
    sprintf(out, "(%s, %s, %s)", tp_repr(t[0], a), tp_repr(t[1], b), tp_repr(t[2], c));
}

int tp_vehicle_params_validate(const TpVehicleParams *p, char *msg, size_t len)
{
    const char *c = "VehicleParams";
    static const char *const axis_names[3] = {"front", "middle", "rear"};
    char b[32], t[112];
    double loads[3], Ms;
    int k;
    /* the face builds ArmParams, StrutParams, TyreParams, RearCornerParams, then VehicleParams */
    if (tp_arm_validate(&p->arm, msg, len) || tp_strut_validate(&p->strut, msg, len) ||
        tp_tyre_validate(&p->tyre, msg, len) || tp_rear_validate(&p->rear, msg, len))
        return -1;
    if (chk(c, "m_total", p->m_total, "kg", 1, msg, len) || chk(c, "I_yy", p->I_yy, "kg m^2", 1, msg, len) ||
        chk(c, "I_xx", p->I_xx, "kg m^2", 1, msg, len) || chk(c, "h_cg", p->h_cg, "m", 1, msg, len))
        return -1;
    for (k = 0; k < 3; ++k) {
        char nm[24];
        snprintf(nm, sizeof nm, "x_axles[%d]", k);
        if (chk(c, nm, p->x_axles[k], "m", 0, msg, len)) return -1;
    }
    if (!(p->x_axles[0] > p->x_axles[1] && p->x_axles[1] > p->x_axles[2])) {
        triple_repr(p->x_axles, t);
        snprintf(msg, len, "VehicleParams.x_axles must be ordered front > middle > rear (x forward) (got %s)", t);
        return -1;
    }
    if (chk(c, "half_track", p->half_track, "m", 1, msg, len)) return -1;
    for (k = 0; k < 3; ++k) {
        char nm[24];
        snprintf(nm, sizeof nm, "driver_seat[%d]", k);
        if (chk(c, nm, p->driver_seat[k], "m", 0, msg, len)) return -1;
    }
    for (k = 0; k < 3; ++k) {
        char nm[24];
        snprintf(nm, sizeof nm, "crew_seat[%d]", k);
        if (chk(c, nm, p->crew_seat[k], "m", 0, msg, len)) return -1;
    }
    if (isnan(p->tau_max)) {
        snprintf(msg, len, "VehicleParams.tau_max must be a number > 0 N m (inf allowed) (got nan)");
        return -1;
    }
    if (p->tau_max <= 0.0) {
        snprintf(msg, len, "VehicleParams.tau_max must be > 0 N m (inf allowed) (got %s)", tp_repr(p->tau_max, b));
        return -1;
    }
    if (chk(c, "g", p->g, "m/s^2", 1, msg, len)) return -1;
    Ms = tp_vehicle_M_s(p);
    if (Ms <= 0.0) {
        snprintf(msg, len, "VehicleParams.m_total = %s kg leaves no sprung mass (M_s = %.6g kg <= 0) after "
                 "4 (m_arm + m_w) + 2 m_r; raise m_total or lower the unsprung masses", tp_repr(p->m_total, b), Ms);
        return -1;
    }
    tp_static_wheel_loads(p, loads);
    for (k = 0; k < 3; ++k) {
        double F = loads[k];
        if (F <= 0.0) {
            triple_repr(p->x_axles, t);
            snprintf(msg, len, "VehicleParams: the static %s wheel load would be %.6g N (<= 0) with x_axles=%s; move "
                     "the axles or the unsprung masses", axis_names[k], F, t);
            return -1;
        }
        if (F / p->tyre.k_t >= p->tyre.R0) {
            snprintf(msg, len, "VehicleParams: static %s tyre deflection %.4g m >= TyreParams.R0 = %s m; increase "
                     "TyreParams.k_t", axis_names[k], F / p->tyre.k_t, tp_repr(p->tyre.R0, b));
            return -1;
        }
    }
    return 0;
}

int tp_design_vehicle(const TpVehicleParams *p, TpVehicleDesign *d, char *msg, size_t len)
{
    const TpArm *arm = &p->arm;
    double ca, sa;
    int k;
    tp_static_wheel_loads(p, d->wheel_loads);
    if (tp_design_corner(arm, &p->strut, d->wheel_loads[0], p->g, -1.0, 0.0, &d->strut_front, msg, len) != 0)
        return -1;
    if (tp_design_corner(arm, &p->strut, d->wheel_loads[1], p->g, -1.0, 0.0, &d->strut_mid, msg, len) != 0)
        return -1;
    for (k = 0; k < 3; ++k) d->z_wheel0[k] = p->tyre.R0 - d->wheel_loads[k] / p->tyre.k_t - p->h_cg;
    ca = cos(arm->a0);
    sa = sin(arm->a0);
    for (k = 0; k < 2; ++k) {
        d->pivots[k][0] = p->x_axles[k] + arm->L_a * ca;
        d->pivots[k][1] = d->z_wheel0[k] + arm->L_a * sa;
    }
    d->rear_preload = d->wheel_loads[2] - p->rear.m_r * p->g;
    tp_arm_geometry(arm, &d->geometry);
    return 0;
}
