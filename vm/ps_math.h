/* ps_math.h: the float32 helpers opcodes.def names, and the VM's only door to maths.
 *
 * All arithmetic is float32. Every maths function the VM calls goes through an opcodes.def
 * expression or this header, and all of them are the VM's own (ps_libm.h): C libraries differ
 * in the last bit (glibc's sinf is not newlib's), ps_libm gives the same bits on every target.
 * <math.h> is included for INFINITY only.
 */
#ifndef PS_MATH_H
#define PS_MATH_H

#include <math.h>
#include <stdint.h>
#include "ps_libm.h"

#define PS_PI_F 3.14159265358979323846f
#define PS_TWO23_F 8388608.0f   /* 2^23: every float at least this large is an integer */

/* The one NaN the VM shows the world, 0x7FC00000. x86 makes 0xFFC00000 where ARM's soft-float
 * makes 0x7FC00000, and no operation reads a NaN's sign or payload, so making every NaN this one
 * where values leave the VM (outputs, exports, actuators, probes) gives the same bits on every
 * target. */
static inline void ps_canon_nans(float *v, uint32_t n)
{
    static const union { uint32_t u; float f; } nan_bits = {0x7FC00000u};
    uint32_t i;
    for (i = 0; i < n; i++)
        if (v[i] != v[i]) v[i] = nan_bits.f;
}

/* Round half to even, by arithmetic alone (no dependence on the FPU rounding mode). */
static inline float ps_round_even(float a)
{
    float f, d, r;
    if (!(ps_fabsf(a) < PS_TWO23_F)) return a;            /* NaN, infinity, already integral */
    f = ps_floorf(a);
    d = a - f;                                          /* exact: |a| < 2^23 */
    if (d > 0.5f) r = f + 1.0f;
    else if (d < 0.5f) r = f;
    else r = (ps_floorf(f * 0.5f) * 2.0f == f) ? f : f + 1.0f;  /* a tie: to the even one */
    return ps_copysignf(r, a);                             /* round(-0.3) is -0 */
}

/* Floored modulo: the result has the sign of b (as Python's and numpy's %). */
static inline float ps_mod_floor(float a, float b)
{
    float r = ps_fmodf(a, b);
    if (r != 0.0f) {
        if ((r < 0.0f) != (b < 0.0f)) r += b;
    } else {
        r = ps_copysignf(0.0f, b);
    }
    return r;
}

/* min and max where a NaN never wins: if either is NaN the other; ties give a. */
static inline float ps_min(float a, float b)
{
    if (a != a) return b;
    if (b != b) return a;
    return b < a ? b : a;
}

static inline float ps_max(float a, float b)
{
    if (a != a) return b;
    if (b != b) return a;
    return b > a ? b : a;
}

#endif
