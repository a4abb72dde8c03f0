/* ps_libm.c: float32 maths from float + - * / and integer operations only (ps_libm.h).
 *
 * The algorithms are fdlibm's (Sun, via FreeBSD and musl): argument reduction, then a short
 * polynomial; the coefficients are theirs. Bits are moved with memcpy, never type punning.
 */
#include <stdint.h>
#include <string.h>

#include "ps_libm.h"

static uint32_t bits(float x)
{
    uint32_t u;
    memcpy(&u, &x, 4);
    return u;
}

static float from_bits(uint32_t u)
{
    float x;
    memcpy(&x, &u, 4);
    return x;
}

#define PS_NAN_BITS 0x7FC00000u
#define PS_INF_BITS 0x7F800000u

float ps_fabsf(float x) { return from_bits(bits(x) & 0x7FFFFFFFu); }

float ps_copysignf(float x, float y)
{
    return from_bits((bits(x) & 0x7FFFFFFFu) | (bits(y) & 0x80000000u));
}

static int is_nan(float x) { return (bits(x) & 0x7FFFFFFFu) > PS_INF_BITS; }

float ps_floorf(float x)
{
    uint32_t u = bits(x), m;
    int e = (int)((u >> 23) & 0xFFu) - 127;
    if (e >= 23) return x;                       /* integral, infinite or NaN */
    if (e < 0) {
        if ((u & 0x7FFFFFFFu) == 0u) return x;   /* +-0 */
        return (u >> 31) ? -1.0f : 0.0f;
    }
    m = 0x007FFFFFu >> e;
    if ((u & m) == 0u) return x;
    if (u >> 31) u += m;
    return from_bits(u & ~m);
}

float ps_ceilf(float x)
{
    uint32_t u = bits(x), m;
    int e = (int)((u >> 23) & 0xFFu) - 127;
    if (e >= 23) return x;
    if (e < 0) {
        if ((u & 0x7FFFFFFFu) == 0u) return x;
        return (u >> 31) ? -0.0f : 1.0f;
    }
    m = 0x007FFFFFu >> e;
    if ((u & m) == 0u) return x;
    if (!(u >> 31)) u += m;
    return from_bits(u & ~m);
}

/* correctly rounded, bit by bit on the integer significand (fdlibm's e_sqrtf) */
float ps_sqrtf(float x)
{
    uint32_t u = bits(x), ix, q = 0, s = 0, r = 0x01000000u, t;
    int m;
    if (is_nan(x) || u == PS_INF_BITS || (u & 0x7FFFFFFFu) == 0u) return x;   /* NaN, +inf, +-0 */
    if (u >> 31) return from_bits(PS_NAN_BITS);
    m = (int)(u >> 23);
    ix = u;
    if (m == 0) {                                /* subnormal: normalise */
        while (!(ix & 0x00800000u)) {
            ix <<= 1;
            m--;
        }
        m++;
    }
    m -= 127;
    ix = (ix & 0x007FFFFFu) | 0x00800000u;
    if ((uint32_t)m & 1u) ix += ix;              /* odd exponent: double the significand */
    m = (m - (int)((uint32_t)m & 1u)) / 2;
    ix += ix;
    while (r != 0u) {
        t = s + r;
        if (t <= ix) {
            s = t + r;
            ix -= t;
            q += r;
        }
        ix += ix;
        r >>= 1;
    }
    if (ix != 0u) q += q & 1u;                   /* round to nearest */
    return from_bits((q >> 1) + ((uint32_t)(m + 126) << 23));
}

