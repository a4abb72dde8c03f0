/* neighbours.c: neighbour discovery over a uniform grid (see neighbours.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "neighbours.h"

/* Cells a hair wider than the range, so rounding in the cell arithmetic can never put two
 * robots within range more than one cell apart. */
#define PS_GRID_SLACK 1.0001

static int finite2(const float *p) {
    return isfinite(p[0]) && isfinite(p[1]);
}

void ps_grid_build(ps_grid *g, const float *pos, uint32_t n, float range) {
    double xmin = 0.0, ymin = 0.0, xmax = 0.0, ymax = 0.0, cols, rows;
    uint32_t i, c, ncells;
    int any = 0;
    for (i = 0; i < n; i++) {
        const float *p = pos + 2 * (size_t)i;
        if (!finite2(p)) continue;
        if (!any || p[0] < xmin) xmin = p[0];
        if (!any || p[0] > xmax) xmax = p[0];
        if (!any || p[1] < ymin) ymin = p[1];
        if (!any || p[1] > ymax) ymax = p[1];
        any = 1;
    }
    g->x0 = xmin;
    g->y0 = ymin;
    /* range 0 still finds robots at the same spot; NaN finds none; inf makes one cell */
    g->cell = range > 0.0f ? (double)range * PS_GRID_SLACK : 1.0;
    if (g->cell > 1e300) g->cell = 1e300;
    for (;;) {
        cols = floor((xmax - xmin) / g->cell) + 1.0;
        rows = floor((ymax - ymin) / g->cell) + 1.0;
        if (cols * rows <= (double)(g->cap_cells ? g->cap_cells : 1)) break;
        g->cell *= 2.0;  /* too many cells for the host's array: coarser, still correct */
    }
    g->cols = (uint32_t)cols;
    g->rows = (uint32_t)rows;
    g->inv = 1.0 / g->cell;
    ncells = g->cols * g->rows;

    for (c = 0; c <= ncells; c++) g->cell_start[c] = 0;
    for (i = 0; i < n; i++) {
        const float *p = pos + 2 * (size_t)i;
        uint32_t cx, cy;
        double fx, fy;
        if (!finite2(p)) {
            g->cell_of[i] = PS_GRID_NOWHERE;
            continue;
        }
        fx = floor(((double)p[0] - g->x0) / g->cell);
        fy = floor(((double)p[1] - g->y0) / g->cell);
        cx = fx < (double)g->cols ? (uint32_t)fx : g->cols - 1;
        cy = fy < (double)g->rows ? (uint32_t)fy : g->rows - 1;
        g->cell_of[i] = cy * g->cols + cx;
        g->cell_start[g->cell_of[i]]++;
    }
    /* counting sort, stable in the robot index: exclusive prefix sums, fill, shift back */
    {
        uint32_t sum = 0;
        for (c = 0; c < ncells; c++) {
            uint32_t k = g->cell_start[c];
            g->cell_start[c] = sum;
            sum += k;
        }
        g->cell_start[ncells] = sum;
    }
    for (i = 0; i < n; i++)
        if (g->cell_of[i] != PS_GRID_NOWHERE) g->order[g->cell_start[g->cell_of[i]]++] = i;
    for (c = ncells; c > 0; c--) g->cell_start[c] = g->cell_start[c - 1];
    g->cell_start[0] = 0;
    if (g->at) {
        const uint32_t placed = g->cell_start[ncells];
        uint32_t k;
        for (k = 0; k < placed; k++) {
            g->at[2 * (size_t)k] = pos[2 * (size_t)g->order[k]];
            g->at[2 * (size_t)k + 1] = pos[2 * (size_t)g->order[k] + 1];
        }
    }
}

/* Insert j into the increasing list idx[0..count) of capacity cap, dropping the largest
 * index when full. Returns the new count. */
static uint32_t insert_sorted(uint32_t *idx, float *d2, uint32_t count, uint32_t cap, uint32_t j, float dj) {
    uint32_t k;
    if (count == cap) {
        if (cap == 0 || j > idx[cap - 1]) return count;
        count--;
    }
    for (k = count; k > 0 && idx[k - 1] > j; k--) {
        idx[k] = idx[k - 1];
        if (d2) d2[k] = d2[k - 1];
    }
    idx[k] = j;
    if (d2) d2[k] = dj;
    return count + 1;
}

uint32_t ps_grid_query(const ps_grid *g, const float *pos, uint32_t i, float range, uint32_t cap, uint32_t *idx,
                       float *d2) {
    const float *p = pos + 2 * (size_t)i;
    const float r2 = range * range;
    uint32_t home = g->cell_of[i], cx, cy, x, y, count = 0;
    uint32_t xlo, xhi, ylo, yhi;
    if (home == PS_GRID_NOWHERE) return 0;
    cx = home % g->cols;
    cy = home / g->cols;
    xlo = cx > 0 ? cx - 1 : 0;
    ylo = cy > 0 ? cy - 1 : 0;
    xhi = cx + 1 < g->cols ? cx + 1 : cx;
    yhi = cy + 1 < g->rows ? cy + 1 : cy;
    for (y = ylo; y <= yhi; y++) {
        for (x = xlo; x <= xhi; x++) {
            uint32_t c = y * g->cols + x, k;
            if (!idx) {  /* counting only: branch-free (about half the candidates are out of range) */
                for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                    const uint32_t j = g->order[k];
                    const float *q = g->at ? g->at + 2 * (size_t)k : pos + 2 * (size_t)j;
                    const float dx = q[0] - p[0], dy = q[1] - p[1];
                    count += (j != i) & (dx * dx + dy * dy <= r2);
                }
                continue;
            }
            for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                uint32_t j = g->order[k];
                const float *q = pos + 2 * (size_t)j;
                float dx, dy, dd;
                if (j == i) continue;
                dx = q[0] - p[0];
                dy = q[1] - p[1];
                dd = dx * dx + dy * dy;
                if (!(dd <= r2)) continue;
                count = insert_sorted(idx, d2, count, cap, j, dd);
            }
        }
    }
    return count;
}

