/* vm.c: one robot's memory, one thread's scratch, and the interpreter that runs a round.
 *
 * The dispatch jumps through a table of labels (GCC's computed goto) or is a switch in a loop
 * (C99 has no computed goto): PS_COMPUTED_GOTO, ps_config.h. Operands are read byte by byte; no
 * instruction looks at the ones after it (a fused instruction's parts are its own bytes). The verifier has already proved every operand in range and every stack depth, so the
 * loop checks only what cannot be known before running: the budget and the call depth.
 * The scalar cases of the FN1/FN2 functions are generated from opcodes.def.
 */
#include <string.h>

#include "ps_internal.h"
#include "ps_math.h"
#include "ps_hash.h"
#include "opcodes.h"

#define PS_GOLDEN 0x9E3779B9u

/* ---- sizes and layout ---- */

#define SIZE_OVERFLOW 0xFFFFFFFFu

static uint32_t align_up(uint32_t n)
{
    if (n > SIZE_OVERFLOW - (PS_ALIGN - 1u)) return SIZE_OVERFLOW;
    return (n + (PS_ALIGN - 1u)) & ~(uint32_t)(PS_ALIGN - 1u);
}

/* a + b and a * b, saturating at SIZE_OVERFLOW */
static uint32_t add_sz(uint32_t a, uint32_t b)
{
    return a > SIZE_OVERFLOW - b ? SIZE_OVERFLOW : a + b;
}

static uint32_t mul_sz(uint32_t a, uint32_t b)
{
    return (b && a > SIZE_OVERFLOW / b) ? SIZE_OVERFLOW : a * b;
}

/* bytes of n items of `item` bytes, rounded up to PS_ALIGN */
static uint32_t array_sz(uint32_t n, uint32_t item)
{
    return align_up(mul_sz(n, item));
}

static int aligned(const void *mem)
{
    return ((uintptr_t)mem & (uintptr_t)(PS_ALIGN - 1u)) == 0;
}

uint32_t ps_vm_size(const ps_program *prog)
{
    uint32_t n = align_up((uint32_t)sizeof(struct ps_vm));
    n = add_sz(n, array_sz(prog->nstate, 4));
    n = add_sz(n, array_sz(prog->nstate, 4));
    n = add_sz(n, array_sz(prog->out_width, 4));
    n = add_sz(n, array_sz(prog->nexport, 4));
    return n == SIZE_OVERFLOW ? 0 : n;
}

ps_vm *ps_vm_init(void *mem, uint32_t size, const ps_program *prog, uint32_t id, uint32_t seed)
{
    struct ps_vm *vm = (struct ps_vm *)mem;
    uint32_t need, i, off;
    uint32_t *stamp;

    if (!mem || !prog || !aligned(mem)) return NULL;
    need = ps_vm_size(prog);
    if (need == 0 || size < need) return NULL;
    memset(mem, 0, need);
    vm->prog = prog;
    vm->id = id;
    vm->rng = ps_hash32(seed ^ ps_hash32(id + PS_GOLDEN));
    vm->status = PS_OK;
    off = align_up((uint32_t)sizeof(struct ps_vm));
    vm->off_state = off;
    off += array_sz(prog->nstate, 4);
    vm->off_stamp = off;
    off += array_sz(prog->nstate, 4);
    vm->off_output = off;
    off += array_sz(prog->out_width, 4);
    vm->off_export = off;
    /* state, output and export are 0 (all-zero bytes are 0.0f in IEEE-754); stamps "never" */
    stamp = PS_VM_STAMP(vm);
    for (i = 0; i < prog->nstate; i++) stamp[i] = 0xFFFFFFFFu;
    return vm;
}

/* the largest max_stack of any function */
static uint32_t max_fn_stack(const ps_program *prog)
{
    uint32_t i, m = 0;
    for (i = 0; i < prog->nfunc; i++)
        if (PS_FN_MAXSTACK(prog, i) > m) m = PS_FN_MAXSTACK(prog, i);
    return m;
}

/* S: main's frame and max_depth frames of the largest function; each frame's base is inside
 * its caller's, so this bounds the depth exactly. */
static uint32_t s_floats(const ps_program *prog)
{
    return add_sz(prog->max_stack, mul_sz(prog->max_depth, max_fn_stack(prog)));
}

