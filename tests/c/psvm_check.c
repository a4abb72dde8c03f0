/* psvm_check.c: a standalone driver that exercises the C VM for tests/test_vm_c.py.
 *
 *   psvm_check run PROG.psb POSITIONS.csv ROUNDS RANGE SEED [BUDGET]
 *       a lockstep swarm over a tiny C HAL; prints each robot's output after the last round
 *   psvm_check verify PROG.psb        prints "ok" or "STATUS offset message"
 *   psvm_check disasm PROG.psb        prints every instruction as "%5u  text"
 *   psvm_check fuzz PROG.psb SEED COUNT
 *       loads COUNT mutations of the file and runs those that verify; must never crash
 *   psvm_check packets PROG.psb SEED COUNT
 *       packet round trips, then COUNT corrupted packets that must all be refused
 *
 *   psvm_check api PROG.psb           checks the memory and error paths of the C API
 *
 * Environment: PSVM_LOG=1 prints every actuate and probe call to stderr; PSVM_CAPACITY=n
 * gives the scratch room for n neighbours only (the rest are ignored). Built with
 * -DPS_TRACE=psvm_trace, the run mode traces every instruction of robot 0 to stderr.
 * Memory is allocated at start-up only; the VM itself never allocates.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../../vm/ps_vm.h"

#define CHECK_NAME "psvm_check"
#include "check.h"

/* ---- small helpers ---- */


/* Every allocation stays reachable from here until exit (freed at exit), so LeakSanitizer
 * sees a driver that allocates once at start-up, not a leak. */
static void *allocations[64];
static int nallocations;

static void free_all(void)
{
    while (nallocations) free(allocations[--nallocations]);
}

static void *xmalloc(size_t n)
{
    void *p;
    if (nallocations == (int)(sizeof allocations / sizeof allocations[0])) die("too many allocations");
    p = malloc(n ? n : 1);
    if (!p) die("out of memory");
    allocations[nallocations++] = p;
    return p;
}


/* xorshift32, the driver's own randomness (not the VM's) */
static uint32_t rng_state = 1;
static uint32_t rnd(void)
{
    uint32_t x = rng_state;
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    return rng_state = x;
}
static uint32_t rnd_below(uint32_t n) { return n ? rnd() % n : 0; }

static void seed_rng(uint32_t seed)
{
    int i;
    rng_state = seed * 2654435761u + 0x9E3779B9u;
    if (!rng_state) rng_state = 1;
    for (i = 0; i < 8; i++) (void)rnd();
}

static uint32_t fnv1a(const uint8_t *p, uint32_t n)
{
    uint32_t h = 0x811C9DC5u, i;
    for (i = 0; i < n; i++) h = (h ^ p[i]) * 0x01000193u;
    return h;
}

static int load(ps_program *prog, const uint8_t *bytes, uint32_t len, int quiet)
{
    ps_error err;
    ps_status st = ps_program_load(prog, bytes, len, &err);
    if (st != PS_OK) {
        if (!quiet) fprintf(stderr, "%s %u %s\n", ps_status_name(st), err.offset, err.message);
        return 0;
    }
    return 1;
}

/* ---- the swarm: a tiny lockstep HAL over arrays ---- */

typedef struct swarm {
    uint32_t n, nexport, round;
    uint32_t capacity;                /* the scratch's neighbour capacity (0: n) */
    float *x, *y, range;
    float *prev, *cur;                /* n * nexport: round k-1's exports, round k's */
    uint8_t *prev_sent, *cur_sent;
    float *nrange, *nvx, *nvy, *nlag, *nhead; /* the neighbour table being handed out */
    const float **nex;
    int log;
} swarm;

typedef struct robot {
    swarm *sw;
    uint32_t i;
} robot;

static void hal_sense(void *ctx, ps_sensor which, float *out, uint32_t n)
{
    robot *r = (robot *)ctx;
    uint32_t k;
    for (k = 0; k < n; k++) out[k] = 0.0f;
    if (which == PS_SENSE_COORD && n >= 2) {
        out[0] = r->sw->x[r->i];
        out[1] = r->sw->y[r->i];
    } else if (which == PS_SENSE_COMM_RANGE && n >= 1) {
        out[0] = r->sw->range;
    }
}

