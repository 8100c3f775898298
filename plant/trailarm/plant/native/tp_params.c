/* C port of plant/params.py: defaults, validation (same order and texts), derived quantities. */
#include "tp_params.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *tp_repr(double v, char *buf)
{
    /* Python's repr: the shortest digits that round-trip, fixed notation for 1e-4 <= |v| < 1e16, else d.ddde+XX */
    char tmp[40], digits[20];
    int prec, e = 0, nd = 0, i;
    const char *p;
    if (isnan(v)) return strcpy(buf, "nan");
    if (isinf(v)) return strcpy(buf, v > 0 ? "inf" : "-inf");
    if (v == 0.0) return strcpy(buf, signbit(v) ? "-0.0" : "0.0");
    for (prec = 1; prec <= 17; ++prec) {
        snprintf(tmp, sizeof(tmp), "%.*e", prec - 1, v);
        if (strtod(tmp, NULL) == v) break;
    }
    for (p = tmp; *p && *p != 'e'; ++p)
        if (*p >= '0' && *p <= '9') digits[nd++] = *p;
    digits[nd] = 0;
    while (nd > 1 && digits[nd - 1] == '0') digits[--nd] = 0;
    e = atoi(p + 1);
    i = 0;
    if (v < 0) buf[i++] = '-';
    if (e >= -4 && e < 16) {
        int k;
        if (e >= 0) {
            for (k = 0; k <= e; ++k) buf[i++] = k < nd ? digits[k] : '0';
            buf[i++] = '.';
            if (nd > e + 1)
                for (k = e + 1; k < nd; ++k) buf[i++] = digits[k];
            else
                buf[i++] = '0';
        } else {
            buf[i++] = '0';
            buf[i++] = '.';
            for (k = 0; k < -e - 1; ++k) buf[i++] = '0';
            for (k = 0; k < nd; ++k) buf[i++] = digits[k];
        }
        buf[i] = 0;
    } else {
        buf[i++] = digits[0];
        if (nd > 1) {
            buf[i++] = '.';
            memcpy(buf + i, digits + 1, (size_t)(nd - 1));
            i += nd - 1;
        }
        snprintf(buf + i, 16, "e%c%02d", e < 0 ? '-' : '+', e < 0 ? -e : e);
    }
    return buf;
}

static int finite_(const char *cls, const char *name, double v, const char *unit, char *msg, size_t len)
{
    char r[32];
    if (isfinite(v)) return 0;
    (void)unit; /* trailarm.validate.finite: a non-finite number (a non-number cannot reach C) */
    snprintf(msg, len, "%s.%s must be finite (got %s)", cls, name, tp_repr(v, r));
    return -1;
}

static int positive_(const char *cls, const char *name, double v, const char *unit, char *msg, size_t len)
{
    char r[32];
    if (finite_(cls, name, v, unit, msg, len)) return -1;
    if (v <= 0.0) {
        snprintf(msg, len, "%s.%s must be > 0%s%s (got %s)", cls, name, unit[0] ? " " : "", unit, tp_repr(v, r));
        return -1;
    }
    return 0;
}

static int nonneg_(const char *cls, const char *name, double v, const char *unit, char *msg, size_t len)
{
    char r[32];
    if (finite_(cls, name, v, unit, msg, len)) return -1;
    if (v < 0.0) {
        snprintf(msg, len, "%s.%s must be >= 0%s%s (got %s)", cls, name, unit[0] ? " " : "", unit, tp_repr(v, r));
        return -1;
    }
    return 0;
}

void tp_arm_default(TpArm *a)
{
    memset(a, 0, sizeof(*a));
    a->L_a = 0.60;
    a->r_arm = 0.30;
    a->m_arm = 120.0;
    a->I_arm_cg = 3.6;
    a->m_w = 300.0;
    a->lever_l_d = 0.20;
    a->lever_bend = 0.715585;
    a->a0 = 0.45;
    a->strut_beta0 = 1.308997;
    a->strut_l0 = 0.55;
    a->a_stop_lo = 0.18;
    a->a_stop_hi = 0.88;
    a->k_stop = 5.0e5;
    a->c_stop = 5.0e3;
    a->custom_mount = 0;
}

