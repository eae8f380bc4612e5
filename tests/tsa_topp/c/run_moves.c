/* Test harness of the exported online planner: reads "start goal" lines [m] from stdin; for each
 * move prints "move status duration blend_duration checks" (the duration fields are the last plan's
 * when the status is not OK: a failed plan leaves the struct alone), then, for a plan, one line
 * "t X Xd Xdd theta theta_dot torque tension" per 1 kHz sample from t = 0 to the first sample at or
 * after t_f (as tsa_topp.Trajectory.sample), all with 17 significant digits. */
#include <stdio.h>
#include <math.h>
#include "tsa_online.h"

int main(void)
{
    double start, goal;
    static tsa_online_plan plan;
    while (scanf("%lf %lf", &start, &goal) == 2) {
        int checks, status = tsa_online_plan_move((tsa_online_real)start, (tsa_online_real)goal, &plan, &checks), i, n;
        printf("move %d %.17g %.17g %d\n", status, (double)plan.duration, (double)plan.blend_duration, checks);
        if (status != TSA_ONLINE_OK)
            continue;
        n = (int)ceil((double)plan.duration * 1000.0 - 1e-9) + 1;
        for (i = 0; i < n; ++i) {
            tsa_online_reference r;
            double t = i / 1000.0;
            tsa_online_reference_at(&plan, (tsa_online_real)t, &r);
            printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", t, (double)r.X, (double)r.Xd,
                   (double)r.Xdd, (double)r.theta, (double)r.theta_dot, (double)r.torque, (double)r.tension);
        }
    }
    return 0;
}