float ps_fmodf(float x, float y)
{
    uint32_t ux = bits(x), uy = bits(y), sx = ux & 0x80000000u, mx, my;
    int ex = (int)((ux >> 23) & 0xFFu), ey = (int)((uy >> 23) & 0xFFu);
    if ((uy & 0x7FFFFFFFu) == 0u || is_nan(y) || ex == 0xFF) return from_bits(PS_NAN_BITS);
    if ((ux & 0x7FFFFFFFu) <= (uy & 0x7FFFFFFFu)) {
        if ((ux & 0x7FFFFFFFu) == (uy & 0x7FFFFFFFu)) return from_bits(sx);
        return x;
    }
    mx = ux & 0x007FFFFFu;
    my = uy & 0x007FFFFFu;
    if (ex) mx |= 0x00800000u; else ex = 1;
    if (ey) my |= 0x00800000u; else ey = 1;
    while (!(mx & 0x00800000u)) { mx <<= 1; ex--; }
    while (!(my & 0x00800000u)) { my <<= 1; ey--; }
    for (; ex > ey; ex--) {                      /* exact long division, keeping the remainder */
        if (mx >= my) mx -= my;
        mx <<= 1;
    }
    if (mx >= my) mx -= my;
    if (mx == 0u) return from_bits(sx);
    while (!(mx & 0x00800000u)) { mx <<= 1; ex--; }
    if (ex > 0) return from_bits(sx | ((uint32_t)ex << 23) | (mx & 0x007FFFFFu));
    return from_bits(sx | (mx >> (1 - ex)));    /* subnormal: exact, the bits shifted out are 0 */
}

/* x * 2^n, for the results of exp-like functions (n in -300 .. 300) */
static float scale2(float x, int n)
{
    while (n > 127) { x *= 0x1p127f; n -= 127; }
    while (n < -126) { x *= 0x1p-126f; n += 126; }
    return x * from_bits((uint32_t)(n + 127) << 23);
}

static const float ln2_hi = 6.9313812256e-01f, ln2_lo = 9.0580006145e-06f;
static const float inv_ln2 = 1.4426950216e+00f;

/* round to nearest integer (|x| < 2^22), by the 1.5 * 2^23 trick */
static float rint_small(float x)
{
    const float big = 12582912.0f;
    float t = x + big;               /* rounds to an integer: |x| < 2^22 */
    return t - big;
}

float ps_expf(float x)
{
    float k, hi, lo, r, z, c;
    uint32_t a = bits(x) & 0x7FFFFFFFu;
    if (a > PS_INF_BITS) return x;
    if (x > 88.72283935f) return from_bits(PS_INF_BITS);
    if (x < -103.972084f) return 0.0f;
    if (a < 0x39000000u) return 1.0f + x;        /* |x| < 2^-13 */
    k = rint_small(x * inv_ln2);
    hi = x - k * ln2_hi;                         /* exact: k has at most 8 bits, ln2_hi 16 */
    lo = k * ln2_lo;
    r = hi - lo;
    z = r * r;
    c = r - z * (1.6666625440e-1f + z * -2.7667332906e-3f);
    return scale2(1.0f - ((lo - (r * c) / (2.0f - c)) - hi), (int)k);
}

static const float Lg1 = 0.66666662693f, Lg2 = 0.40000972152f, Lg3 = 0.28498786688f, Lg4 = 0.24279078841f;

/* log(1 + f) - f for f in [sqrt(2)/2 - 1, sqrt(2) - 1], and the hfsq term */
static float log_kernel(float f, float *hfsq_out)
{
    float s = f / (2.0f + f), z = s * s, w = z * z;
    float t1 = w * (Lg2 + w * Lg4), t2 = z * (Lg1 + w * Lg3), hfsq = 0.5f * f * f;
    *hfsq_out = hfsq;
    return s * (hfsq + t2 + t1);
}

float ps_logf(float x)
{
    uint32_t u = bits(x);
    int k = 0;
    float f, hfsq, r;
    if (is_nan(x)) return x;
    if ((u & 0x7FFFFFFFu) == 0u) return -from_bits(PS_INF_BITS);
    if (u >> 31) return from_bits(PS_NAN_BITS);
    if (u == PS_INF_BITS) return x;
    if (u < 0x00800000u) {                       /* subnormal */
        k -= 25;
        u = bits(x * 0x1p25f);
    }
    u += 0x3F800000u - 0x3F3504F3u;              /* reduce to [sqrt(2)/2, sqrt(2)) */
    k += (int)(u >> 23) - 127;
    u = (u & 0x007FFFFFu) + 0x3F3504F3u;
    f = from_bits(u) - 1.0f;
    r = log_kernel(f, &hfsq);
    return (float)k * ln2_hi - ((hfsq - (r + (float)k * ln2_lo)) - f);
}

