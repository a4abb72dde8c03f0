/* world_check.c: a standalone driver that runs the simulated world (sim/engine/'s C)
 * for tests/test_world_sanitized.py, built with AddressSanitizer and UBSan.
 *
 *   world_check run PROG.psb N SEED TICKS RADIUS THREADS [OPTION ...]
 *       a random layout of N non-overlapping disks of RADIUS in an arena with a circle and a
 *       rectangle, a disk light and a point light, one scripted robot, failures, reboots and
 *       pauses mid-run; after every ps_world_run call it checks the world (see check_after) and
 *       at the end prints "checksum HEX" over the final state, the same for any THREADS.
 *       OPTION: sync | async (the default), comm=R, speed=V (max_speed), turn=W (turn_rate),
 *       period=S, loss=P, growth=P, noise=S, jitter=J, drift=D, delay=S, spacing=S (metres per
 *       robot across the layout), cap=K (nbr_capacity; default the most any robot has, as
 *       Swarm), budget=B, history=H, batch=K (ticks per ps_world_run call), trace=K (trace every 97th robot into
 *       per-thread rings of K records), nofail, noscript, noarena.
 *   world_check poke PROG.psb SEED THREADS
 *       hostile values, one small world each: NaN, infinite and huge velocities, headings and
 *       positions; robots inside walls and obstacles or on top of each other; radius 0;
 *       max_speed 0 with scripts, a script of one waypoint; comm range 0 and infinite; no
 *       neighbour room, a budget of 1, a history of 1 behind a long delay; lists that outgrow
 *       their arrays; microsecond ticks, the widest clocks, world time past 2^32 us; a radius
 *       whose square overflows; a single robot. ps_world_run,
 *       ps_world_neighbours, ps_world_max_degree and ps_world_reset_robot must neither crash
 *       nor trip a sanitizer, and what the world promises for such robots still holds (finite
 *       stays finite, overlapping never closer).
 *
 * The host's part is the binding's (sim/binding.py), array for array and size for size, so an
 * overrun of any of them lands in AddressSanitizer's redzone: each array is its own malloc,
 * made once when a world is built. The one exception is Swarm's: neighbour lists that outgrow
 * csr_cap are made anew between ps_world_run calls, exactly as large as Swarm.run makes them.
 * Exit status: 0, 1 on a violated check (each described on stderr), 2 on a usage error.
 */
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ps_vm.h"
#include "opcodes.h"
#include "world.h"

#define CHECK_NAME "world_check"
#include "check.h"

#define U32_MAX 0xFFFFFFFFu
#define MIN_ROBOTS_PER_THREAD 32u  /* sim/world.py: at most one thread per 32 robots */
#define EPS 1e-5                   /* metres of rounding allowed in the geometric checks */
#define PI 3.14159265358979323846

/* ---- small helpers ---- */


/* xorshift32: the driver's own randomness (layouts, pokes), never the world's */
typedef struct rng {
    uint32_t s;
} rng;

static uint32_t rnd(rng *r)
{
    uint32_t x = r->s;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return r->s = x;
}

static double unit(rng *r) { return (double)(rnd(r) >> 8) * (1.0 / 16777216.0); }

static void seed_rng(rng *r, uint32_t seed, uint32_t purpose)
{
    int i;
    r->s = seed * 2654435761u + purpose * 0x85EBCA6Bu + 0x9E3779B9u;
    if (!r->s) r->s = 1;
    for (i = 0; i < 8; i++) (void)rnd(r);
}

static uint64_t fnv(uint64_t h, const void *p, size_t n)
{
    const uint8_t *b = (const uint8_t *)p;
    size_t i;
    for (i = 0; i < n; i++) h = (h ^ b[i]) * 0x100000001B3ull;
    return h;
}


static uint32_t micros(double seconds) { return (uint32_t)floor(seconds * 1e6 + 0.5); }

/* ---- the world's configuration: World's fields that matter here ---- */

typedef struct config {
    uint32_t n, seed, threads, cap, budget, history, trace;
    int sync, arena, script;
    float radius, comm, speed, turn, period, loss, growth, noise, jitter, drift, delay;
    double spacing;
} config;

static void defaults(config *c, uint32_t n, uint32_t seed, float radius, uint32_t threads)
{
    memset(c, 0, sizeof *c);
    c->n = n;
    c->seed = seed;
    c->radius = radius;
    c->threads = threads;
    c->cap = U32_MAX;  /* the most neighbours any robot has at the start */
    c->budget = PS_DEFAULT_BUDGET;
    c->arena = 1;
    c->script = 1;
    c->comm = 1.0f;
    c->speed = 0.5f;
    c->period = 0.1f;
    c->loss = 0.1f;
    c->growth = 0.2f;
    c->noise = 0.01f;
    c->jitter = 0.2f;
    c->drift = 0.05f;
    c->delay = 0.01f;
    c->spacing = 0.4;
}

/* ---- a host: every array a ps_world points into ---- */

#define MAX_ARRAYS 256  /* the world's arrays, ten per thread, the checks' own */

typedef struct obstacle_set {
    float arena[4];
    float circle[3];
    float rect[4];
    float lights[2][5];
} obstacle_set;

typedef struct host {
    ps_world w;
    ps_program prog;
    uint8_t *bytes;
    void *arrays[MAX_ARRAYS];
    int narrays;
    uint32_t *probe_offset, *probe_width;
    uint8_t *traced;
    float *circles, *rects, *lights, *drive_path;
    uint32_t *drive_robot, *drive_start;
    uint8_t *driven;
    ps_worker *workers;
    uint32_t traced_records, trace_dropped, csr_grows;
} host;

/* A zeroed array of count x size bytes, freed with the host. At least one byte, as numpy's
 * empty arrays still have an address. */
static void *take(host *h, size_t count, size_t size)
{
    void *p;
    if (size && count > SIZE_MAX / size) die("an array too large");
    if (h->narrays == MAX_ARRAYS) die("too many arrays");
    p = calloc(count * size != 0 ? count * size : 1, 1);
    if (!p) die("out of memory");
    if ((uintptr_t)p % PS_ALIGN) die("malloc gave memory less aligned than PS_ALIGN");
    h->arrays[h->narrays++] = p;
    return p;
}

/* Binding.grow_lists (sim/binding.py): lists for `needed` entries and an eighth more. */
static void grow_csr(host *h, uint64_t needed)
{
    ps_world *w = &h->w;
    uint64_t cap = needed + needed / 8u + 16u;
    if (cap > U32_MAX) cap = U32_MAX;
    if (needed > U32_MAX) cap = 16;  /* lists that do not fit in 32-bit offsets: the grid only */
    free(w->csr_list);
    free(w->csr_range);
    w->csr_list = (uint32_t *)malloc((size_t)cap * sizeof(uint32_t));
    w->csr_range = (float *)malloc((size_t)cap * sizeof(float));
    if (!w->csr_list || !w->csr_range) die("out of memory");
    if (w->uses & PS_USES_VEC) {  /* still robots' vectors, as Swarm gives them */
        free(w->csr_vec_x);
        free(w->csr_vec_y);
        w->csr_vec_x = (float *)malloc((size_t)cap * sizeof(float));
        w->csr_vec_y = (float *)malloc((size_t)cap * sizeof(float));
        if (!w->csr_vec_x || !w->csr_vec_y) die("out of memory");
    }
    w->csr_cap = (uint32_t)cap;
    w->csr_needed = needed <= U32_MAX ? 0 : needed;
}