uint32_t ps_scratch_size(const ps_program *prog, uint32_t nbr_capacity)
{
    uint32_t n = align_up((uint32_t)sizeof(struct ps_scratch));
    n = add_sz(n, array_sz(s_floats(prog), 4));
    n = add_sz(n, array_sz(prog->max_depth, (uint32_t)sizeof(ps_frame)));
    n = add_sz(n, array_sz(mul_sz(prog->max_fstack, nbr_capacity), 4));
    n = add_sz(n, array_sz(prog->max_fstack, (uint32_t)sizeof(const float *)));
    n = add_sz(n, array_sz(nbr_capacity, 4));
    n = add_sz(n, array_sz(prog->nproc ? nbr_capacity : 0u, 4));
    n = add_sz(n, array_sz(prog->nexport, 4));
    return n == SIZE_OVERFLOW ? 0 : n;
}

/* does the (verified) code contain one of the n opcodes ops[]? A fused instruction is looked
 * through: its first byte stands for its first part, the parts after it are their own bytes. */
static uint32_t has_op(const ps_program *prog, const uint8_t *ops, uint32_t n)
{
    uint32_t pc = 0, i;
    while (pc < prog->code_len) {
        uint32_t op = ps_op_first(prog->code[pc]);
        for (i = 0; i < n; i++) if (op == ops[i]) return 1;
        pc += ps_op_size(op);
    }
    return 0;
}

ps_scratch *ps_scratch_init(void *mem, uint32_t size, const ps_program *prog, uint32_t nbr_capacity)
{
    /* what reads the neighbour table, and what writes the export */
    static const uint8_t sections[] = {PS_OP_FBEGIN, PS_OP_FBEGINIF, PS_OP_FBEGINKEY, PS_OP_SPAWN};
    static const uint8_t writers[] = {PS_OP_EXPORT, PS_OP_EXPORTN, PS_OP_DOMAIN, PS_OP_SHARE, PS_OP_SHAREN,
                                      PS_OP_SPAWN};
    struct ps_scratch *sc = (struct ps_scratch *)mem;
    uint8_t *at;
    uint32_t need;

    if (!mem || !prog || !aligned(mem)) return NULL;
    need = ps_scratch_size(prog, nbr_capacity);
    if (need == 0 || size < need) return NULL;
    memset(sc, 0, sizeof *sc);
    sc->prog = prog;
    sc->capacity = nbr_capacity;
    sc->has_fields = has_op(prog, sections, sizeof sections);
    sc->writes_exports = has_op(prog, writers, sizeof writers);
    sc->s_size = s_floats(prog);
    at = (uint8_t *)mem + align_up((uint32_t)sizeof(struct ps_scratch));
    sc->S = (float *)(void *)at;
    at += array_sz(sc->s_size, 4);
    sc->frames = (ps_frame *)(void *)at;
    at += array_sz(prog->max_depth, (uint32_t)sizeof(ps_frame));
    sc->F = (float *)(void *)at;
    at += array_sz(prog->max_fstack * nbr_capacity, 4);
    sc->fl = (const float **)(void *)at;
    at += array_sz(prog->max_fstack, (uint32_t)sizeof(const float *));
    sc->idx = (uint32_t *)(void *)at;
    at += array_sz(nbr_capacity, 4);
    sc->poff = (int32_t *)(void *)at;
    at += array_sz(prog->nproc ? nbr_capacity : 0u, 4);
    sc->exports = (float *)(void *)at;
    return sc;
}

/* ---- accessors ---- */

const float *ps_vm_output(const ps_vm *vm) { return PS_VM_OUTPUT(vm); }
const float *ps_vm_exports(const ps_vm *vm) { return PS_VM_EXPORT(vm); }
uint32_t ps_vm_rounds(const ps_vm *vm) { return vm->rounds; }
uint32_t ps_vm_used(const ps_vm *vm) { return vm->used; }
uint32_t ps_vm_drops(const ps_vm *vm) { return vm->drops; }

ps_status ps_vm_status(const ps_vm *vm, uint32_t *pc)
{
    if (pc) *pc = vm->pc;
    return (ps_status)vm->status;
}

/* ---- the interpreter ---- */

static float sense1(const ps_hal *hal, void *ctx, ps_sensor which)
{
    float v = 0.0f;
    if (hal->sense) hal->sense(ctx, which, &v, 1);
    return v;
}

