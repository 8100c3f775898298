/* C port of plant/elements.py (the functions the models use, same operation order). */
#include "tp_elements.h"

#include <math.h>
#include <stdio.h>

int tp_gas_state(double length, const TpStrutDesign *sd, double *F_gas, double *p, double *V, char *msg, size_t len)
{
    char r1[32], r2[32];
    double v = sd->V_s + sd->A_p * (length - sd->l_s);
    if (!(v >= sd->V_min_frac * sd->V_s)) {
        if (msg)
            snprintf(msg, len, "StrutVolumeError: strut gas volume %s m^3 at strut length %s m is below the guard "
                     "V_min_frac*V_s = %.4g m^3 (StrutDesign.V_min_frac); the strut is bottoming out",
                     tp_repr(v, r1), tp_repr(length, r2), sd->V_min_frac * sd->V_s);
        return -1;
    }
    *p = sd->p_s * pow(sd->V_s / v, sd->n_poly);
    *F_gas = (*p - sd->p_atm) * sd->A_p;
    *V = v;
    return 0;
}

double tp_stop_torque(double a, double a_rate, double a_lo, double a_hi, double k_stop, double c_stop)
{
    if (a < a_lo) return k_stop * (a_lo - a) - (a_rate < 0.0 ? c_stop * a_rate : 0.0);
    if (a > a_hi) return -k_stop * (a - a_hi) - (a_rate > 0.0 ? c_stop * a_rate : 0.0);
    return 0.0;
}

double tp_saturate(double tau_cmd, double tau_max)
{
    if (tau_cmd > tau_max) return tau_max;
    if (tau_cmd < -tau_max) return -tau_max;
    return tau_cmd;
}