static void release(host *h)
{
    ps_pool_destroy(h->w.pool);  /* joins the helpers: LeakSanitizer checks they are gone */
    free(h->w.csr_list);
    free(h->w.csr_range);
    free(h->w.csr_vec_x);
    free(h->w.csr_vec_y);
    while (h->narrays) free(h->arrays[--h->narrays]);
    free(h->bytes);
}

/* What the program's code reads (sim/binding.py's uses) and each probe's widest PROBE (probe_widths). */
static uint32_t scan_code(const ps_program *p, uint32_t *widths)
{
    uint32_t pc = 0, uses = 0;
    while (pc < p->code_len) {  /* verified code is a run of whole instructions, fused ones by their parts */
        const uint32_t op = ps_op_first(p->code[pc]);
        if (op == PS_OP_FRANGE) uses |= PS_USES_RANGE;
        if (op == PS_OP_FVEC) uses |= PS_USES_VEC;
        if (op == PS_OP_FLAG) uses |= PS_USES_LAG;
        if (op == PS_OP_FHEADING) uses |= PS_USES_HEADING;
        if (op == PS_OP_PROBE && widths && p->code[pc + 1] < p->nprobe && widths[p->code[pc + 1]] < p->code[pc + 2])
            widths[p->code[pc + 1]] = p->code[pc + 2];
        pc += ps_op_size(op);
    }
    return uses;
}

/* The arena, obstacles and lights of a layout L metres across. */
static void scenery(obstacle_set *o, double side)
{
    const float L = (float)side;
    o->arena[0] = 0.0f;
    o->arena[1] = 0.0f;
    o->arena[2] = L;
    o->arena[3] = L;
    o->circle[0] = 0.3f * L;
    o->circle[1] = 0.35f * L;
    o->circle[2] = 0.08f * L;
    o->rect[0] = 0.6f * L;
    o->rect[1] = 0.55f * L;
    o->rect[2] = 0.78f * L;
    o->rect[3] = 0.7f * L;
    o->lights[0][0] = 0.0f;  /* a disk */
    o->lights[0][1] = 0.7f * L;
    o->lights[0][2] = 0.2f * L;
    o->lights[0][3] = 0.1f * L;
    o->lights[0][4] = 1.0f;
    o->lights[1][0] = 1.0f;  /* a point */
    o->lights[1][1] = 0.2f * L;
    o->lights[1][2] = 0.8f * L;
    o->lights[1][3] = 0.15f * L;
    o->lights[1][4] = 0.8f;
}

/* ---- geometry the checks share ---- */

/* The clearance of a disk of radius r at (x, y) from the arena's walls and the obstacles:
 * negative when it overlaps one (a robot wholly inside an obstacle: the most negative). */
static double clearance(const ps_world *w, double x, double y)
{
    const double r = w->radius;
    double best = INFINITY, d;
    uint32_t k;
    if (w->has_arena) {
        d = x - r - w->arena[0];
        if (d < best) best = d;
        d = w->arena[2] - (x + r);
        if (d < best) best = d;
        d = y - r - w->arena[1];
        if (d < best) best = d;
        d = w->arena[3] - (y + r);
        if (d < best) best = d;
    }
    for (k = 0; k < w->ncircles; k++) {
        const float *c = w->circles + 3 * (size_t)k;
        d = hypot(x - c[0], y - c[1]) - c[2] - r;
        if (d < best) best = d;
    }
    for (k = 0; k < w->nrects; k++) {
        const float *q = w->rects + 4 * (size_t)k;
        const double cx = x < q[0] ? q[0] : x > q[2] ? q[2] : x, cy = y < q[1] ? q[1] : y > q[3] ? q[3] : y;
        d = (x > q[0] && x < q[2] && y > q[1] && y < q[3]) ? -r : hypot(x - cx, y - cy) - r;
        if (d < best) best = d;
    }
    return best;
}

/* Buckets of robots by position, cells at least `reach` wide: every pair closer than reach is
 * in the same or adjacent cells (positions beyond the cells are clamped to the edge ones, which
 * keeps that true). The driver's own, so the checks do not lean on the grid they check. */
typedef struct buckets {
    uint32_t cols, rows, cap_cells;
    double x0, y0, cell;
    uint32_t *head;  /* cap_cells: the first robot of each cell, U32_MAX for none */
    uint32_t *next;  /* n */
} buckets;

static void buckets_make(host *h, buckets *b, uint32_t n)
{
    b->cap_cells = 4u * n + 16u;
    b->head = (uint32_t *)take(h, b->cap_cells, sizeof(uint32_t));
    b->next = (uint32_t *)take(h, n, sizeof(uint32_t));
}

static void buckets_clear(buckets *b, double x0, double y0, double x1, double y1, double reach)
{
    uint32_t c;
    b->x0 = x0;
    b->y0 = y0;
    b->cell = reach > 1e-9 ? reach : 1e-9;
    while ((floor((x1 - x0) / b->cell) + 1.0) * (floor((y1 - y0) / b->cell) + 1.0) > (double)b->cap_cells)
        b->cell *= 2.0;
    b->cols = (uint32_t)(floor((x1 - x0) / b->cell) + 1.0);
    b->rows = (uint32_t)(floor((y1 - y0) / b->cell) + 1.0);
    for (c = 0; c < b->cols * b->rows; c++) b->head[c] = U32_MAX;
}

static uint32_t bucket_axis(double v, double v0, double cell, uint32_t count)
{
    const double f = floor((v - v0) / cell);
    return !(f > 0.0) ? 0u : f < (double)count ? (uint32_t)f : count - 1u;
}

static void bucket_of(const buckets *b, double x, double y, uint32_t *cx, uint32_t *cy)
{
    *cx = bucket_axis(x, b->x0, b->cell, b->cols);
    *cy = bucket_axis(y, b->y0, b->cell, b->rows);
}

static void buckets_put(buckets *b, uint32_t i, double x, double y)
{
    uint32_t cx, cy;
    bucket_of(b, x, y, &cx, &cy);
    b->next[i] = b->head[cy * b->cols + cx];
    b->head[cy * b->cols + cx] = i;
}

/* The robot nearest (x, y) among those in the buckets within one cell, other than `self` and
 * those flagged in `skip` (NULL: none), and its distance (infinite for none). */
