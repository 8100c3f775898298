/* Force elements of a trailing-arm corner (C port of plant/elements.py, plant-spec §2.2). */
#ifndef TP_ELEMENTS_H
#define TP_ELEMENTS_H

#include "tp_params.h"

/* gas spring at strut length l: F_gas, p, V; -1 (StrutVolumeError text in msg) if V < V_min_frac V_s or NaN */
int tp_gas_state(double length, const TpStrutDesign *sd, double *F_gas, double *p, double *V, char *msg, size_t len);
double tp_stop_torque(double a, double a_rate, double a_lo, double a_hi, double k_stop, double c_stop);
/* sat(tau_cmd, +-tau_max); the caller refuses NaN */
double tp_saturate(double tau_cmd, double tau_max);

#endif
