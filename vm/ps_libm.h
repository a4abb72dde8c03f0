/* ps_libm.h: the VM's own float32 maths, identical on every target.
 *
 * C libraries disagree in the last bit on transcendental functions (glibc's sinf, expf, powf
 * are not newlib's), so a robot and the simulator would drift apart. These routines use only
 * float + - * / (IEEE-754 exact on x86 SSE and on ARM soft-float alike) and integer
 * operations on the bits, so they give the same bits everywhere. Build with
 * -ffp-contract=off (no fused multiply-adds), as the VM is. Accuracy: exact for fabs, copysign,
 * floor, ceil, sqrt, fmod; about 1 ulp for exp, log, sin, cos, atan; a few ulp for the rest;
 * powf's relative error grows with |y log x| (up to about |y log x| * 2^-24).
 */
#ifndef PS_LIBM_H
#define PS_LIBM_H

float ps_fabsf(float x);
float ps_copysignf(float x, float y);
float ps_floorf(float x);
float ps_ceilf(float x);
float ps_sqrtf(float x);
float ps_fmodf(float x, float y);
float ps_expf(float x);
float ps_logf(float x);
float ps_log1pf(float x);
float ps_log10f(float x);
float ps_sinf(float x);
float ps_cosf(float x);
float ps_tanf(float x);
float ps_atanf(float x);
float ps_atan2f(float y, float x);
float ps_asinf(float x);
float ps_acosf(float x);
float ps_sinhf(float x);
float ps_coshf(float x);
float ps_tanhf(float x);
float ps_asinhf(float x);
float ps_acoshf(float x);
float ps_atanhf(float x);
float ps_powf(float x, float y);

#endif
