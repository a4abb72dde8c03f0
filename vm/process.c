/* process.c: aggregate processes, the instances of a spawn form (docs/bytecode.md "Processes").
 *
 * A spawn owns a table of `capacity` instances; each runs one copy of the process's code, keyed
 * by a number, with its own state slots and its own block of export slots: key, status (0 left
 * or free, 1 internal: it spreads, 2 border: it stays but does not spread), flags (the domains
 * of the branches inside it), then the body's exports. Every instance's block has the same
 * layout, so a neighbour's instance of the same key is found by its key alone, wherever in its
 * table it sits, and read at the same offset within its block.
 */
#include "ps_internal.h"
#include "ps_math.h"

#define KEY(b) (b)
#define STATUS(b) ((b) + 1u)
#define INTERNAL 1.0f

static int finite(float x)
{
    return x - x == 0.0f;   /* false for infinities and NaN */
}

/* The start of a round: every instance free and every flag down, until SPAWN runs. */
void ps_proc_clear(const ps_program *p, float *ex)
{
    uint32_t q, j, f;
    for (q = 0; q < p->nproc; q++) {
        for (j = 0; j < PS_PROC_CAP(p, q); j++) {
            const uint32_t b = PS_PROC_EXPORT(p, q) + j * PS_PROC_ESTRIDE(p, q);
            ex[KEY(b)] = INFINITY;
            ex[STATUS(b)] = 0.0f;
            for (f = 0; f < PS_PROC_NFLAG(p, q); f++) ex[b + 2u + f] = 0.0f;
        }
    }
}

/* Give `key` an instance of process q, unless it has one: the first free one, its state
 * restarted (every rep in it unstamped); none free: a drop. */
static void admit(ps_vm *vm, float *ex, uint32_t q, float key)
{
    const ps_program *p = vm->prog;
    const uint32_t cap = PS_PROC_CAP(p, q), e = PS_PROC_EXPORT(p, q), es = PS_PROC_ESTRIDE(p, q);
    uint32_t j, i, free = cap;
    if (!finite(key)) return;
    for (j = 0; j < cap; j++) {
        const float held = ex[KEY(e + j * es)];
        if (held == key) return;
        if (free == cap && !finite(held)) free = j;
    }
    if (free == cap) {
        vm->drops++;
        return;
    }
    ex[KEY(e + free * es)] = key;
    ex[STATUS(e + free * es)] = INTERNAL;
    for (i = 0; i < PS_PROC_SSTRIDE(p, q); i++)
        PS_VM_STAMP(vm)[PS_PROC_STATE(p, q) + free * PS_PROC_SSTRIDE(p, q) + i] = 0xFFFFFFFFu;
}

/* SPAWN: the instances whose status was not external last round go on where they are; then the
 * n keys started here are admitted, then the keys the neighbours spread (status internal), least
 * first, so that where room is short every robot keeps the same processes. */
void ps_proc_spawn(ps_vm *vm, ps_scratch *sc, uint32_t q, const float *keys, uint32_t n)
{
    const ps_program *p = vm->prog;
    const uint32_t cap = PS_PROC_CAP(p, q), e = PS_PROC_EXPORT(p, q), es = PS_PROC_ESTRIDE(p, q);
    const float *prev = PS_VM_EXPORT(vm);
    float *ex = sc->exports, last = -INFINITY;
    uint32_t j, k;

    for (j = 0; j < cap; j++) {
        const uint32_t b = e + j * es;
        if (finite(prev[KEY(b)]) && prev[STATUS(b)] != 0.0f) {
            ex[KEY(b)] = prev[KEY(b)];
            ex[STATUS(b)] = INTERNAL;
        }
    }
    for (j = 0; j < n; j++) admit(vm, ex, q, keys[j]);
    for (;;) {
        float best = INFINITY;
        for (k = 0; k < sc->nbr.count; k++) {
            const float *row = ps_nbr_row(&sc->nbr, k);
            for (j = 0; j < cap; j++) {
                const float key = row[KEY(e + j * es)];
                if (row[STATUS(e + j * es)] == INTERNAL && key > last && key < best) best = key;
            }
        }
        if (best == INFINITY) break;
        admit(vm, ex, q, best);
        last = best;
    }
}

/* FBEGINKEY: the neighbours with an instance of the key of this robot's instance `inst`, not
 * left (and, flag > 0, with flag `flag - 1` of it set), packed into idx, with the offset from
 * this robot's instance's export slots to that neighbour's instance's in off. */
uint32_t ps_proc_select(const ps_program *p, const ps_nbr_table *nbr, const float *ex, uint32_t q, uint32_t inst,
                        uint32_t flag, uint32_t *idx, int32_t *off)
{
    const uint32_t cap = PS_PROC_CAP(p, q), e = PS_PROC_EXPORT(p, q), es = PS_PROC_ESTRIDE(p, q);
    const float key = ex[KEY(e + inst * es)];
    uint32_t k, i, m = 0;
    for (k = 0; k < nbr->count; k++) {
        const float *row = ps_nbr_row(nbr, k);
        for (i = 0; i < cap; i++) {
            const uint32_t b = e + i * es;
            if (row[KEY(b)] == key && row[STATUS(b)] != 0.0f && (flag == 0 || row[b + 1u + flag] != 0.0f)) {
                idx[m] = k;
                off[m] = ((int32_t)i - (int32_t)inst) * (int32_t)es;
                m++;
                break;
            }
        }
    }
    return m;
}
