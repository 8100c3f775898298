/* Band-limited ride path: C counterpart of controller/ride.py (RidePath, issue 18).
 *
 *   v_hat = s / (s + w_v)^2 LP_hf(acc)                         body velocity, zero DC gain
 *   a_dot = LP_r((y_k - y_(k-1)) / dt)                         arm rate, band-limited
 *   tau_0 = -c v_hat L_a cos y + k_c (c1 + c2 |l_dot|) l_dot l'   l_dot = l' a_dot
 *   tau   = LP_r LP_r (tau_0)                                  2nd-order roll-off at ride_cutoff
 *
 * Every first-order stage by exact ZOH; the filters start at rest on the first sample. Same operations in the same
 * order as the Python reference; held by value (no pointers, no allocation). */
#ifndef ALQ_RIDE_H
#define ALQ_RIDE_H

typedef struct AlqRide {
    /* constants */
    double gain, cancel, arm_length, lever, c1, c2_bump, c2_reb, dt, w, e_v, e_r, alpha_hf;
    /* state */
    double stages[7]; /* [guard LP of acc, leaky integral, its LP, filtered arm rate, torque 1, torque 2, y_prev] */
    int started;      /* the filters have taken the first acceleration reading as the offset */
    double velocity;  /* last body-velocity estimate v_hat [m/s] */
    double torque;    /* last ride torque [N m] */
} AlqRide;

/* RidePath(gain, cutoff, velocity_cutoff, hf_cutoff, dt, arm_length, cancel, strut_lever, strut_c1, strut_c2_bump,
 * strut_c2_reb); hf_cutoff = inf: no guard section. Then alq_ride_reset(0). */
void alq_ride_init(AlqRide *r, double gain, double cutoff, double velocity_cutoff, double hf_cutoff, double dt,
                   double arm_length, double cancel, double strut_lever, double strut_c1, double strut_c2_bump,
                   double strut_c2_reb);
/* At rest at arm angle y0: zero rate, zero torque; the next acceleration reading is the offset. */
void alq_ride_reset(AlqRide *r, double y0);
/* One sample: arm angle y [rad], vertical acceleration acc [m/s2]; returns the ride torque [N m]. */
double alq_ride_update(AlqRide *r, double y, double acc);

#endif