static void hal_actuate(void *ctx, ps_actuator which, const float *v, uint32_t n)
{
    robot *r = (robot *)ctx;
    uint32_t k;
    if (!r->sw->log) return;
    fprintf(stderr, "robot %u round %u actuate %d:", r->i, r->sw->round, (int)which);
    for (k = 0; k < n; k++) fprintf(stderr, " %.9g", (double)v[k]);
    fprintf(stderr, "\n");
}

static void hal_probe(void *ctx, uint32_t probe, const float *v, uint32_t n)
{
    robot *r = (robot *)ctx;
    uint32_t k;
    if (!r->sw->log) return;
    fprintf(stderr, "robot %u round %u probe %u:", r->i, r->sw->round, probe);
    for (k = 0; k < n; k++) fprintf(stderr, " %.9g", (double)v[k]);
    fprintf(stderr, "\n");
}

static uint32_t hal_clock(void *ctx)
{
    robot *r = (robot *)ctx;
    return r->sw->round * 100000u;
}

static void hal_neighbours(void *ctx, ps_nbr_table *t)
{
    robot *r = (robot *)ctx;
    swarm *sw = r->sw;
    uint32_t j, m = 0;
    for (j = 0; j < sw->n; j++) {
        double dx, dy, d;
        if (j == r->i || !sw->prev_sent[j]) continue;
        dx = (double)sw->x[j] - (double)sw->x[r->i];
        dy = (double)sw->y[j] - (double)sw->y[r->i];
        d = sqrt(dx * dx + dy * dy);
        if (d > (double)sw->range) continue;
        sw->nrange[m] = (float)d;
        sw->nvx[m] = (float)dx;
        sw->nvy[m] = (float)dy;
        sw->nlag[m] = 0.1f;
        sw->nhead[m] = 0.0f;          /* every robot faces along x */
        sw->nex[m] = sw->prev + (size_t)j * sw->nexport;
        m++;
    }
    t->count = m;
    t->range = sw->nrange;
    t->vec_x = sw->nvx;
    t->vec_y = sw->nvy;
    t->lag = sw->nlag;
    t->heading = sw->nhead;
    t->exports = sw->nex;
}

static void hal_send(void *ctx, const float *exports, uint32_t n)
{
    robot *r = (robot *)ctx;
    swarm *sw = r->sw;
    if (n != sw->nexport) die("send with the wrong export width");
    if (n) memcpy(sw->cur + (size_t)r->i * n, exports, n * sizeof(float));
    sw->cur_sent[r->i] = 1;
}

static const ps_hal the_hal = { hal_sense, hal_actuate, hal_clock, hal_neighbours, hal_send, hal_probe };

#ifdef PS_TRACE
void psvm_trace(void *ctx, const struct ps_program *prog, uint32_t pc, const float *stack,
                uint32_t depth)
{
    char text[64];
    (void)stack;
    (void)depth;
    if (((robot *)ctx)->i != 0) return;
    ps_disasm(prog, pc, text, sizeof text);
    fprintf(stderr, "trace %5u  %s\n", pc, text);
}
#endif

/* Everything a swarm of up to n robots running prog needs, carved from preallocated arenas. */
typedef struct arena {
    uint8_t *vm_mem, *scratch_mem;
    uint32_t vm_cap, scratch_cap;     /* bytes per robot, bytes of scratch */
    robot *robots;
    ps_vm **vms;
} arena;

static void swarm_alloc(swarm *sw, uint32_t n, uint32_t nexport_cap)
{
    sw->n = n;
    sw->x = (float *)xmalloc(n * sizeof(float));
    sw->y = (float *)xmalloc(n * sizeof(float));
    sw->prev = (float *)xmalloc((size_t)n * nexport_cap * sizeof(float) + 1);
    sw->cur = (float *)xmalloc((size_t)n * nexport_cap * sizeof(float) + 1);
    sw->prev_sent = (uint8_t *)xmalloc(n);
    sw->cur_sent = (uint8_t *)xmalloc(n);
    sw->nrange = (float *)xmalloc(n * sizeof(float));
    sw->nvx = (float *)xmalloc(n * sizeof(float));
    sw->nvy = (float *)xmalloc(n * sizeof(float));
    sw->nlag = (float *)xmalloc(n * sizeof(float));
    sw->nhead = (float *)xmalloc(n * sizeof(float));
    sw->nex = (const float **)xmalloc(n * sizeof(float *));
}

