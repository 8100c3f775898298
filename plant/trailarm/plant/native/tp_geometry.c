/* C port of plant/geometry.py (ArmGeometry.strut, static_strut_moment, design_corner). */
#include "tp_geometry.h"

#include "tp_elements.h"

#include <math.h>
#include <stdio.h>

void tp_arm_geometry(const TpArm *arm, TpArmGeometry *geo)
{
    geo->L_a = arm->L_a;
    geo->r_arm = arm->r_arm;
    tp_arm_mount_D(arm, &geo->xi_D, &geo->eta_D);
    tp_arm_mount_U(arm, &geo->x_U, &geo->z_U);
}

void tp_geometry_strut(const TpArmGeometry *geo, double a, double *ln, double *l1, double *l2)
{
    double ca = cos(a), sa = sin(a), xi = geo->xi_D, eta = geo->eta_D;
    double xd = -xi * ca - eta * sa;
    double zd = -xi * sa + eta * ca;
    double rx = xd - geo->x_U;
    double rz = zd - geo->z_U;
    double l = sqrt(rx * rx + rz * rz);
    double d1 = (-rx * zd + rz * xd) / l;
    *ln = l;
    *l1 = d1;
    if (l2) *l2 = ((((xd * xd + zd * zd) - rx * xd) - rz * zd) - d1 * d1) / l;
}

int tp_static_strut_moment(const TpArmGeometry *geo, const TpStrutDesign *sd, double a, double wheel_load,
                           double first_moment, double g, double *out, char *msg, size_t len)
{
    double ln, l1, F_gas, p, V;
    tp_geometry_strut(geo, a, &ln, &l1, NULL);
    if (tp_gas_state(ln, sd, &F_gas, &p, &V, msg, len) != 0) return -1;
    *out = (first_moment * g - wheel_load * geo->L_a) * cos(a) + F_gas * l1;
    return 0;
}

int tp_design_corner(const TpArm *arm, const TpStrut *strut, double wheel_load, double g, double first_moment,
                     double tau0, TpStrutDesign *d, char *msg, size_t len)
{
    char r[32];
    TpArmGeometry geo;
    double S, a0 = arm->a0, ln0, l1, l2, p_s, V_s;
    int k, n = 64;
    if (!(isfinite(wheel_load) && wheel_load > 0.0)) {
        snprintf(msg, len, "design_corner: wheel_load_N must be a finite load > 0 N (got %s)", tp_repr(wheel_load, r));
        return -1;
    }
    tp_arm_geometry(arm, &geo);
    S = (first_moment >= 0.0) ? first_moment : tp_arm_first_moment(arm);
    tp_geometry_strut(&geo, a0, &ln0, &l1, &l2);
    if (!strut->design_mode) {
        p_s = strut->p_s;
        V_s = strut->V_s;
    } else {
        double LC = arm->L_a * cos(a0), F_s0, k_gas;
        if (l1 <= 1.0e-6) {
            snprintf(msg, len, "ArmParams geometry: strut lever l'(a0) = %.4g m/rad must be > 0 (the strut must extend "
                     "when the wheel drops); move the hull mount (strut_beta0/strut_l0) or the lower mount "
                     "(xi_D/eta_D)", l1);
            return -1;
        }
        F_s0 = ((wheel_load * arm->L_a - S * g) * cos(a0) - tau0) / l1;
        if (F_s0 <= 0.0) {
            snprintf(msg, len, "design_corner: the static strut force at a0 = %s rad would be %.4g N (<= 0); check "
                     "wheel_load_N, the masses or tau0", tp_repr(a0, r), F_s0);
            return -1;
        }
        p_s = F_s0 / strut->A_p + strut->p_atm;
        k_gas = (strut->k_w_target * LC * LC + F_s0 * l2) / (l1 * l1);
        if (k_gas <= 0.0) {
            snprintf(msg, len, "StrutParams.k_w_target = %s N/m is too low for this geometry (gas stiffness would be "
                     "%.4g N/m <= 0); raise k_w_target", tp_repr(strut->k_w_target, r), k_gas);
            return -1;
        }
        V_s = strut->n_poly * p_s * pow(strut->A_p, 2.0) / k_gas;
    }
    d->A_p = strut->A_p;
    d->n_poly = strut->n_poly;
    d->p_atm = strut->p_atm;
    d->p_s = p_s;
    d->V_s = V_s;
    d->l_s = ln0;
    d->c1 = strut->c1;
    d->c2_bump = strut->c2_bump;
    d->c2_reb = strut->c2_reb;
    d->V_min_frac = strut->V_min_frac;
    if (tp_strut_design_validate(d, msg, len) != 0) return -1;
    for (k = 0; k <= n; ++k) {
        double a = arm->a_stop_lo + (arm->a_stop_hi - arm->a_stop_lo) * (double)k / (double)n;
        double ln, dl1, V;
        tp_geometry_strut(&geo, a, &ln, &dl1, NULL);
        V = d->V_s + d->A_p * (ln - d->l_s);
        if (V < 2.0 * d->V_min_frac * d->V_s) {
            snprintf(msg, len, "strut gas volume falls to %.4g m^3 (< 2*V_min_frac*V_s) at a = %.4f rad inside the "
                     "stop range; the strut would bottom out before the bump stop: enlarge the gas volume (lower "
                     "StrutParams.k_w_target or raise StrutParams.V_s) or raise ArmParams.a_stop_lo", V, a);
            return -1;
        }
    }
    return 0;
}