float ps_log1pf(float x)
{
    float u = 1.0f + x;
    if (is_nan(x) || x == from_bits(PS_INF_BITS)) return x;
    if (u == 1.0f) return x;                     /* |x| tiny: log1p(x) = x */
    if (u <= 0.0f) return ps_logf(u);            /* -1: -inf, below: NaN */
    return ps_logf(u) - ((u - 1.0f) - x) / u;    /* corrects the rounding of 1 + x */
}

float ps_log10f(float x)
{
    const float ivln10hi = 4.3432617188e-01f, ivln10lo = -3.1689971365e-05f;
    const float log10_2hi = 3.0102920532e-01f, log10_2lo = 7.9034151668e-07f;
    uint32_t u = bits(x);
    int k = 0;
    float f, hfsq, r, hi, lo;
    if (is_nan(x) || (u >> 31) || (u & 0x7FFFFFFFu) == 0u || u == PS_INF_BITS) return ps_logf(x);
    if (u < 0x00800000u) {
        k -= 25;
        u = bits(x * 0x1p25f);
    }
    u += 0x3F800000u - 0x3F3504F3u;
    k += (int)(u >> 23) - 127;
    u = (u & 0x007FFFFFu) + 0x3F3504F3u;
    f = from_bits(u) - 1.0f;
    r = log_kernel(f, &hfsq);
    hi = f - hfsq;
    hi = from_bits(bits(hi) & 0xFFFFF000u);
    lo = f - hi - hfsq + r;
    return (float)k * log10_2lo + (lo + hi) * ivln10lo + lo * ivln10hi + hi * ivln10hi + (float)k * log10_2hi;
}

/* sin and cos on [-pi/4, pi/4] */
static float sin_kernel(float x)
{
    const float S1 = -1.6666667163e-01f, S2 = 8.3333337680e-03f, S3 = -1.9841270114e-04f,
                S4 = 2.7557314297e-06f, S5 = -2.5050759689e-08f, S6 = 1.5896910177e-10f;
    float z = x * x;
    return x + x * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
}

static float cos_kernel(float x)
{
    const float C1 = 4.1666667908e-02f, C2 = -1.3888889225e-03f, C3 = 2.4801587642e-05f,
                C4 = -2.7557314297e-07f, C5 = 2.0875723372e-09f, C6 = -1.1359647598e-11f;
    float z = x * x, r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6))))), hz = 0.5f * z;
    float w = 1.0f - hz;
    return w + (((1.0f - w) - hz) + z * r);
}

/* x = n * pi/2 + r, |r| <= pi/4 (about), for |x| < 4096: Cody-Waite with pi/2 in four parts
 * of 12 bits, each k * part exact for |k| < 2^12. */
static float reduce_pio2(float x, uint32_t *n)
{
    const float p1 = 1.5703125f, p2 = 4.837512969970703e-04f, p3 = 7.549533620476723e-08f,
                p4 = 2.5632829192545614e-12f, two_over_pi = 6.3661974669e-01f;
    float k = rint_small(x * two_over_pi);
    *n = (uint32_t)(int32_t)k;                   /* modulo 2^32: only n mod 4 is used */
    return (((x - k * p1) - k * p2) - k * p3) - k * p4;
}

/* the bits of 2/pi after the binary point, 256 of them */
static const uint32_t two_over_pi_bits[] = {0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u,
                                            0xDB629599u, 0x3C439041u, 0xFE5163ABu, 0xDEBBC561u};

/* bits s .. s+31 of 2/pi (bit 1 is the first after the point; bits below 1 are 0) */
static uint32_t two_over_pi_window(int s)
{
    uint32_t w = 0;
    int i, k;
    for (i = 0; i < 32; i++) {
        k = s + i;
        w <<= 1;
        if (k >= 1) w |= (two_over_pi_bits[(k - 1) / 32] >> (31 - (k - 1) % 32)) & 1u;
    }
    return w;
}

/* |x| >= 4096: Payne-Hanek, exact in integers. x = m 2^e with m a 24-bit integer; the terms
 * of m 2^e (2/pi) that are multiples of 4 are skipped, and m times the next 96 bits of 2/pi
 * gives n (mod 4) and the fraction to 62 bits. */
