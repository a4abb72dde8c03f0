/* ps_internal.h: what the VM's own files share and the host never sees: the layout of a robot
 * (ps_vm) and of a thread's scratch, and the functions one file offers another.
 */
#ifndef PS_INTERNAL_H
#define PS_INTERNAL_H

#include <stddef.h>

#include "ps_vm.h"

/* Read little-endian values byte by byte: no unaligned or endian-dependent loads. */
static inline uint32_t ps_rd16(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8);
}

static inline uint32_t ps_rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

/* Function i of the table: offset, nargs, nret, max_stack. */
#define PS_FN_OFFSET(prog, i) ps_rd16((prog)->funcs + 8u * (i))
#define PS_FN_NARGS(prog, i) ps_rd16((prog)->funcs + 8u * (i) + 2u)
#define PS_FN_NRET(prog, i) ps_rd16((prog)->funcs + 8u * (i) + 4u)
#define PS_FN_MAXSTACK(prog, i) ps_rd16((prog)->funcs + 8u * (i) + 6u)

/* Process table entry i: capacity (instances), the first instance's export block and the
 * blocks' stride (key, status, flags, the body's exports), its flag count, the first instance's
 * state slots and their stride. */
#define PS_PROC_CAP(prog, i) ((prog)->procs[6u * (i)])
#define PS_PROC_EXPORT(prog, i) ((prog)->procs[6u * (i) + 1u])
#define PS_PROC_ESTRIDE(prog, i) ((prog)->procs[6u * (i) + 2u])
#define PS_PROC_NFLAG(prog, i) ((prog)->procs[6u * (i) + 3u])
#define PS_PROC_STATE(prog, i) ((prog)->procs[6u * (i) + 4u])
#define PS_PROC_SSTRIDE(prog, i) ((prog)->procs[6u * (i) + 5u])

/* One robot: this struct, then (each aligned to PS_ALIGN) state[nstate] floats,
 * stamp[nstate] u32 (the round each slot was last SETREP'd), output[out_width], export[nexport].
 * Offsets rather than pointers, so a host may copy a robot's bytes elsewhere. */
struct ps_vm {
    const ps_program *prog;
    uint32_t id;
    uint32_t rng;             /* the random generator's state */
    uint32_t round;           /* rounds started: the stamp of this round (first round is 1) */
    uint32_t rounds;          /* rounds completed */
    uint32_t last_clock;      /* clock_us at the start of the previous round */
    uint32_t status;          /* ps_status of the latest round */
    uint32_t pc;              /* where the latest round stopped */
    uint32_t used;            /* instructions the latest round executed */
    uint32_t drops;           /* process keys SPAWN could not admit for want of a free instance */
    uint32_t off_state, off_stamp, off_output, off_export;
};

#define PS_VM_STATE(vm) ((float *)(void *)((uint8_t *)(vm) + (vm)->off_state))
#define PS_VM_STAMP(vm) ((uint32_t *)(void *)((uint8_t *)(vm) + (vm)->off_stamp))
#define PS_VM_OUTPUT(vm) ((float *)(void *)((uint8_t *)(vm) + (vm)->off_output))
#define PS_VM_EXPORT(vm) ((float *)(void *)((uint8_t *)(vm) + (vm)->off_export))

/* A call frame: where to return, and the caller's frame base and result width. */
typedef struct ps_frame {
    uint32_t ret_pc;
    uint32_t fp;
    uint32_t nret;
} ps_frame;

/* One thread's working memory: this struct, then S, the frames, F (max_fstack fields of
 * capacity floats each), the field stack (max_fstack pointers), the section's neighbour index
 * list and export offsets, and the round's export copy.
 *
 * The field stack holds pointers, not floats: slot j of a field section points either at an
 * array of the HAL's table (FRANGE, FVEC, FLAG, FHEADING over every neighbour alias it,
 * read-only) or at a buffer of F, and an instruction that computes a field writes it into its destination
 * slot's own buffer F + j * capacity. FLOCAL copies a pointer. So that no write can reach a
 * field still in use, slot j only ever points at a HAL array or at the buffer of a slot
 * k <= j (FSLIDE copies a field down when it would break this). */
