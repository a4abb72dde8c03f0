/* opcodes.c: the operand table of opcodes.def, kept once for the verifier and the VM. */
#include "opcodes.h"

const char *ps_op_operands(uint32_t op)
{
    static const char *const kinds[PS_OP_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning) operands,
#define FN1(name, spelling, expr) "",
#define FN2(name, spelling, expr) "",
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    };
    return op < PS_OP_COUNT ? kinds[op] : "";
}

uint32_t ps_op_size(uint32_t op)
{
    const char *k = ps_op_operands(op);
    uint32_t n = 1;
    for (; *k; k++) n += ps_operand_size(*k);
    return n;
}
