/* Timing of the core alone (no Python, no FMI): the Rosenbrock step, its parts, along the
 * paper's test trajectory.  Built and run by `python -m handsim.bench`; not part of the FMU.
 * usage: hs_bench h_seconds repetitions  -> one JSON object on stdout */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include "hs_core.h"
#include "hs_internal.h"

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static double paper_u(double t) {
    if (t <= 0.0) return 0.0;
    if (t < 0.2) return t / 0.2;
    return t <= 1.0 ? 1.0 : 0.0;
}

static int cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv) {
    if (argc < 3) { fprintf(stderr, "usage: %s h repetitions\n", argv[0]); return 2; }
    double h = atof(argv[1]);
    int reps = atoi(argv[2]);
    const hs_model *m = hs_model_get();
    hs_data *d = malloc(sizeof(hs_data));
    if (!d || hs_data_init(m, d)) return 1;
    int nx = m->nx, nm = m->nmus, n = (int)(4.0 / h + 0.5);
    double *xs = malloc(sizeof(double) * nx * (n + 1)), *xds = malloc(sizeof(double) * nx * (n + 1));
    double *x = malloc(sizeof(double) * nx), *xd = malloc(sizeof(double) * nx);
    double *u0 = malloc(sizeof(double) * nm), *u1 = malloc(sizeof(double) * nm);
    double *t_step = malloc(sizeof(double) * reps), *t_lin = malloc(sizeof(double) * reps);
    double *t_lu = malloc(sizeof(double) * reps);
    int failed = -1;
    for (int r = 0; r < reps; r++) {
        hs_passive_start(m, d, NULL, x);
        memset(xd, 0, sizeof(double) * nx);
        double t0 = now();
        for (int k = 0; k < n; k++) {
            for (int i = 0; i < nm; i++) { u0[i] = paper_u(k * h); u1[i] = paper_u((k + 1) * h); }
            if (r == 0) { memcpy(xs + (size_t)k * nx, x, sizeof(double) * nx); memcpy(xds + (size_t)k * nx, xd, sizeof(double) * nx); }
            if (hs_step(m, d, x, xd, u0, u1, h)) { failed = k; break; }
        }
        t_step[r] = (now() - t0) / n;
        if (failed >= 0) break;
        /* the residual with every Jacobian block, at the same states */
        t0 = now();
        for (int k = 0; k < n; k++) hs_linearize(m, d, xs + (size_t)k * nx, xds + (size_t)k * nx);
        t_lin[r] = (now() - t0) / n;
        /* the dense nq x nq solve the step ends with, on the step's own matrix */
        double K[HS_MAX_DOF * HS_MAX_DOF], b[HS_MAX_DOF];
        int piv[HS_MAX_DOF], nq = m->nq, nlu = 2000;
        hs_step(m, d, xs + (size_t)(n / 2) * nx, xds + (size_t)(n / 2) * nx, u0, u1, h);
        t0 = now();
        for (int k = 0; k < nlu; k++) {
            for (int j = 0; j < nq * nq; j++) K[j] = (j % (nq + 1) == 0 ? 10.0 : 0.0) + d->M[j] * 1e3;
            for (int j = 0; j < nq; j++) b[j] = 1.0;
            hs_lu_solve(nq, K, piv, b);
        }
        t_lu[r] = (now() - t0) / nlu;
    }
    if (failed >= 0) { printf("{\"error\": \"step %d failed at h=%g\"}\n", failed, h); return 1; }
    qsort(t_step, reps, sizeof(double), cmp);
    qsort(t_lin, reps, sizeof(double), cmp);
    qsort(t_lu, reps, sizeof(double), cmp);
    printf("{\"model\": \"%s\", \"h\": %g, \"steps\": %d, \"repetitions\": %d, "
           "\"step_us\": %.4f, \"step_us_min\": %.4f, \"step_us_max\": %.4f, "
           "\"linearize_us\": %.4f, \"linear_solve_us\": %.4f}\n",
           m->name, h, n, reps, 1e6 * t_step[reps / 2], 1e6 * t_step[0], 1e6 * t_step[reps - 1],
           1e6 * t_lin[reps / 2], 1e6 * t_lu[reps / 2]);
    return 0;
}
