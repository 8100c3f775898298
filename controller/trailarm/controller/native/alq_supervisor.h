/* Fail-soft supervisor of one ALQ channel: C counterpart of controller/supervisor.py (issue 18 item 4).
 *
 * Detectors (first-order means over supervisor_window of band-limited signals of the interval just ended): arm-port
 * power BP_4-20(u) BP_4-20(adot) [W], torque tracking error BP_5-50(c - u) [N m] (mean square), saturation duty.
 * A trip fades the ALQ command to the fallback (0, or the torque opposing the arm rate) in supervisor_fade; after
 * supervisor_hold and once every detector is below supervisor_release x its threshold it fades back. Same
 * operations in the same order as the Python reference. */
#ifndef ALQ_SUPERVISOR_H
#define ALQ_SUPERVISOR_H

#include "alq_params.h"

typedef struct AlqSupervisor {
    /* constants */
    double ap_lo, ap_hi, at_lo, at_hi, aw;
    double p_on, e_on, d_on, p_off, e_off, d_off;
    double fstep, tau0, hold0, backoff;
    int dissipative;
    int verify;                 /* verify, then engage (supervisor_verify finite) */
    double rho, floor_, verify_hold; /* read-back tolerance, floor [N m], first engagement [samples] */
    /* state */
    double st[6]; /* LP_lo(u), BP(u), LP_lo(adot), BP(adot), LP_lo(e), BP(e) */
    double power, tracking_ms, duty, weight, request, hold; /* hold: current hold [samples] */
    int active;
    long long trips, held;
    double cmd_pp; /* the command before the last one (verify) */
} AlqSupervisor;

/* Constants from the parameters (validated by alq_params_check), then alq_supervisor_reset. */
void alq_supervisor_init(AlqSupervisor *s, const AlqParams *p);

/* Engaged (verify: at the fallback), detectors at rest. */
void alq_supervisor_reset(AlqSupervisor *s);

/* Supervisor.step: update with the interval just ended (cmd_prev = the channel's clipped command, u_prev = the
 * applied torque, rate = the arm rate over it) and return the request for the next interval from the ALQ
 * command tau (before the torque clip); fallback: the ride-path torque (verify mode; ignored otherwise). */
double alq_supervisor_step(AlqSupervisor *s, double tau, double cmd_prev, double u_prev, double rate,
                           double fallback);

#endif