static double nearest(const buckets *b, const float *pos, uint32_t self, double x, double y, const uint8_t *skip,
                      uint32_t *who)
{
    uint32_t cx, cy, gx, gy;
    double best = INFINITY;
    bucket_of(b, x, y, &cx, &cy);
    *who = U32_MAX;
    for (gy = cy ? cy - 1 : 0; gy <= cy + 1 && gy < b->rows; gy++)
        for (gx = cx ? cx - 1 : 0; gx <= cx + 1 && gx < b->cols; gx++) {
            uint32_t j;
            for (j = b->head[gy * b->cols + gx]; j != U32_MAX; j = b->next[j]) {
                const double d = hypot(x - pos[2 * (size_t)j], y - pos[2 * (size_t)j + 1]);
                if (j != self && !(skip && skip[j]) && d < best) {
                    best = d;
                    *who = j;
                }
            }
        }
    return best;
}

/* ---- building a world, as World.resolve and the binding do ---- */

/* Random non-overlapping disks clear of the walls and obstacles (layouts.py's random layout
 * does the same with a margin of the radius), with a little room so float rounding cannot
 * make them touch. */
static void random_layout(host *h, const config *c, float *pos, const obstacle_set *o, double side)
{
    const double r = c->radius, room = 2.0 * r + 1e-4;
    buckets b;
    rng g;
    uint32_t i, tries;
    ps_world walls;  /* only what clearance() reads */
    memset(&walls, 0, sizeof walls);
    walls.radius = c->radius;
    walls.has_arena = 1;
    memcpy(walls.arena, o->arena, sizeof walls.arena);
    walls.circles = o->circle;
    walls.ncircles = 1;
    walls.rects = o->rect;
    walls.nrects = 1;
    seed_rng(&g, c->seed, 1);
    buckets_make(h, &b, c->n);
    buckets_clear(&b, 0.0, 0.0, side, side, room);
    for (i = 0; i < c->n; i++) {
        for (tries = 0;; tries++) {
            const float x = (float)(unit(&g) * side), y = (float)(unit(&g) * side);
            uint32_t who;
            if (tries > 100000u) die("the layout does not fit: more spacing");
            if (clearance(&walls, x, y) < 1e-4) continue;
            if (r > 0.0 && nearest(&b, pos, U32_MAX, x, y, NULL, &who) < room) continue;
            pos[2 * (size_t)i] = x;
            pos[2 * (size_t)i + 1] = y;
            buckets_put(&b, i, x, y);
            break;
        }
    }
}

