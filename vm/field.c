/* field.c: field sections, the instructions between FBEGIN(IF) and FOLD(N)/FOLDKEY.
 *
 * A field is one float per neighbour taking part in the section (sc->m of them, packed).
 * Each instruction is one tight loop over the neighbours: gathering from the HAL's table,
 * filling, or folding. FBEGINIF packs the indices of the neighbours in the domain; FBEGIN
 * takes all of them and the loops skip the index list.
 */
#include <string.h>

#include "ps_internal.h"
#include "ps_math.h"
#include "opcodes.h"

void ps_field_begin(ps_scratch *sc)
{
    sc->m = sc->nbr.count;
    sc->all = 1;
}

void ps_field_begin_if(ps_scratch *sc, uint32_t slot)
{
    const float *const *ex = sc->nbr.exports;
    uint32_t k, m = 0, n = sc->nbr.count;
    for (k = 0; k < n; k++)
        if (ex[k][slot] != 0.0f) sc->idx[m++] = k;
    sc->m = m;
    sc->all = 0;
}

void ps_field_nbr(const ps_scratch *sc, float *dst, uint32_t slot)
{
    const float *const *ex = sc->nbr.exports;
    uint32_t j, m = sc->m;
    if (sc->all) {
        for (j = 0; j < m; j++) dst[j] = ex[j][slot];
    } else {
        const uint32_t *idx = sc->idx;
        for (j = 0; j < m; j++) dst[j] = ex[idx[j]][slot];
    }
}

/* dst := src (one of the HAL's per-neighbour arrays) for the section's neighbours. */
void ps_field_gather(const ps_scratch *sc, float *dst, const float *src)
{
    uint32_t j, m = sc->m;
    if (sc->all) {
        for (j = 0; j < m; j++) dst[j] = src[j];   /* a loop: m is often a handful */
    } else {
        const uint32_t *idx = sc->idx;
        for (j = 0; j < m; j++) dst[j] = src[idx[j]];
    }
}

void ps_field_fill(const ps_scratch *sc, float *dst, float v)
{
    uint32_t j, m = sc->m;
    for (j = 0; j < m; j++) dst[j] = v;
}

void ps_field_copy(const ps_scratch *sc, float *dst, const float *src)
{
    if (sc->m && dst != src) memmove(dst, src, sc->m * sizeof *dst);
}

/* c := (c != 0 ? a : b), per neighbour. */
void ps_field_mux(const ps_scratch *sc, float *c, const float *a, const float *b)
{
    uint32_t j, m = sc->m;
    for (j = 0; j < m; j++) c[j] = c[j] != 0.0f ? a[j] : b[j];
}

/* Does tuple x (component i at x[i * xs]) beat tuple y lexicographically, for MIN (max 0)
 * or MAX (max 1)? A NaN component never wins; equal tuples do not beat each other. */
static int beats(const float *x, uint32_t xs, const float *y, uint32_t ys, uint32_t w, int max)
{
    uint32_t i;
    for (i = 0; i < w; i++) {
        float a = x[i * xs], b = y[i * ys];
        if (a == b) continue;
        if (a != a) {
            if (b != b) continue;   /* both NaN: equal here */
            return 0;
        }
        if (b != b) return 1;
        return max ? a > b : a < b;
    }
    return 0;
}

/* Fold `width` fields f[0], f[1*cap], ... into out[0 .. width). */
void ps_fold(const ps_scratch *sc, uint32_t kind, const float *f, uint32_t width, float range,
             float *out)
{
    uint32_t cap = sc->capacity, m = sc->m, i, j;

    if ((kind == PS_HOOD_MIN || kind == PS_HOOD_MAX) && width > 1) {
        /* lexicographic: the first neighbour that beats the best so far; the identity
         * (every component +inf for MIN, -inf for MAX) stands until one does not lose to it */
        int max = kind == PS_HOOD_MAX;
        float id = max ? -INFINITY : INFINITY;
        uint32_t best = m;   /* m: none yet */
        for (i = 0; i < width; i++) out[i] = id;
        for (j = 0; j < m; j++) {
            if (best == m ? !beats(out, 1, f + j, cap, width, max)
                          : beats(f + j, cap, f + best, cap, width, max))
                best = j;
        }
        if (best < m)
            for (i = 0; i < width; i++) out[i] = f[i * cap + best];
        return;
    }

    for (i = 0; i < width; i++) {
        const float *x = f + i * cap;
        float acc;
        switch (kind) {
        case PS_HOOD_MIN:
            acc = INFINITY;
            for (j = 0; j < m; j++) acc = x[j] < acc ? x[j] : acc;   /* a NaN never wins */
            break;
        case PS_HOOD_MAX:
            acc = -INFINITY;
            for (j = 0; j < m; j++) acc = x[j] > acc ? x[j] : acc;
            break;
        case PS_HOOD_SUM:
        case PS_HOOD_INT:
            acc = 0.0f;
            for (j = 0; j < m; j++) acc += x[j];
            if (kind == PS_HOOD_INT) acc = acc * PS_PI_F * range * range / (1.0f + (float)m);
            break;
        case PS_HOOD_ANY:
            acc = 0.0f;
            for (j = 0; j < m; j++) if (x[j] != 0.0f) { acc = 1.0f; break; }
            break;
        case PS_HOOD_ALL:
            acc = 1.0f;
            for (j = 0; j < m; j++) if (x[j] == 0.0f) { acc = 0.0f; break; }
            break;
        default:
            acc = 0.0f;   /* the verifier admits only known kinds */
            break;
        }
        out[i] = acc;
    }
}

/* FOLDKEY: the values (nvalues fields from `values`) of the neighbour whose key (nkeys fields
 * from `keys`) is least (MIN) or greatest (MAX), lexicographically, the first on ties.
 * No neighbour (or none whose key stands against the identity): +inf / -inf everywhere. */
void ps_fold_key(const ps_scratch *sc, uint32_t kind, const float *values, uint32_t nvalues,
                 const float *keys, uint32_t nkeys, float *out)
{
    uint32_t cap = sc->capacity, m = sc->m, best = m, i, j;
    int max = kind == PS_HOOD_MAX;
    float id = max ? -INFINITY : INFINITY;
    float ident[1];

    ident[0] = id;
    for (j = 0; j < m; j++) {
        if (best == m ? !beats(ident, 0, keys + j, cap, nkeys, max)
                      : beats(keys + j, cap, keys + best, cap, nkeys, max))
            best = j;
    }
    for (i = 0; i < nvalues; i++) out[i] = best < m ? values[i * cap + best] : id;
}
