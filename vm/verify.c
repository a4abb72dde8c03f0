/* verify.c: the bytecode verifier (docs/bytecode.md "Verification").
 *
 * One forward pass over main and each function. Jumps only go forward, so each region is a DAG
 * and one pass suffices: an open jump target waits in a small fixed table (no allocation)
 * until the pass reaches it, where the stack depths of the paths that meet must agree. The stack
 * effects come from opcodes.def through X-macros; only CALL and RET (-1 there) are special. A
 * fused instruction must hold the bytes of its parts (its template), and the pass checks each
 * part as the instruction it is, refusing only a jump onto a part after the first: so a fused
 * instruction is valid exactly where its parts are.
 * After it succeeds the interpreter needs no checks but the call depth and the budget.
 */
#include "ps_internal.h"
#include "opcodes.h"

typedef struct pending {
    uint32_t target;          /* code pc a jump goes to */
    uint32_t depth;           /* S depth the jump arrives with */
} pending;

typedef struct region {
    uint32_t start, end;      /* code [start, end) */
    uint32_t depth0;          /* S depth on entry: 0 for main, nargs for a function */
    uint32_t max_stack;
    uint32_t nret;            /* depth required at RET */
} region;

static ps_status refuse(ps_error *err, ps_status st, uint32_t pc, const char *message)
{
    err->status = st;
    err->offset = pc;
    err->message = message;
    return st;
}

/* The stack effects of opcodes.def, evaluated for operands A, B, C. */
static void effects(uint32_t op, uint32_t A, uint32_t B, uint32_t C, long eff[4])
{
    (void)A; (void)B; (void)C;
    switch (op) {
#define OP(name, operands, pop, push, fpop, fpush, meaning) \
    case PS_OP_##name: eff[0] = (pop); eff[1] = (push); eff[2] = (fpop); eff[3] = (fpush); break;
#define FN1(name, spelling, expr) \
    case PS_OP_##name: eff[0] = 1; eff[1] = 1; eff[2] = 0; eff[3] = 0; break;
#define FN2(name, spelling, expr) \
    case PS_OP_##name: eff[0] = 2; eff[1] = 1; eff[2] = 0; eff[3] = 0; break;
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    default: eff[0] = eff[1] = eff[2] = eff[3] = 0; break;
    }
}

/* Operand ranges that depend on the program or on the current depths. */
static ps_status check_operands(const ps_program *p, uint32_t op, uint32_t A, uint32_t B,
                                uint32_t C, uint32_t depth, uint32_t fdepth, uint32_t pc,
                                ps_error *err)
{
#define NEED(cond, msg) do { if (!(cond)) return refuse(err, PS_ERR_OPERAND, pc, msg); } while (0)
    switch (op) {
    case PS_OP_CALL: NEED(A < p->nfunc, "CALL of a function that does not exist"); break;
    case PS_OP_LOCAL: NEED(A < depth, "LOCAL beyond the current frame depth"); break;
    case PS_OP_LOCALN:
        NEED(B > 0, "LOCALN of width 0");
        NEED(A + B <= depth, "LOCALN beyond the current frame depth");
        break;
    case PS_OP_SPLAT: NEED(A > 0, "SPLAT of width 0"); break;
    case PS_OP_MUXN: NEED(A > 0, "MUXN of width 0"); break;
    case PS_OP_VUN:
        NEED(ps_fn_arity(A) == 1, "VUN needs a unary function");
        NEED(B > 0, "VUN of width 0");
        break;
    case PS_OP_VBIN:
        NEED(ps_fn_arity(A) == 2, "VBIN needs a binary function");
        NEED(B > 0, "VBIN of width 0");
        break;
    case PS_OP_CONST: NEED(A < p->nconst, "CONST beyond the constant table"); break;
    case PS_OP_REPFRESH:
    case PS_OP_GETREP:
    case PS_OP_PUTREP:
    case PS_OP_SETREP: NEED(A < p->nstate, "state slot out of range"); break;
    case PS_OP_GETREPN:
    case PS_OP_PUTREPN:
    case PS_OP_SETREPN:
        NEED(B > 0, "rep of width 0");
        NEED(A + B <= p->nstate, "state slots out of range");
        break;
    case PS_OP_SHARE:
        C = 1;
        /* fall through */
    case PS_OP_SHAREN:
        NEED(C > 0, "rep of width 0");
        NEED(A + C <= p->nstate, "state slots out of range");
        NEED(B + C <= p->nexport, "export slots out of range");
        break;
    case PS_OP_EXPORT:
    case PS_OP_FNBR: NEED(A < p->nexport, "export slot out of range"); break;
    case PS_OP_EXPORTN:
        NEED(B > 0, "EXPORTN of width 0");
        NEED(A + B <= p->nexport, "export slots out of range");
        break;
    case PS_OP_DOMAIN: NEED(A < p->nexport, "export slot out of range"); break;
    case PS_OP_FBEGINIF: NEED(A < p->ndomain, "domain slot out of range"); break;
    case PS_OP_FBEGINKEY: NEED(A < p->nproc && C <= PS_PROC_NFLAG(p, A), "process or flag out of range");
        /* fall through */
    case PS_OP_PROCKEY:
    case PS_OP_PROCEND: NEED(A < p->nproc && B < PS_PROC_CAP(p, A), "process or instance out of range"); break;
    case PS_OP_SPAWN: NEED(A < p->nproc, "process or instance out of range"); break;
    case PS_OP_PROBE: NEED(A < p->nprobe, "probe id out of range"); break;
    case PS_OP_FSCALAR: NEED(A < depth, "FSCALAR beyond the current frame depth"); break;
    case PS_OP_FLOCAL: NEED(A < fdepth, "FLOCAL beyond the current field depth"); break;
    case PS_OP_FUN: NEED(ps_fn_arity(A) == 1, "FUN needs a unary function"); break;
    case PS_OP_FBIN: NEED(ps_fn_arity(A) == 2, "FBIN needs a binary function"); break;
    case PS_OP_FOLD: NEED(A < PS_HOOD_COUNT, "unknown fold kind"); break;
    case PS_OP_FOLDN:
        NEED(A < PS_HOOD_COUNT, "unknown fold kind");
        NEED(B > 0, "FOLDN of width 0");
        break;
    case PS_OP_FOLDKEY:
        NEED(A == PS_HOOD_MIN || A == PS_HOOD_MAX, "FOLDKEY needs min-hood or max-hood");
        NEED(B > 0 && C > 0, "FOLDKEY of width 0");
        break;
    default: break;
    }
#undef NEED
    return PS_OK;
}

