/* Variables of AlqControllerNative.fmu: the value references, names and types of AlqController.fmu (the
 * pythonfmu face, fmus/slaves/AlqController.py). fmus/native_build.py checks this table against the
 * modelDescription.xml of AlqController.fmu and copies that modelDescription (units, descriptions, start values), so
 * the two FMUs are interchangeable in an SSP. Format: X(value reference, name, type, causality). */
#ifndef ALQ_FMU_VARS_H
#define ALQ_FMU_VARS_H

#define ALQ_FMU_VARIABLES(X)                                                                                         \
    X(0, mode, String, parameter)                                                                                    \
    X(1, reference_form, String, parameter)                                                                          \
    X(2, gain_update, String, parameter)                                                                             \
    X(3, r_min, Real, parameter)                                                                                     \
    X(4, r_max, Real, parameter)                                                                                     \
    X(5, r_init, Real, parameter)                                                                                    \
    X(6, k_ref, Real, parameter)                                                                                     \
    X(7, acc_scale, Real, parameter)                                                                                 \
    X(8, lpf_cutoff, Real, parameter)                                                                                \
    X(9, hf_cutoff, Real, parameter)                                                                                 \
    X(10, tau0, Real, parameter)                                                                                     \
    X(11, lq_weight, Real, parameter)                                                                                \
    X(12, q1, Real, parameter)                                                                                       \
    X(13, observer_pole, Real, parameter)                                                                            \
    X(14, filter_pole, Real, parameter)                                                                              \
    X(15, gamma, Real, parameter)                                                                                    \
    X(16, alpha_n, Real, parameter)                                                                                  \
    X(17, b0_min_frac, Real, parameter)                                                                              \
    X(18, box_frac, Real, parameter)                                                                                 \
    X(19, sigma0, Real, parameter)                                                                                   \
    X(20, sigma_m0, Real, parameter)                                                                                 \
    X(21, dead_zone, Real, parameter)                                                                                \
    X(22, stability_margin, Real, parameter)                                                                         \
    X(23, ref_change_tol, Real, parameter)                                                                           \
    X(24, velocity_gain, Real, parameter)                                                                            \
    X(25, velocity_cutoff, Real, parameter)                                                                          \
    X(26, headroom, Real, parameter)                                                                                 \
    X(27, skyhook_c, Real, parameter)                                                                                \
    X(28, arm_length, Real, parameter)                                                                               \
    X(29, strut_lever, Real, parameter)                                                                              \
    X(30, strut_c1, Real, parameter)                                                                                 \
    X(31, strut_c2_bump, Real, parameter)                                                                            \
    X(32, strut_c2_reb, Real, parameter)                                                                             \
    X(33, theta0_b0, Real, parameter)                                                                                \
    X(34, theta0_a1, Real, parameter)                                                                                \
    X(35, theta0_a0, Real, parameter)                                                                                \
    X(36, anchor_cutoff, Real, parameter)                                                                            \
    X(37, torque_scale, Real, parameter)                                                                             \
    X(38, tau_max, Real, parameter)                                                                                  \
    X(39, gain_update_steps, Integer, parameter)                                                                     \
    X(40, foh, Boolean, parameter)                                                                                   \
    X(41, use_measured_torque, Boolean, parameter)                                                                   \
    X(42, arm_angle, Real, input)                                                                                    \
    X(43, acc_vertical, Real, input)                                                                                 \
    X(44, tau_applied, Real, input)                                                                                  \
    X(45, body_velocity, Real, input)                                                                                \
    X(46, arm_rate, Real, input)                                                                                     \
    X(47, tau_cmd, Real, output)                                                                                     \
    X(48, reference, Real, output)                                                                                   \
    X(49, theta_hat_b0, Real, output)                                                                                \
    X(50, theta_hat_a1, Real, output)                                                                                \
    X(51, theta_hat_a0, Real, output)                                                                                \
    X(52, lq_gain_1, Real, output)                                                                                   \
    X(53, lq_gain_2, Real, output)                                                                                   \
    X(54, lq_gain_3, Real, output)                                                                                   \
    X(55, estimation_error, Real, output)                                                                            \
    X(56, model_n, Integer, parameter)                                                                               \
    X(57, model_m, Integer, parameter)                                                                               \
    X(58, theta0_b1, Real, parameter)                                                                                \
    X(59, theta0_b2, Real, parameter)                                                                                \
    X(60, theta0_b3, Real, parameter)                                                                                \
    X(61, theta0_a2, Real, parameter)                                                                                \
    X(62, theta0_a3, Real, parameter)                                                                                \
    X(63, theta_hat_b1, Real, output)                                                                                \
    X(64, theta_hat_b2, Real, output)                                                                                \
    X(65, theta_hat_b3, Real, output)                                                                                \
    X(66, theta_hat_a2, Real, output)                                                                                \
    X(67, theta_hat_a3, Real, output)                                                                                \
    X(68, lq_gain_4, Real, output)                                                                                   \
    X(69, lq_gain_5, Real, output)                                                                                   \
    X(70, tau_rate_max, Real, parameter)                                                                             \
    X(71, supervisor_power, Real, parameter)                                                                         \
    X(72, supervisor_tracking, Real, parameter)                                                                      \
    X(73, supervisor_duty, Real, parameter)                                                                          \
    X(74, supervisor_window, Real, parameter)                                                                        \
    X(75, supervisor_release, Real, parameter)                                                                       \
    X(76, supervisor_fade, Real, parameter)                                                                          \
    X(77, supervisor_hold, Real, parameter)                                                                          \
    X(78, supervisor_backoff, Real, parameter)                                                                       \
    X(79, supervisor, Boolean, parameter)                                                                            \
    X(80, supervisor_dissipative, Boolean, parameter)                                                                \
    X(81, supervisor_active, Real, output)                                                                           \
    X(82, supervisor_trips, Real, output)                                                                            \
    X(83, ride_gain, Real, parameter)                                                                                \
    X(84, ride_cutoff, Real, parameter)                                                                              \
    X(85, ride_cancel, Real, parameter)                                                                              \
    X(86, supervisor_verify, Real, parameter)                                                                        \
    X(87, supervisor_verify_floor, Real, parameter)                                                                  \
    X(88, supervisor_verify_time, Real, parameter)

