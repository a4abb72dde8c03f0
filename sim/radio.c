/* radio.c: messages: each sender's history ring, and the neighbour table a round sees.
 *
 * A round's send goes into the pending slot of the sender's ring (world.h has the layout) and
 * becomes visible when the tick commits, so no robot sees a message of its own tick. A
 * receiver's view of a sender is the newest message in the ring that has arrived (sent +
 * delay <= now) and that this receiver did not lose; loss is a hash of (seed, sender, seq,
 * receiver), so it needs no per-pair state and is the same whatever the order of the rounds.
 * A neighbour is heard while that message's lag (time since arrival) is within the timeout.
 *
 * The program hash of a packet is implicit: one world runs one program, so every message
 * carries this program's hash and the check of ps_packet_decode always passes. The sender and
 * seq fields of a packet are the ring's owner and the entry's seq; the values are the export,
 * float for float, as ps_packet_encode would carry them (docs/simulator.md).
 */
#include <math.h>
#include <string.h>
#include "sim_internal.h"

#define HDR_WORDS 4u
#define H_HEAD 0
#define H_COUNT 1
#define H_SEQ 2
#define H_PENDING 3

static uint32_t *ring_of(const ps_world *w, uint32_t i) {
    return (uint32_t *)(void *)(w->msg + (size_t)i * w->msg_stride);
}

static uint32_t *entry_of(const ps_world *w, uint32_t *ring, uint32_t slot) {
    return ring + HDR_WORDS + (size_t)slot * (2u + w->prog->nexport);
}

uint32_t ps_world_msg_stride(uint32_t history, uint32_t nexport) {
    return 4u * (HDR_WORDS + (history + 1u) * (2u + nexport));
}

void ps_radio_init(ps_world *w, uint32_t i) {
    uint32_t *r = ring_of(w, i);
    r[H_HEAD] = w->history;  /* so the first pending slot is 0 */
    r[H_COUNT] = 0;
    r[H_SEQ] = 0;
    r[H_PENDING] = 0;
    w->pub_sent[i] = PS_NEVER;
}

static void trace_put(ps_world *w, ps_worker *wk, uint64_t t, uint32_t seq, uint32_t sender, uint32_t receiver,
                      uint32_t lost, const float *values) {
    const uint32_t nexport = w->prog->nexport;
    ps_trace_rec *rec;
    if (!wk->trace || wk->trace_len >= wk->trace_cap) {
        wk->trace_dropped++;
        return;
    }
    rec = wk->trace + wk->trace_len;
    rec->time_us = t;
    rec->seq = seq;
    rec->sender = sender;
    rec->receiver = receiver;
    rec->lost = lost;
    if (nexport) memcpy(wk->trace_values + (size_t)wk->trace_len * nexport, values, nexport * sizeof(float));
    wk->trace_len++;
}

void ps_radio_send(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, const float *exports, uint32_t n) {
    const uint32_t nexport = w->prog->nexport;
    uint32_t *r = ring_of(w, i), *e = entry_of(w, r, (r[H_HEAD] + 1u) % (w->history + 1u));
    e[0] = (uint32_t)t_us;
    e[1] = r[H_SEQ]++;
    memcpy(e + 2, exports, (n < nexport ? n : nexport) * sizeof(float));
    r[H_PENDING] = 1;
    if (w->traced && w->traced[i]) trace_put(w, wk, t_us, e[1], i, PS_TRACE_SEND, 0, (const float *)(void *)(e + 2));
}

void ps_radio_commit(ps_world *w, uint32_t i, uint64_t t_us) {
    const uint32_t nexport = w->prog->nexport;
    uint32_t *r = ring_of(w, i), *e;
    if (!r[H_PENDING]) return;
    r[H_HEAD] = (r[H_HEAD] + 1u) % (w->history + 1u);
    if (r[H_COUNT] < w->history) r[H_COUNT]++;
    r[H_PENDING] = 0;
    /* the newest message again, where the fast path reads it: its full send time is within
     * the tick that just ended */
    e = entry_of(w, r, r[H_HEAD]);
    w->pub_sent[i] = (int64_t)(t_us - (uint32_t)(t_us - e[0]));
    memcpy(w->pub + (size_t)i * nexport, e + 2, nexport * sizeof(float));
}

/* The message receiver i hears from sender j at time t (low 32 bits), or NULL; *lag_us its
 * time since arrival. d2 is their squared distance, for the loss's growth with distance. */