static uint32_t cell_index(double v, double v0, double inv, uint32_t count) {
    const double f = floor((v - v0) * inv);
    return f <= 0.0 ? 0u : f < (double)count ? (uint32_t)f : count - 1u;
}

void ps_grid_cells(const ps_grid *g, float x, float y, float reach, uint32_t span[4]) {
    const double r = (double)reach * PS_GRID_SLACK + 1e-6;
    span[0] = cell_index((double)x - r, g->x0, g->inv, g->cols);
    span[1] = cell_index((double)y - r, g->y0, g->inv, g->rows);
    span[2] = cell_index((double)x + r, g->x0, g->inv, g->cols);
    span[3] = cell_index((double)y + r, g->y0, g->inv, g->rows);
}

/* Flags every robot of a pair closer than clearance with changed robot t: t itself when the other
 * is of lower index, else the other. */
static uint32_t crowded_near(const ps_grid *g, const float *pos, float clearance, uint32_t t, uint8_t *flags) {
    const float c2 = clearance * clearance;
    const float *p = pos + 2 * (size_t)t;
    uint32_t span[4], cx, cy, k, count = 0;
    if (g->cell_of[t] == PS_GRID_NOWHERE) return 0;
    ps_grid_cells(g, p[0], p[1], clearance, span);
    for (cy = span[1]; cy <= span[3]; cy++)
        for (cx = span[0]; cx <= span[2]; cx++) {
            const uint32_t c = cy * g->cols + cx;
            for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                const uint32_t j = g->order[k], flagged = j < t ? t : j;
                const float dx = pos[2 * (size_t)j] - p[0], dy = pos[2 * (size_t)j + 1] - p[1];
                if (j != t && dx * dx + dy * dy < c2 && !flags[flagged]) {
                    flags[flagged] = 1;
                    count++;
                }
            }
        }
    return count;
}

uint32_t ps_grid_crowded(const ps_grid *g, const float *pos, uint32_t n, float clearance, const uint32_t *changed,
                         uint32_t nchanged, uint8_t *flags) {
    const float c2 = clearance * clearance;
    uint32_t i, count = 0;
    if (changed) {
        memset(flags, 0, n);
        for (i = 0; i < nchanged; i++) count += crowded_near(g, pos, clearance, changed[i], flags);
        return count;
    }
    for (i = 0; i < n; i++) {
        const float *p = pos + 2 * (size_t)i;
        uint32_t span[4], cx, cy, k;
        flags[i] = 0;
        if (g->cell_of[i] == PS_GRID_NOWHERE) continue;
        ps_grid_cells(g, p[0], p[1], clearance, span);
        for (cy = span[1]; cy <= span[3] && !flags[i]; cy++)
            for (cx = span[0]; cx <= span[2] && !flags[i]; cx++) {
                const uint32_t c = cy * g->cols + cx;
                for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                    const uint32_t j = g->order[k];
                    const float dx = pos[2 * (size_t)j] - p[0], dy = pos[2 * (size_t)j + 1] - p[1];
                    if (j < i && dx * dx + dy * dy < c2) {
                        flags[i] = 1;
                        count++;
                        break;
                    }
                }
            }
    }
    return count;
}

uint32_t ps_grid_list(const ps_grid *g, const float *pos, uint32_t i, float range, uint32_t count, uint32_t *idx,
                      float *d2) {
    const float *p = pos + 2 * (size_t)i;
    const float r2 = range * range;
    uint32_t home = g->cell_of[i], x, y, m = 0, k;
    uint32_t xlo, xhi, ylo, yhi;
    if (home == PS_GRID_NOWHERE || count == 0) return 0;
    xlo = home % g->cols > 0 ? home % g->cols - 1 : 0;
    ylo = home / g->cols > 0 ? home / g->cols - 1 : 0;
    xhi = home % g->cols + 1 < g->cols ? home % g->cols + 1 : home % g->cols;
    yhi = home / g->cols + 1 < g->rows ? home / g->cols + 1 : home / g->cols;
    /* branch-free: each candidate is written at m, which advances past those in range; once all
     * `count` are found the rest are out of range (the same arithmetic counted them) */
    for (y = ylo; y <= yhi && m < count; y++)
        for (x = xlo; x <= xhi && m < count; x++) {
            const uint32_t c = y * g->cols + x;
            for (k = g->cell_start[c]; k < g->cell_start[c + 1] && m < count; k++) {
                const uint32_t j = g->order[k];
                const float *q = g->at ? g->at + 2 * (size_t)k : pos + 2 * (size_t)j;
                const float dx = q[0] - p[0], dy = q[1] - p[1];
                idx[m] = j;
                m += (j != i) & (dx * dx + dy * dy <= r2);
            }
        }
    for (k = 1; k < m; k++) {  /* into increasing index */
        const uint32_t j = idx[k];
        uint32_t q = k;
        for (; q > 0 && idx[q - 1] > j; q--) idx[q] = idx[q - 1];
        idx[q] = j;
    }
    for (k = 0; d2 && k < m; k++) {  /* the distances once sorted: the same arithmetic again */
        const float dx = pos[2 * (size_t)idx[k]] - p[0], dy = pos[2 * (size_t)idx[k] + 1] - p[1];
        d2[k] = dx * dx + dy * dy;
    }
    return m;
}
