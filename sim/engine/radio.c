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

#if defined(__GNUC__)
__attribute__((noinline))  /* rare: kept out of the send's and the gathers' prologues */
#endif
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

/* the slot after `slot` in a ring of history + 1 slots */
static uint32_t next_slot(uint32_t history, uint32_t slot) {
    return slot == history ? 0u : slot + 1u;
}

/* out of line, so the send of one value keeps a light prologue */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void copy_values(float *v, const float *x, uint32_t m) {
    uint32_t k;
    for (k = 0; k < m; k++) v[k] = x[k];
}

void ps_radio_send(void *ctx, const float *exports, uint32_t n) {
    const ps_sim_ctx *c = ctx;
    ps_world *w = c->w;
    const uint32_t i = c->id;
    const uint64_t t_us = c->t_us;
    const uint32_t nexport = w->prog->nexport, m = n < nexport ? n : nexport;
    uint32_t *r = ring_of(w, i), *e = entry_of(w, r, next_slot(w->history, r[H_HEAD]));
    float *v = (float *)(void *)(e + 2);
    e[0] = (uint32_t)t_us;
    e[1] = r[H_SEQ]++;
    if (m == 1)
        v[0] = exports[0];
    else
        copy_values(v, exports, m);
    r[H_PENDING] = 1;
    if (w->traced && w->traced[i]) trace_put(w, c->wk, t_us, e[1], i, PS_TRACE_SEND, 0, v);
}

uint32_t ps_radio_seq(const float *values) {
    return ((const uint32_t *)(const void *)values)[-1];  /* the entry's { sent_us, seq } precede them */
}

void ps_world_transmit(void *radio, const uint8_t *packet, uint32_t len) {
    ps_sim_ctx *c = radio;
    const ps_program *prog = c->w->prog;
    uint32_t sender = PS_TRACE_SEND;
    if (ps_packet_decode(prog, packet, len, &sender, NULL, c->wk->decoded) != PS_OK || sender != c->id) {
        c->wk->refused++;
        return;
    }
    ps_radio_send(c, c->wk->decoded, prog->nexport);
}

/* Commit robots lo .. hi-1 at the end of a tick (t_us): each pending message becomes the
 * ring's newest, and is mirrored, with its full send time, where the fast path reads it (pub,
 * pub_sent; the send time is within the tick that just ended). Returns the least pub_sent
 * among them (INT64_MAX if none). */