static const uint32_t *visible(ps_world *w, ps_worker *wk, uint32_t i, uint32_t j, uint32_t t, float d2,
                               uint32_t *lag_us, uint64_t t_us) {
    uint32_t *r = ring_of(w, j);
    const uint32_t count = r[H_COUNT], slots = w->history + 1u;
    const int trace = w->traced && (w->traced[i] || w->traced[j]);
    const float r2 = w->comm_range * w->comm_range;
    const float p = w->loss + (w->loss_growth != 0.0f && r2 > 0.0f ? w->loss_growth * (d2 / r2) : 0.0f);
    uint32_t k, slot = r[H_HEAD];
    for (k = 0; k < count; k++, slot = slot ? slot - 1u : slots - 1u) {
        const uint32_t *e = entry_of(w, r, slot);
        const uint32_t since = t - e[0];
        if (since < w->delay_us) continue;  /* not arrived yet; an older one may have */
        if (since - w->delay_us > w->timeout_us) return NULL;  /* older ones are older still */
        if (p > 0.0f && ps_unit(ps_hash4(w->seed, j, e[1], i ^ PS_SALT_LOSS)) < p) {
            if (trace) trace_put(w, wk, t_us, e[1], j, i, 1, (const float *)(const void *)(e + 2));
            continue;
        }
        if (trace) trace_put(w, wk, t_us, e[1], j, i, 0, (const float *)(const void *)(e + 2));
        *lag_us = since - w->delay_us;
        return e;
    }
    return NULL;
}

/* Insert neighbour j into the worker's table, kept in increasing j and capped: the direct
 * (grid) path finds candidates out of order. Returns the new count. */
static uint32_t insert(ps_worker *wk, uint32_t m, uint32_t cap, uint32_t j, float dx, float dy, uint32_t lag,
                       const float *ex) {
    uint32_t k;
    if (m == cap) {
        if (cap == 0 || j > wk->nbr_index[cap - 1]) return m;
        m--;
    }
    for (k = m; k > 0 && wk->nbr_index[k - 1] > j; k--) {
        wk->nbr_index[k] = wk->nbr_index[k - 1];
        wk->nbr_vec_x[k] = wk->nbr_vec_x[k - 1];
        wk->nbr_vec_y[k] = wk->nbr_vec_y[k - 1];
        wk->nbr_lag[k] = wk->nbr_lag[k - 1];
        wk->nbr_exports[k] = wk->nbr_exports[k - 1];
    }
    wk->nbr_index[k] = j;
    wk->nbr_vec_x[k] = dx;
    wk->nbr_vec_y[k] = dy;
    wk->nbr_lag[k] = (float)lag;
    wk->nbr_exports[k] = ex;
    return m + 1;
}

/* The direct path, while robots move: scan the 3x3 grid cells around i. */
static uint32_t gather_grid(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us) {
    const ps_grid *g = &w->grid;
    const float *pos = w->pos, px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1];
    const float r2 = w->comm_range * w->comm_range;
    const uint32_t home = g->cell_of[i], cap = w->nbr_capacity;
    uint32_t cx, cy, x, y, m = 0;
    if (home == PS_GRID_NOWHERE) return 0;
    cx = home % g->cols;
    cy = home / g->cols;
    for (y = cy > 0 ? cy - 1 : 0; y <= cy + 1 && y < g->rows; y++) {
        for (x = cx > 0 ? cx - 1 : 0; x <= cx + 1 && x < g->cols; x++) {
            const uint32_t c = y * g->cols + x;
            uint32_t k;
            for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                const uint32_t j = g->order[k];
                const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py, d2 = dx * dx + dy * dy;
                const uint32_t *e;
                uint32_t lag = 0;
                if (j == i || !(d2 <= r2)) continue;
                if (m == cap && (cap == 0 || j > wk->nbr_index[cap - 1])) continue;
                e = visible(w, wk, i, j, (uint32_t)t_us, d2, &lag, t_us);
                if (e) m = insert(wk, m, cap, j, dx, dy, lag, (const float *)(const void *)(e + 2));
            }
        }
    }
    return m;
}

/* The cached path: robot i's neighbour list, already in increasing index. */
static uint32_t gather_csr(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us) {
    const float *pos = w->pos, px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1];
    const uint32_t *l = w->csr_list + w->csr_start[i], *end = w->csr_list + w->csr_start[i + 1];
    const uint32_t cap = w->nbr_capacity, t = (uint32_t)t_us;
    uint32_t m = 0;
    for (; l < end && m < cap; l++) {
        const uint32_t j = *l;
        const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py;
        uint32_t lag = 0;
        const uint32_t *e = visible(w, wk, i, j, t, dx * dx + dy * dy, &lag, t_us);
        if (!e) continue;
        wk->nbr_index[m] = j;
        wk->nbr_vec_x[m] = dx;
        wk->nbr_vec_y[m] = dy;
        wk->nbr_lag[m] = (float)lag;
        wk->nbr_exports[m] = (const float *)(const void *)(e + 2);
        m++;
    }
    return m;
}

/* A perfect radio without delay, noise or tracing, over the lists: the newest committed
 * message (pub), if it is fresh, and the table finished in the same pass. */
