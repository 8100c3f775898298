/* One adaptive-LQ trailing-arm channel: C counterpart of controller/channel.py (AlqChannel), model orders
 * n <= ALQ_N_MAX, 0 <= m <= n - 1 (error-system order N = n + 1 <= ALQ_NMAX; fixed-size arrays).
 *
 * The struct holds every constant and state by value (no pointers, no allocation, no global state), so a channel
 * can be copied with memcpy (FMU state save/restore) and any number of channels can live in one process. */
#ifndef ALQ_CHANNEL_H
#define ALQ_CHANNEL_H

#include "alq_estimator.h"
#include "alq_lq.h"
#include "alq_observer.h"
#include "alq_params.h"
#include "alq_reference.h"
#include "alq_ride.h"
#include "alq_supervisor.h"

#include <stddef.h>

typedef struct AlqChannel {
    AlqParams params;
    /* constants */
    int n, m, nb, nst;   /* model orders, m + 1, N = n + 1 */
    double u_scale, theta0[ALQ_THETA_MAX], a_star[ALQ_NMAX], q1, dt, y_op, u_op, tau_lim;
    int switching, skyhook, anchored, governor;
    double compliance; /* static compliance b0/a0 of theta0 [rad/(N m)] (anchored form) */
    AlqEstimator est;
    AlqObserverBank bank;
    AlqReference ref;
    AlqAnchoredReference aref; /* used if anchored */
    AlqLqScheduler lq;
    double lq_initial_k[ALQ_NMAX], lq_initial_p[ALQ_NMAX * ALQ_NMAX];
    /* state */
    double b_hat[ALQ_NMAX], k_o[ALQ_NMAX], w, y_prev, r_prev, tau_prev;
    double tau_cmd, tau_unsat, reference, estimation_error;
    long long step_index;
    /* issue 18: rate-aware command (window +-rate_d around the applied torque) and the fail-soft supervisor */
    int rate, sup_on;
    double rate_d, u_base;
    AlqSupervisor sup; /* used if sup_on */
    /* issue 18: the band-limited ride path (alq_ride.c): alone in mode ride, else added to the servo's command */
    int ride_on, ride_only, verify; /* verify: the ride path is the supervisor's fallback, not added */
    AlqRide ride; /* used if ride_on */
} AlqChannel;

enum { ALQ_OK = 0, ALQ_ERR_PARAMS = -1, ALQ_ERR_INPUT = -2 };

/* AlqChannel(params) followed by reset(r_init). Returns ALQ_OK, or ALQ_ERR_PARAMS with a message in msg. */
int alq_channel_init(AlqChannel *c, const AlqParams *p, char *msg, size_t len);

/* reset(arm_angle, reference); reference NaN = r_init. Returns ALQ_OK or ALQ_ERR_INPUT (non-finite arm angle or
 * infinite reference) with a message. */
int alq_channel_reset(AlqChannel *c, double arm_angle, double reference, char *msg, size_t len);

/* step(arm_angle, acc_vertical, tau_applied, reference, body_velocity, arm_rate): tau_applied NaN = the channel's
 * own saturated command; reference NaN = the channel's reference (eq (4) or anchored); body_velocity and arm_rate
 * are read in mode skyhook only. On ALQ_ERR_INPUT (NaN/inf arm angle or acceleration, inf tau_applied or reference,
 * in mode skyhook NaN/inf body_velocity or arm_rate) the channel is unchanged and msg names the input. */
int alq_channel_step(AlqChannel *c, double arm_angle, double acc_vertical, double tau_applied, double reference,
                     double body_velocity, double arm_rate, char *msg, size_t len);

/* Read-outs in SI units, like AlqChannel.theta_hat (m + 1 + n entries) / lq_gain (N entries). */
void alq_channel_theta_hat(const AlqChannel *c, double *out);
void alq_channel_lq_gain(const AlqChannel *c, double *out);

#endif
