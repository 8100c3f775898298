/* Variables of the master-test FMUs (issue 20), one X-macro table per model: the single source of the C wrapper and of
 * the modelDescription.xml written by fmus/testsys_build.py.
 *   X(value reference, name, causality, start, unit, description)
 * Every variable is a Real; parameters are fixed, inputs/outputs continuous. */
#ifndef TS_VARS_H
#define TS_VARS_H

/* TsMass: one body on a wall spring, with a coupling spring-damper to a body whose motion is an input.
 *   m a = -k x - d v - kc (x - x_in) - dc (v - v_in) + F_in
 *   F   =  kc (x - x_in) + dc (v - v_in)     (the coupling force that acts on the body at x_in, + along x) */
#define TS_MASS_VARIABLES(X)                                                                                          \
    X(0, m, parameter, 1.0, "kg", "mass of the body")                                                                 \
    X(1, k, parameter, 0.0, "N/m", "stiffness of the spring from the body to the wall")                               \
    X(2, d, parameter, 0.0, "N.s/m", "damping of the damper from the body to the wall")                               \
    X(3, kc, parameter, 0.0, "N/m", "stiffness of the coupling spring to the body at x_in")                           \
    X(4, dc, parameter, 0.0, "N.s/m", "damping of the coupling damper to the body at x_in")                           \
    X(5, x0, parameter, 0.0, "m", "initial displacement")                                                             \
    X(6, v0, parameter, 0.0, "m/s", "initial velocity")                                                               \
    X(7, h_int, parameter, 1e-4, "s", "largest internal RK4 step (a communication step is split into equal steps)")   \
    X(8, x_in, input, 0.0, "m", "displacement of the body at the other end of the coupling spring")                   \
    X(9, v_in, input, 0.0, "m/s", "velocity of the body at the other end of the coupling spring")                     \
    X(10, F_in, input, 0.0, "N", "external force on the body")                                                        \
    X(11, x, output, 0.0, "m", "displacement of the body")                                                            \
    X(12, v, output, 0.0, "m/s", "velocity of the body")                                                              \
    X(13, F, output, 0.0, "N", "coupling force kc (x - x_in) + dc (v - v_in) on the body at x_in")

#define TS_MASS_NVARS 14
#define TS_MASS_FIRST_INPUT 8
#define TS_MASS_FIRST_OUTPUT 11

/* TsLoopGain: a static element with direct feedthrough, y = a u + b sin(omega t + phase) + c. */
#define TS_LOOP_VARIABLES(X)                                                                                          \
    X(0, a, parameter, 0.5, "1", "gain from u to y")                                                                  \
    X(1, b, parameter, 1.0, "1", "amplitude of the sine source")                                                      \
    X(2, omega, parameter, 1.0, "rad/s", "angular frequency of the sine source")                                      \
    X(3, phase, parameter, 0.0, "rad", "phase of the sine source")                                                    \
    X(4, c, parameter, 0.0, "1", "offset of y")                                                                       \
    X(5, u, input, 0.0, "1", "input")                                                                                 \
    X(6, y, output, 0.0, "1", "output a u + b sin(omega t + phase) + c")

#define TS_LOOP_NVARS 7
#define TS_LOOP_FIRST_INPUT 5
#define TS_LOOP_FIRST_OUTPUT 6

#endif