/* Sets up h->w for configuration c: what World.resolve and sim/binding.py do with a World, in their order. */
static void build(host *h, const config *c, const char *path)
{
    ps_world *w = &h->w;
    const uint32_t n = c->n;
    obstacle_set o;
    uint32_t len, i, k, vm_stride, msg_stride, cap_cells, threads, cap, most, nprobe, stride = 0;
    uint32_t *widths;
    double side, pmin = INFINITY, pmax = 0.0, shortest = INFINITY;
    uint64_t total = 0;
    ps_error err;
    rng g;

    memset(h, 0, sizeof *h);
    if (n < 1) die("a world needs a robot");
    h->bytes = read_file(path, &len, malloc);
    if (ps_program_load(&h->prog, h->bytes, len, &err) != PS_OK) {
        fprintf(stderr, "%s %u %s\n", ps_status_name(err.status), err.offset, err.message);
        die("the program does not load");
    }
    side = c->spacing * sqrt((double)n) * 1.1 + 8.0 * c->radius;  /* room for the obstacles */
    scenery(&o, side);
    seed_rng(&g, c->seed, 2);

    w->prog = &h->prog;
    w->n = n;
    w->seed = c->seed;
    w->budget = c->budget;
    w->pos = (float *)take(h, 2 * (size_t)n, sizeof(float));
    w->grid_pos = (float *)take(h, 2 * (size_t)n, sizeof(float));
    random_layout(h, c, w->pos, &o, side);
    w->heading = (float *)take(h, n, sizeof(float));
    w->light = (float *)take(h, n, sizeof(float));
    w->button = (float *)take(h, n, sizeof(float));
    w->bump = (float *)take(h, n, sizeof(float));
    w->alive = (uint8_t *)take(h, n, 1);
    w->period = (float *)take(h, n, sizeof(float));
    w->jitter = (float *)take(h, n, sizeof(float));
    w->drift = (float *)take(h, n, sizeof(float));
    w->next_us = (uint64_t *)take(h, n, sizeof(uint64_t));
    for (i = 0; i < n; i++) {
        /* async robots' periods differ by up to 10%, so each clock is computed on its own */
        const double p = c->sync ? c->period : c->period * (0.9 + 0.2 * unit(&g));
        w->heading[i] = (float)(unit(&g) * 2.0 * PI - PI);
        w->alive[i] = 1;
        w->period[i] = (float)p;
        w->jitter[i] = c->sync ? 0.0f : c->jitter;
        w->drift[i] = c->sync ? 0.0f : (float)((2.0 * unit(&g) - 1.0) * c->drift);
        w->next_us[i] = c->sync ? 0 : (uint64_t)floor(unit(&g) * w->period[i] * 1e6 + 0.5);
        if (w->period[i] < pmin) pmin = w->period[i];
        if (w->period[i] > pmax) pmax = w->period[i];
        if (w->period[i] * (1.0 - w->jitter[i]) / (1.0 + w->drift[i]) * 1e6 < shortest)
            shortest = w->period[i] * (1.0 - w->jitter[i]) / (1.0 + w->drift[i]) * 1e6;
    }
    w->tick_us = micros(c->sync ? w->period[0] : pmin / 4.0);
    if (w->tick_us < 1) die("a tick must be at least a microsecond");
    w->comm_range = c->comm;
    w->loss = c->sync ? 0.0f : c->loss;
    w->loss_growth = c->sync ? 0.0f : c->growth;
    w->noise = c->sync ? 0.0f : c->noise;
    w->delay_us = c->sync ? 0 : micros(c->delay);
    w->timeout_us = micros(pmax * (c->sync ? 1 : 3));
    if (c->history)
        w->history = c->history;
    else if (c->sync)
        w->history = 1;
    else {
        const double need = ceil((w->timeout_us + (double)w->delay_us) / (shortest > 1.0 ? shortest : 1.0)) + 1.0;
        w->history = need > 64.0 ? 64u : need < 2.0 ? 2u : (uint32_t)need;
    }
    w->outputs = (float *)take(h, n, h->prog.out_width * sizeof(float));
    w->rgb = (float *)take(h, n, 3 * sizeof(float));
    w->velocity = (float *)take(h, n, 2 * sizeof(float));

    nprobe = h->prog.nprobe;
    widths = (uint32_t *)take(h, nprobe ? nprobe : 1, sizeof(uint32_t));
    w->uses = scan_code(&h->prog, widths);
    if (w->uses & PS_USES_VEC) w->list_heading = (float *)take(h, n, sizeof(float));
    h->probe_width = widths;
    h->probe_offset = (uint32_t *)take(h, nprobe ? nprobe : 1, sizeof(uint32_t));
    for (k = 0; k < nprobe; k++) {
        h->probe_offset[k] = stride;
        stride += widths[k];
    }
    w->probe_width = h->probe_width;
    w->probe_offset = h->probe_offset;
    w->probe_stride = stride;
    w->probes = (float *)take(h, n, (stride ? stride : 1) * sizeof(float));
    for (i = 0; i < n * (stride ? stride : 1); i++) w->probes[i] = NAN;  /* never set: nan */
    w->status = (int32_t *)take(h, n, sizeof(int32_t));
    w->pc = (uint32_t *)take(h, n, sizeof(uint32_t));
    w->drops = (uint32_t *)take(h, n, sizeof(uint32_t));
    msg_stride = ps_world_msg_stride(w->history, h->prog.nexport);
    w->msg_stride = msg_stride;
    w->msg = (uint8_t *)take(h, n, msg_stride);
    w->pub = (float *)take(h, n, (h->prog.nexport ? h->prog.nexport : 1) * sizeof(float));
    w->pub_sent = (int64_t *)take(h, n, sizeof(int64_t));
    cap_cells = 2u * n > 16u ? 2u * n : 16u;
    w->grid.cap_cells = cap_cells;
    w->grid.cell_start = (uint32_t *)take(h, (size_t)cap_cells + 1, sizeof(uint32_t));
    w->grid.order = (uint32_t *)take(h, n, sizeof(uint32_t));
    w->grid.cell_of = (uint32_t *)take(h, n, sizeof(uint32_t));
    w->grid.at = (float *)take(h, n, 2 * sizeof(float));  /* as Swarm gives it */
    w->csr_start = (uint32_t *)take(h, (size_t)n + 1, sizeof(uint32_t));
    vm_stride = (ps_vm_size(&h->prog) + PS_ALIGN - 1u) / PS_ALIGN * PS_ALIGN;
    w->vm_stride = vm_stride;
    w->vm_mem = (uint8_t *)take(h, n, vm_stride);

    /* Swarm gives a dummy entry when there is none; the counts say how many are real */
    h->circles = (float *)take(h, 3, sizeof(float));
    h->rects = (float *)take(h, 4, sizeof(float));
    h->lights = (float *)take(h, 2 * 5, sizeof(float));
    memcpy(h->circles, o.circle, sizeof o.circle);
    memcpy(h->rects, o.rect, sizeof o.rect);
    memcpy(h->lights, o.lights, sizeof o.lights);
    w->circles = h->circles;
    w->rects = h->rects;
    w->lights = h->lights;
    w->ncircles = 1;
    w->nrects = 1;
    w->nlights = 2;
    if (c->arena) {
        w->has_arena = 1;
        memcpy(w->arena, o.arena, sizeof o.arena);
    }
    if (c->script) {
        /* the last robot (the last thread's chunk) tours the arena, through the circle (where
         * the obstacle stops it) and back; it starts at its first waypoint, as Swarm puts it */
        const uint32_t s = n - 1u;
        const float *p = w->pos + 2 * (size_t)s;
        const float way[5][3] = {
            {0.0f, p[0], p[1]},
            {0.5f, o.circle[0], o.circle[1]},
            {1.5f, 0.9f * (float)side, 0.1f * (float)side},
            {3.0f, 0.5f * (float)side, 0.95f * (float)side},
            {4.0f, p[0], p[1]},
        };
        h->drive_robot = (uint32_t *)take(h, 1, sizeof(uint32_t));
        h->drive_start = (uint32_t *)take(h, 2, sizeof(uint32_t));
        h->drive_path = (float *)take(h, 5 * 3, sizeof(float));
        h->driven = (uint8_t *)take(h, n, 1);
        h->drive_robot[0] = s;
        h->drive_start[0] = 0;
        h->drive_start[1] = 5;
        memcpy(h->drive_path, way, sizeof way);
        h->driven[s] = 1;
        w->ndriven = 1;
        w->drive_robot = h->drive_robot;
        w->drive_start = h->drive_start;
        w->drive_path = h->drive_path;
        w->driven = h->driven;
    }
    w->radius = c->radius;
    w->max_speed = c->speed;
    w->turn_rate = c->turn;
    if (c->speed > 0.0f || c->script) {
        w->goal = (float *)take(h, n, 2 * sizeof(float));
        w->avoid = (float *)take(h, n, 2 * sizeof(float));
        if (w->radius > 0.0f) {  /* contact's own grid, as Swarm gives it */
            w->contact_grid.cap_cells = cap_cells;
            w->contact_grid.cell_start = (uint32_t *)take(h, (size_t)cap_cells + 1, sizeof(uint32_t));
            w->contact_grid.order = (uint32_t *)take(h, n, sizeof(uint32_t));
            w->contact_grid.cell_of = (uint32_t *)take(h, n, sizeof(uint32_t));
        }
        /* the moving world's lists, with Swarm's default skin */
        w->skin = w->comm_range / 5.0f;
        if (w->skin > 0.0f) {
            w->list_pos = (float *)take(h, n, 2 * sizeof(float));
            w->list_grid.cap_cells = cap_cells;
            w->list_grid.cell_start = (uint32_t *)take(h, (size_t)cap_cells + 1, sizeof(uint32_t));
            w->list_grid.order = (uint32_t *)take(h, n, sizeof(uint32_t));
            w->list_grid.cell_of = (uint32_t *)take(h, n, sizeof(uint32_t));
            w->list_grid.at = (float *)take(h, n, 2 * sizeof(float));
        }
    }

    most = ps_world_max_degree(w, &total);
    grow_csr(h, total);
    cap = c->cap != U32_MAX ? c->cap : most > 1u ? most : 1u;
    w->nbr_capacity = cap;

    threads = c->threads < n / MIN_ROBOTS_PER_THREAD ? c->threads : n / MIN_ROBOTS_PER_THREAD;
    if (threads < 1) threads = 1;
    if (threads > 1) {
        w->pool = ps_pool_create(threads);
        if (!w->pool) threads = 1;
    }
    w->nworkers = threads;
    h->workers = (ps_worker *)take(h, threads, sizeof(ps_worker));
    w->workers = h->workers;
    for (k = 0; k < threads; k++) {
        ps_worker *wk = &h->workers[k];
        const uint32_t size = ps_scratch_size(&h->prog, cap), room = cap ? cap : 1u;
        void *mem = take(h, size, 1);
        wk->scratch = ps_scratch_init(mem, size, &h->prog, cap);
        if (!wk->scratch) die("the VM refused the scratch memory it asked for");
        wk->nbr_index = (uint32_t *)take(h, room, sizeof(uint32_t));
        wk->nbr_exports = (const float **)take(h, room, sizeof(float *));
        wk->nbr_range = (float *)take(h, room, sizeof(float));
        wk->nbr_vec_x = (float *)take(h, room, sizeof(float));
        wk->nbr_vec_y = (float *)take(h, room, sizeof(float));
        wk->nbr_lag = (float *)take(h, room, sizeof(float));
        wk->nbr_heading = (float *)take(h, room, sizeof(float));
        wk->nbr_d2 = (float *)take(h, room, sizeof(float));
        if (c->trace) {
            wk->trace = (ps_trace_rec *)take(h, c->trace, sizeof(ps_trace_rec));
            wk->trace_values = (float *)take(h, c->trace, (h->prog.nexport ? h->prog.nexport : 1) * sizeof(float));
            wk->trace_cap = c->trace;
        }
    }
    if (c->trace) {
        h->traced = (uint8_t *)take(h, n, 1);
        for (i = 0; i < n; i += 97) h->traced[i] = 1;
        w->traced = h->traced;
    }
    if (ps_world_init(w) != PS_OK) die("ps_world_init refused the memory");
}

