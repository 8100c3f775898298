/* Variables of AlqControllerNative.fmu: the value references, names and types of AlqController.fmu (the
 * pythonfmu face, fmus/slaves/AlqController.py). fmus/native_build.py checks this table against the
 * modelDescription.xml of AlqController.fmu and copies that modelDescription (units, descriptions, start values), so
 * the two FMUs are interchangeable in an SSP. Format: X(value reference, name, type, causality). */
#ifndef ALQ_FMU_VARS_H
#define ALQ_FMU_VARS_H

#define ALQ_FMU_VARIABLES(X)                                                                                         \
    X(0, mode, String, parameter)                                                                                    \
    X(1, gain_update, String, parameter)                                                                             \
    X(2, r_min, Real, parameter)                                                                                     \
    X(3, r_max, Real, parameter)                                                                                     \
    X(4, r_init, Real, parameter)                                                                                    \
    X(5, k_ref, Real, parameter)                                                                                     \
    X(6, acc_scale, Real, parameter)                                                                                 \
    X(7, lpf_cutoff, Real, parameter)                                                                                \
    X(8, hf_cutoff, Real, parameter)                                                                                 \
    X(9, tau0, Real, parameter)                                                                                      \
    X(10, lq_weight, Real, parameter)                                                                                \
    X(11, q1, Real, parameter)                                                                                       \
    X(12, observer_pole, Real, parameter)                                                                            \
    X(13, filter_pole, Real, parameter)                                                                              \
    X(14, gamma, Real, parameter)                                                                                    \
    X(15, alpha_n, Real, parameter)                                                                                  \
    X(16, b0_min_frac, Real, parameter)                                                                              \
    X(17, box_frac, Real, parameter)                                                                                 \
    X(18, sigma0, Real, parameter)                                                                                   \
    X(19, sigma_m0, Real, parameter)                                                                                 \
    X(20, dead_zone, Real, parameter)                                                                                \
    X(21, stability_margin, Real, parameter)                                                                         \
    X(22, ref_change_tol, Real, parameter)                                                                           \
    X(23, theta0_b0, Real, parameter)                                                                                \
    X(24, theta0_a1, Real, parameter)                                                                                \
    X(25, theta0_a0, Real, parameter)                                                                                \
    X(26, torque_scale, Real, parameter)                                                                             \
    X(27, tau_max, Real, parameter)                                                                                  \
    X(28, gain_update_steps, Integer, parameter)                                                                     \
    X(29, foh, Boolean, parameter)                                                                                   \
    X(30, use_measured_torque, Boolean, parameter)                                                                   \
    X(31, arm_angle, Real, input)                                                                                    \
    X(32, acc_vertical, Real, input)                                                                                 \
    X(33, tau_applied, Real, input)                                                                                  \
    X(34, tau_cmd, Real, output)                                                                                     \
    X(35, reference, Real, output)                                                                                   \
    X(36, theta_hat_b0, Real, output)                                                                                \
    X(37, theta_hat_a1, Real, output)                                                                                \
    X(38, theta_hat_a0, Real, output)                                                                                \
    X(39, lq_gain_1, Real, output)                                                                                   \
    X(40, lq_gain_2, Real, output)                                                                                   \
    X(41, lq_gain_3, Real, output)                                                                                   \
    X(42, estimation_error, Real, output)

#define ALQ_FMU_NVARS 43

#define ALQ_VR_ENUM(vr, name, type, causality) VR_##name = vr,
enum { ALQ_FMU_VARIABLES(ALQ_VR_ENUM) VR_COUNT_ };
#undef ALQ_VR_ENUM

/* "no limit" stand-in of fmus/layer.py (UNLIMITED): tau_max values >= this mean an ideal actuator */
#define ALQ_FMU_UNLIMITED 1e30
/* the controller's sample time and the communication step unit [s] */
#define ALQ_FMU_DT 1e-3

#endif