int64_t ps_radio_commit_chunk(ps_world *w, uint32_t lo, uint32_t hi, uint64_t t_us) {
    const uint32_t nexport = w->prog->nexport, history = w->history, words = 2u + nexport;
    const size_t stride = w->msg_stride;
    uint8_t *const msg = w->msg;
    float *const pub_all = w->pub;
    int64_t *const pub_sent = w->pub_sent;
    int64_t oldest = INT64_MAX;
    uint32_t i, k;
    for (i = lo; i < hi; i++) {
        uint32_t *r = (uint32_t *)(void *)(msg + (size_t)i * stride);
        if (r[H_PENDING]) {
            const uint32_t head = next_slot(history, r[H_HEAD]);
            const uint32_t *e = r + HDR_WORDS + (size_t)head * words;
            const float *v = (const float *)(const void *)(e + 2);
            float *pub = pub_all + (size_t)i * nexport;
            r[H_HEAD] = head;
            if (r[H_COUNT] < history) r[H_COUNT]++;
            r[H_PENDING] = 0;
            pub_sent[i] = (int64_t)(t_us - (uint32_t)(t_us - e[0]));
            for (k = 0; k < nexport; k++) pub[k] = v[k];
        }
        if (pub_sent[i] < oldest) oldest = pub_sent[i];
    }
    return oldest;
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

/* The cached path: robot i's neighbour list, already in increasing index, the robots within
 * range now (a moving world's lists hold more: the skin). */
static uint32_t gather_csr(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us) {
    const float *pos = w->pos, px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1];
    const uint32_t *l = w->csr_list + w->csr_start[i], *end = w->csr_list + w->csr_start[i + 1];
    const uint32_t cap = w->nbr_capacity, t = (uint32_t)t_us;
    const float r2 = w->comm_range * w->comm_range;
    uint32_t m = 0;
    for (; l < end && m < cap; l++) {
        const uint32_t j = *l;
        const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py, d2 = dx * dx + dy * dy;
        uint32_t lag = 0;
        const uint32_t *e;
        if (!(d2 <= r2)) continue;
        e = visible(w, wk, i, j, t, d2, &lag, t_us);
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

static void fill_columns(const ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, const uint32_t *l, uint32_t m,
                         uint32_t uses);

/* The listed neighbours (deg of them from csr_list + s) whose newest message is within the
 * timeout, capped, into the worker's index and range columns (and exports without
 * PS_NBR_INDEX). Returns how many. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static uint32_t fresh_only(const ps_world *w, ps_worker *wk, uint32_t s, uint32_t deg, uint64_t t_us) {
    const uint32_t *l = w->csr_list + s, cap = w->nbr_capacity;
    const float *restrict range = w->csr_range + s;
    const int64_t t = (int64_t)t_us, timeout = w->timeout_us;
    const int64_t *restrict sent = w->pub_sent;
    uint32_t *idx = wk->nbr_index, k, m = 0;
    float *restrict rg = wk->nbr_range;
#if !PS_NBR_INDEX
    const uint32_t nexport = w->prog->nexport;
    const float *restrict pub = w->pub;
    const float **restrict ex = wk->nbr_exports;
#endif
    for (k = 0; k < deg && m < cap; k++) {
        const uint32_t j = l[k];
        if (t - sent[j] > timeout) continue;
        idx[m] = j;
        rg[m] = range[k];
#if !PS_NBR_INDEX
        ex[m] = pub + (size_t)j * nexport;
#endif
        m++;
    }
    return m;
}

/* A perfect radio over a moving world's lists: the listed robots within range now whose newest
 * message is fresh (every one, when the world's all_fresh says so), as fresh_only, with the
 * columns the program reads measured now in the grid path's and fill_columns's arithmetic. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void gather_near(const ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, ps_nbr_table *table) {
    const uint32_t s = w->csr_start[i], deg = w->csr_start[i + 1] - s, cap = w->nbr_capacity;
    const uint32_t *l = w->csr_list + s, uses = w->uses;
    const float *restrict pos = w->pos;
    const float px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1], r2 = w->comm_range * w->comm_range;
    const int every_fresh = (int)w->all_fresh, range = (uses & PS_USES_RANGE) != 0, vec = (uses & PS_USES_VEC) != 0;
    const int turned = (uses & PS_USES_HEADING) != 0;
    const float *restrict heading = w->heading;
    const float h = heading[i], cs = !vec || h == 0.0f ? 1.0f : cosf(h), sn = !vec || h == 0.0f ? 0.0f : sinf(h);
    const int64_t t = (int64_t)t_us, timeout = w->timeout_us;
    const int64_t *restrict sent = w->pub_sent;
    const uint32_t nexport = w->prog->nexport;
    const float *restrict pub = w->pub;
    uint32_t *idx = wk->nbr_index, k, m = 0;
    float *restrict rg = wk->nbr_range, *restrict vx = wk->nbr_vec_x, *restrict vy = wk->nbr_vec_y;
    float *restrict hd = wk->nbr_heading;
    /* branch-free: each candidate is written at m, and m advances past it if it is heard (about a
     * third of a list is not in range, at random: a branch on it mispredicts) */
    for (k = 0; k < deg && m < cap; k++) {
        const uint32_t j = l[k];
        const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py, d2 = dx * dx + dy * dy;
        const uint32_t heard = (d2 <= r2) & (every_fresh | (t - sent[j] <= timeout));
        idx[m] = j;
        if (range) rg[m] = sqrtf(d2);
        if (vec) {
            vx[m] = cs * dx + sn * dy;
            vy[m] = cs * dy - sn * dx;
        }
        if (turned) hd[m] = ps_wrap_pi(heading[j] - h);
#if !PS_NBR_INDEX
        wk->nbr_exports[m] = pub + (size_t)j * nexport;
#endif
        m += heard;
    }
    table->count = m;
    table->range = rg;
    table->vec_x = vx;
    table->vec_y = vy;
    table->lag = wk->nbr_lag;
    table->heading = hd;
    table->exports = wk->nbr_exports;
#if PS_NBR_INDEX
    table->export_base = pub;
    table->export_stride = nexport;
    table->export_index = idx;
#endif
    if (uses & PS_USES_LAG) {
        const double lag_scale = (1.0 + (double)w->drift[i]) * 1e-6;
        for (k = 0; k < m; k++) wk->nbr_lag[k] = (float)((double)(t - sent[idx[k]]) * lag_scale);
    }
}

/* A perfect radio without delay, noise or tracing, over the lists: the newest committed
 * message (pub) of each listed neighbour whose message is fresh. When every robot's is (the
 * world's all_fresh), the table is the list itself: its ranges are read in place, and only the
 * columns the program reads are filled. */
static void gather_fast(const ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, ps_nbr_table *table) {
    const uint32_t s = w->csr_start[i], deg = w->csr_start[i + 1] - s, cap = w->nbr_capacity;
    const uint32_t *l = w->csr_list + s;  /* then the heard ones, for the columns below */
    const uint32_t nexport = w->prog->nexport;
    const float *restrict pub = w->pub;
    uint32_t m = 0, uses = w->uses;
    table->vec_x = wk->nbr_vec_x;
    table->vec_y = wk->nbr_vec_y;
    table->lag = wk->nbr_lag;
    table->heading = wk->nbr_heading;
    table->exports = wk->nbr_exports;
#if PS_NBR_INDEX
    table->export_base = pub;
    table->export_stride = nexport;
#endif
    if (w->all_fresh) {
        m = deg < cap ? deg : cap;
#if PS_NBR_INDEX
        table->export_index = l;  /* the list is the table: nothing to write */
#else
        {
            const float **restrict ex = wk->nbr_exports;
            uint32_t k;
            for (k = 0; k < m; k++) ex[k] = pub + (size_t)l[k] * nexport;
        }
#endif
        table->range = w->csr_range + s;  /* sqrtf of the same float d2 as the other paths */
        if (w->csr_vec_x) {  /* the vectors too, turned at the lists' build */
            table->vec_x = w->csr_vec_x + s;
            table->vec_y = w->csr_vec_y + s;
            uses &= ~PS_USES_VEC;
        }
    } else {
        m = fresh_only(w, wk, s, deg, t_us);
        table->range = wk->nbr_range;
        l = wk->nbr_index;
#if PS_NBR_INDEX
        table->export_index = l;
#endif
    }
    table->count = m;
    if (uses & (PS_USES_VEC | PS_USES_LAG | PS_USES_HEADING)) fill_columns(w, wk, i, t_us, l, m, uses);
}

/* The fast path's vector, lag and heading columns for the m heard neighbours l[0 .. m), when the
 * program reads them (out of line, so a program that reads only ranges pays nothing). */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void fill_columns(const ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, const uint32_t *l, uint32_t m,
                         uint32_t uses) {
    uint32_t k;
    if (uses & PS_USES_VEC) {
        const float *restrict pos = w->pos;
        const float px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1], h = w->heading[i];
        const float cs = h == 0.0f ? 1.0f : cosf(h), sn = h == 0.0f ? 0.0f : sinf(h);
        float *restrict vx = wk->nbr_vec_x, *restrict vy = wk->nbr_vec_y;
        for (k = 0; k < m; k++) {
            const uint32_t j = l[k];
            const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py;
            vx[k] = cs * dx + sn * dy;
            vy[k] = cs * dy - sn * dx;
        }
    }
    if (uses & PS_USES_LAG) {
        const int64_t t = (int64_t)t_us;
        const int64_t *restrict sent = w->pub_sent;
        const double lag_scale = (1.0 + (double)w->drift[i]) * 1e-6;
        float *restrict lag = wk->nbr_lag;
        for (k = 0; k < m; k++) lag[k] = (float)((double)(t - sent[l[k]]) * lag_scale);
    }
    if (uses & PS_USES_HEADING) {
        const float *restrict heading = w->heading, h = heading[i];
        float *restrict hd = wk->nbr_heading;
        for (k = 0; k < m; k++) hd[k] = ps_wrap_pi(heading[l[k]] - h);
    }
}

