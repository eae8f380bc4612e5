/* Timing harness of the exported online planner (benchmarks/bench_export_c.py): reads a repeat count,
 * then "start goal" lines [m]; per move prints "status plan_ns sample_ns", the medians over the
 * repeats of one tsa_online_plan_move call and of one tsa_online_reference_at call (averaged over
 * the plan's 1 kHz samples). POSIX clock_gettime(CLOCK_MONOTONIC). */
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "tsa_online.h"

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec * 1e9 + ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* the per-check cost: the time of a plan is fixed + checks x per-check; the harness reports both
 * parts by least squares over the moves (bench_export_c.py) */
int main(void)
{
    static tsa_online_plan plan;
    double start, goal, plan_t[101], sample_t[101], sink = 0.0;
    int repeats, r;
    if (scanf("%d", &repeats) != 1 || repeats < 1 || repeats > 101)
        return 2;
    while (scanf("%lf %lf", &start, &goal) == 2) {
        int status = 0, n, i;
        for (r = 0; r < repeats; ++r) {
            double t0 = now_ns();
            status = tsa_online_plan_move((tsa_online_real)start, (tsa_online_real)goal, &plan, NULL);
            plan_t[r] = now_ns() - t0;
        }
        qsort(plan_t, repeats, sizeof(double), cmp);
        if (status != TSA_ONLINE_OK) {
            printf("%d %.1f nan 0\n", status, plan_t[repeats / 2]);
            continue;
        }
        n = (int)((double)plan.duration * 1000.0) + 1;
        for (r = 0; r < repeats; ++r) {
            double t0 = now_ns();
            for (i = 0; i < n; ++i) {
                tsa_online_reference ref;
                tsa_online_reference_at(&plan, (tsa_online_real)(i / 1000.0), &ref);
                sink += (double)ref.torque;
            }
            sample_t[r] = (now_ns() - t0) / n;
        }
        qsort(sample_t, repeats, sizeof(double), cmp);
        printf("%d %.1f %.2f %d\n", status, plan_t[repeats / 2], sample_t[repeats / 2], plan.evaluations);
    }
    return sink == 12345.678 ? 1 : 0;   /* keeps the samples from being optimized away */
}
