/* clock.c: time and scheduling: each robot's own clock and when its next round is.
 *
 * World time is integer microseconds (uint64). Robot i's clock reads t * (1 + drift_i),
 * rounded down, reduced mod 2^32 as a free-running hardware counter would be. Its rounds are
 * period_i apart on its own clock, each interval stretched by jitter_i * u with u uniform in
 * [-1, 1) by a hash of (seed, robot, the round's time), so no generator state is kept.
 */
#include <math.h>
#include "sim_internal.h"

uint32_t ps_clock_us(const ps_world *w, uint32_t i, uint64_t t_us) {
    const double rate = 1.0 + (double)w->drift[i];
    if (rate == 1.0) return (uint32_t)t_us;
    /* rate in (0.5, 1.5) (the host checks), t below 2^53: exact enough and never negative */
    return (uint32_t)(uint64_t)floor((double)t_us * rate);
}

uint64_t ps_clock_next(const ps_world *w, uint32_t i, uint64_t t_us) {
    double own_us = floor((double)w->period[i] * 1e6 + 0.5), world_us;
    if (w->jitter[i] != 0.0f) {
        const float u = 2.0f * ps_unit(ps_hash4(w->seed, i, (uint32_t)t_us, PS_SALT_JITTER)) - 1.0f;
        own_us = floor(own_us * (1.0 + (double)w->jitter[i] * (double)u) + 0.5);
    }
    world_us = w->drift[i] != 0.0f ? floor(own_us / (1.0 + (double)w->drift[i]) + 0.5) : own_us;
    return t_us + (world_us >= 1.0 ? (uint64_t)world_us : 1u);
}

uint64_t ps_clock_phase(const ps_world *w, uint32_t i, uint64_t t_us, uint32_t salt) {
    const double period_us = (double)w->period[i] * 1e6;
    const double at = floor((double)ps_unit(ps_hash4(w->seed, i, (uint32_t)t_us, salt)) * period_us);
    return t_us + (at > 0.0 ? (uint64_t)at : 0u);
}