void tp_strut_default(TpStrut *s)
{
    memset(s, 0, sizeof(*s));
    s->A_p = 1.9635e-3;
    s->n_poly = 1.35;
    s->p_atm = 1.0e5;
    s->k_w_target = 125.0e3;
    s->c1 = 2.0e3;
    s->c2_bump = 1.5e4;
    s->c2_reb = 3.5e4;
    s->design_mode = 1;
    s->V_min_frac = 0.05;
}

void tp_tyre_default(TpTyre *t)
{
    t->R0 = 0.62;
    t->k_t = 7.0e5;
    t->c_t = 1.0e3;
}

void tp_quarter_car_params_default(TpQuarterCarParams *p)
{
    memset(p, 0, sizeof(*p));
    p->M_q = 2260.0;
    tp_arm_default(&p->arm);
    tp_strut_default(&p->strut);
    tp_tyre_default(&p->tyre);
    p->tau_max = INFINITY;
    p->g = 9.81;
}

void tp_arm_mount_D(const TpArm *a, double *xi, double *eta)
{
    if (!a->custom_mount) {
        *xi = a->L_a + a->lever_l_d * cos(a->lever_bend);
        *eta = a->lever_l_d * sin(a->lever_bend);
    } else {
        *xi = a->xi_D;
        *eta = a->eta_D;
    }
}

void tp_arm_mount_U(const TpArm *a, double *x, double *z)
{
    double xi, eta, ca = cos(a->a0), sa = sin(a->a0);
    tp_arm_mount_D(a, &xi, &eta);
    *x = (-xi * ca - eta * sa) + a->strut_l0 * cos(a->strut_beta0);
    *z = (-xi * sa + eta * ca) + a->strut_l0 * sin(a->strut_beta0);
}

double tp_arm_first_moment(const TpArm *a) { return a->m_arm * a->r_arm + a->m_w * a->L_a; }

double tp_arm_inertia_pivot(const TpArm *a)
{
    return (a->I_arm_cg + a->m_arm * pow(a->r_arm, 2.0)) + a->m_w * pow(a->L_a, 2.0);
}

double tp_qc_total_mass(const TpQuarterCarParams *p) { return (p->M_q + p->arm.m_arm) + p->arm.m_w; }
double tp_qc_wheel_load(const TpQuarterCarParams *p) { return tp_qc_total_mass(p) * p->g; }