/* Run `rounds` lockstep rounds of prog. 0 if the memory did not fit the arena. */
static int swarm_run(swarm *sw, arena *a, const ps_program *prog, uint32_t rounds, uint32_t seed,
                     uint32_t budget)
{
    uint32_t capacity = sw->capacity ? sw->capacity : sw->n;
    uint32_t vm_size = ps_vm_size(prog), sc_size = ps_scratch_size(prog, capacity), i, k;
    ps_scratch *sc;
    if (vm_size == 0 || vm_size > a->vm_cap || sc_size == 0 || sc_size > a->scratch_cap) return 0;
    /* the scratch ends where its arena ends, so an overrun trips AddressSanitizer */
    sc = ps_scratch_init(a->scratch_mem + (a->scratch_cap - sc_size), sc_size, prog, capacity);
    if (!sc) die("ps_scratch_init refused memory of the size it asked for");
    sw->nexport = prog->nexport;
    for (i = 0; i < sw->n; i++) {
        a->robots[i].sw = sw;
        a->robots[i].i = i;
        a->vms[i] = ps_vm_init(a->vm_mem + (size_t)i * a->vm_cap + (a->vm_cap - vm_size), vm_size,
                               prog, i, seed);
        if (!a->vms[i]) die("ps_vm_init refused memory of the size it asked for");
        sw->prev_sent[i] = sw->cur_sent[i] = 0;
    }
    for (k = 0; k < rounds; k++) {
        float *t;
        uint8_t *ts;
        sw->round = k;
        memset(sw->cur_sent, 0, sw->n);
        for (i = 0; i < sw->n; i++) ps_vm_round(a->vms[i], sc, &the_hal, &a->robots[i], budget);
        t = sw->prev; sw->prev = sw->cur; sw->cur = t;
        ts = sw->prev_sent; sw->prev_sent = sw->cur_sent; sw->cur_sent = ts;
    }
    return 1;
}

static void arena_alloc(arena *a, uint32_t n, uint32_t vm_cap, uint32_t scratch_cap)
{
    a->vm_cap = vm_cap;
    a->scratch_cap = scratch_cap;
    a->vm_mem = (uint8_t *)xmalloc((size_t)n * vm_cap);
    a->scratch_mem = (uint8_t *)xmalloc(scratch_cap);
    a->robots = (robot *)xmalloc(n * sizeof(robot));
    a->vms = (ps_vm **)xmalloc(n * sizeof(ps_vm *));
}

static uint32_t round_up8(uint32_t n) { return (n + 7u) & ~7u; }

/* ---- modes ---- */

