/* field.c: field sections, the instructions between FBEGIN(IF) and FOLD(N)/FOLDKEY.
 *
 * A field is one float per neighbour taking part in the section (m of them, packed), reached
 * through the field stack of pointers (see struct ps_scratch). The gathers are short loops in
 * vm.c; here are the domain selection, FMUX and the folds.
 */
#include <stddef.h>

#include "ps_internal.h"
#include "ps_math.h"
#include "opcodes.h"

/* FBEGINIF: the indices of the neighbours whose export[slot] != 0, packed into idx. */
uint32_t ps_field_select(const ps_nbr_table *nbr, uint32_t slot, uint32_t *idx)
{
    const float *const *ex = nbr->exports;
    uint32_t k, m = 0, n = nbr->count;
#if PS_NBR_INDEX
    if (nbr->export_index) {
        const uint32_t *ix = nbr->export_index, stride = nbr->export_stride;
        const float *base = nbr->export_base + slot;
        for (k = 0; k < n; k++)
            if (base[(size_t)ix[k] * stride] != 0.0f) idx[m++] = k;
        return m;
    }
#endif
    for (k = 0; k < n; k++)
        if (ex[k][slot] != 0.0f) idx[m++] = k;
    return m;
}

/* FNBR: d := the section's neighbours' export[slot] (in a process section, export[slot + off[j]]:
 * the same slot of that neighbour's instance of the process). */
void ps_field_nbr(float *d, const ps_nbr_table *nbr, const uint32_t *sel, const int32_t *off, uint32_t m,
                  uint32_t slot)
{
    const float *const *nx = nbr->exports;
    uint32_t j;
    if (off) {
        for (j = 0; j < m; j++) d[j] = ps_nbr_row(nbr, sel[j])[(int32_t)slot + off[j]];
        return;
    }
#if PS_NBR_INDEX
    if (nbr->export_index) {
        const uint32_t *ix = nbr->export_index, stride = nbr->export_stride;
        const float *base = nbr->export_base + slot;
        if (sel) for (j = 0; j < m; j++) d[j] = base[(size_t)ix[sel[j]] * stride];
        else for (j = 0; j < m; j++) d[j] = base[(size_t)ix[j] * stride];
        return;
    }
#endif
    if (sel) for (j = 0; j < m; j++) d[j] = nx[sel[j]][slot];
    else for (j = 0; j < m; j++) d[j] = nx[j][slot];
}

/* FRANGE, FVEC, FLAG, FHEADING: an array of the HAL's table, itself when the section is every
 * neighbour (sel NULL), else its section's neighbours gathered into d. */
const float *ps_field_hal(float *d, const float *src, const uint32_t *sel, uint32_t m)
{
    uint32_t j;
    if (!sel) return src;
    for (j = 0; j < m; j++) d[j] = src[sel[j]];
    return d;
}

/* FSCALAR */
void ps_field_fill(float *d, float v, uint32_t m)
{
    uint32_t j;
    for (j = 0; j < m; j++) d[j] = v;
}

/* FSLIDE a b over the field stack fl of depth n (slot k's own buffer F + k * cap): slot t of
 * the a kept takes the pointer of slot s above it, or, if that pointer is the buffer of a slot
 * above t (a slot only ever points at a HAL array or at the buffer of a slot at or below it; see
 * struct ps_scratch), that buffer's field swapped into t's own buffer. A swap, not a copy: t's
 * buffer may hold the field another kept slot still points at (a let's value in a neighbourhood,
 * dropped while its name is kept), which moves to the other buffer, the pointers of the kept
 * slots still to come following their fields. */
void ps_field_slide(const float **fl, float *F, uint32_t cap, uint32_t n, uint32_t a, uint32_t b,
                    uint32_t m)
{
    uint32_t i, j, k;
    for (i = 0; i < a; i++) {
        uint32_t t = n - a - b + i;
        const float *src = fl[n - a + i];
        float *own = F + t * cap;
        for (k = t + 1u; k < n && src != F + k * cap; k++) continue;
        if (k < n) {
            float *other = F + k * cap;
            for (j = 0; j < m; j++) {
                const float x = own[j];
                own[j] = other[j];
                other[j] = x;
            }
            for (j = n - a + i + 1u; j < n; j++)
                fl[j] = fl[j] == own ? other : fl[j] == other ? own : fl[j];
            src = own;
        }
        fl[t] = src;
    }
}

/* out := (c != 0 ? a : b), per neighbour. */
void ps_field_mux(float *out, const float *c, const float *a, const float *b, uint32_t m)
{
    uint32_t j;
    for (j = 0; j < m; j++) out[j] = c[j] != 0.0f ? a[j] : b[j];
}

