/* vm_round.c: libFuzzer harness for the VM's loader and verifier, and for rounds of what they
 * accept (docs/reliability.md "Fuzzing").
 *
 * The input is a .psb file. ps_program_load must refuse it or accept it; an accepted program
 * must disassemble instruction by instruction to exactly its code length, and then runs
 * ROUNDS lockstep rounds on four robots that all hear each other. The swarm runs twice, once
 * over zeroed memory and once over memory filled with garbage, and both runs must agree bit
 * for bit: a VM that reads memory it never wrote would differ (AddressSanitizer sees only
 * reads outside the memory). The HAL checks what the VM hands it against the program's header.
 *
 * The robots share two scratches: robots 0 and 1 one with room for all three neighbours,
 * robots 2 and 3 one with room for two (the third is ignored). Robots 0 and 2 get their
 * neighbours' exports as pointers, 1 and 3 as the simulator gives them (an index per
 * neighbour into one array).
 *
 * LLVMFuzzerCustomMutator reseals the program hash after libFuzzer's own mutation, seven
 * times in eight, so that mutations reach the verifier instead of stopping at the hash check.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../../vm/ps_vm.h"
#include "fuzz_common.h"

#define ROBOTS 4u
#define ROUNDS 3u
#define BUDGET 20000u
#define MAX_MEMORY (4u << 20)  /* a program asking for more state or scratch is skipped */

typedef struct swarm swarm;

typedef struct robot {
    swarm *sw;
    uint32_t i;
} robot;

struct swarm {
    const ps_program *prog;
    uint32_t round;
    float *prev, *cur;                      /* ROBOTS * nexport: last round's exports, this one's */
    uint8_t prev_sent[ROBOTS], cur_sent[ROBOTS];
    float range[ROBOTS], vx[ROBOTS], vy[ROBOTS], lag[ROBOTS], heading[ROBOTS];
    const float *ex[ROBOTS];
    uint32_t index[ROBOTS];
    robot robots[ROBOTS];
};

static const float X[ROBOTS] = { 0.0f, 1.0f, 2.0f, 0.5f };
static const float Y[ROBOTS] = { 0.0f, 0.0f, 0.5f, 1.5f };

static void hal_sense(void *ctx, ps_sensor which, float *out, uint32_t n)
{
    robot *r = ctx;
    uint32_t k;
    FUZZ_CHECK(n == (which == PS_SENSE_COORD ? 2u : 1u) && which <= PS_SENSE_COMM_RANGE);
    for (k = 0; k < n; k++) out[k] = 0.25f * (float)(r->i + k);
    if (which == PS_SENSE_COORD) {
        out[0] = X[r->i];
        out[1] = Y[r->i];
    }
}

static void hal_actuate(void *ctx, ps_actuator which, const float *v, uint32_t n)
{
    static const uint32_t width[] = { 2, 3, 1, 1, 1 };
    volatile float sink = 0.0f;
    uint32_t k;
    (void)ctx;
    FUZZ_CHECK(which <= PS_ACT_BLUE && n == width[which]);
    for (k = 0; k < n; k++) sink += v[k];   /* every value readable */
    (void)sink;
}

static void hal_probe(void *ctx, uint32_t probe, const float *v, uint32_t n)
{
    robot *r = ctx;
    volatile float sink = 0.0f;
    uint32_t k;
    FUZZ_CHECK(probe < r->sw->prog->nprobe);
    for (k = 0; k < n; k++) sink += v[k];
    (void)sink;
}

static uint32_t hal_clock(void *ctx)
{
    robot *r = ctx;
    return 0xFFFF0000u + r->sw->round * 100000u + r->i;   /* wraps during the rounds */
}

static void hal_neighbours(void *ctx, ps_nbr_table *t)
{
    robot *r = ctx;
    swarm *sw = r->sw;
    uint32_t j, m = 0;
    for (j = 0; j < ROBOTS; j++) {
        if (j == r->i || !sw->prev_sent[j]) continue;
        sw->vx[m] = X[j] - X[r->i];
        sw->vy[m] = Y[j] - Y[r->i];
        sw->range[m] = 1.0f + 0.5f * (float)j;
        sw->lag[m] = 0.1f * (float)j;
        sw->heading[m] = 0.25f * (float)j - 1.0f;
        sw->ex[m] = sw->prev + (size_t)j * sw->prog->nexport;
        sw->index[m] = j;
        m++;
    }
    t->count = m;
    t->range = sw->range;
    t->vec_x = sw->vx;
    t->vec_y = sw->vy;
    t->lag = sw->lag;
    t->heading = sw->heading;
    t->exports = sw->ex;
    if (r->i & 1u) {   /* the simulator's form */
        t->exports = NULL;
        t->export_base = sw->prev;
        t->export_index = sw->index;
        t->export_stride = sw->prog->nexport;
    }
}