/* What Swarm.run does after each call: empty the trace rings, grow lists that did not fit. */
static void after_run(host *h)
{
    ps_world *w = &h->w;
    uint32_t k;
    for (k = 0; k < w->nworkers; k++) {
        h->traced_records += w->workers[k].trace_len;
        h->trace_dropped += w->workers[k].trace_dropped;
        w->workers[k].trace_len = w->workers[k].trace_dropped = 0;
    }
    if (w->csr_needed > w->csr_cap) {
        grow_csr(h, w->csr_needed);
        h->csr_grows++;
    }
}

/* ---- the checks ---- */

typedef struct checker {
    buckets b;
    float *before;          /* n x 2: positions before the latest call */
    uint8_t *crowded;       /* n: placed overlapping another robot (exempt from the overlap check) */
    uint8_t *was_alive;     /* n: alive during the latest call */
    uint32_t violations;
} checker;

static void checker_make(host *h, checker *k)
{
    const uint32_t n = h->w.n;
    buckets_make(h, &k->b, n);
    k->before = (float *)take(h, 2 * (size_t)n, sizeof(float));
    k->crowded = (uint8_t *)take(h, n, 1);
    k->was_alive = (uint8_t *)take(h, n, 1);
    k->violations = 0;
}

static void violation(checker *k, const char *fmt, ...)
{
    va_list ap;
    if (k->violations++ >= 20) return;  /* the first ones say enough */
    va_start(ap, fmt);
    fprintf(stderr, "violation: ");
    vfprintf(stderr, fmt, ap);
    fprintf(stderr, "\n");
    va_end(ap);
}

/* Sort the robots into buckets two radii wide over the arena (or where they are). */
static void bucket_robots(const ps_world *w, buckets *b)
{
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    uint32_t i;
    for (i = 0; i < w->n; i++) {
        const double x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
        if (!isfinite(x) || !isfinite(y)) continue;
        if (x < x0) x0 = x;
        if (x > x1) x1 = x;
        if (y < y0) y0 = y;
        if (y > y1) y1 = y;
    }
    if (!(x0 <= x1)) x0 = y0 = x1 = y1 = 0.0;
    buckets_clear(b, x0, y0, x1, y1, 2.0 * w->radius);
    for (i = 0; i < w->n; i++) {
        const double x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
        if (isfinite(x) && isfinite(y)) buckets_put(b, i, x, y);
    }
}

/* Before a call: mark robots placed overlapping (once), remember positions and who is alive. */
static void check_before(const ps_world *w, checker *k, int first)
{
    uint32_t i, who;
    if (first && w->radius > 0.0f) {
        bucket_robots(w, &k->b);
        for (i = 0; i < w->n; i++) {
            const double x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
            if (nearest(&k->b, w->pos, i, x, y, NULL, &who) < 2.0 * w->radius) k->crowded[i] = 1;
        }
    }
    memcpy(k->before, w->pos, 2 * (size_t)w->n * sizeof(float));
    memcpy(k->was_alive, w->alive, w->n);
}

/* After a call of `ticks` ticks: positions finite; disks inside the arena and clear of the
 * obstacles (all robots start so); no two disks that did not start overlapping overlap; failed
 * robots did not move; no robot moved further than max_speed allows; `failed` counts the
 * robots whose latest round failed. */
static void check_after(const ps_world *w, checker *k, uint32_t ticks, uint32_t returned)
{
    const double reach = (double)w->max_speed * w->tick_us * 1e-6 * ticks * (1.0 + 1e-4) + 1e-6;
    uint32_t i, who, failed = 0;
    for (i = 0; i < w->n; i++) {
        const double x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
        const double moved = hypot(x - k->before[2 * (size_t)i], y - k->before[2 * (size_t)i + 1]);
        if (w->status[i] != PS_OK) failed++;
        if (!isfinite(x) || !isfinite(y)) {
            violation(k, "robot %u at a non-finite position (%g, %g)", i, x, y);
            continue;
        }
        if (clearance(w, x, y) < -EPS) violation(k, "robot %u at (%g, %g) overlaps a wall or an obstacle", i, x, y);
        if (!k->was_alive[i] && moved != 0.0) violation(k, "failed robot %u moved by %g", i, moved);
        if (w->max_speed > 0.0f && moved > reach)
            violation(k, "robot %u moved %g, further than max_speed allows (%g)", i, moved, reach);
    }
    if (failed != returned || failed != w->failed)
        violation(k, "ps_world_run returned %u failed, w->failed is %u, the statuses say %u", returned, w->failed,
                  failed);
    if (w->radius > 0.0f) {
        bucket_robots(w, &k->b);
        for (i = 0; i < w->n; i++) {
            const double x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
            double d;
            if (k->crowded[i] || !isfinite(x) || !isfinite(y)) continue;
            d = nearest(&k->b, w->pos, i, x, y, k->crowded, &who);
            if (d < 2.0 * w->radius - EPS) violation(k, "robots %u and %u overlap: centres %g apart", i, who, d);
        }
    }
}

static uint64_t checksum(const ps_world *w)
{
    const size_t n = w->n;
    uint64_t h = 0xCBF29CE484222325ull;
    h = fnv(h, w->pos, 2 * n * sizeof(float));
    h = fnv(h, w->outputs, n * w->prog->out_width * sizeof(float));
    h = fnv(h, w->velocity, 2 * n * sizeof(float));
    h = fnv(h, w->rgb, 3 * n * sizeof(float));
    h = fnv(h, w->bump, n * sizeof(float));
    h = fnv(h, w->light, n * sizeof(float));
    h = fnv(h, w->status, n * sizeof(int32_t));
    h = fnv(h, w->pc, n * sizeof(uint32_t));
    h = fnv(h, w->next_us, n * sizeof(uint64_t));
    h = fnv(h, w->pub_sent, n * sizeof(int64_t));
    h = fnv(h, w->probes, n * (w->probe_stride ? w->probe_stride : 1) * sizeof(float));
    h = fnv(h, w->msg, n * w->msg_stride);
    if (w->avoid) h = fnv(h, w->avoid, 2 * n * sizeof(float));
    return h;
}

/* ---- run ---- */

static int option_float(const char *arg, const char *key, float *out)
{
    const size_t len = strlen(key);
    if (strncmp(arg, key, len) != 0 || arg[len] != '=') return 0;
    *out = strtof(arg + len + 1, NULL);
    return 1;
}

static int option_u32(const char *arg, const char *key, uint32_t *out)
{
    const size_t len = strlen(key);
    if (strncmp(arg, key, len) != 0 || arg[len] != '=') return 0;
    *out = (uint32_t)strtoul(arg + len + 1, NULL, 10);
    return 1;
}