static int mode_run(int argc, char **argv)
{
    ps_program prog;
    uint32_t len, n = 0, cap = 0, rounds, seed, budget = PS_DEFAULT_BUDGET, i, k;
    uint8_t *bytes;
    float *xs, *ys, range;
    char line[256];
    FILE *f;
    swarm sw;
    arena a;

    if (argc < 7) die("usage: run PROG.psb POSITIONS.csv ROUNDS RANGE SEED [BUDGET]");
    bytes = read_file(argv[2], &len, xmalloc);
    if (!load(&prog, bytes, len, 0)) return 1;
    rounds = (uint32_t)strtoul(argv[4], NULL, 10);
    range = strtof(argv[5], NULL);
    seed = (uint32_t)strtoul(argv[6], NULL, 10);
    if (argc > 7) budget = (uint32_t)strtoul(argv[7], NULL, 10);

    f = fopen(argv[3], "r");
    if (!f) die("cannot open the positions");
    while (fgets(line, sizeof line, f)) cap++;
    rewind(f);
    xs = (float *)xmalloc((cap + 1) * sizeof(float));
    ys = (float *)xmalloc((cap + 1) * sizeof(float));
    while (n < cap && fgets(line, sizeof line, f)) {
        float x, y;
        if (sscanf(line, "%f,%f", &x, &y) != 2) continue;   /* a header, a blank line */
        xs[n] = x;
        ys[n] = y;
        n++;
    }
    fclose(f);
    if (n == 0) die("no positions");

    memset(&sw, 0, sizeof sw);
    swarm_alloc(&sw, n, prog.nexport);
    memcpy(sw.x, xs, n * sizeof(float));
    memcpy(sw.y, ys, n * sizeof(float));
    sw.range = range;
    sw.log = getenv("PSVM_LOG") != NULL;
    if (getenv("PSVM_CAPACITY")) sw.capacity = (uint32_t)strtoul(getenv("PSVM_CAPACITY"), NULL, 10);
    arena_alloc(&a, n, round_up8(ps_vm_size(&prog)), round_up8(ps_scratch_size(&prog, n)));
    if (!swarm_run(&sw, &a, &prog, rounds, seed, budget)) die("the program's memory does not fit");

    for (i = 0; i < n; i++) {
        const float *out = ps_vm_output(a.vms[i]);
        uint32_t pc;
        ps_status st = ps_vm_status(a.vms[i], &pc);
        for (k = 0; k < prog.out_width; k++) printf(k ? " %.9g" : "%.9g", (double)out[k]);
        printf("\n");
        if (st != PS_OK)
            fprintf(stderr, "robot %u: %s at pc %u after %u instructions (%u rounds completed)\n",
                    i, ps_status_name(st), pc, ps_vm_used(a.vms[i]), ps_vm_rounds(a.vms[i]));
    }
    return 0;
}

static int mode_verify(int argc, char **argv)
{
    ps_program prog;
    ps_error err;
    ps_status st;
    uint32_t len;
    uint8_t *bytes;
    if (argc < 3) die("usage: verify PROG.psb");
    bytes = read_file(argv[2], &len, xmalloc);
    st = ps_program_load(&prog, bytes, len, &err);
    if (st == PS_OK) {
        printf("ok\n");
        return 0;
    }
    printf("%s %u %s\n", ps_status_name(st), err.offset, err.message);
    return 1;
}

static int mode_disasm(int argc, char **argv)
{
    ps_program prog;
    uint32_t len, pc = 0;
    uint8_t *bytes;
    char text[64];
    if (argc < 3) die("usage: disasm PROG.psb");
    bytes = read_file(argv[2], &len, xmalloc);
    if (!load(&prog, bytes, len, 0)) return 1;
    while (pc < prog.code_len) {
        uint32_t next = ps_disasm(&prog, pc, text, sizeof text);
        if (!next) die("ps_disasm refused a verified instruction");
        printf("%5u  %s\n", pc, text);
        pc = next;
    }
    return 0;
}

/* One random change to buf (len bytes, room for cap): returns the new length. */
static uint32_t mutate(uint8_t *buf, uint32_t len, uint32_t cap)
{
    uint32_t pos = len ? rnd_below(len) : 0, k, n;
    switch (rnd_below(7)) {
    case 0: /* flip one to three bits */
        if (!len) return len;
        n = 1 + rnd_below(3);
        for (k = 0; k < n; k++) buf[rnd_below(len)] ^= (uint8_t)(1u << rnd_below(8));
        return len;
    case 1: /* a random byte */
        if (len) buf[pos] = (uint8_t)rnd();
        return len;
    case 2: /* a small or extreme byte, likely to land near a limit */
        if (len) {
            static const uint8_t edge[] = { 0, 1, 2, 3, 4, 0x7F, 0x80, 0xFE, 0xFF };
            buf[pos] = edge[rnd_below(sizeof edge)];
        }
        return len;
    case 3: /* truncation */
        return rnd_below(len + 1);
    case 4: /* insertion of one to four bytes */
        n = 1 + rnd_below(4);
        if (len + n > cap) return len;
        memmove(buf + pos + n, buf + pos, len - pos);
        for (k = 0; k < n; k++) buf[pos + k] = (uint8_t)rnd();
        return len + n;
    case 5: /* deletion of one to four bytes */
        n = 1 + rnd_below(4);
        if (pos + n > len) return len;
        memmove(buf + pos, buf + pos + n, len - pos - n);
        return len - n;
    default: /* swap two bytes */
        if (len) {
            uint32_t q = rnd_below(len);
            uint8_t t = buf[pos];
            buf[pos] = buf[q];
            buf[q] = t;
        }
        return len;
    }
}

