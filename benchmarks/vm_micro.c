/* vm_micro.c: the VM's hot path against a hand-written C loop, over the same neighbour lists.
 *
 *   vm_micro [--seconds S] [--reps R] [--seed X] [--rounds F] [--no-check] DIST.psb GRAD.psb DISP.psb N K [N K ...]
 *
 * For each (N, K): N robots on a random 2-D layout (a torus of side sqrt(N), one robot per
 * unit area, radio range sqrt(K / pi), so about K neighbours each), the neighbour lists built
 * once as CSR arrays with every per-edge value (range, vector, lag, export pointer)
 * precomputed. The HAL's `neighbours` only points the ps_nbr_table into those arrays, so what is
 * timed is the VM: round setup, dispatch, field sections, export commit. Rounds are lockstep:
 * a robot reads the exports its neighbours published last round and publishes into the other
 * buffer (double-buffered, no copy between rounds).
 *
 * The baseline is distance-to written by hand over the same CSR lists:
 *     d_new[i] = source_i ? 0 : min_k(d_old[nbr_k] + range_k)
 * Before timing, both run the same rounds from the same start and must agree bit for bit.
 *
 * --rounds F times F rounds per run instead of calibrating to S seconds (for instruction counts
 * under valgrind --tool=callgrind, say); --no-check skips the comparison with the hand loop (so
 * any program can stand in for DIST).
 *
 * Prints one line per (N, K), key=value pairs (benchmarks/bench_vm.py makes the table):
 *   n k deg cap dist_vm dist_c grad_vm disp_vm (robot-rounds per second; the best of R runs,
 *   the VM's and the hand loop's runs interleaved)
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "../vm/ps_vm.h"

#define PERIOD_US 100000u

static void die(const char *what)
{
    fprintf(stderr, "vm_micro: %s\n", what);
    exit(2);
}

static void *xmalloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    if (!p) die("out of memory");
    return p;
}

static double now_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* splitmix64: the layout's random numbers */
static uint64_t rng_state;
static double urand(void)
{
    uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

/* ---- the neighbour graph, CSR ---- */

typedef struct graph {
    uint32_t n, e, maxdeg;
    float side, radius;
    float *x, *y;
    uint32_t *off;            /* n + 1 */
    uint32_t *nbr;            /* e */
    float *range, *vx, *vy, *lag, *heading;   /* e each */
} graph;

static float wrap(float d, float side)
{
    if (d > 0.5f * side) d -= side;
    else if (d < -0.5f * side) d += side;
    return d;
}

static void graph_build(graph *g, uint32_t n, double k)
{
    uint32_t i, c, gx, gy, ncell, pass;
    uint32_t *cell_start, *cell_item, *cell_of;
    double side = sqrt((double)n), r = sqrt(k / 3.14159265358979323846);
    g->n = n;
    g->side = (float)side;
    g->radius = (float)r;
    g->x = xmalloc(n * sizeof(float));
    g->y = xmalloc(n * sizeof(float));
    for (i = 0; i < n; i++) {
        g->x[i] = (float)(urand() * side);
        g->y[i] = (float)(urand() * side);
    }
    /* a grid of cells at least r wide; with fewer than 3 cells a side, every pair is checked */
    gx = (uint32_t)(side / r);
    if (gx < 3) gx = 1;
    gy = gx;
    ncell = gx * gy;
    cell_start = xmalloc((ncell + 1) * sizeof(uint32_t));
    cell_item = xmalloc(n * sizeof(uint32_t));
    cell_of = xmalloc(n * sizeof(uint32_t));
    memset(cell_start, 0, (ncell + 1) * sizeof(uint32_t));
    for (i = 0; i < n; i++) {
        uint32_t cx = (uint32_t)(g->x[i] / side * gx), cy = (uint32_t)(g->y[i] / side * gy);
        if (cx >= gx) cx = gx - 1;
        if (cy >= gy) cy = gy - 1;
        cell_of[i] = cy * gx + cx;
        cell_start[cell_of[i] + 1]++;
    }
    for (c = 0; c < ncell; c++) cell_start[c + 1] += cell_start[c];
    {
        uint32_t *fill = xmalloc(ncell * sizeof(uint32_t));
        memcpy(fill, cell_start, ncell * sizeof(uint32_t));
        for (i = 0; i < n; i++) cell_item[fill[cell_of[i]]++] = i;
        free(fill);
    }
    g->off = xmalloc((n + 1) * sizeof(uint32_t));
    g->nbr = NULL;
    /* pass 0 counts, pass 1 fills */
    for (pass = 0; pass < 2; pass++) {
        uint32_t e = 0;
        for (i = 0; i < n; i++) {
            uint32_t cx = cell_of[i] % gx, cy = cell_of[i] / gx;
            int dx, dy, span = gx == 1 ? 0 : 1;
            g->off[i] = e;
            for (dy = -span; dy <= span; dy++) {
                for (dx = -span; dx <= span; dx++) {
                    uint32_t ccx = (cx + gx + (uint32_t)(dx + 1) - 1u) % gx;
                    uint32_t ccy = (cy + gy + (uint32_t)(dy + 1) - 1u) % gy;
                    uint32_t cc = ccy * gx + ccx, t;
                    for (t = cell_start[cc]; t < cell_start[cc + 1]; t++) {
                        uint32_t j = cell_item[t];
                        float ddx, ddy, d2;
                        if (j == i) continue;
                        ddx = wrap(g->x[j] - g->x[i], g->side);
                        ddy = wrap(g->y[j] - g->y[i], g->side);
                        d2 = ddx * ddx + ddy * ddy;
                        if (d2 > g->radius * g->radius) continue;
                        if (pass == 1) {
                            g->nbr[e] = j;
                            g->range[e] = sqrtf(d2);
                            g->vx[e] = ddx;
                            g->vy[e] = ddy;
                            g->lag[e] = 0.1f * (float)(j % 3u);
                            g->heading[e] = 0.0f;   /* every robot faces along x */
                        }
                        e++;
                    }
                }
            }
        }
        g->off[n] = e;
        if (pass == 0) {
            g->e = e;
            g->nbr = xmalloc(e * sizeof(uint32_t));
            g->range = xmalloc(e * sizeof(float));
            g->vx = xmalloc(e * sizeof(float));
            g->vy = xmalloc(e * sizeof(float));
            g->lag = xmalloc(e * sizeof(float));
            g->heading = xmalloc(e * sizeof(float));
        }
    }
    g->maxdeg = 0;
    for (i = 0; i < n; i++)
        if (g->off[i + 1] - g->off[i] > g->maxdeg) g->maxdeg = g->off[i + 1] - g->off[i];
    free(cell_start);
    free(cell_item);
    free(cell_of);
}

static void graph_free(graph *g)
{
    free(g->x); free(g->y); free(g->off); free(g->nbr);
    free(g->range); free(g->vx); free(g->vy); free(g->lag); free(g->heading);
}

/* ---- a swarm of VMs over the graph ---- */

typedef struct swarm {
    const graph *g;
    const ps_program *prog;
    uint32_t nexport, stride, parity;
    uint8_t *robots_mem;
    uint8_t *robots;          /* n robots at `stride` bytes, from a 64-byte boundary in robots_mem */
    void *scratch_mem;
    ps_scratch *scratch;
    float *pub[2];            /* pub[b][i * nexport ..]: what robot i published into buffer b */
    const float **ptrs[2];    /* ptrs[b][edge]: the neighbour's exports in buffer b */
    uint32_t cur;             /* the robot being stepped */
    uint32_t round;
    float sink;               /* actuator values land here */
} swarm;

static void hal_sense(void *ctx, ps_sensor which, float *out, uint32_t n)
{
    const swarm *s = ctx;
    uint32_t k;
    for (k = 0; k < n; k++) out[k] = 0.0f;
    if (which == PS_SENSE_COMM_RANGE && n) out[0] = s->g->radius;
    if (which == PS_SENSE_COORD && n >= 2) {
        out[0] = s->g->x[s->cur];
        out[1] = s->g->y[s->cur];
    }
}

static void hal_actuate(void *ctx, ps_actuator which, const float *values, uint32_t n)
{
    swarm *s = ctx;
    (void)which;
    if (n) s->sink += values[0];
}

static uint32_t hal_clock(void *ctx)
{
    const swarm *s = ctx;
    return s->round * PERIOD_US;
}

static void hal_neighbours(void *ctx, ps_nbr_table *t)
{
    const swarm *s = ctx;
    const graph *g = s->g;
    uint32_t a = g->off[s->cur];
    t->count = g->off[s->cur + 1] - a;
    t->range = g->range + a;
    t->vec_x = g->vx + a;
    t->vec_y = g->vy + a;
    t->lag = g->lag + a;
    t->heading = g->heading + a;
    t->exports = s->ptrs[s->parity] + a;
}

static void hal_send(void *ctx, const float *exports, uint32_t n)
{
    const swarm *s = ctx;
    float *dst = s->pub[s->parity ^ 1u] + (size_t)s->cur * s->nexport;
    uint32_t k;
    for (k = 0; k < n; k++) dst[k] = exports[k];
}

static const ps_hal bench_hal = {hal_sense, hal_actuate, hal_clock, hal_neighbours, hal_send, NULL};

static uint8_t *read_file(const char *path, uint32_t *len)
{
    FILE *f = fopen(path, "rb");
    uint8_t *buf;
    long n;
    if (!f) die(path);
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    buf = xmalloc((size_t)n);
    if (fread(buf, 1, (size_t)n, f) != (size_t)n) die(path);
    fclose(f);
    *len = (uint32_t)n;
    return buf;
}

static void swarm_init(swarm *s, const graph *g, const ps_program *prog, float init_export)
{
    uint32_t i, b, size;
    size_t k;
    memset(s, 0, sizeof *s);
    s->g = g;
    s->prog = prog;
    s->nexport = prog->nexport;
    /* robots packed at the smallest stride the VM allows, as the simulator keeps them */
    s->stride = (ps_vm_size(prog) + (PS_ALIGN - 1u)) & ~(uint32_t)(PS_ALIGN - 1u);
    s->robots_mem = xmalloc((size_t)g->n * s->stride + 64);
    s->robots = s->robots_mem + ((64u - ((uintptr_t)s->robots_mem & 63u)) & 63u);
    for (i = 0; i < g->n; i++)
        if (!ps_vm_init(s->robots + (size_t)i * s->stride, s->stride, prog, i, 1u)) die("ps_vm_init");
    size = ps_scratch_size(prog, g->maxdeg);
    s->scratch_mem = xmalloc(size);
    s->scratch = ps_scratch_init(s->scratch_mem, size, prog, g->maxdeg);
    if (!s->scratch) die("ps_scratch_init");
    for (b = 0; b < 2; b++) {
        s->pub[b] = xmalloc(((size_t)g->n * s->nexport + 1) * sizeof(float));
        for (k = 0; k < (size_t)g->n * s->nexport; k++) s->pub[b][k] = init_export;
        s->ptrs[b] = xmalloc(((size_t)g->e + 1) * sizeof(float *));
        for (k = 0; k < g->e; k++) s->ptrs[b][k] = s->pub[b] + (size_t)g->nbr[k] * s->nexport;
    }
}

static void swarm_free(swarm *s)
{
    free(s->pub[0]); free(s->pub[1]); free(s->ptrs[0]); free(s->ptrs[1]);
    free(s->scratch_mem);
    free(s->robots_mem);
}

static void swarm_rounds(swarm *s, uint32_t rounds)
{
    uint32_t r, i, n = s->g->n;
    for (r = 0; r < rounds; r++) {
        s->round++;
        for (i = 0; i < n; i++) {
            ps_status st;
            s->cur = i;
            st = ps_vm_round((ps_vm *)(void *)(s->robots + (size_t)i * s->stride), s->scratch,
                             &bench_hal, s, PS_DEFAULT_BUDGET);
            if (st != PS_OK) die(ps_status_name(st));
        }
        s->parity ^= 1u;
    }
}

/* ---- distance-to by hand ---- */

typedef struct hand {
    const graph *g;
    float *d[2];
    uint8_t *source;
    uint32_t parity;
} hand;

static void hand_init(hand *h, const graph *g)
{
    uint32_t i;
    h->g = g;
    h->d[0] = xmalloc(g->n * sizeof(float));
    h->d[1] = xmalloc(g->n * sizeof(float));
    h->source = xmalloc(g->n);
    for (i = 0; i < g->n; i++) {
        h->d[0][i] = h->d[1][i] = INFINITY;
        h->source[i] = i == 0;
    }
    h->parity = 0;
}

static void hand_rounds(hand *h, uint32_t rounds)
{
    const graph *g = h->g;
    const uint32_t *off = g->off, *nbr = g->nbr;
    const float *range = g->range;
    const uint8_t *source = h->source;
    uint32_t r, i, k, n = g->n;
    for (r = 0; r < rounds; r++) {
        const float *d_old = h->d[h->parity];
        float *d_new = h->d[h->parity ^ 1u];
        for (i = 0; i < n; i++) {
            float m = INFINITY;
            for (k = off[i]; k < off[i + 1]; k++) {
                float v = d_old[nbr[k]] + range[k];
                m = v < m ? v : m;
            }
            d_new[i] = source[i] ? 0.0f : m;
        }
        h->parity ^= 1u;
    }
}

/* ---- timing ---- */

typedef void (*step_fn)(void *obj, uint32_t rounds);
static void step_swarm(void *o, uint32_t r) { swarm_rounds(o, r); }
static void step_hand(void *o, uint32_t r) { hand_rounds(o, r); }

static uint32_t fixed_rounds;   /* --rounds: 0 to calibrate */

/* rounds that take at least `seconds` (from one timed round) */
static uint32_t calibrate(step_fn step, void *obj, double seconds)
{
    double t0 = now_s(), t1;
    uint32_t rounds;
    if (fixed_rounds) return fixed_rounds;
    step(obj, 1);
    t1 = now_s();
    rounds = (uint32_t)(seconds / (t1 - t0 > 1e-9 ? t1 - t0 : 1e-9)) + 1u;
    return rounds < 2 ? 2 : rounds;
}

static double timed(step_fn step, void *obj, uint32_t n, uint32_t rounds)
{
    double t0 = now_s(), t1;
    step(obj, rounds);
    t1 = now_s();
    return (double)n * rounds / (t1 - t0);
}

/* robot-rounds per second of up to two subjects, the best of `reps` runs of at least
 * `seconds` each, their runs interleaved so that both see the same machine */
static void measure(step_fn step[2], void *obj[2], int nsub, uint32_t n, double seconds, int reps,
                    double best[2])
{
    uint32_t rounds[2];
    int rep, k;
    for (k = 0; k < nsub; k++) {
        rounds[k] = calibrate(step[k], obj[k], seconds);
        best[k] = 0.0;
    }
    for (rep = 0; rep < reps; rep++) {
        for (k = 0; k < nsub; k++) {
            double rate = timed(step[k], obj[k], n, rounds[k]);
            if (rate > best[k]) best[k] = rate;
        }
    }
}

int main(int argc, char **argv)
{
    double seconds = 0.3;
    int reps = 3, a = 1, which, check = 1;
    uint64_t seed = 1;
    const char *paths[3];
    uint8_t *bytes[3];
    uint32_t len[3];
    ps_program progs[3];
    ps_error err;

    while (a < argc && argv[a][0] == '-' && argv[a][1] == '-') {
        if (!strcmp(argv[a], "--seconds") && a + 1 < argc) seconds = atof(argv[++a]);
        else if (!strcmp(argv[a], "--reps") && a + 1 < argc) reps = atoi(argv[++a]);
        else if (!strcmp(argv[a], "--seed") && a + 1 < argc) seed = (uint64_t)atoll(argv[++a]);
        else if (!strcmp(argv[a], "--rounds") && a + 1 < argc) fixed_rounds = (uint32_t)atol(argv[++a]);
        else if (!strcmp(argv[a], "--no-check")) check = 0;
        else die("usage: vm_micro [--seconds S] [--reps R] [--seed X] DIST GRAD DISP N K [N K ...]");
        a++;
    }
    if (argc - a < 5 || (argc - a - 3) % 2) die("usage: vm_micro [options] DIST GRAD DISP N K [N K ...]");
    for (which = 0; which < 3; which++) {
        paths[which] = argv[a++];
        bytes[which] = read_file(paths[which], &len[which]);
        if (ps_program_load(&progs[which], bytes[which], len[which], &err) != PS_OK) {
            fprintf(stderr, "%s: %s\n", paths[which], err.message);
            return 2;
        }
    }
    for (; a + 1 < argc; a += 2) {
        uint32_t n = (uint32_t)atol(argv[a]), i;
        double k = atof(argv[a + 1]), best[2], dist_vm, dist_c, grad_vm, disp_vm;
        step_fn steps[2];
        void *objs[2];
        graph g;
        swarm s;
        hand h;
        rng_state = seed;
        graph_build(&g, n, k);

        /* distance-to: check the VM against the hand loop, then time both */
        swarm_init(&s, &g, &progs[0], INFINITY);
        hand_init(&h, &g);
        swarm_rounds(&s, 6);
        hand_rounds(&h, 6);
        for (i = 0; check && i < n; i++) {
            const float *out = ps_vm_output((ps_vm *)(void *)(s.robots + (size_t)i * s.stride));
            if (memcmp(out, &h.d[h.parity][i], sizeof(float)) != 0) {
                fprintf(stderr, "robot %u: VM %g, hand-written %g\n", i, out[0], h.d[h.parity][i]);
                die("distance-to: the VM and the hand-written loop disagree");
            }
        }
        steps[0] = step_swarm; objs[0] = &s;
        steps[1] = step_hand; objs[1] = &h;
        measure(steps, objs, 2, n, seconds, reps, best);
        dist_vm = best[0];
        dist_c = best[1];
        swarm_free(&s);
        free(h.d[0]); free(h.d[1]); free(h.source);

        swarm_init(&s, &g, &progs[1], INFINITY);
        objs[0] = &s;
        measure(steps, objs, 1, n, seconds, reps, best);
        grad_vm = best[0];
        swarm_free(&s);

        swarm_init(&s, &g, &progs[2], 0.0f);
        measure(steps, objs, 1, n, seconds, reps, best);
        disp_vm = best[0];
        if (s.sink != s.sink) fprintf(stderr, "(disperse sink is NaN)\n");
        swarm_free(&s);

        printf("n=%u k=%g deg=%.2f cap=%u dist_vm=%.0f dist_c=%.0f grad_vm=%.0f disp_vm=%.0f\n",
               n, k, (double)g.e / n, g.maxdeg, dist_vm, dist_c, grad_vm, disp_vm);
        fflush(stdout);
        graph_free(&g);
    }
    for (which = 0; which < 3; which++) free(bytes[which]);
    return 0;
}
