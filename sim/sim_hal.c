/* sim_hal.c: the ps_hal of the simulator: sensors, actuators, radio and probes as array rows.
 *
 * Every call finds its robot through the ps_sim_ctx the runner passes; nothing is global.
 * Values the VM asks for beyond what a sensor has read 0; extra values it gives are ignored.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "sim_hal.h"

static void sim_sense(void *ctx, ps_sensor which, float *out, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    const ps_swarm *sw = c->sw;
    float v[2] = {0.0f, 0.0f};
    uint32_t k;
    switch (which) {
    case PS_SENSE_LIGHT: v[0] = sw->light ? sw->light[c->id] : 0.0f; break;
    case PS_SENSE_BUTTON: v[0] = sw->button ? sw->button[c->id] : 0.0f; break;
    case PS_SENSE_BUMP: v[0] = sw->bump ? sw->bump[c->id] : 0.0f; break;
    case PS_SENSE_COORD:
        v[0] = sw->pos[2 * (size_t)c->id];
        v[1] = sw->pos[2 * (size_t)c->id + 1];
        break;
    case PS_SENSE_COMM_RANGE: v[0] = sw->comm_range; break;
    default: break;
    }
    for (k = 0; k < n; k++) out[k] = k < 2 ? v[k] : 0.0f;
}

static void put(float *row, uint32_t width, const float *values, uint32_t n) {
    memcpy(row, values, (n < width ? n : width) * sizeof(float));
}

static void sim_actuate(void *ctx, ps_actuator which, const float *values, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    float *rgb = c->sw->rgb + 3 * (size_t)c->id;
    switch (which) {
    case PS_ACT_MOV: put(c->sw->velocity + 2 * (size_t)c->id, 2, values, n); break;
    case PS_ACT_RGB: put(rgb, 3, values, n); break;
    case PS_ACT_RED: put(rgb, 1, values, n); break;
    case PS_ACT_GREEN: put(rgb + 1, 1, values, n); break;
    case PS_ACT_BLUE: put(rgb + 2, 1, values, n); break;
    default: break;
    }
}

static uint32_t sim_clock_us(void *ctx) {
    const ps_sim_ctx *c = ctx;
    /* reduced mod 2^32: the clock may wrap */
    return (uint32_t)((uint64_t)(c->round - 1) * c->sw->period_us);
}

/* Only neighbours whose latest export is fresh take part. */
static int fresh(void *env, uint32_t i, uint32_t j) {
    const ps_sim_ctx *c = env;
    uint32_t sent = c->sw->published_round[j];
    (void)i;
    return sent != 0 && (uint64_t)(c->round - sent) * c->sw->period_us <= c->sw->timeout_us;
}

static void sim_neighbours(void *ctx, ps_nbr_table *table) {
    ps_sim_ctx *c = ctx;
    const ps_swarm *sw = c->sw;
    ps_worker *w = c->w;
    const float *p = sw->pos + 2 * (size_t)c->id;
    const uint32_t nexport = sw->prog->nexport;
    const double period_s = sw->period_us * 1e-6;
    float cs = 1.0f, sn = 0.0f;
    uint32_t m, k;
    /* the squared distances land in nbr_range and are rooted in place */
    m = ps_grid_query(&sw->grid, sw->pos, c->id, sw->comm_range, fresh, c, sw->nbr_capacity,
                      w->nbr_index, w->nbr_range);
    if (sw->heading) {
        cs = cosf(sw->heading[c->id]);
        sn = sinf(sw->heading[c->id]);
    }
    for (k = 0; k < m; k++) {
        uint32_t j = w->nbr_index[k];
        float dx = sw->pos[2 * (size_t)j] - p[0], dy = sw->pos[2 * (size_t)j + 1] - p[1];
        w->nbr_range[k] = sqrtf(w->nbr_range[k]);
        /* into the robot's frame: rotate by -heading */
        w->nbr_vec_x[k] = cs * dx + sn * dy;
        w->nbr_vec_y[k] = cs * dy - sn * dx;
        w->nbr_lag[k] = (float)((c->round - sw->published_round[j]) * period_s);
        w->nbr_exports[k] = sw->published + (size_t)j * nexport;
    }
    table->count = m;
    table->range = w->nbr_range;
    table->vec_x = w->nbr_vec_x;
    table->vec_y = w->nbr_vec_y;
    table->lag = w->nbr_lag;
    table->exports = w->nbr_exports;
}

static void sim_send(void *ctx, const float *exports, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    const uint32_t nexport = c->sw->prog->nexport;
    put(c->sw->outbox + (size_t)c->id * nexport, nexport, exports, n);
    c->sw->outbox_round[c->id] = c->round;
}

static void sim_probe(void *ctx, uint32_t probe, const float *values, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    const ps_swarm *sw = c->sw;
    if (probe >= sw->prog->nprobe) return;
    put(sw->probes + (size_t)c->id * sw->probe_stride + sw->probe_offset[probe], sw->probe_width[probe],
        values, n);
}

const ps_hal ps_sim_hal = {sim_sense, sim_actuate, sim_clock_us, sim_neighbours, sim_send, sim_probe};