static int mode_fuzz(int argc, char **argv)
{
    ps_program prog;
    uint32_t len, cap, count, it, refused = 0, ran = 0, toobig = 0, okrounds = 0;
    uint8_t *orig, *work, *tail;
    swarm sw;
    arena a;
    int i;
    static const float line_x[4] = { 0.0f, 1.0f, 2.0f, 3.0f };

    if (argc < 5) die("usage: fuzz PROG.psb SEED COUNT");
    orig = read_file(argv[2], &len, xmalloc);
    seed_rng((uint32_t)strtoul(argv[3], NULL, 10));
    count = (uint32_t)strtoul(argv[4], NULL, 10);
    cap = len + 64;
    work = (uint8_t *)xmalloc(cap);
    tail = (uint8_t *)xmalloc(cap);
    memset(&sw, 0, sizeof sw);
    swarm_alloc(&sw, 4, 256);
    for (i = 0; i < 4; i++) {
        sw.x[i] = line_x[i];
        sw.y[i] = 0.0f;
    }
    sw.range = 1.5f;
    arena_alloc(&a, 4, 1u << 16, 1u << 20);

    for (it = 0; it < count; it++) {
        uint32_t n = len, k, muts = 1 + rnd_below(3);
        uint8_t *bytes;
        memcpy(work, orig, len);
        for (k = 0; k < muts; k++) n = mutate(work, n, cap);
        /* half the time reseal the hash, so the mutation reaches the verifier */
        if (n >= 8 && (rnd() & 1u)) {
            uint32_t h = fnv1a(work + 8, n - 8);
            work[4] = (uint8_t)h; work[5] = (uint8_t)(h >> 8);
            work[6] = (uint8_t)(h >> 16); work[7] = (uint8_t)(h >> 24);
        }
        /* the bytes end where their buffer ends, so an overread trips AddressSanitizer */
        bytes = tail + (cap - n);
        memcpy(bytes, work, n);
        if (!load(&prog, bytes, n, 1)) {
            refused++;
            continue;
        }
        if (!swarm_run(&sw, &a, &prog, 4, it, 2000)) {
            toobig++;
            continue;
        }
        ran++;
        for (i = 0; i < 4; i++) okrounds += ps_vm_rounds(a.vms[i]);
    }
    printf("refused %u ran %u too-big %u completed-rounds %u\n", refused, ran, toobig, okrounds);
    return 0;
}

