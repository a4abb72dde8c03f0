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
