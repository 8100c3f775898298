/* A plain C host for the all-native quarter car (tests/test_native_fmu.py, the Wine test): no Python, no FMI library.
 *
 * Loads QuarterCarNative and AlqControllerNative (dlopen, or LoadLibrary when built with MinGW-w64), builds N systems
 * of one plant and one ALQ channel wired as ssp/quarter_car/SystemStructure.ssd (plant.arm_angle_meas ->
 * controller.arm_angle, acc_body_meas -> acc_vertical, tau_applied -> tau_applied; controller.tau_cmd ->
 * plant.tau_cmd), sets the parameters the SSP binds (host_common.h), initializes like the project's master and runs
 * Gauss-Seidel at 1 ms, controller first. Writes controller.tau_cmd and plant.acc_body of system 0 per step (hex),
 * checks that every system computed the same bits, frees everything and exits 0.
 *
 * usage: qc_host QC.so QC_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt  <8 value references:
 *   arm_angle_meas, acc_body_meas, tau_applied, tau_cmd (plant); arm_angle, acc_vertical, tau_applied, tau_cmd
 *   (controller); then acc_body (plant)> */
#include "host_common.h"

enum { NC = 2 }; /* controller, plant */
static const char *const COMP[NC] = {"controller", "plant"};

int main(int argc, char **argv)
{
    Api qc, ctrl;
    Callbacks cb = {logger, calloc, free, NULL, NULL};
    fmi2ValueReference w[9];
    Param *params;
    int np = 0, steps, nsys, s, c, n, i;
    fmi2Component (*inst)[NC];
    double *rec, *tau;
    if (argc != 9 + 9) {
        fprintf(stderr, "usage: %s QC.so QC_GUID CTRL.so CTRL_GUID params.txt STEPS NSYS out.txt <9 vrs>\n", argv[0]);
        return 2;
    }
    load(&qc, argv[1]);
    load(&ctrl, argv[3]);
    steps = atoi(argv[6]);
    nsys = atoi(argv[7]);
    for (i = 0; i < 9; ++i) w[i] = (fmi2ValueReference)strtoul(argv[9 + i], NULL, 10);
    params = read_params(argv[5], COMP, NC, &np);
    inst = calloc((size_t)nsys, sizeof *inst);
    rec = calloc((size_t)nsys * (size_t)steps * 2, sizeof(double));
    tau = calloc((size_t)nsys, sizeof *tau);
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 1 ? &qc : &ctrl;
            inst[s][c] = make_instance(a, COMP[c], s, c, argv[c == 1 ? 2 : 4], &cb, params, np);
            if (!inst[s][c]) return 1;
        }
    for (n = -2; n < steps; ++n) { /* n = -2: initialization sweep, -1: after exitInitializationMode */
        for (s = 0; s < nsys; ++s) {
            fmi2Component *I = inst[s];
            double vo[3];
            if (n == -2)
                for (c = 0; c < NC; ++c) CHECK((c == 1 ? &qc : &ctrl)->enter(I[c]), "enter");
            if (n == -1)
                for (c = 0; c < NC; ++c) CHECK((c == 1 ? &qc : &ctrl)->exit_(I[c]), "exitInitializationMode");
            CHECK(qc.get_real(I[1], w, 3, vo), "get plant outputs");
            CHECK(ctrl.set_real(I[0], w + 4, 3, vo), "set controller inputs");
            if (n >= 0) CHECK(ctrl.do_step(I[0], (double)n * 1e-3, 1e-3, 1), "controller doStep");
            CHECK(ctrl.get_real(I[0], w + 7, 1, &tau[s]), "get tau_cmd");
            CHECK(qc.set_real(I[1], w + 3, 1, &tau[s]), "set plant torque");
            if (n >= 0) {
                double acc;
                CHECK(qc.do_step(I[1], (double)n * 1e-3, 1e-3, 1), "plant doStep");
                CHECK(qc.get_real(I[1], w + 8, 1, &acc), "get acc_body");
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2] = tau[s];
                rec[((size_t)s * (size_t)steps + (size_t)n) * 2 + 1] = acc;
            }
        }
    }
    if (check_and_write(rec, nsys, steps, argv[8]) != 0) return 1;
    for (s = 0; s < nsys; ++s)
        for (c = 0; c < NC; ++c) {
            Api *a = c == 1 ? &qc : &ctrl;
            a->terminate(inst[s][c]);
            a->free_instance(inst[s][c]);
        }
    free(inst);
    free(rec);
    free(tau);
    free(params);
    lib_close(qc.lib);
    lib_close(ctrl.lib);
    printf("%d systems x %d steps ok\n", nsys, steps);
    return 0;
}