static void parse_options(config *c, uint32_t *batch, int *fail, int argc, char **argv)
{
    int a;
    for (a = 8; a < argc; a++) {
        const char *s = argv[a];
        float spacing;
        if (strcmp(s, "sync") == 0) c->sync = 1;
        else if (strcmp(s, "async") == 0) c->sync = 0;
        else if (strcmp(s, "nofail") == 0) *fail = 0;
        else if (strcmp(s, "noscript") == 0) c->script = 0;
        else if (strcmp(s, "noarena") == 0) c->arena = 0;
        else if (option_float(s, "comm", &c->comm) || option_float(s, "speed", &c->speed) ||
                 option_float(s, "turn", &c->turn) ||
                 option_float(s, "period", &c->period) || option_float(s, "loss", &c->loss) ||
                 option_float(s, "growth", &c->growth) || option_float(s, "noise", &c->noise) ||
                 option_float(s, "jitter", &c->jitter) || option_float(s, "drift", &c->drift) ||
                 option_float(s, "delay", &c->delay))
            continue;
        else if (option_float(s, "spacing", &spacing)) c->spacing = spacing;
        else if (option_u32(s, "cap", &c->cap) || option_u32(s, "budget", &c->budget) ||
                 option_u32(s, "history", &c->history) || option_u32(s, "batch", batch) ||
                 option_u32(s, "trace", &c->trace))
            continue;
        else {
            fprintf(stderr, "world_check: unknown option %s\n", s);
            exit(2);
        }
    }
    /* what World and Swarm refuse, refused here too: this mode runs worlds a host can make */
    if (!(c->comm >= 0.0f) || !(c->speed >= 0.0f) || !(c->turn >= 0.0f) || !(c->radius >= 0.0f) ||
        !(c->period > 0.0f) ||
        !(c->loss >= 0.0f && c->loss <= 1.0f) || !(c->growth >= 0.0f) || !(c->noise >= 0.0f) ||
        !(c->jitter >= 0.0f && c->jitter < 1.0f) || !(c->drift >= 0.0f && c->drift < 0.5f) ||
        !(c->delay >= 0.0f) || !(c->spacing > 0.0) || *batch < 1 || c->budget < 1 ||
        (c->history && c->history > 1u << 16) || (c->cap >= 1u << 24 && c->cap != U32_MAX))
        die("an option out of the range a World allows");
}

/* The host's pokes of a run, at fixed fractions of it, robots chosen by the seed: failures,
 * pauses, reboots (ps_world_reset_robot, the Swarm's revive), button presses. */
static void events(host *h, uint32_t tick, uint32_t ticks, rng *g)
{
    ps_world *w = &h->w;
    uint32_t i;
    if (tick == ticks / 4) {
        for (i = 0; i < w->n; i++)
            if (rnd(g) % 10u == 0) w->alive[i] = 0;  /* fail a tenth */
        if (w->ndriven) w->alive[w->drive_robot[0]] = 0;
        for (i = 0; i < w->n; i += 5) w->button[i] = 1.0f;
    } else if (tick == ticks / 2) {
        for (i = 0; i < w->n; i++)
            if (!w->alive[i] && rnd(g) % 2u == 0) {
                ps_world_reset_robot(w, i);  /* revive: a reboot, then alive */
                w->alive[i] = 1;
            }
        for (i = 0; i < w->n; i += 31) ps_world_reset_robot(w, i);  /* reboot some alive ones */
        for (i = 0; i < w->n; i += 5) w->button[i] = 0.0f;
    } else if (tick == 3 * ticks / 4) {
        for (i = 0; i < w->n; i++) w->alive[i] = 1;  /* resume the rest without a reboot */
        for (i = 1; i < w->n; i += 13) w->alive[i] = 0;  /* and pause others */
    }
}

static int mode_run(int argc, char **argv)
{
    config c;
    host h;
    checker k;
    uint32_t ticks, batch = 1, t = 0, lists = 0, dead = 0, bumped = 0, i;
    int fail = 1;
    rng g;
    if (argc < 8) die("usage: run PROG.psb N SEED TICKS RADIUS THREADS [OPTION ...]");
    defaults(&c, (uint32_t)strtoul(argv[3], NULL, 10), (uint32_t)strtoul(argv[4], NULL, 10), strtof(argv[6], NULL),
             (uint32_t)strtoul(argv[7], NULL, 10));
    ticks = (uint32_t)strtoul(argv[5], NULL, 10);
    parse_options(&c, &batch, &fail, argc, argv);
    build(&h, &c, argv[2]);
    checker_make(&h, &k);
    seed_rng(&g, c.seed, 3);
    while (t < ticks) {
        const uint32_t m = ticks - t < batch ? ticks - t : batch;
        uint32_t failed, e;
        for (e = t; e < t + m && fail; e++) events(&h, e, ticks, &g);
        check_before(&h.w, &k, t == 0);
        failed = ps_world_run(&h.w, m);
        check_after(&h.w, &k, m, failed);
        after_run(&h);
        lists += h.w.csr_valid;
        t += m;
    }
    if (h.w.ticks != ticks || h.w.now_us != (uint64_t)ticks * h.w.tick_us)
        violation(&k, "after %u ticks the world counts %llu, at %llu us", ticks, (unsigned long long)h.w.ticks,
                  (unsigned long long)h.w.now_us);
    for (i = 0; i < h.w.n; i++) {
        dead += !h.w.alive[i];
        bumped += h.w.bump[i] != 0.0f;
    }
    printf("checksum %016llx\n", (unsigned long long)checksum(&h.w));
    printf("robots %u threads %u ticks %u failed %u paused %u bumped %u calls-with-lists %u csr-grows %u "
           "nbr-capacity %u history %u traced %u dropped %u\n",
           h.w.n, h.w.nworkers, ticks, h.w.failed, dead, bumped, lists, h.csr_grows, h.w.nbr_capacity,
           h.w.history, h.traced_records, h.trace_dropped);
    release(&h);
    return k.violations ? 1 : 0;
}

/* ---- poke ---- */

/* Two robots placed overlapping, d0 apart: they may move apart, never closer (motion.c). */
typedef struct pair {
    uint32_t i, j;
    double d0;
} pair;

static double distance(const ps_world *w, uint32_t i, uint32_t j)
{
    return hypot((double)w->pos[2 * (size_t)i] - w->pos[2 * (size_t)j],
                 (double)w->pos[2 * (size_t)i + 1] - w->pos[2 * (size_t)j + 1]);
}

/* The checks that hold for any robot, however poked: finite stays finite, the failed count is
 * the statuses', placed-overlapping pairs come no closer. How many failed, each on stderr. */