static float reduce_huge(float x, uint32_t *n)
{
    const float pio2_hi = 1.5707963705e+00f, pio2_lo = -4.3711388287e-08f;
    uint32_t u = bits(x) & 0x7FFFFFFFu, m = (u & 0x007FFFFFu) | 0x00800000u, w0, w1, w2, l1, l2, q;
    int e = (int)(u >> 23) - 150;
    uint64_t p, f;
    float hi, lo, r;
    w2 = two_over_pi_window(e - 1);
    w1 = two_over_pi_window(e + 31);
    w0 = two_over_pi_window(e + 63);
    p = (uint64_t)m * w0;
    p = (uint64_t)m * w1 + (p >> 32);
    l1 = (uint32_t)p;
    p = (uint64_t)m * w2 + (p >> 32);
    l2 = (uint32_t)p;
    q = l2 >> 30;
    f = ((uint64_t)(l2 & 0x3FFFFFFFu) << 32) | l1;    /* the fraction times 2^62 */
    if (f >= ((uint64_t)1 << 61)) {             /* >= 1/2: to the next quadrant, negative */
        f = ((uint64_t)1 << 62) - f;
        q++;
        hi = -(float)(uint32_t)(f >> 38);
        lo = -(float)(uint32_t)((f >> 14) & 0xFFFFFFu);
    } else {
        hi = (float)(uint32_t)(f >> 38);
        lo = (float)(uint32_t)((f >> 14) & 0xFFFFFFu);
    }
    hi *= 0x1p-24f;
    lo *= 0x1p-48f;
    r = hi * pio2_hi + (hi * pio2_lo + lo * pio2_hi);
    if (bits(x) >> 31) {
        r = -r;
        q = 0u - q;
    }
    *n = q;
    return r;
}

static float reduce(float x, uint32_t *n)
{
    if ((bits(x) & 0x7FFFFFFFu) >= 0x45800000u) return reduce_huge(x, n);   /* |x| >= 4096 */
    return reduce_pio2(x, n);
}

static float sin_cos(float x, uint32_t cosine)
{
    uint32_t n;
    float r;
    if (is_nan(x) || (bits(x) & 0x7FFFFFFFu) == PS_INF_BITS) return from_bits(PS_NAN_BITS);
    if ((bits(x) & 0x7FFFFFFFu) <= 0x3F490FDAu) return cosine ? cos_kernel(x) : sin_kernel(x);  /* |x| <= pi/4 */
    r = reduce(x, &n);
    switch ((n + cosine) & 3u) {
    case 0: return sin_kernel(r);
    case 1: return cos_kernel(r);
    case 2: return -sin_kernel(r);
    default: return -cos_kernel(r);
    }
}

float ps_sinf(float x) { return sin_cos(x, 0u); }
float ps_cosf(float x) { return sin_cos(x, 1u); }

float ps_tanf(float x)
{
    uint32_t n;
    float r, s, c;
    if (is_nan(x) || (bits(x) & 0x7FFFFFFFu) == PS_INF_BITS) return from_bits(PS_NAN_BITS);
    r = reduce(x, &n);
    s = sin_kernel(r);
    c = cos_kernel(r);
    return (n & 1u) ? -c / s : s / c;
}