/* Record that a jump reaches target with S depth `depth`. */
static ps_status add_target(pending *pend, uint32_t *npend, const region *r, uint32_t target,
                            uint32_t depth, uint32_t pc, ps_error *err)
{
    uint32_t i;
    if (target >= r->end) return refuse(err, PS_ERR_JUMP, pc, "a jump that leaves its function");
    for (i = 0; i < *npend; i++) {
        if (pend[i].target == target) {
            if (pend[i].depth != depth)
                return refuse(err, PS_ERR_STACK, pc, "stack depths differ where paths meet");
            return PS_OK;
        }
    }
    if (*npend == PS_VERIFY_MAX_PENDING)
        return refuse(err, PS_ERR_JUMP, pc, "more open jump targets than PS_VERIFY_MAX_PENDING");
    pend[*npend].target = target;
    pend[*npend].depth = depth;
    (*npend)++;
    return PS_OK;
}

static ps_status verify_region(const ps_program *p, const region *r, ps_error *err)
{
    pending pend[PS_VERIFY_MAX_PENDING];
    uint32_t npend = 0, pc = r->start, depth = r->depth0, fdepth = 0;
    uint32_t fused_end = 0;   /* the end of the fused instruction pc is inside, if it is */
    int reach = 1, in_section = 0;
    ps_status st;

    while (pc < r->end) {
        uint32_t op, size, next, A = 0, B = 0, C = 0, target = 0, i, n;
        const uint8_t *tmpl;
        const char *kinds;
        long eff[4];

        /* paths that jump here meet the one falling through */
        for (i = 0; i < npend;) {
            if (pend[i].target < pc)
                return refuse(err, PS_ERR_JUMP, pend[i].target, "a jump into the middle of an instruction");
            if (pend[i].target == pc) {
                if (pc < fused_end)
                    return refuse(err, PS_ERR_JUMP, pc, "a jump into the middle of an instruction");
                if (reach && depth != pend[i].depth)
                    return refuse(err, PS_ERR_STACK, pc, "stack depths differ where paths meet");
                if (in_section) return refuse(err, PS_ERR_FIELD, pc, "a jump into a field section");
                depth = pend[i].depth;
                reach = 1;
                pend[i] = pend[--npend];
            } else {
                i++;
            }
        }
        if (!reach) return refuse(err, PS_ERR_STACK, pc, "unreachable code (no depth is known for it)");

        op = p->code[pc];
        tmpl = pc >= fused_end ? ps_fuse_template(op, &n) : NULL;
        if (tmpl) {   /* a fused instruction: its bytes must be its parts', checked one by one from here */
            if (n > r->end - pc) return refuse(err, PS_ERR_END, pc, "an instruction runs past the end of its function");
            for (i = 1; i < n; i++)
                if (tmpl[i] != PS_FUSE_ANY && p->code[pc + i] != tmpl[i])
                    return refuse(err, PS_ERR_OPCODE, pc + i, "a fused instruction with other parts");
            op = tmpl[0];
            fused_end = pc + n;
        }
        if (op >= PS_OP_COUNT) return refuse(err, PS_ERR_OPCODE, pc, "an unknown opcode");
        size = ps_op_size(op);
        if (size > r->end - pc) return refuse(err, PS_ERR_END, pc, "an instruction runs past the end of its function");
        next = pc + size;

        /* decode the operands into A, B, C (a jump offset into its target) */
        kinds = ps_op_operands(op);
        for (i = 0, n = pc + 1; kinds[i]; i++) {
            uint32_t val = kinds[i] == 'j' ? ps_rd16(p->code + n) : p->code[n];
            n += ps_operand_size(kinds[i]);
            if (kinds[i] == 'j') target = next + val;
            if (i == 0) A = val;
            else if (i == 1) B = val;
            else C = val;
        }
        st = check_operands(p, op, A, B, C, depth, fdepth, pc, err);
        if (st != PS_OK) return st;
        effects(op, A, B, C, eff);

        /* field sections */
        if (op == PS_OP_JMP || op == PS_OP_JZ || op == PS_OP_REPFRESH || op == PS_OP_CALL || op == PS_OP_RET) {
            if (in_section) return refuse(err, PS_ERR_FIELD, pc, "a jump, call or return inside a field section");
        } else if (op == PS_OP_FBEGIN || op == PS_OP_FBEGINIF || op == PS_OP_FBEGINKEY) {
            if (in_section) return refuse(err, PS_ERR_FIELD, pc, "a field section inside a field section");
            in_section = 1;
        } else if (op == PS_OP_FOLD || op == PS_OP_FOLDN || op == PS_OP_FOLDKEY) {
            if (!in_section) return refuse(err, PS_ERR_FIELD, pc, "a fold outside a field section");
            if ((long)fdepth != eff[2])
                return refuse(err, PS_ERR_STACK, pc, "the field depth at a fold is not the folded width");
            in_section = 0;
        } else if ((eff[2] || eff[3]) && !in_section) {
            return refuse(err, PS_ERR_FIELD, pc, "a field instruction outside a field section");
        }

        /* stack depths */
        if (op == PS_OP_RET) {
            if (depth != r->nret) return refuse(err, PS_ERR_STACK, pc, "RET with a stack depth other than the result width");
            reach = 0;
        } else if (op == PS_OP_CALL) {
            uint32_t nargs = PS_FN_NARGS(p, A), nret = PS_FN_NRET(p, A);
            if (depth < nargs) return refuse(err, PS_ERR_STACK, pc, "CALL with fewer scalars than the function's arguments");
            depth = depth - nargs + nret;
        } else {
            if ((long)depth < eff[0]) return refuse(err, PS_ERR_STACK, pc, "the stack underflows");
            if ((long)fdepth < eff[2]) return refuse(err, PS_ERR_STACK, pc, "the field stack underflows");
            depth = (uint32_t)((long)depth - eff[0] + eff[1]);
            fdepth = (uint32_t)((long)fdepth - eff[2] + eff[3]);
        }
        if (depth > r->max_stack) return refuse(err, PS_ERR_STACK, pc, "the stack exceeds its declared maximum");
        if (fdepth > p->max_fstack) return refuse(err, PS_ERR_STACK, pc, "the field stack exceeds max_fstack");

        /* jumps */
        if (op == PS_OP_JMP || op == PS_OP_JZ || op == PS_OP_REPFRESH) {
            st = add_target(pend, &npend, r, target, depth, pc, err);
            if (st != PS_OK) return st;
            if (op == PS_OP_JMP) reach = 0;
        }
        pc = next;
    }
    if (npend) return refuse(err, PS_ERR_JUMP, pend[0].target, "a jump into the middle of an instruction");
    if (reach) return refuse(err, PS_ERR_END, r->end, "the code can run off the end of its function");
    return PS_OK;
}

ps_status ps_verify(const ps_program *p, ps_error *err)
{
    region r;
    uint32_t i;
    ps_status st;

    r.start = 0;
    r.end = p->nfunc ? PS_FN_OFFSET(p, 0) : p->code_len;
    r.depth0 = 0;
    r.max_stack = p->max_stack;
    r.nret = p->out_width;
    st = verify_region(p, &r, err);
    for (i = 0; st == PS_OK && i < p->nfunc; i++) {
        r.start = PS_FN_OFFSET(p, i);
        r.end = i + 1 < p->nfunc ? PS_FN_OFFSET(p, i + 1) : p->code_len;
        r.depth0 = PS_FN_NARGS(p, i);
        r.max_stack = PS_FN_MAXSTACK(p, i);
        r.nret = PS_FN_NRET(p, i);
        st = verify_region(p, &r, err);
    }
    return st;
}
