/* Times fopid_controller_step_n on a configuration read from a file (used by `make bench`).
 * Usage: bench_controller CFG.bin N_JOINTS N_STEPS */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "controller_api.h"

static double cfg[12 * FOPID_CTRL_CFG_SIZE], state[12 * FOPID_CTRL_STATE_SIZE];

int main(int argc, char **argv)
{
    FILE *f;
    int n = argc > 2 ? atoi(argv[2]) : 3, j;
    long steps = argc > 3 ? atol(argv[3]) : 100000L, k;
    double r[12], y[12], u[12], acc = 0.0, t;
    struct timespec a, b;
    if (argc < 2 || n < 1 || n > 12 || !(f = fopen(argv[1], "rb"))) return 2;
    if (fread(cfg, sizeof(double), (size_t)n * FOPID_CTRL_CFG_SIZE, f) != (size_t)n * FOPID_CTRL_CFG_SIZE) return 2;
    fclose(f);
    for (j = 0; j < n; ++j) {
        r[j] = 0.5;
        y[j] = 0.0;
    }
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < steps; ++k) {
        y[0] = 1e-6 * (double)(k % 1000);
        if (fopid_controller_step_n(cfg, r, y, 1e-3 * (double)k, n, state, u)) return 3;
        acc += u[0];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    t = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
    printf("%.3f %.17g\n", t / (double)steps, acc);
    return 0;
}