float ps_atanf(float x)
{
    static const float atanhi[] = {4.6364760399e-01f, 7.8539812565e-01f, 9.8279368877e-01f, 1.5707962513e+00f};
    static const float atanlo[] = {5.0121582440e-09f, 3.7748947079e-08f, 3.4473217170e-08f, 7.5497894159e-08f};
    static const float aT[] = {3.3333328366e-01f, -1.9999158382e-01f, 1.4253635705e-01f, -1.0648017377e-01f,
                               6.1687607318e-02f};
    uint32_t a = bits(x) & 0x7FFFFFFFu, sign = bits(x) >> 31;
    int id;
    float z, w, s1, s2;
    if (a >= 0x4C800000u) {                      /* |x| >= 2^26 */
        if (is_nan(x)) return x;
        return sign ? -atanhi[3] - atanlo[3] : atanhi[3] + atanlo[3];
    }
    if (a < 0x3EE00000u) {                       /* |x| < 0.4375 */
        if (a < 0x39800000u) return x;           /* |x| < 2^-12 */
        id = -1;
    } else {
        x = ps_fabsf(x);
        if (a < 0x3F980000u) {                   /* |x| < 1.1875 */
            if (a < 0x3F300000u) { id = 0; x = (2.0f * x - 1.0f) / (2.0f + x); }
            else { id = 1; x = (x - 1.0f) / (x + 1.0f); }
        } else if (a < 0x401C0000u) { id = 2; x = (x - 1.5f) / (1.0f + 1.5f * x); }
        else { id = 3; x = -1.0f / x; }
    }
    z = x * x;
    w = z * z;
    s1 = z * (aT[0] + w * (aT[2] + w * aT[4]));
    s2 = w * (aT[1] + w * aT[3]);
    if (id < 0) return x - x * (s1 + s2);
    z = atanhi[id] - ((x * (s1 + s2) - atanlo[id]) - x);
    return sign ? -z : z;
}

float ps_atan2f(float y, float x)
{
    const float pi = 3.1415927410e+00f, pi_lo = -8.7422776573e-08f, pio2 = 1.5707963705e+00f;
    uint32_t ux = bits(x), uy = bits(y), ax = ux & 0x7FFFFFFFu, ay = uy & 0x7FFFFFFFu;
    uint32_t m = ((uy >> 31) & 1u) | ((ux >> 30) & 2u);   /* bit 0: y < 0, bit 1: x < 0 */
    float z;
    if (ax > PS_INF_BITS || ay > PS_INF_BITS) return x + y;
    if (ux == 0x3F800000u) return ps_atanf(y);            /* x = 1 */
    if (ay == 0u) {
        switch (m) {
        case 0: case 1: return y;                          /* atan(+-0, +anything) */
        case 2: return pi;
        default: return -pi;
        }
    }
    if (ax == 0u) return (m & 1u) ? -pio2 : pio2;
    if (ax == PS_INF_BITS) {
        if (ay == PS_INF_BITS) {
            switch (m) {
            case 0: return pio2 * 0.5f;
            case 1: return -pio2 * 0.5f;
            case 2: return 3.0f * pio2 * 0.5f;
            default: return -3.0f * pio2 * 0.5f;
            }
        }
        switch (m) {
        case 0: return 0.0f;
        case 1: return -0.0f;
        case 2: return pi;
        default: return -pi;
        }
    }
    if (ay == PS_INF_BITS || ax + (26u << 23) < ay) return (m & 1u) ? -pio2 : pio2;
    if ((m & 2u) && ay + (26u << 23) < ax) z = 0.0f;      /* |y/x| tiny, x < 0 */
    else z = ps_atanf(ps_fabsf(y / x));
    switch (m) {
    case 0: return z;
    case 1: return -z;
    case 2: return pi - (z - pi_lo);
    default: return (z - pi_lo) - pi;
    }
}

float ps_asinf(float x)
{
    float a = ps_fabsf(x);
    if (is_nan(x)) return x;
    if (a > 1.0f) return from_bits(PS_NAN_BITS);
    if (a < 0x1p-12f) return x;
    return ps_atan2f(x, ps_sqrtf((1.0f - x) * (1.0f + x)));
}

float ps_acosf(float x)
{
    if (is_nan(x)) return x;
    if (ps_fabsf(x) > 1.0f) return from_bits(PS_NAN_BITS);
    return ps_atan2f(ps_sqrtf((1.0f - x) * (1.0f + x)), x);
}

/* sinh(x) for |x| < 1 by its series, to 1 ulp */
static float sinh_small(float x)
{
    float z = x * x;
    return x + x * z * (1.0f / 6.0f + z * (1.0f / 120.0f + z * (1.0f / 5040.0f + z * (1.0f / 362880.0f
                        + z * (1.0f / 39916800.0f)))));
}

