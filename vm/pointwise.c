/* pointwise.c: the FN1/FN2 functions of opcodes.def applied to runs of values, for VUN/VBIN
 * (tuples, in place) and FUN/FBIN (fields, into the destination slot's own buffer). Every case
 * is generated from opcodes.def. With PS_FN_INLINE (ps_config.h) the switch is outside the
 * loop, so each case is a tight loop the compiler can unroll; without it each function is
 * written once, in ps_fn1/ps_fn2, which the loops (and the interpreter's scalar opcodes) call.
 */
#include "ps_internal.h"
#include "ps_math.h"
#include "opcodes.h"

#if PS_FN_INLINE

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

#else

float ps_fn1(uint32_t fn, float a)
{
    switch (fn) {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr) case PS_FN_##name: return (expr);
#define FN2(name, spelling, expr)
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    default: return a;   /* the verifier admits only unary functions here */
    }
}

float ps_fn2(uint32_t fn, float a, float b)
{
    switch (fn) {
#define OP(name, operands, pop, push, fpop, fpush, meaning)
#define FN1(name, spelling, expr)
#define FN2(name, spelling, expr) case PS_FN_##name: return (expr);
#define HOOD(name, spelling)
#include "opcodes.def"
#undef OP
#undef FN1
#undef FN2
#undef HOOD
    default: return a;   /* the verifier admits only binary functions here */
    }
}

void ps_apply1(uint32_t fn, float *out, const float *x, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) out[i] = ps_fn1(fn, x[i]);
}

void ps_apply2(uint32_t fn, float *out, const float *x, const float *y, uint32_t n)
{
    uint32_t i;
    for (i = 0; i < n; i++) out[i] = ps_fn2(fn, x[i], y[i]);
}

#endif