static float rnd01(ps_vm *vm)
{
    vm->rng += PS_GOLDEN;
    return (float)(ps_hash32(vm->rng) >> 8) * (1.0f / 16777216.0f);
}

typedef struct run_result {
    ps_status status;
    uint32_t pc;
    uint32_t used;
} run_result;

/* PS_CHECKED builds (the fuzzers', the sanitized tests') check each slot operand against the
 * program's sizes as it runs, so that a verifier that let one through is caught even where the
 * slot lands inside the robot's memory, where AddressSanitizer cannot see it. */
#define IN_RANGE(a, n, size) PS_ASSERT((uint32_t)(a) + (uint32_t)(n) <= (uint32_t)(size))
#define IN_FRAME(a, n) PS_ASSERT(fp + (a) + (n) <= sp)

/* Dispatch: with PS_COMPUTED_GOTO (ps_config.h) each instruction ends by jumping through a
 * table of label addresses straight to the next one's code, a GCC extension (so __extension__:
 * -pedantic builds stay quiet); without it, the switch in a loop of C99. CASE names an
 * instruction's code, NEXT ends it. Both charge the budget the same way, one per instruction
 * (a fused instruction one per part). */
#ifdef PS_TRACE
#define TRACE_HOOK() PS_TRACE(ctx, p, (uint32_t)(ip - code), S, (uint32_t)(sp - S))
#else
#define TRACE_HOOK() ((void)0)
#endif
#define TOP()                                                                               \
    do {                                                                                    \
        PS_ASSERT(sp >= S && sp <= S + sc->s_size && fp >= S && fp <= sp);                  \
        PS_ASSERT(fdepth <= p->max_fstack && ip < code + p->code_len && *ip < PS_OP_COUNT);  \
        TRACE_HOOK();                                                                       \
        if (left == 0) goto out_of_budget;                                                  \
        left--;                                                                             \
    } while (0)
#if PS_COMPUTED_GOTO
#define CASE(name) L_##name
#define NEXT() do { TOP(); __extension__ ({ goto *dispatch[*ip++]; }); } while (0)
#else
#define CASE(name) case PS_OP_##name
#define NEXT() break
#endif
/* May a fused instruction of n parts run as one? The first part is paid for; the others must
 * be affordable, or it runs as its first part (jumping to that part's code, fb_NAME) and the
 * rest one by one, so a budget runs out at the very part it did before. */
#define FUSED(n) (PS_FUSE && left >= (n) - 1u)

static run_result run(ps_vm *vm, ps_scratch *sc, const ps_hal *hal, void *ctx, uint32_t budget,
                      uint32_t elapsed_us)
{
    const ps_program *p = vm->prog;
    const uint8_t *const code = p->code;
    const uint8_t *ip = code;
    float *const S = sc->S;
    float *sp = S, *fp = S;
    float *const state = PS_VM_STATE(vm);
    uint32_t *const stamp = PS_VM_STAMP(vm);
    float *const ex = sc->exports;
    float *const F = sc->F;
    const float **const fl = sc->fl;
    const uint32_t cap = sc->capacity, round = vm->round;
    const uint32_t *sel = NULL;   /* the section's neighbours, NULL: all of them */
    const int32_t *poff = NULL;   /* in a process section: offsets to each one's instance */
    uint32_t m = 0;               /* how many */
    uint32_t fdepth = 0, depth = 0, nret = p->out_width, left = budget;
    uint32_t A, B, off, i;
    run_result res;
#if PS_COMPUTED_GOTO
    static const void *const dispatch[PS_OP_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning) __extension__ &&L_##name,
#define FUSE(name, parts, meaning) __extension__ &&L_##name,
#define FN1(name, spelling, expr) __extension__ &&L_##name,
#define FN2(name, spelling, expr) __extension__ &&L_##name,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FUSE
#undef FN1
#undef FN2
#undef HOOD
    };

    TOP();
    __extension__ ({ goto *dispatch[*ip++]; });
