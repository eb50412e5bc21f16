/* Times a model's generated forward dynamics in a plain C loop (used by `make bench`).
 * Built with -DMODEL_HEADER='"<model>_api.h"' -DFD=fopid_<model>_forward_dynamics -DNJ=<n> -DNP=<params>;
 * with -DFD_NO_PARAMS for a forward dynamics without a parameter input (an exported, baked plant). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include MODEL_HEADER

int main(int argc, char **argv)
{
    long n = argc > 1 ? atol(argv[1]) : 1000000L, k;
    double p[NP], q[NJ], qd[NJ], u[NJ], qdd[NJ];
    double acc = 0.0, t;
    struct timespec a, b;
    int j;
    for (j = 0; j < NP; ++j) p[j] = argc > 2 + j ? atof(argv[2 + j]) : 0.0;
    (void)p;
    for (j = 0; j < NJ; ++j) {
        q[j] = 0.1 * (j + 1);
        qd[j] = 0.2 - 0.05 * j;
        u[j] = 1.0;
    }
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (k = 0; k < n; ++k) {
        q[0] = 1e-7 * (double)k; /* vary the input so the call cannot be hoisted */
#ifdef FD_NO_PARAMS
        FD(q, qd, u, qdd);
#else
        FD(q, qd, u, p, qdd);
#endif
        acc += qdd[0] + qdd[NJ - 1];
    }
    clock_gettime(CLOCK_MONOTONIC, &b);
    t = (double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec);
    printf("%.3f %.17g\n", t / (double)n, acc);
    return 0;
}