static uint32_t poke_check(const host *h, const float *before, const pair *pairs, uint32_t npairs, const char *what)
{
    const ps_world *w = &h->w;
    uint32_t i, failed = 0, bad = 0;
    for (i = 0; i < w->n; i++) {
        const float *p = w->pos + 2 * (size_t)i, *b = before + 2 * (size_t)i;
        if (w->status[i] != PS_OK) failed++;
        if (isfinite(b[0]) && isfinite(b[1]) && !(isfinite(p[0]) && isfinite(p[1]))) {
            fprintf(stderr, "violation: %s: robot %u went from (%g, %g) to (%g, %g)\n", what, i, (double)b[0],
                    (double)b[1], (double)p[0], (double)p[1]);
            bad++;
        }
    }
    if (failed != w->failed) {
        fprintf(stderr, "violation: %s: failed %u, the statuses say %u\n", what, w->failed, failed);
        bad++;
    }
    for (i = 0; i < npairs; i++) {
        const double d = distance(w, pairs[i].i, pairs[i].j), contact = 2.0 * w->radius;
        if (w->radius > 0.0f && d < (pairs[i].d0 < contact ? pairs[i].d0 : contact) - EPS) {
            fprintf(stderr, "violation: %s: robots %u and %u placed %g apart came to %g\n", what, pairs[i].i,
                    pairs[i].j, pairs[i].d0, d);
            bad++;
        }
    }
    return bad;
}

/* Steps a poked world: ticks, each followed by the checks and the host's work; then the
 * queries on every robot. */
static uint32_t poke_steps(host *h, const pair *pairs, uint32_t npairs, uint32_t ticks, const char *what)
{
    ps_world *w = &h->w;
    uint32_t t, i, most, cap = w->nbr_capacity, bad = 0;
    uint64_t total = 0;
    float *before = (float *)malloc(2 * (size_t)w->n * sizeof(float));
    uint32_t *idx = (uint32_t *)malloc((cap ? cap : 1) * sizeof(uint32_t));
    float *range = (float *)malloc((cap ? cap : 1) * sizeof(float));
    if (!before || !idx || !range) die("out of memory");
    for (t = 0; t <= ticks; t++) {
        uint32_t failed = 0;
        memcpy(before, w->pos, 2 * (size_t)w->n * sizeof(float));
        failed = ps_world_run(w, 1);
        if (failed != w->failed) {
            fprintf(stderr, "violation: %s: ps_world_run returned %u, w->failed is %u\n", what, failed, w->failed);
            bad++;
        }
        after_run(h);
        bad += poke_check(h, before, pairs, npairs, what);
    }
    most = ps_world_max_degree(w, &total);
    for (i = 0; i < w->n; i++) {
        const uint32_t m = ps_world_neighbours(w, i, idx, range, cap), all = ps_world_neighbours(w, i, NULL, NULL, 0);
        uint32_t q;
        if (m > cap || m > all || all > most) {
            fprintf(stderr, "violation: %s: robot %u has %u of %u neighbours (cap %u, most %u)\n", what, i, m, all, cap,
                    most);
            bad++;
        }
        for (q = 0; q < m; q++)
            if (idx[q] >= w->n || idx[q] == i || (q && idx[q] <= idx[q - 1])) {
                fprintf(stderr, "violation: %s: robot %u's neighbour list is not increasing ids\n", what, i);
                bad++;
                break;
            }
    }
    free(before);
    free(idx);
    free(range);
    printf("poke %s %s: failed %u\n", what, bad ? "VIOLATED" : "ok", w->failed);
    return bad;
}

/* A small world of n robots (below PS_POOL_MIN_ROBOTS the phases run on the calling thread,
 * in the same parts as on the pool's threads). */
static void poke_world(config *c, uint32_t n, uint32_t seed, uint32_t threads)
{
    defaults(c, n, seed, 0.05f, threads);
    c->spacing = 0.3;
}

static void set_pos(ps_world *w, uint32_t i, float x, float y)
{
    w->pos[2 * (size_t)i] = x;
    w->pos[2 * (size_t)i + 1] = y;
}

static void set_vel(ps_world *w, uint32_t i, float x, float y)
{
    w->velocity[2 * (size_t)i] = x;
    w->velocity[2 * (size_t)i + 1] = y;
}