#else
    for (;;) {
        TOP();
        switch (*ip++) {
#endif
        /* control */
        CASE(RET):
            if (depth == 0) {
                float *out = PS_VM_OUTPUT(vm);
                for (i = 0; i < nret; i++) out[i] = sp[(int32_t)i - (int32_t)nret];
                ps_canon_nans(out, nret);
                res.status = PS_OK;
                res.pc = (uint32_t)(ip - 1 - code);
                goto stop;
            } else {
                ps_frame *f = &sc->frames[--depth];
                for (i = 0; i < nret; i++) fp[i] = sp[(int32_t)i - (int32_t)nret];
                sp = fp + nret;
                fp = S + f->fp;
                nret = f->nret;
                ip = code + f->ret_pc;
            }
            NEXT();
        CASE(JMP): off = ps_rd16(ip); ip += 2 + off; NEXT();
        CASE(JZ):
            off = ps_rd16(ip);
            ip += 2;
            if (*--sp == 0.0f) ip += off;
            NEXT();
        CASE(CALL): {
            ps_frame *f;
            A = *ip++;
            IN_RANGE(A, 1, p->nfunc);
            if (depth >= p->max_depth) {
                res.status = PS_ERR_DEPTH;
                res.pc = (uint32_t)(ip - 2 - code);
                goto stop;
            }
            f = &sc->frames[depth++];
            f->ret_pc = (uint32_t)(ip - code);
            f->fp = (uint32_t)(fp - S);
            f->nret = nret;
            fp = sp - PS_FN_NARGS(p, A);
            nret = PS_FN_NRET(p, A);
            ip = code + PS_FN_OFFSET(p, A);
            NEXT();
        }

        /* stack and locals */
        CASE(POP): sp -= *ip++; NEXT();
        CASE(SLIDE):
            A = ip[0]; B = ip[1]; ip += 2;
            if (A == 1) sp[-1 - (int32_t)B] = sp[-1];   /* the usual case: one result */
            else for (i = 0; i < A; i++) sp[(int32_t)i - (int32_t)(A + B)] = sp[(int32_t)i - (int32_t)A];
            sp -= B;
            NEXT();
        CASE(LOCAL): IN_FRAME(ip[0], 1); *sp = fp[*ip++]; sp++; NEXT();
        CASE(LOCALN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_FRAME(A, B);
            for (i = 0; i < B; i++) sp[i] = fp[A + i];
            sp += B;
            NEXT();
        CASE(SPLAT): {
            float x = sp[-1];
            A = *ip++;
            for (i = 1; i < A; i++) sp[i - 1] = x;
            sp += A - 1;
            NEXT();
        }
        CASE(MUX):
        fb_MUX:
            sp[-3] = sp[-3] != 0.0f ? sp[-2] : sp[-1];
            sp -= 2;
            NEXT();
        CASE(MUXN): {
            float *c = sp - (2 * *ip + 1), *src;
            A = *ip++;
            src = *c != 0.0f ? c + 1 : c + 1 + A;
            for (i = 0; i < A; i++) c[i] = src[i];
            sp = c + A;
            NEXT();
        }
        CASE(VUN):
            A = ip[0]; B = ip[1]; ip += 2;
            ps_apply1(A, sp - B, sp - B, B);
            NEXT();
        CASE(VBIN):
            A = ip[0]; B = ip[1]; ip += 2;
            ps_apply2(A, sp - 2 * B, sp - 2 * B, sp - B, B);
            sp -= B;
            NEXT();

        /* constants */
        CASE(ZERO): *sp++ = 0.0f; NEXT();
        CASE(ONE): *sp++ = 1.0f; NEXT();
        CASE(INF): *sp++ = INFINITY; NEXT();
        CASE(INT): *sp++ = (float)(int32_t)(ip[0] >= 128u ? (int32_t)ip[0] - 256 : (int32_t)ip[0]); ip++; NEXT();
        CASE(CONST): {
            uint32_t bits;
            IN_RANGE(ip[0], 1, p->nconst);
            bits = ps_rd32(p->consts + 4u * *ip++);
            memcpy(sp, &bits, 4);
            sp++;
            NEXT();
        }

        /* state */
        CASE(REPFRESH):
            A = ip[0]; off = ps_rd16(ip + 1); ip += 3;
            IN_RANGE(A, 1, p->nstate);
            if (stamp[A] == round - 1u) ip += off;
            NEXT();
        CASE(GETREP): IN_RANGE(ip[0], 1, p->nstate); *sp++ = state[*ip++]; NEXT();
        CASE(GETREPN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_RANGE(A, B, p->nstate);
            for (i = 0; i < B; i++) sp[i] = state[A + i];
            sp += B;
            NEXT();
        CASE(PUTREP): IN_RANGE(ip[0], 1, p->nstate); state[*ip++] = *--sp; NEXT();
        CASE(PUTREPN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_RANGE(A, B, p->nstate);
            sp -= B;
            for (i = 0; i < B; i++) state[A + i] = sp[i];
            NEXT();
        CASE(SETREP):
            A = *ip++;
            IN_RANGE(A, 1, p->nstate);
            state[A] = sp[-1];
            stamp[A] = round;
            NEXT();
        CASE(SETREPN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_RANGE(A, B, p->nstate);
            for (i = 0; i < B; i++) state[A + i] = sp[(int32_t)i - (int32_t)B];
            stamp[A] = round;
            NEXT();

        CASE(SHARE):
        CASE(SHAREN): {
            const uint32_t one = ip[-1] == PS_OP_SHARE, C = one ? 1u : ip[2];
            A = ip[0]; B = ip[1]; ip += one ? 2 : 3;
            IN_RANGE(A, C, p->nstate);
            IN_RANGE(B, C, p->nexport);
            for (i = 0; i < C; i++) state[A + i] = ex[B + i] = sp[(int32_t)i - (int32_t)C];
            stamp[A] = round;
            NEXT();
        }

        /* exports */
        CASE(EXPORT): IN_RANGE(ip[0], 1, p->nexport); ex[*ip++] = *--sp; NEXT();
        CASE(EXPORTN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_RANGE(A, B, p->nexport);
            sp -= B;
            for (i = 0; i < B; i++) ex[A + i] = sp[i];
            NEXT();
        CASE(DOMAIN): IN_RANGE(ip[0], 1, p->ndomain); ex[*ip++] = 1.0f; NEXT();

        /* aggregate processes */
        CASE(SPAWN):
            A = ip[0]; B = ip[1]; ip += 2;
            IN_RANGE(A, 1, p->nproc);
            sp -= B;
            ps_proc_spawn(vm, sc, A, sp, B);
            NEXT();
        CASE(PROCKEY):
        CASE(PROCEND): {
            uint32_t b;
            IN_RANGE(ip[0], 1, p->nproc);
            b = PS_PROC_EXPORT(p, ip[0]) + ip[1] * PS_PROC_ESTRIDE(p, ip[0]);
            IN_RANGE(b, 2, p->nexport);
            if (ip[-1] == PS_OP_PROCKEY) {
                *sp++ = ex[b];
            } else if (sp[-1] == 0.0f) {   /* external: the instance leaves, and is free */
                ex[b] = INFINITY;
                ex[b + 1u] = 0.0f;
            } else {
                ex[b + 1u] = sp[-1] == 2.0f ? 2.0f : 1.0f;
                sp[-1] = 1.0f;
            }
            ip += 2;
            NEXT();
        }

        /* the robot */
        CASE(ID): *sp++ = (float)vm->id; NEXT();
        CASE(DT): *sp++ = round == 1u ? 0.0f : (float)elapsed_us * 1e-6f; NEXT();
        CASE(COMMRANGE): *sp++ = sense1(hal, ctx, PS_SENSE_COMM_RANGE); NEXT();
        CASE(LIGHT): *sp++ = sense1(hal, ctx, PS_SENSE_LIGHT); NEXT();
        CASE(BUTTON): *sp++ = sense1(hal, ctx, PS_SENSE_BUTTON); NEXT();
        CASE(BUMP): *sp++ = sense1(hal, ctx, PS_SENSE_BUMP); NEXT();
        CASE(COORD):
            sp[0] = sp[1] = 0.0f;
            if (hal->sense) hal->sense(ctx, PS_SENSE_COORD, sp, 2);
            sp += 2;
            NEXT();
        CASE(RND): {
            float hi = sp[-1], lo = sp[-2];
            sp[-2] = lo + rnd01(vm) * (hi - lo);
            sp--;
            NEXT();
        }
        CASE(MOV): A = PS_ACT_MOV; B = 2; goto actuate;
        CASE(RGB): A = PS_ACT_RGB; B = 3; goto actuate;
        CASE(RED): A = PS_ACT_RED; B = 1; goto actuate;
        CASE(GREEN): A = PS_ACT_GREEN; B = 1; goto actuate;
        CASE(BLUE): A = PS_ACT_BLUE; B = 1;
        actuate:
            ps_canon_nans(sp - B, B);
            if (hal->actuate) hal->actuate(ctx, (ps_actuator)A, sp - B, B);
            NEXT();
        CASE(PROBE):
            A = ip[0]; B = ip[1]; ip += 2;
            ps_canon_nans(sp - B, B);
            if (hal->probe) hal->probe(ctx, A, sp - B, B);
            NEXT();

        /* field sections: slot j of the field stack fl points at its field (struct
         * ps_scratch says which); a computed field goes into its slot's own buffer OWN(j) */
#define OWN(j) (F + (j) * cap)
        CASE(FBEGIN):
        fb_FBEGIN:
            m = sc->nbr.count;
            sel = NULL;
            poff = NULL;
            NEXT();
        CASE(FBEGINIF):
            IN_RANGE(ip[0], 1, p->ndomain);
            sel = sc->idx;
            poff = NULL;
            m = ps_field_select(&sc->nbr, *ip++, sc->idx);
            NEXT();
        CASE(FBEGINKEY):
            IN_RANGE(ip[0], 1, p->nproc);
            sel = sc->idx;
            poff = sc->poff;
            m = ps_proc_select(p, &sc->nbr, ex, ip[0], ip[1], ip[2], sc->idx, sc->poff);
            ip += 3;
            NEXT();
        CASE(FNBR):
        fb_FNBR:
            IN_RANGE(ip[0], 1, p->nexport);
            ps_field_nbr(OWN(fdepth), &sc->nbr, sel, poff, m, *ip++);
            fl[fdepth] = OWN(fdepth);
            fdepth++;
            NEXT();
        CASE(FRANGE):
        CASE(FVEC):
        CASE(FLAG):
        CASE(FHEADING): {
            const uint32_t op = ip[-1];
            const float *src = op == PS_OP_FRANGE ? sc->nbr.range : op == PS_OP_FLAG ? sc->nbr.lag
                             : op == PS_OP_FHEADING ? sc->nbr.heading : sc->nbr.vec_x;
            fl[fdepth] = ps_field_hal(OWN(fdepth), src, sel, m);
            fdepth++;
            if (op == PS_OP_FVEC) {
                fl[fdepth] = ps_field_hal(OWN(fdepth), sc->nbr.vec_y, sel, m);
                fdepth++;
            }
            NEXT();
        }
        CASE(FSCALAR):
            IN_FRAME(ip[0], 1);
            ps_field_fill(OWN(fdepth), fp[*ip++], m);
            fl[fdepth] = OWN(fdepth);
            fdepth++;
            NEXT();
        CASE(FLOCAL): IN_RANGE(ip[0], 1, fdepth); fl[fdepth] = fl[*ip++]; fdepth++; NEXT();
        CASE(FSLIDE):
        fb_FSLIDE:
            A = ip[0]; B = ip[1]; ip += 2;
            ps_field_slide(fl, F, cap, fdepth, A, B, m);
            fdepth -= B;
            NEXT();
        CASE(FUN):
            ps_apply1(*ip++, OWN(fdepth - 1), fl[fdepth - 1], m);
            fl[fdepth - 1] = OWN(fdepth - 1);
            NEXT();
        CASE(FBIN):
        fb_FBIN:
            ps_apply2(*ip++, OWN(fdepth - 2), fl[fdepth - 2], fl[fdepth - 1], m);
            fl[fdepth - 2] = OWN(fdepth - 2);
            fdepth--;
            NEXT();
        CASE(FMUX):
            ps_field_mux(OWN(fdepth - 3), fl[fdepth - 3], fl[fdepth - 2], fl[fdepth - 1], m);
            fl[fdepth - 3] = OWN(fdepth - 3);
            fdepth -= 2;
            NEXT();
#undef OWN
        CASE(FOLD):
        fb_FOLD:
            A = *ip++;
            if (A == PS_HOOD_MIN || A == PS_HOOD_MAX)
                *sp = ps_fold_minmax(fl[0], NULL, m, A == PS_HOOD_MAX);
            else
                ps_fold(A, fl, 1, m, A == PS_HOOD_INT ? sense1(hal, ctx, PS_SENSE_COMM_RANGE) : 0.0f, sp);
            sp++;
            fdepth = 0;
            NEXT();
        CASE(FOLDN):
        fb_FOLDN:
            A = ip[0]; B = ip[1]; ip += 2;
            ps_fold(A, fl, B, m, A == PS_HOOD_INT ? sense1(hal, ctx, PS_SENSE_COMM_RANGE) : 0.0f, sp);
            sp += B;
            fdepth = 0;
            NEXT();
        CASE(FOLDKEY): {
            uint32_t C;
        fb_FOLDKEY:
            A = ip[0]; B = ip[1]; C = ip[2]; ip += 3;
            /* the C value fields, then the B key fields on top */
            ps_fold_key(A, fl, C, fl + C, B, m, sp);
            sp += C;
            fdepth = 0;
            NEXT();
        }

        /* fused instructions (opcodes.def): ip is past the fused opcode, at the first part's
         * operands; the verifier has proved the bytes after them are the other parts */
        CASE(MUXSETREP):   /* MUX; SETREP A */
            if (!FUSED(2)) goto fb_MUX;
            left--;
            sp[-3] = sp[-3] != 0.0f ? sp[-2] : sp[-1];
            sp -= 2;
            A = ip[1];
            ip += 2;
            IN_RANGE(A, 1, p->nstate);
            state[A] = sp[-1];
            stamp[A] = round;
            NEXT();
        CASE(MUXSHARE):   /* MUX; SHARE A B */
            if (!FUSED(2)) goto fb_MUX;
            left--;
            sp[-3] = sp[-3] != 0.0f ? sp[-2] : sp[-1];
            sp -= 2;
            A = ip[1];
            B = ip[2];
            ip += 3;
            IN_RANGE(A, 1, p->nstate);
            IN_RANGE(B, 1, p->nexport);
            state[A] = ex[B] = sp[-1];
            stamp[A] = round;
            NEXT();
        CASE(FBEGINNBR):   /* FBEGIN; FNBR A */
            if (!FUSED(2)) goto fb_FBEGIN;
            left--;
            m = sc->nbr.count;
            sel = NULL;
            poff = NULL;
            ip++;
            goto fb_FNBR;
        CASE(GRADMIN):
        CASE(GRADMAX):   /* FBEGIN; FNBR A; FRANGE; FBIN +; FOLD min-hood|max-hood */
            if (!FUSED(5)) goto fb_FBEGIN;
            left -= 4;
            m = sc->nbr.count;
            sel = NULL;
            poff = NULL;
            IN_RANGE(ip[1], 1, p->nexport);
            *sp++ = ps_fold_minmax_nbr(&sc->nbr, ip[1], sc->nbr.range, m, ip[-1] == PS_OP_GRADMAX);
            ip += 7;
            NEXT();
        CASE(FKEYNBR):   /* FBEGIN; FNBR A; FNBR B; FLOCAL C; FOLDKEY D 1 2 (its kernel is PS_UNROLL's) */
#if PS_FUSE && PS_UNROLL
            if (FUSED(5)) {
                left -= 4;
                m = sc->nbr.count;
                sel = NULL;
                poff = NULL;
                IN_RANGE(ip[1], 1, p->nexport);
                IN_RANGE(ip[3], 1, p->nexport);
                ps_fold_key_nbr(&sc->nbr, NULL, m, ip[5] == 0u ? ip[1] : ip[3], ip[1], ip[3], ip[7] == PS_HOOD_MAX,
                                sp);
                sp += 2;
                ip += 10;
                NEXT();
            }
#endif
            goto fb_FBEGIN;
        CASE(FADDMIN):
        CASE(FADDMAX):   /* FBIN +; FOLD min-hood|max-hood, the sum never stored (fdepth is 2) */
            if (!FUSED(2)) goto fb_FBIN;
            left--;
            *sp++ = ps_fold_minmax(fl[0], fl[1], m, ip[-1] == PS_OP_FADDMAX);
            ip += 3;
            fdepth = 0;
            NEXT();
        CASE(FSLIDEFOLD):
        CASE(FSLIDEFOLDN):
        CASE(FSLIDEFOLDKEY): {   /* FSLIDE A B; then a fold, which nothing writes a field before:
                                  * the kept fields need not be copied away, their pointers move */
            const uint32_t op = ip[-1];
            if (!FUSED(2)) goto fb_FSLIDE;
            left--;
            A = ip[0];
            B = ip[1];
            ip += 3;
            for (i = 0; i < A; i++) fl[fdepth - A - B + i] = fl[fdepth - A + i];
            fdepth -= B;
            if (op == PS_OP_FSLIDEFOLD) goto fb_FOLD;
            if (op == PS_OP_FSLIDEFOLDN) goto fb_FOLDN;
            goto fb_FOLDKEY;
        }

        /* the pointwise functions as scalar opcodes: each inline, or all through ps_fn1/ps_fn2
         * (PS_FN_INLINE, ps_config.h) */
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define HOOD(name, spelling)
#if PS_FN_INLINE
#define FN1(name, spelling, expr) \
        CASE(name): { float a = sp[-1]; sp[-1] = (expr); NEXT(); }
#define FN2(name, spelling, expr) \
        CASE(name): { float a = sp[-2], b = sp[-1]; (void)a; (void)b; sp[-2] = (expr); sp--; NEXT(); }
#include "opcodes.def"
#else
#define FN1(name, spelling, expr) CASE(name):
#define FN2(name, spelling, expr)
#include "opcodes.def"
            sp[-1] = ps_fn1((uint32_t)ip[-1] - PS_OP_FN_BASE, sp[-1]);
            NEXT();
#undef FN1
#undef FN2
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr) CASE(name):
#include "opcodes.def"
            sp[-2] = ps_fn2((uint32_t)ip[-1] - PS_OP_FN_BASE, sp[-2], sp[-1]);
            sp--;
            NEXT();
#endif
#undef OP
#undef FN1
#undef FN2
#undef HOOD

#if !PS_COMPUTED_GOTO
        default:   /* unreachable: the verifier admits only known opcodes */
            res.status = PS_ERR_OPCODE;
            res.pc = (uint32_t)(ip - 1 - code);
            goto stop;
        }
    }
#endif
out_of_budget:
    res.status = PS_ERR_BUDGET;
    res.pc = (uint32_t)(ip - code);
stop:
    res.used = budget - left;
    return res;
}
#undef TRACE_HOOK
#undef TOP
#undef CASE
#undef NEXT
#undef FUSED

ps_status ps_vm_round(ps_vm *vm, ps_scratch *sc, const ps_hal *hal, void *ctx, uint32_t budget)
{
    const ps_program *p;
    uint32_t now, elapsed, i;
    run_result r;

    if (!vm) return PS_ERR_MEMORY;
    if (!sc || !hal || sc->prog != vm->prog) {
        vm->status = PS_ERR_MEMORY;
        return PS_ERR_MEMORY;
    }
    p = vm->prog;
    vm->round++;
    /* this round's export starts as the last one, with the domain flags down; a program that
     * never writes an export (only mirrors) needs no copy of it */
    if (sc->writes_exports) {
        const float *prev = PS_VM_EXPORT(vm);
        for (i = 0; i < p->ndomain; i++) sc->exports[i] = 0.0f;
        for (; i < p->nexport; i++) sc->exports[i] = prev[i];
        if (p->nproc) ps_proc_clear(p, sc->exports);
    }

    now = hal->clock_us ? hal->clock_us(ctx) : 0u;
    elapsed = now - vm->last_clock;   /* DT: seconds since the previous round (may wrap) */
    vm->last_clock = now;

    sc->nbr.count = 0;   /* a HAL without neighbours, or one that finds none */
#if PS_NBR_INDEX
    sc->nbr.export_index = NULL;   /* a HAL that gives exports leaves it so */
#endif
    if (sc->has_fields && hal->neighbours) {
        hal->neighbours(ctx, &sc->nbr);
        if (sc->nbr.count > sc->capacity) sc->nbr.count = sc->capacity;
    }

    r = run(vm, sc, hal, ctx, budget, elapsed);
    vm->status = r.status;
    vm->pc = r.pc;
    vm->used = r.used;
    if (r.status == PS_OK) {
        float *ex = PS_VM_EXPORT(vm);
        const float *state = PS_VM_STATE(vm);
        if (sc->writes_exports)
            for (i = 0; i < p->nexport; i++) ex[i] = sc->exports[i];
        else
            for (i = 0; i < p->ndomain; i++) ex[i] = 0.0f;
        for (i = 0; i < p->nmirror; i++) ex[p->mirrors[2u * i]] = state[p->mirrors[2u * i + 1u]];
        ps_canon_nans(ex, p->nexport);
        vm->rounds++;
        if (hal->send) hal->send(ctx, PS_VM_EXPORT(vm), p->nexport);
    }
    return r.status;
}