static int mode_packets(int argc, char **argv)
{
    ps_program prog;
    uint32_t len, count, size, it, k, sender, s2, refused = 0, noop = 0;
    uint16_t seq, q2;
    uint8_t *bytes, *pkt, *mut, *tail;
    float *ex, *back;

    if (argc < 5) die("usage: packets PROG.psb SEED COUNT");
    bytes = read_file(argv[2], &len, xmalloc);
    if (!load(&prog, bytes, len, 0)) return 1;
    seed_rng((uint32_t)strtoul(argv[3], NULL, 10));
    count = (uint32_t)strtoul(argv[4], NULL, 10);
    size = ps_packet_size(&prog);
    pkt = (uint8_t *)xmalloc(size);
    mut = (uint8_t *)xmalloc(size + 16);
    tail = (uint8_t *)xmalloc(size + 16);
    ex = (float *)xmalloc((prog.nexport + 1) * sizeof(float));
    back = (float *)xmalloc((prog.nexport + 1) * sizeof(float));

    if (ps_packet_encode(&prog, 1, 2, ex, pkt, size - 1) != 0) die("encode into a short buffer");
    for (it = 0; it < 200; it++) {
        for (k = 0; k < prog.nexport; k++) {
            uint32_t bits = rnd();
            memcpy(&ex[k], &bits, 4);
        }
        sender = rnd();
        seq = (uint16_t)rnd();
        if (ps_packet_encode(&prog, sender, seq, ex, pkt, size) != size) die("encode failed");
        if (ps_packet_decode(&prog, pkt, size, &s2, &q2, back) != PS_OK) die("round trip refused");
        if (s2 != sender || q2 != seq || memcmp(ex, back, prog.nexport * sizeof(float)) != 0)
            die("round trip changed the packet");
    }
    /* a well-sealed packet for another program, or with another count, is still refused */
    for (k = 0; k < 2; k++) {
        uint32_t crc = 0xFFFFu, i;
        int bit;
        memcpy(mut, pkt, size);
        mut[k ? 11 : 1] ^= 0x01u;
        for (i = 0; i < size - 2; i++) {
            crc ^= (uint32_t)mut[i] << 8;
            for (bit = 0; bit < 8; bit++) crc = (crc & 0x8000u) ? ((crc << 1) ^ 0x1021u) & 0xFFFFu : (crc << 1) & 0xFFFFu;
        }
        mut[size - 2] = (uint8_t)crc;
        mut[size - 1] = (uint8_t)(crc >> 8);
        if (ps_packet_decode(&prog, mut, size, NULL, NULL, back) != PS_ERR_PACKET)
            die(k ? "accepted a resealed packet with the wrong count" : "accepted a resealed packet with the wrong hash");
    }
    /* corruptions CRC-16 always detects: one changed byte (a burst of <= 8 bits), up to three
     * flipped bits, a wrong length */
    for (it = 0; it < count; it++) {
        uint32_t n = size, i;
        uint8_t *p;
        memcpy(mut, pkt, size);
        switch (rnd_below(4)) {
        case 0: mut[rnd_below(size)] = (uint8_t)rnd(); break;
        case 1:
            for (i = 1 + rnd_below(3); i; i--) mut[rnd_below(size)] ^= (uint8_t)(1u << rnd_below(8));
            break;
        case 2: n = rnd_below(size); break;
        default:
            n = size + 1 + rnd_below(16);
            for (i = size; i < n; i++) mut[i] = (uint8_t)rnd();
            break;
        }
        if (n == size && memcmp(mut, pkt, size) == 0) {
            noop++;
            continue;
        }
        p = tail + (size + 16 - n);
        memcpy(p, mut, n);
        if (ps_packet_decode(&prog, p, n, &s2, &q2, back) == PS_OK) {
            fprintf(stderr, "accepted corrupt packet %u\n", it);
            return 1;
        }
        refused++;
    }
    printf("roundtrip ok refused %u noop %u\n", refused, noop);
    return 0;
}

#define CHECK(cond) do { if (!(cond)) { fprintf(stderr, "api check failed: %s\n", #cond); return 1; } } while (0)