static void hal_send(void *ctx, const float *exports, uint32_t n)
{
    robot *r = ctx;
    swarm *sw = r->sw;
    FUZZ_CHECK(n == sw->prog->nexport && !sw->cur_sent[r->i]);
    if (n) memcpy(sw->cur + (size_t)r->i * n, exports, n * sizeof(float));
    sw->cur_sent[r->i] = 1;
}

static const ps_hal the_hal = { hal_sense, hal_actuate, hal_clock, hal_neighbours, hal_send, hal_probe };

/* What one run leaves: every robot's output, export, status, pc, rounds and instructions used. */
typedef struct outcome {
    uint8_t *bytes;
    size_t len;
} outcome;

static void put(outcome *o, const void *p, size_t n)
{
    memcpy(o->bytes + o->len, p, n);
    o->len += n;
}

/* One swarm of ROBOTS over prog, in memory first filled with `fill`. */
static void run_swarm(const ps_program *prog, uint32_t vm_size, uint32_t sc_full, uint32_t sc_cut,
                      uint8_t fill, outcome *o)
{
    swarm sw;
    uint8_t *vm_mem[ROBOTS], *mem_full = fuzz_alloc(sc_full), *mem_cut = fuzz_alloc(sc_cut);
    ps_vm *vms[ROBOTS];
    ps_scratch *full, *cut;
    size_t ex_bytes = (size_t)ROBOTS * prog->nexport * sizeof(float);
    uint32_t i, k;

    memset(&sw, 0, sizeof sw);
    sw.prog = prog;
    sw.prev = fuzz_alloc(ex_bytes);
    sw.cur = fuzz_alloc(ex_bytes);
    memset(mem_full, fill, sc_full);
    memset(mem_cut, fill, sc_cut);
    full = ps_scratch_init(mem_full, sc_full, prog, ROBOTS - 1u);
    cut = ps_scratch_init(mem_cut, sc_cut, prog, ROBOTS - 2u);
    FUZZ_CHECK(full && cut);
    for (i = 0; i < ROBOTS; i++) {
        vm_mem[i] = fuzz_alloc(vm_size);
        memset(vm_mem[i], fill, vm_size);
        vms[i] = ps_vm_init(vm_mem[i], vm_size, prog, i, 7u);
        FUZZ_CHECK(vms[i] == (ps_vm *)(void *)vm_mem[i]);
        sw.robots[i].sw = &sw;
        sw.robots[i].i = i;
    }
    for (k = 0; k < ROUNDS; k++) {
        float *t;
        sw.round = k;
        memset(sw.cur_sent, 0, sizeof sw.cur_sent);
        for (i = 0; i < ROBOTS; i++) {
            uint32_t before = ps_vm_rounds(vms[i]), pc;
            ps_status st = ps_vm_round(vms[i], i < 2 ? full : cut, &the_hal, &sw.robots[i], BUDGET);
            FUZZ_CHECK(st == ps_vm_status(vms[i], &pc) && st < PS_STATUS_COUNT);
            FUZZ_CHECK(ps_vm_used(vms[i]) <= BUDGET);
            FUZZ_CHECK(ps_vm_rounds(vms[i]) == before + (st == PS_OK));
            FUZZ_CHECK(sw.cur_sent[i] == (st == PS_OK));
            if (st != PS_OK) FUZZ_CHECK(pc < prog->code_len);
        }
        t = sw.prev; sw.prev = sw.cur; sw.cur = t;
        memcpy(sw.prev_sent, sw.cur_sent, sizeof sw.prev_sent);
    }
    for (i = 0; i < ROBOTS; i++) {
        uint32_t pc, n;
        ps_status st = ps_vm_status(vms[i], &pc);
        put(o, ps_vm_output(vms[i]), prog->out_width * sizeof(float));
        put(o, ps_vm_exports(vms[i]), prog->nexport * sizeof(float));
        put(o, &st, sizeof st);
        put(o, &pc, sizeof pc);
        n = ps_vm_rounds(vms[i]);
        put(o, &n, sizeof n);
        n = ps_vm_used(vms[i]);
        put(o, &n, sizeof n);
        free(vm_mem[i]);
    }
    free(sw.prev);
    free(sw.cur);
    free(mem_full);
    free(mem_cut);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ps_program prog;
    ps_error err;
    uint8_t *bytes;
    uint32_t pc = 0, vm_size, sc_full, sc_cut;
    char text[64];
    outcome a, b;
    size_t cap;

    if (size > 1u << 20) return 0;
    /* a copy of exactly the input's size, so an overread trips AddressSanitizer */
    bytes = fuzz_alloc(size);
    memcpy(bytes, data, size);
    if (ps_program_load(&prog, bytes, (uint32_t)size, &err) != PS_OK) {
        FUZZ_CHECK(err.message != NULL && err.status != PS_OK && err.status < PS_ERR_BUDGET);
        FUZZ_CHECK(prog.code == NULL && prog.code_len == 0);
        free(bytes);
        return 0;
    }
    /* verified code is whole instructions, every one of which the disassembler knows */
    while (pc < prog.code_len) {
        uint32_t next = ps_disasm(&prog, pc, text, sizeof text);
        FUZZ_CHECK(next > pc && next <= prog.code_len && strlen(text) < sizeof text);
        pc = next;
    }
    FUZZ_CHECK(ps_disasm(&prog, prog.code_len, text, sizeof text) == 0);

    vm_size = ps_vm_size(&prog);
    sc_full = ps_scratch_size(&prog, ROBOTS - 1u);
    sc_cut = ps_scratch_size(&prog, ROBOTS - 2u);
    if (vm_size == 0 || sc_full == 0 || vm_size > MAX_MEMORY || sc_full > MAX_MEMORY) {
        free(bytes);
        return 0;
    }
    FUZZ_CHECK(vm_size % PS_ALIGN == 0 && sc_full % PS_ALIGN == 0 && sc_cut % PS_ALIGN == 0 && sc_cut <= sc_full);
    cap = ROBOTS * ((size_t)prog.out_width + prog.nexport + 4u) * 4u;
    a.bytes = fuzz_alloc(cap);
    b.bytes = fuzz_alloc(cap);
    a.len = b.len = 0;
    run_swarm(&prog, vm_size, sc_full, sc_cut, 0x00, &a);
    run_swarm(&prog, vm_size, sc_full, sc_cut, 0xFF, &b);
    FUZZ_CHECK(a.len == b.len && memcmp(a.bytes, b.bytes, a.len) == 0);
    free(a.bytes);
    free(b.bytes);
    free(bytes);
    return 0;
}

