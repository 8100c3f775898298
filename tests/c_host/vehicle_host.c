/* A plain C host for the all-native vehicle (tests/test_native_vehicle.py): no Python, no FMI library.
 *
 * Loads VehicleNative and AlqControllerNative with dlopen (LoadLibrary when built with MinGW-w64: the win64 DLLs
 * under Wine, tests/test_native_fmu.py), builds N systems of one vehicle and four ALQ channels
 * (ctrl_FL, ctrl_FR, ctrl_ML, ctrl_MR) wired as ssp/vehicle/SystemStructure.ssd, sets the parameters the SSP binds
 * (a text file "component kind vr value", reals in C99 hex), initializes like the project's master
 * (setupExperiment, parameters, enterInitializationMode, propagate, exitInitializationMode controllers then vehicle,
 * propagate) and runs Gauss-Seidel at 1 ms, controllers first. Writes ctrl_FL.tau_cmd and vehicle.acc_driver of
 * system 0 per step (hex) and checks that every system computed the same bits; frees everything and exits 0.
 *
 * usage: vehicle_host VEH.so VEH_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt  <29 value references:
 *   a_meas x4, acc_meas_driver, acc_meas_hull_mid, tau_app x4, vel_body x4, adot x4, tau_in x4 (vehicle);
 *   arm_angle, acc_vertical, tau_applied, body_velocity, arm_rate, tau_cmd (controller); acc_driver (vehicle)> */
#include "host_common.h"

enum { NC = 5 }; /* ctrl_FL, ctrl_FR, ctrl_ML, ctrl_MR, vehicle */
static const char *const COMP[NC] = {"ctrl_FL", "ctrl_FR", "ctrl_ML", "ctrl_MR", "vehicle"};

int main(int argc, char **argv)
{
    Api veh, ctrl;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference w[29];
    Param *params;
    int np = 0, steps, nsys, s, c, n, i;
    fmi2Component (*inst)[NC];
    double *rec, (*tau)[4];
    if (argc != 9 + 29) {
        fprintf(stderr, "usage: %s VEH.so VEH_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt <29 vrs>\n",
                argv[0]);
        return 2;
    }
    load(&veh, argv[1]);
    load(&ctrl, argv[3]);
    steps = atoi(argv[6]);
    nsys = atoi(argv[7]);
    for (i = 0; i < 29; ++i) w[i] = (fmi2ValueReference)strtoul(argv[9 + i], NULL, 10);
    params = read_params(argv[5], COMP, NC, &np);
    inst = calloc((size_t)nsys, sizeof *inst);
    rec = calloc((size_t)nsys * (size_t)steps * 2, sizeof(double));
    tau = calloc((size_t)nsys, sizeof *tau);
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 4 ? &veh : &ctrl;
            inst[s][c] = make_instance(a, COMP[c], s, c, argv[c == 4 ? 2 : 4], &cb, params, np);
            if (!inst[s][c]) return 1;
        }
    for (n = -2; n < steps; ++n) { /* n = -2: initialization sweep, -1: after exitInitializationMode */
        for (s = 0; s < nsys; ++s) {
            fmi2Component *I = inst[s];
            double vo[18];
            if (n == -2)
                for (c = 0; c < NC; ++c) CHECK((c == 4 ? &veh : &ctrl)->enter(I[c]), "enter");
            if (n == -1)
                for (c = 0; c < NC; ++c) CHECK((c == 4 ? &veh : &ctrl)->exit_(I[c]), "exitInitializationMode");
            CHECK(veh.get_real(I[4], w, 18, vo), "get vehicle outputs"); /* the first 18 vrs: vehicle outputs */
            for (c = 0; c < 4; ++c) {
                double in[5];
                in[0] = vo[c];
                in[1] = vo[c < 2 ? 4 : 5];
                in[2] = vo[6 + c];
                in[3] = vo[10 + c];
                in[4] = vo[14 + c];
                CHECK(ctrl.set_real(I[c], w + 22, 5, in), "set controller inputs");
                if (n >= 0) CHECK(ctrl.do_step(I[c], (double)n * 1e-3, 1e-3, 1), "controller doStep");
                CHECK(ctrl.get_real(I[c], w + 27, 1, &tau[s][c]), "get tau_cmd");
            }
            CHECK(veh.set_real(I[4], w + 18, 4, tau[s]), "set vehicle torques");
            if (n >= 0) {
                double acc;
                CHECK(veh.do_step(I[4], (double)n * 1e-3, 1e-3, 1), "vehicle doStep");
                CHECK(veh.get_real(I[4], w + 28, 1, &acc), "get acc_driver");
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2] = tau[s][0];
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2 + 1] = acc;
            }
        }
    }
    if (check_and_write(rec, nsys, steps, argv[8]) != 0) return 1;
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 4 ? &veh : &ctrl;
            a->terminate(inst[s][c]);
            a->free_instance(inst[s][c]);
        }
    free(inst);
    free(rec);
    free(tau);
    free(params);
    lib_close(veh.lib);
    lib_close(ctrl.lib);
    printf("%d systems x %d steps ok\n", nsys, steps);
    return 0;
}