struct ps_scratch {
    const ps_program *prog;
    uint32_t capacity;        /* neighbours a round can see (more are ignored) */
    uint32_t has_fields;      /* the program has a field section: read the neighbour table */
    uint32_t writes_exports;  /* the code has EXPORT, EXPORTN, DOMAIN, SHARE or SHAREN */
    uint32_t s_size;          /* floats in S */
    float *S;
    ps_frame *frames;         /* prog->max_depth of them */
    float *F;                 /* the own buffer of field slot j is F + j * capacity */
    const float **fl;         /* the field stack: prog->max_fstack pointers */
    uint32_t *idx;            /* neighbours in the current section, when not all of them */
    int32_t *poff;            /* in a process section: each one's export offset to its instance */
    float *exports;           /* this round's export, committed to the robot at its end */
    ps_nbr_table nbr;         /* this round's neighbours, count clamped to capacity */
};

/* Neighbour k's export values, in either form of the table (hal.h). */
static inline const float *ps_nbr_row(const ps_nbr_table *nbr, uint32_t k)
{
#if PS_NBR_INDEX
    if (nbr->export_index) return nbr->export_base + (size_t)nbr->export_index[k] * nbr->export_stride;
#endif
    return nbr->exports[k];
}

/* verify.c: check every instruction of a loaded program (docs/bytecode.md "Verification"). */
ps_status ps_verify(const ps_program *prog, ps_error *err);

/* pointwise.c: apply function fn to n values: out[i] := fn(x[i]) or out[i] := x[i] fn y[i].
 * out may be x or y (each element is read before it is written). */
void ps_apply1(uint32_t fn, float *out, const float *x, uint32_t n);
void ps_apply2(uint32_t fn, float *out, const float *x, const float *y, uint32_t n);
#if !PS_FN_INLINE
/* fn(a) and a fn b: the one copy of each function (ps_config.h) */
float ps_fn1(uint32_t fn, float a);
float ps_fn2(uint32_t fn, float a, float b);
#endif

/* field.c: the field-section loops and folds over the m neighbours of a section. */
uint32_t ps_field_select(const ps_nbr_table *nbr, uint32_t slot, uint32_t *idx);
void ps_field_nbr(float *d, const ps_nbr_table *nbr, const uint32_t *sel, const int32_t *off, uint32_t m,
                  uint32_t slot);
const float *ps_field_hal(float *d, const float *src, const uint32_t *sel, uint32_t m);
void ps_field_fill(float *d, float v, uint32_t m);
void ps_field_slide(const float **fl, float *F, uint32_t cap, uint32_t n, uint32_t a, uint32_t b,
                    uint32_t m);
void ps_field_mux(float *out, const float *c, const float *a, const float *b, uint32_t m);
float ps_fold_minmax(const float *x, const float *y, uint32_t m, int max);
float ps_fold_minmax_nbr(const ps_nbr_table *nbr, uint32_t slot, const float *y, uint32_t m, int max);
/* Fold fields f[0 .. width) into out[0 .. width) (range: the comm range, for INT). */
void ps_fold(uint32_t kind, const float *const *f, uint32_t width, uint32_t m, float range,
             float *out);
#if PS_FUSE && PS_UNROLL
void ps_fold_key_nbr(const ps_nbr_table *nbr, const uint32_t *sel, uint32_t m, uint32_t key, uint32_t a,
                     uint32_t b, int max, float *out);
#endif
void ps_fold_key(uint32_t kind, const float *const *values, uint32_t nvalues,
                 const float *const *keys, uint32_t nkeys, uint32_t m, float *out);

/* process.c: the instances of spawn forms (docs/bytecode.md "Processes"). */
void ps_proc_clear(const ps_program *p, float *ex);
void ps_proc_spawn(ps_vm *vm, ps_scratch *sc, uint32_t q, const float *keys, uint32_t n);
uint32_t ps_proc_select(const ps_program *p, const ps_nbr_table *nbr, const float *ex, uint32_t q, uint32_t inst,
                        uint32_t flag, uint32_t *idx, int32_t *off);

#endif
