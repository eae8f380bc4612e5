/* Harness of the emulated Cortex-M7 image (tsa_topp.online.firmware): one static plan, planned and
 * sampled by the emulator through these two functions (float arguments in s0, s1). */
#include "tsa_online.h"

int m7_plan(tsa_online_real start, tsa_online_real goal);
void m7_sample(tsa_online_real t);

tsa_online_plan m7_plan_buf;
tsa_online_reference m7_ref;
int m7_checks;

int m7_plan(tsa_online_real start, tsa_online_real goal)
{
    return tsa_online_plan_move(start, goal, &m7_plan_buf, &m7_checks);
}

void m7_sample(tsa_online_real t)
{
    tsa_online_reference_at(&m7_plan_buf, t, &m7_ref);
}
