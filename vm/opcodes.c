/* opcodes.c: the operand table of opcodes.def, kept once for the verifier and the VM.
 *
 * The OP entries' operand strings lie one after another in one array, each with its NUL, and
 * each opcode has the byte offset of its own: 203 bytes of flash, where a pointer per opcode
 * took 405. An enumerator per entry counts the offsets (the next string starts sizeof(operands)
 * on); the FN1/FN2 opcodes, which have no operands, share the array's final NUL, and so do the
 * fused instructions, whose bytes are their parts' (the templates below).
 */
#include <stddef.h>

#include "opcodes.h"

enum {
#define OP(name, operands, pop, push, fpop, fpush, meaning) \
    PS_KINDS_AT_##name, PS_KINDS_LAST_##name = PS_KINDS_AT_##name + (int)sizeof(operands) - 1,
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    PS_KINDS_NONE   /* the final NUL */
};

/* the offsets fit a byte */
typedef char ps_operand_offsets_fit_a_byte[PS_KINDS_NONE <= 255 ? 1 : -1];

static const char kinds[] =
#define OP(name, operands, pop, push, fpop, fpush, meaning) operands "\0"
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    ;

static const uint8_t kinds_at[PS_OP_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning) PS_KINDS_AT_##name,
#define FUSE(name, parts, meaning) PS_KINDS_NONE,
#define FN1(name, spelling, expr) PS_KINDS_NONE,
#define FN2(name, spelling, expr) PS_KINDS_NONE,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
#undef FUSE
};

/* The fused instructions' templates, one after another, and where each starts (the last entry:
 * where they end). */
#define O0(op) PS_OP_##op,
#define O1(op, x) PS_OP_##op, x,
#define O2(op, x, y) PS_OP_##op, x, y,
#define O3(op, x, y, z) PS_OP_##op, x, y, z,
#define ANY PS_FUSE_ANY
#define FN(name) PS_FN_##name
#define KIND(name) PS_HOOD_##name
static const uint8_t fuse_bytes[] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FUSE(name, parts, meaning) parts
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef FUSE
};
#undef O0
#undef O1
#undef O2
#undef O3
#define O0(op) +1
#define O1(op, x) +2
#define O2(op, x, y) +3
#define O3(op, x, y, z) +4
enum {
#define FUSE(name, parts, meaning) PS_FUSE_AT_##name, PS_FUSE_LAST_##name = PS_FUSE_AT_##name + (0 parts) - 1,
#include "opcodes.def"
#undef FUSE
    PS_FUSE_END
};
static const uint8_t fuse_at[PS_FUSE_COUNT + 1] = {
#define FUSE(name, parts, meaning) PS_FUSE_AT_##name,
#include "opcodes.def"
#undef FUSE
    PS_FUSE_END
};
typedef char ps_fuse_offsets_fit_a_byte[PS_FUSE_END <= 255 ? 1 : -1];
#undef OP
#undef FN1
#undef FN2
#undef HOOD
#undef O0
#undef O1
#undef O2
#undef O3
#undef ANY
#undef FN
#undef KIND

const uint8_t *ps_fuse_template(uint32_t op, uint32_t *len)
{
    uint32_t f = op - PS_OP_FUSE_BASE;
    if (op < PS_OP_FUSE_BASE || f >= PS_FUSE_COUNT) return NULL;
    *len = (uint32_t)fuse_at[f + 1] - fuse_at[f];
    return fuse_bytes + fuse_at[f];
}

const char *ps_op_operands(uint32_t op)
{
    return kinds + (op < PS_OP_COUNT ? kinds_at[op] : PS_KINDS_NONE);
}

uint32_t ps_op_size(uint32_t op)
{
    const char *k = ps_op_operands(op);
    uint32_t n = 1;
    if (ps_fuse_template(op, &n)) return n;
    for (; *k; k++) n += ps_operand_size(*k);
    return n;
}