static uint32_t gather_fast(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us) {
    const float *pos = w->pos, px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1];
    const uint32_t *l = w->csr_list + w->csr_start[i], *end = w->csr_list + w->csr_start[i + 1];
    const float *range = w->csr_range + w->csr_start[i];
    const uint32_t cap = w->nbr_capacity, nexport = w->prog->nexport, uses = w->uses;
    const int64_t t = (int64_t)t_us, timeout = w->timeout_us;
    const int64_t *sent = w->pub_sent;
    const float h = w->heading[i];
    const float cs = h == 0.0f ? 1.0f : cosf(h), sn = h == 0.0f ? 0.0f : sinf(h);
    const double lag_scale = (1.0 + (double)w->drift[i]) * 1e-6;
    uint32_t m = 0;
    for (; l < end && m < cap; l++, range++) {
        const uint32_t j = *l;
        const int64_t age = t - sent[j];
        if (age > timeout) continue;
        wk->nbr_index[m] = j;
        wk->nbr_range[m] = *range;  /* sqrtf of the same float d2 as the other paths */
        if (uses & PS_USES_VEC) {
            const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py;
            wk->nbr_vec_x[m] = cs * dx + sn * dy;
            wk->nbr_vec_y[m] = cs * dy - sn * dx;
        }
        if (uses & PS_USES_LAG) wk->nbr_lag[m] = (float)((double)age * lag_scale);
        wk->nbr_exports[m] = w->pub + (size_t)j * nexport;
        m++;
    }
    return m;
}

/* Gaussian pair from two hashes (Box-Muller). */
static void gauss2(uint32_t h1, uint32_t h2, float *gx, float *gy) {
    const float u1 = ((float)(h1 >> 8) + 1.0f) * (1.0f / 16777216.0f);  /* (0, 1] */
    const float u2 = ps_unit(h2), rad = sqrtf(-2.0f * logf(u1)), a = 6.28318530718f * u2;
    *gx = rad * cosf(a);
    *gy = rad * sinf(a);
}

static void finish(ps_nbr_table *table, ps_worker *wk, uint32_t m) {
    table->count = m;
    table->range = wk->nbr_range;
    table->vec_x = wk->nbr_vec_x;
    table->vec_y = wk->nbr_vec_y;
    table->lag = wk->nbr_lag;
    table->exports = wk->nbr_exports;
}

void ps_radio_gather(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, ps_nbr_table *table) {
    const int lossy = w->loss > 0.0f || w->loss_growth > 0.0f || w->delay_us || w->traced;
    const float h = w->heading[i];
    const float cs = h == 0.0f ? 1.0f : cosf(h), sn = h == 0.0f ? 0.0f : sinf(h);
    const double lag_scale = (1.0 + (double)w->drift[i]) * 1e-6;
    const float noise = w->noise;
    uint32_t m, k;
    if (w->csr_valid && !lossy && noise == 0.0f) {
        finish(table, wk, gather_fast(w, wk, i, t_us));
        return;
    }
    m = w->csr_valid ? gather_csr(w, wk, i, t_us) : gather_grid(w, wk, i, t_us);
    for (k = 0; k < m; k++) {
        float dx = wk->nbr_vec_x[k], dy = wk->nbr_vec_y[k];
        if (noise > 0.0f) {
            float gx, gy;
            const uint32_t j = wk->nbr_index[k];
            gauss2(ps_hash4(w->seed, i, j, (uint32_t)t_us ^ PS_SALT_NOISE_A),
                   ps_hash4(w->seed, j, i, (uint32_t)t_us ^ PS_SALT_NOISE_B), &gx, &gy);
            dx += noise * gx;
            dy += noise * gy;
        }
        wk->nbr_range[k] = sqrtf(dx * dx + dy * dy);
        /* into the robot's frame: rotate by -heading */
        wk->nbr_vec_x[k] = cs * dx + sn * dy;
        wk->nbr_vec_y[k] = cs * dy - sn * dx;
        wk->nbr_lag[k] = (float)((double)wk->nbr_lag[k] * lag_scale);
    }
    finish(table, wk, m);
}

void ps_csr_count(ps_world *w, uint32_t lo, uint32_t hi) {
    uint32_t i;
    for (i = lo; i < hi; i++)
        w->csr_start[i + 1] = ps_grid_query(&w->grid, w->grid_pos, i, w->comm_range, NULL, NULL, 0, NULL, NULL);
}

void ps_csr_fill(ps_world *w, uint32_t lo, uint32_t hi) {
    uint32_t i;
    for (i = lo; i < hi; i++) {
        const uint32_t start = w->csr_start[i], count = w->csr_start[i + 1] - start;
        float *range = w->csr_range + start;
        uint32_t k;
        (void)ps_grid_query(&w->grid, w->grid_pos, i, w->comm_range, NULL, NULL, count, w->csr_list + start, range);
        for (k = 0; k < count; k++) range[k] = sqrtf(range[k]);
    }
}
