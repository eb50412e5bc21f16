/* Times an exported plant's forward dynamics in a plain C loop (`make bench`, export section).
 * Built with -DNJ=<joints> against the export folder of `fopid export plant [--bake-params] --prefix bench_`. */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "bench_plant.h"

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 1000000L, k;
    double q[NJ], qd[NJ], u[NJ], qdd[NJ];
    double acc = 0.0, t;
    struct timespec a, b;
    int j;
    for (j = 0; j < NJ; ++j) {
        q[j] = 0.1 * (j + 1);
        qd[j] = 0.2 - 0.05 * j;
        u[j] = 1.0;
    }
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; ++k) {
        q[0] = 1e-7 * (double)k; /* vary the input so the call cannot be hoisted */
        bench_plant_forward_dynamics(q, qd, u, qdd);
        acc += qdd[0] + qdd[NJ - 1];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    t = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
    printf("%.3f %.17g\n", t / (double)n, acc);
    return 0;
}