static int mode_poke(int argc, char **argv)
{
    const char *path;
    uint32_t seed, threads, i, bad = 0;
    config c;
    host h;
    pair pairs[3];
    if (argc < 5) die("usage: poke PROG.psb SEED THREADS");
    path = argv[2];
    seed = (uint32_t)strtoul(argv[3], NULL, 10);
    threads = (uint32_t)strtoul(argv[4], NULL, 10);

    /* non-finite and huge velocities, headings and positions, robots turning */
    poke_world(&c, 96, seed, threads);
    c.turn = 4.0f;
    build(&h, &c, path);
    (void)ps_world_run(&h.w, 4);
    set_vel(&h.w, 0, NAN, 0.1f);
    set_vel(&h.w, 1, INFINITY, 0.0f);
    set_vel(&h.w, 2, -INFINITY, NAN);
    set_vel(&h.w, 3, 1e20f, 1e20f);       /* its square overflows float */
    set_vel(&h.w, 4, 3e38f, -3e38f);
    set_vel(&h.w, 5, 1e-40f, 0.0f);       /* subnormal */
    h.w.heading[6] = NAN;
    h.w.heading[7] = INFINITY;
    h.w.heading[8] = 1e30f;
    set_vel(&h.w, 6, 0.3f, 0.0f);
    set_vel(&h.w, 7, 0.3f, 0.0f);
    set_vel(&h.w, 8, 0.3f, 0.0f);
    set_pos(&h.w, 9, NAN, 0.0f);
    set_pos(&h.w, 10, INFINITY, -INFINITY);
    set_pos(&h.w, 11, 1e30f, 1e30f);      /* far outside the arena */
    set_pos(&h.w, 12, 3e38f, -3e38f);
    set_pos(&h.w, 13, 0.0f, NAN);
    set_vel(&h.w, 9, 0.2f, 0.2f);
    set_vel(&h.w, 11, 0.2f, 0.2f);
    set_vel(&h.w, 12, -0.2f, 0.2f);
    ps_world_reset_robot(&h.w, 9);        /* a reboot of a robot that is nowhere */
    bad += poke_steps(&h, NULL, 0, 12, "non-finite");
    release(&h);

    /* the same with no arena (nothing stops the far robots), huge max_speed, a huge comm range */
    poke_world(&c, 64, seed, threads);
    c.arena = 0;
    c.speed = 1e30f;
    c.comm = 1e30f;
    build(&h, &c, path);
    set_pos(&h.w, 1, 3e38f, 3e38f);
    set_pos(&h.w, 2, -3e38f, -3e38f);
    set_vel(&h.w, 3, 1e15f, 0.0f);
    bad += poke_steps(&h, NULL, 0, 8, "huge");
    release(&h);

    /* robots in walls, in obstacles, on top of each other */
    poke_world(&c, 48, seed, threads);
    build(&h, &c, path);
    {
        ps_world *w = &h.w;
        const float *ci = w->circles, *re = w->rects;
        set_pos(w, 0, ci[0], ci[1]);                          /* the circle's centre */
        set_pos(w, 1, ci[0] + 0.5f * ci[2], ci[1]);           /* inside it, off centre */
        set_pos(w, 2, 0.5f * (re[0] + re[2]), 0.5f * (re[1] + re[3]));  /* inside the rectangle */
        set_pos(w, 3, re[0], re[1]);                          /* on its corner */
        set_pos(w, 4, w->arena[0] - 1.0f, 0.5f * w->arena[3]);  /* outside the arena */
        set_pos(w, 5, w->arena[2], w->arena[3]);              /* on its far corner */
        set_pos(w, 6, 0.5f * w->arena[2], w->arena[1] + 0.5f * w->radius);  /* through a wall */
        set_pos(w, 8, w->pos[14], w->pos[15]);                /* exactly on robot 7 */
        set_pos(w, 10, w->pos[18] + 0.5f * w->radius, w->pos[19]);  /* half over robot 9 */
        set_pos(w, 12, w->pos[22], w->pos[23] + 1.5f * w->radius);  /* partly over robot 11 */
        for (i = 0; i < 13; i++) set_vel(w, i, 0.4f, -0.3f);
        pairs[0].i = 7, pairs[0].j = 8;
        pairs[1].i = 9, pairs[1].j = 10;
        pairs[2].i = 11, pairs[2].j = 12;
        for (i = 0; i < 3; i++) pairs[i].d0 = distance(w, pairs[i].i, pairs[i].j);
    }
    bad += poke_steps(&h, pairs, 3, 40, "inside");
    release(&h);

    /* radius 0: points that pass through each other, many on one spot */
    poke_world(&c, 64, seed, threads);
    c.radius = 0.0f;
    build(&h, &c, path);
    for (i = 0; i < 16; i++) set_pos(&h.w, i, 1.0f, 1.0f);
    bad += poke_steps(&h, NULL, 0, 20, "radius-0");
    release(&h);

    /* max_speed 0 with a script (it moves at any speed); a second script of one waypoint */
    poke_world(&c, 40, seed, threads);
    c.speed = 0.0f;
    build(&h, &c, path);
    {
        ps_world *w = &h.w;
        /* two scripts in arrays of their own, as a host that added one would give them */
        uint32_t *robots = (uint32_t *)take(&h, 2, sizeof(uint32_t));
        uint32_t *starts = (uint32_t *)take(&h, 3, sizeof(uint32_t));
        float *way = (float *)take(&h, 6 * 3, sizeof(float));
        uint8_t *driven = (uint8_t *)take(&h, w->n, 1);
        memcpy(way, w->drive_path, 5 * 3 * sizeof(float));
        way[15] = 0.0f;
        way[16] = w->pos[0];  /* robot 0's one waypoint is where it stands: pushed off, it goes back */
        way[17] = w->pos[1];
        robots[0] = w->drive_robot[0];
        robots[1] = 0;
        starts[0] = 0;
        starts[1] = 5;
        starts[2] = 6;
        memcpy(driven, w->driven, w->n);
        driven[0] = 1;
        way[3 * 2 + 1] = 1e30f;  /* a waypoint far beyond the walls */
        w->ndriven = 2;
        w->drive_robot = robots;
        w->drive_start = starts;
        w->drive_path = way;
        w->driven = driven;
        set_pos(w, 0, w->pos[0] + 0.3f, w->pos[1]);
        bad += poke_steps(&h, NULL, 0, 60, "speed-0-scripts");
        w->has_arena = 0;  /* now nothing stops it short of 1e30 */
        bad += poke_steps(&h, NULL, 0, 60, "speed-0-no-arena");
    }
    release(&h);

    /* comm range 0 (only robots on the same spot hear each other), sync and async */
    poke_world(&c, 40, seed, threads);
    c.comm = 0.0f;
    build(&h, &c, path);
    set_pos(&h.w, 1, h.w.pos[0], h.w.pos[1]);
    bad += poke_steps(&h, NULL, 0, 12, "comm-0");
    release(&h);
    poke_world(&c, 40, seed, threads);
    c.comm = 0.0f;
    c.sync = 1;
    c.speed = 0.0f;
    build(&h, &c, path);
    set_pos(&h.w, 1, h.w.pos[0], h.w.pos[1]);
    bad += poke_steps(&h, NULL, 0, 6, "comm-0-sync");
    release(&h);
    poke_world(&c, 40, seed, threads);
    c.comm = INFINITY;  /* the host allows it: every robot hears every other */
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 12, "comm-inf");
    release(&h);

    /* no room for neighbours, every round over budget, a ring of one behind a long delay, then
     * every robot rebooted (the failed count goes back down) */
    poke_world(&c, 40, seed, threads);
    c.cap = 0;
    c.budget = 1;
    c.history = 1;
    c.delay = 0.5f;
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 12, "budget-1");
    for (i = 0; i < h.w.n; i++) ps_world_reset_robot(&h.w, i);
    bad += poke_steps(&h, NULL, 0, 2, "rebooted");
    release(&h);

    /* a still world's lists (the fast path), then robots crowded together: the lists no longer
     * fit, the host grows them, and the next still tick builds them in arrays of that size */
    poke_world(&c, 96, seed, threads);
    c.sync = 1;
    c.speed = 0.0f;
    c.script = 0;
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 3, "lists");
    for (i = 0; i < h.w.n; i++) set_pos(&h.w, i, 0.01f * (float)(i % 10), 0.01f * (float)(i / 10));
    bad += poke_steps(&h, NULL, 0, 4, "lists-grown");
    if (!h.csr_grows || !h.w.csr_valid) {
        fprintf(stderr, "violation: the crowded lists were not grown and rebuilt (grows %u, valid %u)\n", h.csr_grows,
                h.w.csr_valid);
        bad++;
    }
    release(&h);

    /* a tick of a microsecond: a round every tick, timeouts of a few microseconds */
    poke_world(&c, 40, seed, threads);
    c.period = 4e-6f;
    c.delay = 0.0f;
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 20, "microsecond");
    release(&h);

    /* the widest clocks a World allows: jitter near 1, drift near 1/2 */
    poke_world(&c, 40, seed, threads);
    c.jitter = 0.99f;
    c.drift = 0.49f;
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 40, "clocks");
    release(&h);

    /* periods of 1,000 s: world time passes 2^32 us (the rings' 32-bit send times wrap) */
    poke_world(&c, 40, seed, threads);
    c.period = 1000.0f;
    c.delay = 30.0f;
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 40, "long-periods");
    release(&h);

    /* a radius whose contact distance squares past float (every robot touches every other),
     * first in the arena (every robot is in a wall), then without one */
    poke_world(&c, 40, seed, threads);
    build(&h, &c, path);
    h.w.radius = 1e20f;
    bad += poke_steps(&h, NULL, 0, 8, "radius-huge");
    h.w.has_arena = 0;
    bad += poke_steps(&h, NULL, 0, 8, "radius-huge-no-arena");
    release(&h);

    /* one robot, more threads asked for than it can use */
    poke_world(&c, 1, seed, threads + 3);
    build(&h, &c, path);
    bad += poke_steps(&h, NULL, 0, 8, "one-robot");
    release(&h);

    return bad ? 1 : 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) die("usage: world_check run|poke ...");
    if (strcmp(argv[1], "run") == 0) return mode_run(argc, argv);
    if (strcmp(argv[1], "poke") == 0) return mode_poke(argc, argv);
    die("unknown mode");
    return 2;
}