static int mode_api(int argc, char **argv)
{
    ps_program prog, other;
    ps_error err;
    uint32_t len, vm_size, sc_size, pc, i;
    uint8_t *bytes, *mem, *smem;
    ps_vm *vm;
    ps_scratch *sc;
    char text[64], tiny[4];
    swarm sw;
    robot r;

    if (argc < 3) die("usage: api PROG.psb");
    bytes = read_file(argv[2], &len, xmalloc);
    if (!load(&prog, bytes, len, 0)) return 1;
    CHECK(ps_program_load(&other, bytes, len, NULL) == PS_OK);
    vm_size = ps_vm_size(&prog);
    sc_size = ps_scratch_size(&prog, 4);
    CHECK(vm_size % PS_ALIGN == 0 && sc_size % PS_ALIGN == 0);
    mem = (uint8_t *)xmalloc(vm_size + 2 * PS_ALIGN);
    smem = (uint8_t *)xmalloc(sc_size + 2 * PS_ALIGN);
    /* misaligned or short memory is refused */
    CHECK(ps_vm_init(mem + 1, vm_size, &prog, 0, 1) == NULL);
    CHECK(ps_vm_init(mem, vm_size - 1, &prog, 0, 1) == NULL);
    CHECK(ps_vm_init(NULL, vm_size, &prog, 0, 1) == NULL);
    CHECK(ps_scratch_init(smem + 4, sc_size, &prog, 4) == NULL);
    CHECK(ps_scratch_init(smem, sc_size - 1, &prog, 4) == NULL);
    /* a fresh robot: nothing done, output and export 0 */
    vm = ps_vm_init(mem, vm_size, &prog, 7, 1);
    CHECK(vm != NULL && (void *)vm == (void *)mem);   /* mem itself: hosts keep robots at a stride */
    CHECK(ps_vm_rounds(vm) == 0 && ps_vm_used(vm) == 0 && ps_vm_status(vm, &pc) == PS_OK && pc == 0);
    for (i = 0; i < prog.out_width; i++) CHECK(ps_vm_output(vm)[i] == 0.0f);
    for (i = 0; i < prog.nexport; i++) CHECK(ps_vm_exports(vm)[i] == 0.0f);
    /* a scratch laid out for another program is refused */
    sc = ps_scratch_init(smem, sc_size, &other, 4);
    CHECK(sc != NULL);
    memset(&sw, 0, sizeof sw);
    swarm_alloc(&sw, 1, prog.nexport + 1);
    sw.x[0] = sw.y[0] = 0.0f;
    sw.range = 1.0f;
    sw.nexport = prog.nexport;
    sw.prev_sent[0] = sw.cur_sent[0] = 0;
    r.sw = &sw;
    r.i = 0;
    CHECK(ps_vm_round(vm, sc, &the_hal, &r, 1000) == PS_ERR_MEMORY);
    CHECK(ps_vm_round(vm, NULL, &the_hal, &r, 1000) == PS_ERR_MEMORY);
    sc = ps_scratch_init(smem, sc_size, &prog, 4);
    CHECK(sc != NULL);
    /* budget 0 runs nothing */
    CHECK(ps_vm_round(vm, sc, &the_hal, &r, 0) == PS_ERR_BUDGET && ps_vm_used(vm) == 0);
    CHECK(ps_vm_rounds(vm) == 0 && sw.cur_sent[0] == 0);
    CHECK(ps_vm_round(vm, sc, &the_hal, &r, PS_DEFAULT_BUDGET) == PS_OK);
    CHECK(ps_vm_rounds(vm) == 1 && sw.cur_sent[0] == 1 && ps_vm_used(vm) > 0);
    /* the disassembler: past the end or a cut buffer */
    CHECK(ps_disasm(&prog, prog.code_len, text, sizeof text) == 0);
    CHECK(ps_disasm(&prog, 0, text, sizeof text) != 0);
    CHECK(ps_disasm(&prog, 0, tiny, sizeof tiny) == ps_disasm(&prog, 0, text, sizeof text));
    CHECK(strlen(tiny) == 3 && strncmp(tiny, text, 3) == 0);
    CHECK(ps_disasm(&prog, 0, NULL, 0) != 0);
    /* every status has a name, and an unknown one does not crash */
    for (i = 0; i < PS_STATUS_COUNT; i++) CHECK(strncmp(ps_status_name((ps_status)i), "PS_", 3) == 0);
    CHECK(ps_status_name(PS_STATUS_COUNT) != NULL);
    /* a failed load sets status, offset and message, and leaves no usable program */
    CHECK(ps_program_load(&other, bytes, 5, &err) == PS_ERR_TRUNCATED && err.message && err.offset == 5);
    CHECK(other.code == NULL && other.code_len == 0);
    CHECK(ps_program_load(&other, NULL, 0, &err) == PS_ERR_TRUNCATED);
    printf("api ok\n");
    return 0;
}

int main(int argc, char **argv)
{
    if (argc < 2) die("usage: psvm_check run|verify|disasm|fuzz|packets ...");
    atexit(free_all);
    if (strcmp(argv[1], "run") == 0) return mode_run(argc, argv);
    if (strcmp(argv[1], "verify") == 0) return mode_verify(argc, argv);
    if (strcmp(argv[1], "disasm") == 0) return mode_disasm(argc, argv);
    if (strcmp(argv[1], "fuzz") == 0) return mode_fuzz(argc, argv);
    if (strcmp(argv[1], "packets") == 0) return mode_packets(argc, argv);
    if (strcmp(argv[1], "api") == 0) return mode_api(argc, argv);
    die("unknown mode");
    return 2;
}