int tp_arm_validate(const TpArm *a, char *msg, size_t len)
{
    const char *c = "ArmParams";
    char r1[32], r2[32];
    double xi, eta, xu, zu, A, B, a_star, lmin, half_pi = 0.5 * TP_PI;
    double cands[6];
    int nc = 0, k, i;
    if (positive_(c, "L_a", a->L_a, "m", msg, len) || nonneg_(c, "r_arm", a->r_arm, "m", msg, len) ||
        positive_(c, "m_arm", a->m_arm, "kg", msg, len) || nonneg_(c, "I_arm_cg", a->I_arm_cg, "kg m^2", msg, len) ||
        positive_(c, "m_w", a->m_w, "kg", msg, len) || nonneg_(c, "lever_l_d", a->lever_l_d, "m", msg, len) ||
        finite_(c, "lever_bend", a->lever_bend, "rad", msg, len) || finite_(c, "a0", a->a0, "rad", msg, len) ||
        finite_(c, "strut_beta0", a->strut_beta0, "rad", msg, len) ||
        positive_(c, "strut_l0", a->strut_l0, "m", msg, len) ||
        finite_(c, "a_stop_lo", a->a_stop_lo, "rad", msg, len) ||
        finite_(c, "a_stop_hi", a->a_stop_hi, "rad", msg, len) ||
        nonneg_(c, "k_stop", a->k_stop, "N m/rad", msg, len) ||
        nonneg_(c, "c_stop", a->c_stop, "N m s/rad", msg, len))
        return -1;
    if (a->custom_mount &&
        (finite_(c, "xi_D", a->xi_D, "m", msg, len) || finite_(c, "eta_D", a->eta_D, "m", msg, len)))
        return -1;
    if (!(-half_pi < a->a_stop_lo && a->a_stop_lo < a->a_stop_hi && a->a_stop_hi < half_pi)) {
        snprintf(msg, len, "ArmParams.a_stop_lo < ArmParams.a_stop_hi required, both inside (-pi/2, pi/2) so the tyre "
                 "has a lever (got a_stop_lo=%s, a_stop_hi=%s); correct the stop angles", tp_repr(a->a_stop_lo, r1),
                 tp_repr(a->a_stop_hi, r2));
        return -1;
    }
    if (!(a->a_stop_lo <= a->a0 && a->a0 <= a->a_stop_hi)) {
        snprintf(msg, len, "ArmParams.a0 must lie within the stops [%s, ", tp_repr(a->a_stop_lo, r1));
        {
            size_t n = strlen(msg);
            char r3[32];
            snprintf(msg + n, len - n, "%s] rad (got %s)", tp_repr(a->a_stop_hi, r2), tp_repr(a->a0, r3));
        }
        return -1;
    }
    tp_arm_mount_D(a, &xi, &eta);
    tp_arm_mount_U(a, &xu, &zu);
    A = eta * zu - xi * xu;
    B = -(eta * xu + xi * zu);
    a_star = atan2(B, A);
    cands[nc++] = a->a_stop_lo;
    cands[nc++] = a->a_stop_hi;
    cands[nc++] = a->a0;
    for (k = -1; k <= 1; ++k) {
        double ak = a_star + (2.0 * TP_PI) * (double)k;
        if (a->a_stop_lo < ak && ak < a->a_stop_hi) cands[nc++] = ak;
    }
    lmin = INFINITY;
    for (i = 0; i < nc; ++i) {
        double ai = cands[i];
        double xd = -xi * cos(ai) - eta * sin(ai);
        double zd = -xi * sin(ai) + eta * cos(ai);
        double l = hypot(xd - xu, zd - zu);
        if (l < lmin) lmin = l;
    }
    if (lmin < 1.0e-3) {
        snprintf(msg, len, "ArmParams geometry is impossible: the strut length falls to %.3g m within the stop range "
                 "[%s, ", lmin, tp_repr(a->a_stop_lo, r1));
        {
            size_t n = strlen(msg);
            snprintf(msg + n, len - n, "%s] rad; change strut_l0/strut_beta0 (hull mount) or xi_D/eta_D",
                     tp_repr(a->a_stop_hi, r2));
        }
        return -1;
    }
    return 0;
}

int tp_strut_validate(const TpStrut *s, char *msg, size_t len)
{
    const char *c = "StrutParams";
    char r[32], r2[32];
    if (positive_(c, "A_p", s->A_p, "m^2", msg, len) || finite_(c, "n_poly", s->n_poly, "", msg, len)) return -1;
    if (s->n_poly < 1.0) {
        snprintf(msg, len, "StrutParams.n_poly must be >= 1 (1 isothermal ... 1.4 adiabatic N2) (got %s)",
                 tp_repr(s->n_poly, r));
        return -1;
    }
    if (nonneg_(c, "p_atm", s->p_atm, "Pa", msg, len) || positive_(c, "k_w_target", s->k_w_target, "N/m", msg, len) ||
        nonneg_(c, "c1", s->c1, "N s/m", msg, len) || nonneg_(c, "c2_bump", s->c2_bump, "N s^2/m^2", msg, len) ||
        nonneg_(c, "c2_reb", s->c2_reb, "N s^2/m^2", msg, len) || finite_(c, "V_min_frac", s->V_min_frac, "", msg, len))
        return -1;
    if (!(0.0 < s->V_min_frac && s->V_min_frac < 1.0)) {
        snprintf(msg, len, "StrutParams.V_min_frac must be in (0, 1) (got %s)", tp_repr(s->V_min_frac, r));
        return -1;
    }
    if (!s->design_mode) {
        if (positive_(c, "V_s", s->V_s, "m^3", msg, len) || finite_(c, "p_s", s->p_s, "Pa", msg, len)) return -1;
        if (s->p_s <= s->p_atm) {
            snprintf(msg, len, "StrutParams.p_s must exceed p_atm = %s Pa for a supporting strut (got %s)",
                     tp_repr(s->p_atm, r), tp_repr(s->p_s, r2));
            return -1;
        }
    }
    return 0;
}