float ps_sinhf(float x)
{
    float a = ps_fabsf(x), e;
    if (is_nan(x)) return x;
    if (a < 1.0f) return sinh_small(x);
    if (a > 89.0f) {                             /* exp(a) overflows, sinh may not */
        e = ps_expf(0.5f * a);
        return ps_copysignf(0.5f * e * e, x);
    }
    e = ps_expf(a);
    return ps_copysignf(0.5f * (e - 1.0f / e), x);
}

float ps_coshf(float x)
{
    float a = ps_fabsf(x), e;
    if (is_nan(x)) return x;
    if (a > 89.0f) {
        e = ps_expf(0.5f * a);
        return 0.5f * e * e;
    }
    e = ps_expf(a);
    return 0.5f * (e + 1.0f / e);
}

float ps_tanhf(float x)
{
    float a = ps_fabsf(x), s, e;
    if (is_nan(x)) return x;
    if (a < 0.5f) {
        s = sinh_small(x);
        return s / ps_sqrtf(1.0f + s * s);
    }
    if (a > 9.0f) return ps_copysignf(1.0f, x);  /* 1 to float precision */
    e = ps_expf(2.0f * a);
    return ps_copysignf(1.0f - 2.0f / (e + 1.0f), x);
}

float ps_asinhf(float x)
{
    float a = ps_fabsf(x), r;
    if (is_nan(x) || a == from_bits(PS_INF_BITS)) return x;
    if (a < 0x1p-12f) return x;
    if (a > 0x1p12f) r = ps_logf(a) + 6.9314718246e-01f;
    else r = ps_log1pf(a + a * a / (1.0f + ps_sqrtf(1.0f + a * a)));
    return ps_copysignf(r, x);
}

float ps_acoshf(float x)
{
    float t;
    if (is_nan(x)) return x;
    if (x < 1.0f) return from_bits(PS_NAN_BITS);
    if (x > 0x1p12f) return ps_logf(x) + 6.9314718246e-01f;
    t = x - 1.0f;
    return ps_log1pf(t + ps_sqrtf(2.0f * t + t * t));
}

float ps_atanhf(float x)
{
    float a = ps_fabsf(x);
    if (is_nan(x)) return x;
    if (a > 1.0f) return from_bits(PS_NAN_BITS);
    if (a < 0x1p-12f) return x;
    return ps_copysignf(0.5f * ps_log1pf(2.0f * a / (1.0f - a)), x);
}

/* y is an integer: 0 not, 1 odd, 2 even */
static int int_kind(float y)
{
    float a = ps_fabsf(y);
    if (a >= 0x1p24f) return a == from_bits(PS_INF_BITS) ? 0 : 2;
    if (ps_floorf(a) != a) return 0;
    return ((uint32_t)a & 1u) ? 1 : 2;
}

float ps_powf(float x, float y)
{
    int yk;
    float a, r;
    if (y == 0.0f || x == 1.0f) return 1.0f;
    if (is_nan(x) || is_nan(y)) return x + y;
    yk = int_kind(y);
    a = ps_fabsf(x);
    if (ps_fabsf(y) == from_bits(PS_INF_BITS)) {
        if (a == 1.0f) return 1.0f;
        return ((a > 1.0f) == (y > 0.0f)) ? from_bits(PS_INF_BITS) : 0.0f;
    }
    if (a == 0.0f || a == from_bits(PS_INF_BITS)) {
        r = ((a == 0.0f) == (y < 0.0f)) ? from_bits(PS_INF_BITS) : 0.0f;
        return (yk == 1 && (bits(x) >> 31)) ? -r : r;
    }
    if ((bits(x) >> 31) && yk == 0) return from_bits(PS_NAN_BITS);
    if (yk && ps_fabsf(y) <= 64.0f) {            /* small integer powers by squaring */
        uint32_t n = (uint32_t)ps_fabsf(y);
        float b = a;
        r = 1.0f;
        while (n) {
            if (n & 1u) r *= b;
            b *= b;
            n >>= 1;
        }
        if (y < 0.0f) r = 1.0f / r;
    } else if (y == 0.5f) {
        r = ps_sqrtf(a);
    } else {
        r = ps_expf(y * ps_logf(a));
    }
    return (yk == 1 && (bits(x) >> 31)) ? -r : r;
}
