/* sim_internal.h: what the simulator's C files share and Python does not see.
 *
 * One concept per file: world.c the tick and its phases, clock.c time and scheduling, radio.c
 * history rings and neighbour tables, motion.c movement, walls, obstacles and lights,
 * sim_hal.c the ps_hal over the arrays, neighbours.c the grid, pool.c the threads.
 */
#ifndef PS_SIM_INTERNAL_H
#define PS_SIM_INTERNAL_H

#include <math.h>
#include <stddef.h>
#include "ps_hash.h"
#include "world.h"

/* The per-robot context the VM hands back to every HAL call. */
typedef struct ps_sim_ctx {
    ps_world *w;
    ps_worker *wk;
    uint32_t id;
    uint64_t t_us;      /* world time of this round */
} ps_sim_ctx;

extern const ps_hal ps_sim_hal;

/* hashing: every random decision of the world is a hash of the seed and what it is about, so
 * it does not depend on the order robots run in */
static inline uint32_t ps_hash4(uint32_t a, uint32_t b, uint32_t c, uint32_t d) {
    uint32_t h = ps_hash32(a + 0x9e3779b9u);
    h = ps_hash32(h ^ (b + 0x85ebca6bu));
    h = ps_hash32(h ^ (c + 0xc2b2ae35u));
    return ps_hash32(h ^ (d + 0x27d4eb2fu));
}

/* uniform in [0, 1) with 24 bits */
static inline float ps_unit(uint32_t h) {
    return (float)(h >> 8) * (1.0f / 16777216.0f);
}

/* what each hash is about (the d of ps_hash4) */
#define PS_SALT_JITTER 0x4a170001u
#define PS_SALT_LOSS 0x1055u
#define PS_SALT_NOISE_A 0x4015e0a1u
#define PS_SALT_NOISE_B 0x4015e0b2u
#define PS_SALT_NOISE_H1 0x4015e0c3u
#define PS_SALT_NOISE_H2 0x4015e0d4u
#define PS_SALT_REBOOT 0xb0070001u
#define PS_SALT_AVOID 0xa5001de1u

/* An angle in [-pi, pi), with pi the float nearest it (3.1415927, a little above): the relative
 * headings and, with turn_rate, the headings themselves. fmod is exact, so this is the same
 * bits on every host. NaN stays NaN. */
static inline float ps_wrap_pi(float a) {
    const float pi = 3.14159265358979f;
    double x;
    float r;
    if (a >= -pi && a < pi) return a;
    x = fmod((double)a + 3.14159265358979323846, 6.28318530717958647692);
    if (x < 0.0) x += 6.28318530717958647692;
    r = (float)(x - 3.14159265358979323846);
    return r >= pi ? -pi : r;  /* rounded up to pi: the same direction */
}

static inline ps_vm *ps_vm_of(const ps_world *w, uint32_t i) {
    /* ps_world_init checked that each robot's ps_vm sits at the start of its stride */
    return (ps_vm *)(void *)(w->vm_mem + (size_t)i * w->vm_stride);
}

/* clock.c */
uint32_t ps_clock_us(const ps_world *w, uint32_t i, uint64_t t_us);   /* robot i's clock at t */
uint64_t ps_clock_next(const ps_world *w, uint32_t i, uint64_t t_us); /* next round after one at t */
uint64_t ps_clock_phase(const ps_world *w, uint32_t i, uint64_t t_us, uint32_t salt); /* a round in [t, t + period) */

/* radio.c */
void ps_radio_init(ps_world *w, uint32_t i);
void ps_radio_send(void *ctx, const float *exports, uint32_t n);   /* the HAL's send; ctx a ps_sim_ctx */
int64_t ps_radio_commit_chunk(ps_world *w, uint32_t lo, uint32_t hi, uint64_t t_us);  /* the least pub_sent */
void ps_radio_gather(void *ctx, ps_nbr_table *table);   /* the HAL's neighbours; ctx a ps_sim_ctx */
/* the seq of a message whose values the slow path's table points at (an entry of a ring) */
uint32_t ps_radio_seq(const float *values);
void ps_csr_count(ps_world *w, uint32_t lo, uint32_t hi);   /* csr_start[i + 1] = degree of i */
void ps_csr_fill(ps_world *w, uint32_t lo, uint32_t hi);

/* motion.c: a tick's moves in two passes (propose every goal, then settle contacts) */
float ps_motion_propose(ps_world *w, uint32_t lo, uint32_t hi);  /* velocity goals; the longest step */
float ps_motion_drive(ps_world *w);                             /* scripted robots; the longest step */
void ps_motion_settle(ps_world *w, uint32_t lo, uint32_t hi);    /* needs max_step and the grid */
void ps_motion_light(ps_world *w, uint32_t i);

#endif
