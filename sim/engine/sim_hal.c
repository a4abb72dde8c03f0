/* sim_hal.c: the ps_hal of the simulator: sensors, actuators, radio and probes as array rows.
 *
 * Every call finds its robot through the ps_sim_ctx the runner passes; nothing is global.
 * Values the VM asks for beyond what a sensor has read 0; extra values it gives are ignored.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "sim_internal.h"

static void sim_sense(void *ctx, ps_sensor which, float *out, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    const ps_world *w = c->w;
    float v[2] = {0.0f, 0.0f};
    uint32_t k;
    switch (which) {
    case PS_SENSE_LIGHT: v[0] = w->light[c->id]; break;
    case PS_SENSE_BUTTON: v[0] = w->button[c->id]; break;
    case PS_SENSE_BUMP: v[0] = w->bump[c->id]; break;
    case PS_SENSE_COORD:
        v[0] = w->pos[2 * (size_t)c->id];
        v[1] = w->pos[2 * (size_t)c->id + 1];
        break;
    case PS_SENSE_COMM_RANGE: v[0] = w->comm_range; break;
    default: break;
    }
    for (k = 0; k < n; k++) out[k] = k < 2 ? v[k] : 0.0f;
}

static void put(float *row, uint32_t width, const float *values, uint32_t n) {
    memcpy(row, values, (n < width ? n : width) * sizeof(float));
}

static void sim_actuate(void *ctx, ps_actuator which, const float *values, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    float *rgb = c->w->rgb + 3 * (size_t)c->id;
    switch (which) {
    case PS_ACT_MOV: put(c->w->velocity + 2 * (size_t)c->id, 2, values, n); break;
    case PS_ACT_RGB: put(rgb, 3, values, n); break;
    case PS_ACT_RED: put(rgb, 1, values, n); break;
    case PS_ACT_GREEN: put(rgb + 1, 1, values, n); break;
    case PS_ACT_BLUE: put(rgb + 2, 1, values, n); break;
    default: break;
    }
}

static uint32_t sim_clock_us(void *ctx) {
    const ps_sim_ctx *c = ctx;
    return ps_clock_us(c->w, c->id, c->t_us);
}

static void sim_probe(void *ctx, uint32_t probe, const float *values, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    const ps_world *w = c->w;
    if (probe >= w->prog->nprobe) return;
    put(w->probes + (size_t)c->id * w->probe_stride + w->probe_offset[probe], w->probe_width[probe],
        values, n);
}

/* neighbours and send are radio.c's own, called by the VM directly */
const ps_hal ps_sim_hal = {sim_sense, sim_actuate, sim_clock_us, ps_radio_gather, ps_radio_send, sim_probe};
