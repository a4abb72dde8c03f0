/* pointwise.c: the FN1/FN2 functions of opcodes.def applied to runs of values, for VUN/VBIN
 * (tuples, in place) and FUN/FBIN (fields, into the destination slot's own buffer). The switch
 * is outside the loop, so each case is a tight loop the compiler can unroll; every case is
 * generated from opcodes.def.
 */
#include "ps_internal.h"
#include "ps_math.h"
#include "opcodes.h"

void ps_apply1(uint32_t fn, float *out, const float *x, uint32_t n)
{
    uint32_t i;
    switch (fn) {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) \
    case PS_FN_##name: for (i = 0; i < n; i++) { float a = x[i]; out[i] = (expr); } break;
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    default: break;   /* the verifier admits only unary functions here */
    }
}

void ps_apply2(uint32_t fn, float *out, const float *x, const float *y, uint32_t n)
{
    uint32_t i;
    switch (fn) {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr) \
    case PS_FN_##name: for (i = 0; i < n; i++) { float a = x[i], b = y[i]; out[i] = (expr); } break;
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    default: break;   /* the verifier admits only binary functions here */
    }
}