/* ---- the mutator: libFuzzer's, then the hash resealed ---- */

size_t LLVMFuzzerMutate(uint8_t *data, size_t size, size_t max_size);

/* The end of the body the hash covers (docs/bytecode.md "Layout"), or 0 if the header does not
 * say one inside the bytes. */
static size_t body_end(const uint8_t *p, size_t n)
{
    uint32_t v[12];
    size_t pos = 8, end;
    int i, k;
    for (i = 0; i < 12; i++) {
        v[i] = 0;
        for (k = 0;; k++) {
            if (pos >= n || k == 3) return 0;
            v[i] |= (uint32_t)(p[pos] & 0x7Fu) << (7 * k);
            if (!(p[pos++] & 0x80u)) break;
        }
    }
    end = pos + v[0] + 4u * (size_t)v[1] + 8u * (size_t)v[8] + 2u * (size_t)v[11];
    return end <= n ? end : 0;
}

size_t LLVMFuzzerCustomMutator(uint8_t *data, size_t size, size_t max_size, unsigned int seed)
{
    size_t end;
    size = LLVMFuzzerMutate(data, size, max_size);
    end = body_end(data, size);
    if (end && seed % 8u != 0u) {
        uint32_t h = fuzz_fnv1a(data + 8, end - 8);
        data[4] = (uint8_t)h;
        data[5] = (uint8_t)(h >> 8);
        data[6] = (uint8_t)(h >> 16);
        data[7] = (uint8_t)(h >> 24);
    }
    return size;
}
