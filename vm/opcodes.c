/* opcodes.c: the operand table of opcodes.def, kept once for the verifier and the VM.
 *
 * The OP entries' operand strings lie one after another in one array, each with its NUL, and
 * each opcode has the byte offset of its own: 203 bytes of flash, where a pointer per opcode
 * took 405. An enumerator per entry counts the offsets (the next string starts sizeof(operands)
 * on); the FN1/FN2 opcodes, which have no operands, share the array's final NUL.
 */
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
#define FN1(name, spelling, expr) PS_KINDS_NONE,
#define FN2(name, spelling, expr) PS_KINDS_NONE,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
};

const char *ps_op_operands(uint32_t op)
{
    return kinds + (op < PS_OP_COUNT ? kinds_at[op] : PS_KINDS_NONE);
}

uint32_t ps_op_size(uint32_t op)
{
    const char *k = ps_op_operands(op);
    uint32_t n = 1;
    for (; *k; k++) n += ps_operand_size(*k);
    return n;
}