/* Gaussian pair from two hashes (Box-Muller). */
static void gauss2(uint32_t h1, uint32_t h2, float *gx, float *gy) {
    const float u1 = ((float)(h1 >> 8) + 1.0f) * (1.0f / 16777216.0f);  /* (0, 1] */
    const float u2 = ps_unit(h2), rad = sqrtf(-2.0f * logf(u1)), a = 6.28318530718f * u2;
    *gx = rad * cosf(a);
    *gy = rad * sinf(a);
}

/* The slow path's heading column: each heard neighbour's heading less robot i's, with an angle
 * error of std noise / max(d, noise) radians at true distance d (the angle a position error of
 * `noise` subtends there, as the bearing's; at most a radian), drawn apart from the position's. */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void relative_headings(const ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, uint32_t m) {
    const float *pos = w->pos, px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1], h = w->heading[i];
    const float noise = w->noise;
    uint32_t k;
    for (k = 0; k < m; k++) {
        const uint32_t j = wk->nbr_index[k];
        float a = w->heading[j] - h;
        if (noise > 0.0f) {
            const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py, d = sqrtf(dx * dx + dy * dy);
            float g, unused;
            gauss2(ps_hash4(w->seed, i, j, (uint32_t)t_us ^ PS_SALT_NOISE_H1),
                   ps_hash4(w->seed, j, i, (uint32_t)t_us ^ PS_SALT_NOISE_H2), &g, &unused);
            a += g * (noise / (d > noise ? d : noise));
        }
        wk->nbr_heading[k] = ps_wrap_pi(a);
    }
}

