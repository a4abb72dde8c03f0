/* opcodes.h: the instruction set of opcodes.def expanded for C (enums and name tables).
 *
 * Nothing here lists an opcode by hand: every enum and table is an X-macro expansion of
 * opcodes.def, so the C VM, its verifier and its disassembler follow the one table.
 * Opcodes count OP, FUSE, FN1 and FN2 entries in file order; function ids count FN1 and FN2 entries;
 * fold kinds count HOOD entries. The name tables are static inline functions, so a file pays
 * only for those it uses (the disassembler's names never reach a robot's flash).
 */
#ifndef PS_OPCODES_H
#define PS_OPCODES_H

#include <stdint.h>

enum ps_opcode {
#define OP(name, operands, pop, push, fpop, fpush, meaning) PS_OP_##name,
#define FUSE(name, parts, meaning) PS_OP_##name,
#define FN1(name, spelling, expr) PS_OP_##name,
#define FN2(name, spelling, expr) PS_OP_##name,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
#undef FUSE
    PS_OP_COUNT
};

enum ps_fn {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) PS_FN_##name,
#define FN2(name, spelling, expr) PS_FN_##name,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    PS_FN_COUNT
};

enum ps_hood {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling) PS_HOOD_##name,
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    PS_HOOD_COUNT
};

/* The FN1/FN2 opcodes come after every OP, in function id order, so the scalar opcode of
 * function f is PS_OP_FN_BASE + f (the interpreter's PS_FN_INLINE 0 form relies on it). An OP
 * entry placed after them in opcodes.def fails to compile here. */
#define PS_OP_FN_BASE ((uint32_t)PS_OP_COUNT - (uint32_t)PS_FN_COUNT)
typedef char ps_fn_opcodes_are_last[1 - 2 * !(1
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) && (uint32_t)PS_OP_##name == PS_OP_FN_BASE + (uint32_t)PS_FN_##name
#define FN2(name, spelling, expr) && (uint32_t)PS_OP_##name == PS_OP_FN_BASE + (uint32_t)PS_FN_##name
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    )];

/* The fused instructions (FUSE entries), numbered from 0 in file order; they come just before
 * the FN1/FN2 opcodes, so fused instruction f is opcode PS_OP_FUSE_BASE + f. */
enum ps_fuse {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FUSE(name, parts, meaning) PS_FUSE_##name,
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FUSE
#undef FN1
#undef FN2
#undef HOOD
    PS_FUSE_COUNT
};
#define PS_OP_FUSE_BASE (PS_OP_FN_BASE - (uint32_t)PS_FUSE_COUNT)
typedef char ps_fused_opcodes_come_before_the_functions[1 - 2 * !(1
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FUSE(name, parts, meaning) && (uint32_t)PS_OP_##name == PS_OP_FUSE_BASE + (uint32_t)PS_FUSE_##name
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FUSE
#undef FN1
#undef FN2
#undef HOOD
    )];

/* A fused instruction's bytes as its parts are encoded: the first part's opcode, then every
 * byte after it, each a value it must hold or PS_FUSE_ANY (an operand of the fused
 * instruction; no template fixes a byte to 255, tests/test_opcode_table.py checks). *len is
 * how many (the instruction's size). NULL for any other opcode. */
#define PS_FUSE_ANY 0xFFu
const uint8_t *ps_fuse_template(uint32_t op, uint32_t *len);

/* The opcode of an instruction's first part: a fused instruction's first part, any other itself. */
static inline uint32_t ps_op_first(uint32_t op)
{
    uint32_t len;
    const uint8_t *t = ps_fuse_template(op, &len);
    return t ? t[0] : op;
}

/* The opcode's name, as the disassembler prints it ("REPFRESH"). */
static inline const char *ps_op_name(uint32_t op)
{
    static const char *const names[PS_OP_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning) #name,
#define FUSE(name, parts, meaning) #name,
#define FN1(name, spelling, expr) #name,
#define FN2(name, spelling, expr) #name,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
#undef FUSE
    };
    return op < PS_OP_COUNT ? names[op] : "?";
}

/* The operand kinds of an opcode, one letter each (see opcodes.def: b c j f k; "" for a fused
 * instruction, whose operands are its parts'), and the bytes the whole instruction takes,
 * opcode included. Functions in opcodes.c, not inline: the VM and
 * the verifier both need them, and one table in flash is what a robot can afford. */
const char *ps_op_operands(uint32_t op);
uint32_t ps_op_size(uint32_t op);

/* Bytes an operand of kind k takes. */
static inline uint32_t ps_operand_size(char k)
{
    return k == 'j' ? 2u : 1u;
}

/* A function's source spelling ("+", "sqrt"). */
static inline const char *ps_fn_spelling(uint32_t fn)
{
    static const char *const spellings[PS_FN_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) spelling,
#define FN2(name, spelling, expr) spelling,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    };
    return fn < PS_FN_COUNT ? spellings[fn] : "?";
}

/* A function's arity: 1 (FN1), 2 (FN2), 0 for no such function. */
static inline uint32_t ps_fn_arity(uint32_t fn)
{
    static const uint8_t arity[PS_FN_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) 1,
#define FN2(name, spelling, expr) 2,
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    };
    return fn < PS_FN_COUNT ? arity[fn] : 0u;
}

/* A fold kind's spelling ("min-hood"). */
static inline const char *ps_hood_spelling(uint32_t kind)
{
    static const char *const spellings[PS_HOOD_COUNT] = {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr)
#define HOOD(name, spelling) spelling,
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    };
    return kind < PS_HOOD_COUNT ? spellings[kind] : "?";
}

#endif
