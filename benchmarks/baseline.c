/* baseline.c: distance-to by hand over the CSR neighbour lists (see baseline.h). */
#include <math.h>
#include <stddef.h>
#include "baseline.h"

void ps_baseline_round(const uint32_t *start, const uint32_t *list, const float *range, uint32_t cap,
                       const uint8_t *source, const float *prev, float *next, uint32_t lo, uint32_t hi) {
    uint32_t i;
    for (i = lo; i < hi; i++) {
        const uint32_t s = start[i], e = start[i + 1], end = e - s > cap ? s + cap : e;
        float best = INFINITY;
        uint32_t k;
        for (k = s; k < end; k++) {
            const float d = prev[list[k]] + range[k];
            best = d < best ? d : best;
        }
        next[i] = source[i] ? 0.0f : best;
    }
}

typedef struct job {
    uint32_t n, cap;
    const uint32_t *start, *list;
    const float *range;
    const uint8_t *source;
    const float *prev;
    float *next;
} job;

static void part(void *arg, uint32_t k, uint32_t parts) {
    const job *j = arg;
    const uint32_t lo = (uint32_t)((uint64_t)j->n * k / parts), hi = (uint32_t)((uint64_t)j->n * (k + 1u) / parts);
    ps_baseline_round(j->start, j->list, j->range, j->cap, j->source, j->prev, j->next, lo, hi);
}

void ps_baseline_run(ps_pool *pool, uint32_t n, const uint32_t *start, const uint32_t *list, const float *range,
                     uint32_t cap, const uint8_t *source, float *a, float *b, uint32_t rounds) {
    job j;
    uint32_t r;
    j.n = n;
    j.cap = cap;
    j.start = start;
    j.list = list;
    j.range = range;
    j.source = source;
    for (r = 0; r < rounds; r++) {
        j.prev = r % 2u ? b : a;
        j.next = r % 2u ? a : b;
        (n < PS_POOL_MIN_ROBOTS ? ps_pool_run_here : ps_pool_run)(pool, part, &j);  /* as the world does */
    }
}

/* The naive floor for robots that move: every round, every robot steps, the cell grid is built
 * again (a counting sort), and distance-to reads the robots within range through it. */
static uint32_t cell_index(const ps_moving_grid *g, float x, float y) {
    float fx = (x - g->x0) / g->cell, fy = (y - g->y0) / g->cell;
    uint32_t cx, cy;
    fx = fx < 0.0f ? 0.0f : fx;
    fy = fy < 0.0f ? 0.0f : fy;
    cx = fx >= (float)(g->cols - 1u) ? g->cols - 1u : (uint32_t)fx;
    cy = fy >= (float)(g->rows - 1u) ? g->rows - 1u : (uint32_t)fy;
    return cy * g->cols + cx;
}

static uint32_t mix(uint32_t x) {
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    return x ^ (x >> 16);
}

void ps_baseline_moving_run(ps_moving_grid *g, uint32_t n, float *pos, float step, float range,
                            const uint8_t *source, float *a, float *b, uint32_t rounds) {
    const uint32_t ncells = g->cols * g->rows;
    const float r2 = range * range;
    uint32_t r, i, c;
    for (r = 0; r < rounds; r++) {
        const float *prev = r % 2u ? b : a;
        float *next = r % 2u ? a : b;
        for (i = 0; i < n; i++) {  /* a step in a direction drawn each round */
            const float t = (float)(mix(i * 0x9e3779b9u ^ mix(r + 1u)) >> 8) * (6.2831853f / 16777216.0f);
            pos[2 * (size_t)i] += step * cosf(t);
            pos[2 * (size_t)i + 1] += step * sinf(t);
        }
        for (c = 0; c <= ncells; c++) g->cell_start[c] = 0;
        for (i = 0; i < n; i++) {
            g->cell_of[i] = cell_index(g, pos[2 * (size_t)i], pos[2 * (size_t)i + 1]);
            g->cell_start[g->cell_of[i] + 1]++;
        }
        for (c = 0; c < ncells; c++) {
            g->cell_start[c + 1] += g->cell_start[c];
            g->fill[c] = g->cell_start[c];
        }
        for (i = 0; i < n; i++) g->order[g->fill[g->cell_of[i]]++] = i;
        for (i = 0; i < n; i++) {
            const float px = pos[2 * (size_t)i], py = pos[2 * (size_t)i + 1];
            const uint32_t home = g->cell_of[i], cx = home % g->cols, cy = home / g->cols;
            const uint32_t x0 = cx ? cx - 1u : 0u, y0 = cy ? cy - 1u : 0u;
            const uint32_t x1 = cx + 1u < g->cols ? cx + 1u : cx, y1 = cy + 1u < g->rows ? cy + 1u : cy;
            float best = INFINITY;
            uint32_t x, y, k;
            for (y = y0; y <= y1; y++)
                for (x = x0; x <= x1; x++)
                    for (k = g->cell_start[y * g->cols + x]; k < g->cell_start[y * g->cols + x + 1u]; k++) {
                        const uint32_t j = g->order[k];
                        const float dx = pos[2 * (size_t)j] - px, dy = pos[2 * (size_t)j + 1] - py;
                        const float d2 = dx * dx + dy * dy;
                        if (j != i && d2 <= r2) {
                            const float d = prev[j] + sqrtf(d2);
                            best = d < best ? d : best;
                        }
                    }
            next[i] = source[i] ? 0.0f : best;
        }
    }
}