static void finish(ps_nbr_table *table, ps_worker *wk, uint32_t m) {
    table->count = m;
    table->range = wk->nbr_range;
    table->vec_x = wk->nbr_vec_x;
    table->vec_y = wk->nbr_vec_y;
    table->lag = wk->nbr_lag;
    table->heading = wk->nbr_heading;
    table->exports = wk->nbr_exports;
#if PS_NBR_INDEX
    table->export_index = NULL;  /* each points into its sender's ring */
#endif
}

/* The lossy, delayed, noisy or traced path, and the one while robots move (kept out of line,
 * so the fast path's call stays light). */
#if defined(__GNUC__)
__attribute__((noinline))
#endif
static void gather_slow(ps_world *w, ps_worker *wk, uint32_t i, uint64_t t_us, ps_nbr_table *table) {
    float h, cs, sn, noise;
    double lag_scale;
    uint32_t m, k;
    h = w->heading[i];
    cs = h == 0.0f ? 1.0f : cosf(h);
    sn = h == 0.0f ? 0.0f : sinf(h);
    lag_scale = (1.0 + (double)w->drift[i]) * 1e-6;
    noise = w->noise;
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
    if (w->uses & PS_USES_HEADING) relative_headings(w, wk, i, t_us, m);
    finish(table, wk, m);
}

void ps_radio_gather(void *ctx, ps_nbr_table *table) {
    const ps_sim_ctx *c = ctx;
    if (c->w->fast)  /* ps_world_run: a perfect radio over valid lists, exact or a moving world's */
        (c->w->lists_exact ? gather_fast : gather_near)(c->w, c->wk, c->id, c->t_us, table);
    else
        gather_slow(c->w, c->wk, c->id, c->t_us, table);
}

/* The grid, positions and range the lists are built from: exact lists from the tick's grid,
 * a moving world's from the positions at its build, with the skin. */
static void list_source(const ps_world *w, const ps_grid **g, const float **pos, float *range) {
    if (w->lists_exact) {
        *g = &w->grid;
        *pos = w->grid_pos;
        *range = w->comm_range;
    } else {
        *g = &w->list_grid;
        *pos = w->list_pos;
        *range = w->comm_range + w->skin;
    }
}

void ps_csr_count(ps_world *w, uint32_t lo, uint32_t hi) {
    const ps_grid *g;
    const float *pos;
    float range;
    uint32_t i;
    list_source(w, &g, &pos, &range);
    for (i = lo; i < hi; i++) w->csr_start[i + 1] = ps_grid_query(g, pos, i, range, 0, NULL, NULL);
}

void ps_csr_fill(ps_world *w, uint32_t lo, uint32_t hi) {
    const ps_grid *g;
    const float *pos;
    float range;
    uint32_t i;
    list_source(w, &g, &pos, &range);
    for (i = lo; i < hi; i++) {
        const uint32_t start = w->csr_start[i], count = w->csr_start[i + 1] - start;
        float *d = w->csr_range + start;
        uint32_t k;
        /* a moving world's lists: the rounds measure each distance themselves */
        (void)ps_grid_list(g, pos, i, range, count, w->csr_list + start, w->lists_exact ? d : NULL);
        if (!w->lists_exact) continue;
        for (k = 0; k < count; k++) d[k] = sqrtf(d[k]);
        if (w->csr_vec_x) {  /* turned as fill_columns turns them, from the same positions */
            const uint32_t *l = w->csr_list + start;
            const float px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1], h = w->heading[i];
            const float cs = h == 0.0f ? 1.0f : cosf(h), sn = h == 0.0f ? 0.0f : sinf(h);
            float *vx = w->csr_vec_x + start, *vy = w->csr_vec_y + start;
            for (k = 0; k < count; k++) {
                const float dx = pos[2 * (size_t)l[k]] - px, dy = pos[2 * (size_t)l[k] + 1] - py;
                vx[k] = cs * dx + sn * dy;
                vy[k] = cs * dy - sn * dx;
            }
        }
    }
}
