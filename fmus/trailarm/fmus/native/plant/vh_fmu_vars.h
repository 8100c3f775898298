/* Variables of VehicleNative.fmu: the value references, names, types, causalities and start values of Vehicle.fmu
 * (the pythonfmu face, fmus/faces/vehicle.py). fmus/native_plant_build.py checks this table against the
 * modelDescription.xml of Vehicle.fmu and copies that modelDescription (units, descriptions, structure), so the two
 * FMUs are interchangeable in an SSP. The outputs are contiguous, in the order of plant/vehicle.py OUTPUT_NAMES
 * (= tp_vehicle.h TP_VEHICLE_OUTPUTS). Format: X(value reference, name, type, causality, start). */
#ifndef VH_FMU_VARS_H
#define VH_FMU_VARS_H

#define VH_FMU_VARIABLES(X) \
    X(0, m_total, Real, parameter, 16000.0) \
    X(1, I_yy, Real, parameter, 60000.0) \
    X(2, I_xx, Real, parameter, 20000.0) \
    X(3, h_cg, Real, parameter, 1.25) \
    X(4, half_track, Real, parameter, 1.15) \
    X(5, g, Real, parameter, 9.81) \
    X(6, x_axle_front, Real, parameter, 2.2) \
    X(7, x_axle_middle, Real, parameter, -0.4) \
    X(8, x_axle_rear, Real, parameter, -1.8) \
    X(9, driver_seat_x, Real, parameter, 2.55) \
    X(10, driver_seat_y, Real, parameter, 0.55) \
    X(11, driver_seat_z, Real, parameter, 0.3) \
    X(12, crew_seat_x, Real, parameter, -1.6) \
    X(13, crew_seat_y, Real, parameter, -0.55) \
    X(14, crew_seat_z, Real, parameter, 0.2) \
    X(15, L_a, Real, parameter, 0.6) \
    X(16, r_arm, Real, parameter, 0.3) \
    X(17, m_arm, Real, parameter, 120.0) \
    X(18, I_arm_cg, Real, parameter, 3.6) \
    X(19, m_w, Real, parameter, 300.0) \
    X(20, lever_l_d, Real, parameter, 0.2) \
    X(21, lever_bend, Real, parameter, 0.715585) \
    X(22, a0, Real, parameter, 0.45) \
    X(23, strut_beta0, Real, parameter, 1.308997) \
    X(24, strut_l0, Real, parameter, 0.55) \
    X(25, a_stop_lo, Real, parameter, 0.18) \
    X(26, a_stop_hi, Real, parameter, 0.88) \
    X(27, k_stop, Real, parameter, 500000.0) \
    X(28, c_stop, Real, parameter, 5000.0) \
    X(29, A_p, Real, parameter, 0.0019635) \
    X(30, n_poly, Real, parameter, 1.35) \
    X(31, p_atm, Real, parameter, 100000.0) \
    X(32, k_w_target, Real, parameter, 125000.0) \
    X(33, c1, Real, parameter, 2000.0) \
    X(34, c2_bump, Real, parameter, 15000.0) \
    X(35, c2_reb, Real, parameter, 35000.0) \
    X(36, V_min_frac, Real, parameter, 0.05) \
    X(37, R0, Real, parameter, 0.62) \
    X(38, k_t, Real, parameter, 700000.0) \
    X(39, c_t, Real, parameter, 1000.0) \
    X(40, m_r, Real, parameter, 380.0) \
    X(41, k_r, Real, parameter, 125000.0) \
    X(42, c_r_bump, Real, parameter, 6000.0) \
    X(43, c_r_reb, Real, parameter, 14000.0) \
    X(44, s_lo, Real, parameter, -0.14) \
    X(45, s_hi, Real, parameter, 0.17) \
    X(46, k_rstop, Real, parameter, 2000000.0) \
    X(47, tau_max, Real, parameter, 1e+30) \
    X(48, n_sub, Integer, parameter, 1) \
    X(49, road_kind, String, parameter, "bump") \
    X(50, road_mode, String, parameter, "time") \
    X(51, road_h, Real, parameter, 0.04) \
    X(52, road_speed, Real, parameter, 6.944444444444445) \
    X(53, road_t0, Real, parameter, 0.0) \
    X(54, road_sides, String, parameter, "both") \
    X(55, road_class, String, parameter, "C") \
    X(56, road_seed, Integer, parameter, 0) \
    X(57, road_lateral, String, parameter, "identical") \
    X(58, env_acc_max, Real, parameter, 29.41995) \
    X(59, env_disp_max, Real, parameter, 0.5) \
    X(60, env_stop_time, Real, parameter, 0.5) \
    X(61, acc_bias, Real, parameter, 0.0) \
    X(62, acc_noise_rms, Real, parameter, 0.0) \
    X(63, sensor_seed, Integer, parameter, 0) \
    X(64, angle_resolution, Real, parameter, 0.0) \
    X(65, actuator_lag, Real, parameter, 0.0) \
    X(66, actuator_rate_max, Real, parameter, 1e+30) \
    X(67, actuator_delay, Real, parameter, 0.0) \
    X(68, payload_mass, Real, parameter, 0.0) \
    X(69, payload_x, Real, parameter, 0.0) \
    X(70, gas_precharge_scale, Real, parameter, 1.0) \
    X(71, damping_scale, Real, parameter, 1.0) \
    X(72, tyre_stiffness_scale, Real, parameter, 1.0) \
    X(73, road_grade, Real, parameter, 0.0) \
    X(74, tau_FL, Real, input, 0.0) \
    X(75, tau_FR, Real, input, 0.0) \
    X(76, tau_ML, Real, input, 0.0) \
    X(77, tau_MR, Real, input, 0.0) \
    X(78, a_FL, Real, output, 0.0) \
    X(79, a_FR, Real, output, 0.0) \
    X(80, a_ML, Real, output, 0.0) \
    X(81, a_MR, Real, output, 0.0) \
    X(82, adot_FL, Real, output, 0.0) \
    X(83, adot_FR, Real, output, 0.0) \
    X(84, adot_ML, Real, output, 0.0) \
    X(85, adot_MR, Real, output, 0.0) \
    X(86, acc_driver, Real, output, 0.0) \
    X(87, acc_driver_full, Real, output, 0.0) \
    X(88, acc_hull_mid, Real, output, 0.0) \
    X(89, acc_heave, Real, output, 0.0) \
    X(90, acc_crew, Real, output, 0.0) \
    X(91, acc_pitch, Real, output, 0.0) \
    X(92, acc_roll, Real, output, 0.0) \
    X(93, heave, Real, output, 0.0) \
    X(94, pitch, Real, output, 0.0) \
    X(95, roll, Real, output, 0.0) \
    X(96, defl_FL, Real, output, 0.0) \
    X(97, defl_FR, Real, output, 0.0) \
    X(98, defl_ML, Real, output, 0.0) \
    X(99, defl_MR, Real, output, 0.0) \
    X(100, defl_RL, Real, output, 0.0) \
    X(101, defl_RR, Real, output, 0.0) \
    X(102, tyre_FL, Real, output, 0.0) \
    X(103, tyre_FR, Real, output, 0.0) \
    X(104, tyre_ML, Real, output, 0.0) \
    X(105, tyre_MR, Real, output, 0.0) \
    X(106, tyre_RL, Real, output, 0.0) \
    X(107, tyre_RR, Real, output, 0.0) \
    X(108, contact_FL, Real, output, 0.0) \
    X(109, contact_FR, Real, output, 0.0) \
    X(110, contact_ML, Real, output, 0.0) \
    X(111, contact_MR, Real, output, 0.0) \
    X(112, contact_RL, Real, output, 0.0) \
    X(113, contact_RR, Real, output, 0.0) \
    X(114, p_FL, Real, output, 0.0) \
    X(115, p_FR, Real, output, 0.0) \
    X(116, p_ML, Real, output, 0.0) \
    X(117, p_MR, Real, output, 0.0) \
    X(118, stroke_FL, Real, output, 0.0) \
    X(119, stroke_FR, Real, output, 0.0) \
    X(120, stroke_ML, Real, output, 0.0) \
    X(121, stroke_MR, Real, output, 0.0) \
    X(122, tau_app_FL, Real, output, 0.0) \
    X(123, tau_app_FR, Real, output, 0.0) \
    X(124, tau_app_ML, Real, output, 0.0) \
    X(125, tau_app_MR, Real, output, 0.0) \
    X(126, power_FL, Real, output, 0.0) \
    X(127, power_FR, Real, output, 0.0) \
    X(128, power_ML, Real, output, 0.0) \
    X(129, power_MR, Real, output, 0.0) \
    X(130, road_FL, Real, output, 0.0) \
    X(131, road_FR, Real, output, 0.0) \
    X(132, road_ML, Real, output, 0.0) \
    X(133, road_MR, Real, output, 0.0) \
    X(134, road_RL, Real, output, 0.0) \
    X(135, road_RR, Real, output, 0.0) \
    X(136, driver_z, Real, output, 0.0) \
    X(137, crew_z, Real, output, 0.0) \
    X(138, vel_body_FL, Real, output, 0.0) \
    X(139, vel_body_FR, Real, output, 0.0) \
    X(140, vel_body_ML, Real, output, 0.0) \
    X(141, vel_body_MR, Real, output, 0.0) \
    X(142, a_meas_FL, Real, output, 0.0) \
    X(143, a_meas_FR, Real, output, 0.0) \
    X(144, a_meas_ML, Real, output, 0.0) \
    X(145, a_meas_MR, Real, output, 0.0) \
    X(146, acc_meas_driver, Real, output, 0.0) \
    X(147, acc_meas_hull_mid, Real, output, 0.0)

#define VH_FMU_NVARS 148
#define VH_FMU_FIRST_OUTPUT 78

#define VH_VR_ENUM(vr, name, type, causality, start) VR_##name = vr,
enum { VH_FMU_VARIABLES(VH_VR_ENUM) VR_COUNT_ };
#undef VH_VR_ENUM

#endif