/* Does the tuple of f at neighbour j beat the tuple of g at k (g NULL: every component id),
 * lexicographically, for MIN (max 0) or MAX (max 1)? +1 it wins, -1 it loses, 0 equal.
 * At the first component where they differ, a NaN loses; both NaN count as equal. */
static int lex(const float *const *f, uint32_t j, const float *const *g, uint32_t k, uint32_t w,
               float id, int max)
{
    uint32_t i;
    for (i = 0; i < w; i++) {
        float a = f[i][j], b = g ? g[i][k] : id;
        if (a == b || (a != a && b != b)) continue;
        if (a != a) return -1;
        if (b != b) return 1;
        return (max ? a > b : a < b) ? 1 : -1;
    }
    return 0;
}

/* The first neighbour whose tuple (w fields f) is least (MIN) or greatest (MAX), among those
 * that do not lose to the identity (every component +inf for MIN, -inf for MAX); m if none. */
static uint32_t lex_best(const float *const *f, uint32_t w, uint32_t m, float id, int max)
{
    uint32_t j, best = m;
    for (j = 0; j < m; j++) {
        if (best == m ? lex(f, j, 0, 0, w, id, max) >= 0 : lex(f, j, f, best, w, id, max) > 0)
            best = j;
    }
    return best;
}

#if PS_UNROLL
/* Four partial folds over the values V(j), compared with CMP (< or >), into a0. They find the
 * same value as one sequential fold, which keeps the first of equal values; that matters only
 * for the sign of a zero, which FIRST_ZERO fixes up. */
#define MINMAX(V, CMP)                                                                      \
    do {                                                                                    \
        float a1 = a0, a2 = a0, a3 = a0;                                                    \
        for (; j + 4u <= m; j += 4u) {                                                      \
            float v0 = V(j), v1 = V(j + 1u), v2 = V(j + 2u), v3 = V(j + 3u);                \
            a0 = v0 CMP a0 ? v0 : a0;                                                       \
            a1 = v1 CMP a1 ? v1 : a1;                                                       \
            a2 = v2 CMP a2 ? v2 : a2;                                                       \
            a3 = v3 CMP a3 ? v3 : a3;                                                       \
        }                                                                                   \
        for (; j < m; j++) { float v = V(j); a0 = v CMP a0 ? v : a0; }                      \
        a0 = a1 CMP a0 ? a1 : a0;                                                           \
        a2 = a3 CMP a2 ? a3 : a2;                                                           \
        a0 = a2 CMP a0 ? a2 : a0;                                                           \
    } while (0)
#define FIRST_ZERO(V)                                                                       \
    do {                                                                                    \
        if (a0 == 0.0f)                                                                     \
            for (j = 0; j < m; j++)                                                         \
                if (V(j) == 0.0f) return V(j);                                              \
    } while (0)
#else
/* One sequential fold: the first of equal values stays. */
#define MINMAX(V, CMP) \
    do { for (; j < m; j++) { float v = V(j); a0 = v CMP a0 ? v : a0; } } while (0)
#define FIRST_ZERO(V) ((void)0)
#endif
#define PLAIN(j) x[j]
#define SUM(j) (x[j] + y[j])
#define NBR_SUM(j) (nx[j][slot] + y[j])
#define IX_SUM(j) (base[(size_t)ix[j] * stride] + y[j])
#define IX1_SUM(j) (base[ix[j]] + y[j])

/* min-hood (max 0) or max-hood (max 1) of the field x, or (y not NULL) of the field x + y:
 * the first value that is least (greatest); a NaN never wins; +inf (-inf) if there is none.
 * With PS_UNROLL, four partial folds break the chain of dependent compares. */
float ps_fold_minmax(const float *x, const float *y, uint32_t m, int max)
{
    float a0 = max ? -INFINITY : INFINITY;
    uint32_t j = 0;
    if (y) {
        if (max) MINMAX(SUM, >);
        else MINMAX(SUM, <);
        FIRST_ZERO(SUM);
    } else {
        if (max) MINMAX(PLAIN, >);
        else MINMAX(PLAIN, <);
        FIRST_ZERO(PLAIN);
    }
    return a0;
}

/* The same of the field (nbr export[slot]) + y over every neighbour, without gathering it. */
float ps_fold_minmax_nbr(const ps_nbr_table *nbr, uint32_t slot, const float *y, uint32_t m, int max)
{
    const float *const *nx = nbr->exports;
    float a0 = max ? -INFINITY : INFINITY;
    size_t j = 0;   /* not uint32_t: x86-64 then indexes with it directly */
#if PS_NBR_INDEX
    if (nbr->export_index) {
        const uint32_t *ix = nbr->export_index, stride = nbr->export_stride;
        const float *base = nbr->export_base + slot;
        if (stride == 1u) {   /* one export: the loop of a hand-written gradient */
            if (max) MINMAX(IX1_SUM, >);
            else MINMAX(IX1_SUM, <);
            FIRST_ZERO(IX1_SUM);
        } else {
            if (max) MINMAX(IX_SUM, >);
            else MINMAX(IX_SUM, <);
            FIRST_ZERO(IX_SUM);
        }
        return a0;
    }
#endif
    if (max) MINMAX(NBR_SUM, >);
    else MINMAX(NBR_SUM, <);
    FIRST_ZERO(NBR_SUM);
    return a0;
}
#undef MINMAX
#undef FIRST_ZERO
#undef PLAIN
#undef SUM
#undef NBR_SUM
#undef IX_SUM
#undef IX1_SUM

