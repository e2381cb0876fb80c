/* main.c: a fixed-step driver of the generated truck (truck_model.h).
 *
 * Integrates the state-space ODE xdot = F(x, u(t), a) from rest (x = 0, the
 * static equilibrium) with the classical Runge-Kutta method (RK4), step h,
 * the road u(t) from truck_road(t) and no actuator force, and prints
 * "t p9" at every k-th step.  The road's slope jumps at the times
 * TRUCK_ROAD_KINKS; each step evaluates the road inside its own interval
 * (stage times nudged by 1e-9 h), so with h dividing those times RK4 keeps
 * its fourth order.
 *
 * Build: cc -O2 -std=c99 main.c truck_model.c -o truck_driver -lm
 * Usage: ./truck_driver [h = 0.005] [t_end = 20] [k = 1]
 * A state that is no longer finite (h too long for RK4) stops it with exit status 1.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>

#include "truck_model.h"

static casadi_int iw[TRUCK_SZ_IW];
static casadi_real w[TRUCK_SZ_W];

/* xdot = F(x, u(t), 0) */
static int rhs(double t, const double *x, double *xdot) {
    double u[TRUCK_NU], a[TRUCK_NA + 1] = {0.0};
    const casadi_real *arg[TRUCK_SZ_ARG] = {0};
    casadi_real *res[TRUCK_SZ_RES] = {0};
    arg[0] = &t;
    res[0] = u;
    if (truck_road(arg, res, iw, w, 0)) return 1;
    arg[0] = x;
    arg[1] = u;
    arg[2] = a;
    res[0] = xdot;
    return truck_rhs(arg, res, iw, w, 0);
}

/* One RK4 step from (t, x) to t + h; the road seen from inside [t, t + h]. */
static int rk4_step(double t, double h, double *x) {
    double k1[TRUCK_NX], k2[TRUCK_NX], k3[TRUCK_NX], k4[TRUCK_NX], y[TRUCK_NX];
    const double inside = 1e-9 * h;
    int i;
    if (rhs(t + inside, x, k1)) return 1;
    for (i = 0; i < TRUCK_NX; i++) y[i] = x[i] + 0.5 * h * k1[i];
    if (rhs(t + 0.5 * h, y, k2)) return 1;
    for (i = 0; i < TRUCK_NX; i++) y[i] = x[i] + 0.5 * h * k2[i];
    if (rhs(t + 0.5 * h, y, k3)) return 1;
    for (i = 0; i < TRUCK_NX; i++) y[i] = x[i] + h * k3[i];
    if (rhs(t + h - inside, y, k4)) return 1;
    for (i = 0; i < TRUCK_NX; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    return 0;
}

static double argument(int argc, char **argv, int i, double fallback, const char *name) {
    char *end;
    double value;
    if (argc <= i) return fallback;
    value = strtod(argv[i], &end);
    if (*end != '\0' || !(value > 0.0) || !isfinite(value)) {
        fprintf(stderr, "truck_driver: %s must be a finite number > 0, got '%s'\n", name, argv[i]);
        exit(2);
    }
    return value;
}

int main(int argc, char **argv) {
    const double h = argument(argc, argv, 1, 0.005, "h (step, s)");
    const double t_end = argument(argc, argv, 2, 20.0, "t_end (s)");
    const double every = argument(argc, argv, 3, 1.0, "k (print every k-th step)");
    const double kinks[] = TRUCK_ROAD_KINKS;
    const long n = lround(t_end / h), k = lround(every);
    double x[TRUCK_NX] = {0.0};
    long i;
    int j;
    if (argc > 4 || n < 1 || fabs(n * h - t_end) > 1e-9 * t_end || k < 1 || k != every) {
        fprintf(stderr, "usage: truck_driver [h] [t_end, a multiple of h] [k, an integer]\n");
        return 2;
    }
    for (i = 0; i < TRUCK_N_ROAD_KINKS; i++) {
        double steps = kinks[i] / h;
        if (kinks[i] < t_end && fabs(steps - round(steps)) > 1e-6)
            fprintf(stderr, "truck_driver: warning: the road's slope jumps at t = %g s, "
                    "inside a step of h = %g s: RK4 drops to first order there\n", kinks[i], h);
    }
    printf("# t [s]   p9 [m] (seat vertical displacement)\n");
    printf("%.17g %.17g\n", 0.0, x[TRUCK_X_P9]);
    for (i = 0; i < n; i++) {
        if (rk4_step(i * h, h, x)) {
            fprintf(stderr, "truck_driver: evaluation failed at t = %g s\n", i * h);
            return 1;
        }
        for (j = 0; j < TRUCK_NX; j++) {
            if (!isfinite(x[j])) { /* RK4 unstable at this h: no number is a result */
                fprintf(stderr, "truck_driver: the state is not finite at t = %g s: h = %g s "
                        "is too long for RK4 on this truck (its fastest mode; 0.005 s is stable)\n",
                        (i + 1) * h, h);
                return 1;
            }
        }
        if ((i + 1) % k == 0 || i + 1 == n) printf("%.17g %.17g\n", (i + 1) * h, x[TRUCK_X_P9]);
    }
    return 0;
}