#define ALQ_FMU_NVARS 89

#define ALQ_VR_ENUM(vr, name, type, causality) VR_##name = vr,
enum { ALQ_FMU_VARIABLES(ALQ_VR_ENUM) VR_COUNT_ };
#undef ALQ_VR_ENUM

/* Declared ranges R(name, value array, min, max) of the ranged parameters, inclusive: the min/max of
 * modelDescription.xml (declared by fmus/slaves/AlqController.py; fmus/native_build.py checks this table against
 * it). A value outside is refused at fmi2ExitInitializationMode, naming the parameter and the range. */
#define ALQ_FMU_RANGES(R)                                                                                            \
    R(anchor_cutoff, real, 0.0, HUGE_VAL)                                                                            \
    R(torque_scale, real, 0.0, HUGE_VAL)                                                                             \
    R(tau_max, real, 0.0, HUGE_VAL)                                                                                  \
    R(gain_update_steps, integer, 1, 2147483647)                                                                     \
    R(model_n, integer, 1, 4)                                                                                        \
    R(model_m, integer, 0, 3)                                                                                        \
    R(ride_gain, real, 0.0, HUGE_VAL)                                                                                \
    R(ride_cutoff, real, 0.0, HUGE_VAL)                                                                              \
    R(ride_cancel, real, 0.0, 1.0)

/* "no limit" stand-in of fmus/layer.py (UNLIMITED): tau_max values >= this mean an ideal actuator */
#define ALQ_FMU_UNLIMITED 1e30
/* the controller's sample time and the communication step unit [s] */
#define ALQ_FMU_DT 1e-3

#endif