int tp_tyre_validate(const TpTyre *t, char *msg, size_t len)
{
    const char *c = "TyreParams";
    return (positive_(c, "R0", t->R0, "m", msg, len) || positive_(c, "k_t", t->k_t, "N/m", msg, len) ||
            nonneg_(c, "c_t", t->c_t, "N s/m", msg, len)) ? -1 : 0;
}

int tp_quarter_car_params_validate(const TpQuarterCarParams *p, char *msg, size_t len)
{
    const char *c = "QuarterCarParams";
    char r[32];
    double delta0;
    if (tp_arm_validate(&p->arm, msg, len) || tp_strut_validate(&p->strut, msg, len) ||
        tp_tyre_validate(&p->tyre, msg, len))
        return -1;
    if (positive_(c, "M_q", p->M_q, "kg", msg, len)) return -1;
    if (isnan(p->tau_max)) { /* trailarm.validate.positive_or_inf */
        snprintf(msg, len, "QuarterCarParams.tau_max must be a number > 0 or inf N m (got nan)");
        return -1;
    }
    if (p->tau_max <= 0.0) {
        snprintf(msg, len, "QuarterCarParams.tau_max must be > 0 N m (inf allowed; got %s)", tp_repr(p->tau_max, r));
        return -1;
    }
    if (positive_(c, "g", p->g, "m/s^2", msg, len)) return -1;
    delta0 = tp_qc_total_mass(p) * p->g / p->tyre.k_t;
    if (delta0 >= p->tyre.R0) {
        snprintf(msg, len, "QuarterCarParams: static tyre deflection %.3g m >= TyreParams.R0 = %s m; increase "
                 "TyreParams.k_t or reduce M_q", delta0, tp_repr(p->tyre.R0, r));
        return -1;
    }
    return 0;
}

int tp_strut_design_validate(const TpStrutDesign *s, char *msg, size_t len)
{
    const char *c = "StrutDesign";
    char r[32];
    if (positive_(c, "A_p", s->A_p, "m^2", msg, len) || finite_(c, "n_poly", s->n_poly, "", msg, len)) return -1;
    if (s->n_poly < 1.0) {
        snprintf(msg, len, "StrutDesign.n_poly must be >= 1 (got %s)", tp_repr(s->n_poly, r));
        return -1;
    }
    if (nonneg_(c, "p_atm", s->p_atm, "Pa", msg, len) || positive_(c, "p_s", s->p_s, "Pa", msg, len) ||
        positive_(c, "V_s", s->V_s, "m^3", msg, len) || positive_(c, "l_s", s->l_s, "m", msg, len) ||
        nonneg_(c, "c1", s->c1, "N s/m", msg, len) || nonneg_(c, "c2_bump", s->c2_bump, "N s^2/m^2", msg, len) ||
        nonneg_(c, "c2_reb", s->c2_reb, "N s^2/m^2", msg, len) || finite_(c, "V_min_frac", s->V_min_frac, "", msg, len))
        return -1;
    if (!(0.0 < s->V_min_frac && s->V_min_frac < 1.0)) {
        snprintf(msg, len, "StrutDesign.V_min_frac must be in (0, 1) (got %s)", tp_repr(s->V_min_frac, r));
        return -1;
    }
    return 0;
}