void ps_fold(uint32_t kind, const float *const *f, uint32_t width, uint32_t m, float range,
             float *out)
{
    uint32_t i, j;

    if (kind == PS_HOOD_MIN || kind == PS_HOOD_MAX) {
        int max = kind == PS_HOOD_MAX;
        float id = max ? -INFINITY : INFINITY;
        if (width == 1) {
            out[0] = ps_fold_minmax(f[0], NULL, m, max);
        } else {
            /* lexicographic: the first neighbour that beats the best so far */
            uint32_t best = lex_best(f, width, m, id, max);
            for (i = 0; i < width; i++) out[i] = best < m ? f[i][best] : id;
        }
        return;
    }

    for (i = 0; i < width; i++) {
        const float *x = f[i];
        float acc;
        switch (kind) {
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

#if PS_FUSE && PS_UNROLL
/* FNBR a; FNBR b; FLOCAL j; FOLDKEY kind 1 2 (gradcast's step): the values (export[a],
 * export[b]) of the section's neighbour whose export[key] is least (MIN) or greatest (MAX),
 * exactly as ps_fold_key does it over the gathered fields, but read in place. */
void ps_fold_key_nbr(const ps_nbr_table *nbr, const uint32_t *sel, uint32_t m, uint32_t key, uint32_t a,
                     uint32_t b, int max, float *out)
{
    const float id = max ? -INFINITY : INFINITY;
    float bk = id;
    uint32_t i, best = m;
#define KEYFOLD(V, CMP)                                                                     \
    for (i = 0; i < m; i++) {                                                               \
        const float v = V;                                                                  \
        const int win = v CMP bk;                                                           \
        bk = win ? v : bk;                                                                  \
        best = win ? i : best;                                                              \
    }
#if PS_NBR_INDEX
    if (nbr->export_index && !sel) {
        const uint32_t *ix = nbr->export_index;
        const size_t stride = nbr->export_stride;
        const float *base = nbr->export_base + key;
        if (max) KEYFOLD(base[ix[i] * stride], >)
        else KEYFOLD(base[ix[i] * stride], <)
    } else
#endif
    {
        if (max) KEYFOLD(ps_nbr_row(nbr, sel ? sel[i] : i)[key], >)
        else KEYFOLD(ps_nbr_row(nbr, sel ? sel[i] : i)[key], <)
    }
#undef KEYFOLD
    if (best == m)   /* every key is the identity or NaN: the first identity, if any */
        for (i = 0; i < m && best == m; i++) {
            const float v = ps_nbr_row(nbr, sel ? sel[i] : i)[key];
            if (v == v) best = i;
        }
    if (best < m) {
        const float *row = ps_nbr_row(nbr, sel ? sel[best] : best);
        out[0] = row[a];
        out[1] = row[b];
    } else {
        out[0] = out[1] = id;
    }
}
#endif

/* FOLDKEY: the values (nvalues fields) of the neighbour whose key (nkeys fields) is least
 * (MIN) or greatest (MAX), lexicographically, the first on ties.
 * No neighbour (or none whose key stands against the identity): +inf / -inf everywhere. */
void ps_fold_key(uint32_t kind, const float *const *values, uint32_t nvalues,
                 const float *const *keys, uint32_t nkeys, uint32_t m, float *out)
{
    int max = kind == PS_HOOD_MAX;
    float id = max ? -INFINITY : INFINITY;
    uint32_t i, best;
    if (nkeys == 1) {
        /* lex_best of one field: the first of the least (greatest) keys that are not NaN */
        const float *k = keys[0];
        float bk = id;
        best = m;
        if (max) {
            for (i = 0; i < m; i++) if (k[i] > bk) { bk = k[i]; best = i; }
        } else {
            for (i = 0; i < m; i++) if (k[i] < bk) { bk = k[i]; best = i; }
        }
        if (best == m)   /* every key is the identity or NaN: the first identity, if any */
            for (i = 0; i < m && best == m; i++) if (k[i] == k[i]) best = i;
    } else {
        best = lex_best(keys, nkeys, m, id, max);
    }
    for (i = 0; i < nvalues; i++) out[i] = best < m ? values[i][best] : id;
}
