/* Variables of QuarterCarNative.fmu: the value references, names, types, causalities and start values of
 * QuarterCar.fmu (the pythonfmu face, fmus/faces/quarter_car.py). fmus/native_plant_build.py checks this table
 * against the modelDescription.xml of QuarterCar.fmu and copies that modelDescription (units, descriptions,
 * structure), so the two FMUs are interchangeable in an SSP. Format: X(value reference, name, type, causality,
 * start). */
#ifndef QC_FMU_VARS_H
#define QC_FMU_VARS_H

#define QC_FMU_VARIABLES(X) \
    X(0, L_a, Real, parameter, 0.6) \
    X(1, r_arm, Real, parameter, 0.3) \
    X(2, m_arm, Real, parameter, 120.0) \
    X(3, I_arm_cg, Real, parameter, 3.6) \
    X(4, m_w, Real, parameter, 300.0) \
    X(5, lever_l_d, Real, parameter, 0.2) \
    X(6, lever_bend, Real, parameter, 0.715585) \
    X(7, a0, Real, parameter, 0.45) \
    X(8, strut_beta0, Real, parameter, 1.308997) \
    X(9, strut_l0, Real, parameter, 0.55) \
    X(10, a_stop_lo, Real, parameter, 0.18) \
    X(11, a_stop_hi, Real, parameter, 0.88) \
    X(12, k_stop, Real, parameter, 500000.0) \
    X(13, c_stop, Real, parameter, 5000.0) \
    X(14, A_p, Real, parameter, 0.0019635) \
    X(15, n_poly, Real, parameter, 1.35) \
    X(16, p_atm, Real, parameter, 100000.0) \
    X(17, k_w_target, Real, parameter, 125000.0) \
    X(18, c1, Real, parameter, 2000.0) \
    X(19, c2_bump, Real, parameter, 15000.0) \
    X(20, c2_reb, Real, parameter, 35000.0) \
    X(21, V_min_frac, Real, parameter, 0.05) \
    X(22, R0, Real, parameter, 0.62) \
    X(23, k_t, Real, parameter, 700000.0) \
    X(24, c_t, Real, parameter, 1000.0) \
    X(25, M_q, Real, parameter, 2260.0) \
    X(26, g, Real, parameter, 9.81) \
    X(27, p_s, Real, parameter, 0.0) \
    X(28, V_s, Real, parameter, 0.0) \
    X(29, custom_mount, Boolean, parameter, 0) \
    X(30, xi_D, Real, parameter, 0.8) \
    X(31, eta_D, Real, parameter, 0.13) \
    X(32, tau_max, Real, parameter, 1e+30) \
    X(33, start_angle, Real, parameter, 0.45) \
    X(34, n_sub, Integer, parameter, 1) \
    X(35, road_kind, String, parameter, "bump") \
    X(36, road_mode, String, parameter, "time") \
    X(37, road_h, Real, parameter, 0.04) \
    X(38, road_speed, Real, parameter, 6.944444444444445) \
    X(39, road_t0, Real, parameter, 0.0) \
    X(40, road_sides, String, parameter, "both") \
    X(41, road_class, String, parameter, "C") \
    X(42, road_seed, Integer, parameter, 0) \
    X(43, road_lateral, String, parameter, "identical") \
    X(44, env_acc_max, Real, parameter, 29.41995) \
    X(45, env_disp_max, Real, parameter, 0.5) \
    X(46, env_stop_time, Real, parameter, 0.5) \
    X(47, acc_bias, Real, parameter, 0.0) \
    X(48, acc_noise_rms, Real, parameter, 0.0) \
    X(49, sensor_seed, Integer, parameter, 0) \
    X(50, angle_resolution, Real, parameter, 0.0) \
    X(51, actuator_lag, Real, parameter, 0.0) \
    X(52, actuator_rate_max, Real, parameter, 1e+30) \
    X(53, actuator_delay, Real, parameter, 0.0) \
    X(54, payload_mass, Real, parameter, 0.0) \
    X(55, gas_precharge_scale, Real, parameter, 1.0) \
    X(56, damping_scale, Real, parameter, 1.0) \
    X(57, tyre_stiffness_scale, Real, parameter, 1.0) \
    X(58, road_grade, Real, parameter, 0.0) \
    X(59, tau_cmd, Real, input, 0.0) \
    X(60, road_z, Real, input, 0.0) \
    X(61, road_zdot, Real, input, 0.0) \
    X(62, arm_angle, Real, output, 0.0) \
    X(63, arm_rate, Real, output, 0.0) \
    X(64, acc_body, Real, output, 0.0) \
    X(65, body_z, Real, output, 0.0) \
    X(66, wheel_z, Real, output, 0.0) \
    X(67, tyre_force, Real, output, 0.0) \
    X(68, strut_pressure, Real, output, 0.0) \
    X(69, strut_length, Real, output, 0.0) \
    X(70, suspension_deflection, Real, output, 0.0) \
    X(71, tau_applied, Real, output, 0.0) \
    X(72, road_z_used, Real, output, 0.0) \
    X(73, arm_angle_meas, Real, output, 0.0) \
    X(74, acc_body_meas, Real, output, 0.0)

#define QC_FMU_NVARS 75

#define QC_VR_ENUM(vr, name, type, causality, start) VR_##name = vr,
enum { QC_FMU_VARIABLES(QC_VR_ENUM) VR_COUNT_ };
#undef QC_VR_ENUM

#endif
