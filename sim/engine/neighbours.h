/* neighbours.h: who is within radio range of whom, found with a uniform grid over positions.
 *
 * Square cells no smaller than the comm range, so a robot's neighbours lie in the 3x3 cells
 * around its own: building is O(N) (a counting sort), one robot's query O(k). The arrays
 * belong to the host; the grid only lays indices into them.
 */
#ifndef PS_NEIGHBOURS_H
#define PS_NEIGHBOURS_H

#include <stdint.h>

typedef struct ps_grid {
    uint32_t *cell_start;   /* cap_cells + 1: cell c holds order[cell_start[c] .. cell_start[c+1]) */
    uint32_t *order;        /* n: robot indices grouped by cell, increasing within a cell */
    uint32_t *cell_of;      /* n: each robot's cell, PS_GRID_NOWHERE for a non-finite position */
    float *at;              /* n x 2, or NULL: the positions in `order`'s order (at[2k] is robot
                             * order[k]'s x), so a cell's candidates are read one after another */
    uint32_t cap_cells;     /* the most cells the grid may use, >= 1 (cells grow to fit) */
    uint32_t cols, rows;    /* set by ps_grid_build */
    double x0, y0, cell;
    double inv;             /* 1 / cell: spans are found by multiplying, with slack for its rounding */
} ps_grid;

#define PS_GRID_NOWHERE 0xFFFFFFFFu

/* Sort the n robots at pos (n x 2 floats) into cells for queries within `range`. */
void ps_grid_build(ps_grid *g, const float *pos, uint32_t n, float range);

/* The robots j != i with squared distance <= range^2 (in float, as the VM will see it): the
 * `cap` smallest indices, written in increasing order to idx with
 * their squared distances in d2 (unless d2 is NULL). Returns how many were written. With idx NULL it only counts
 * them all (no cap). The grid must have been built with the same pos, n and range. */
uint32_t ps_grid_query(const ps_grid *g, const float *pos, uint32_t i, float range, uint32_t cap, uint32_t *idx,
                       float *d2);

/* The robots ps_grid_query would list with no cap, when it has counted `count` of them: into
 * idx in increasing index with their squared distances in d2 (unless NULL), faster (branch-free,
 * one sort at the end). Returns how many. */
uint32_t ps_grid_list(const ps_grid *g, const float *pos, uint32_t i, float range, uint32_t count, uint32_t *idx,
                      float *d2);

/* flags[i] = 1 where robot i's centre is closer than `clearance` to a robot of lower index, else
 * 0 (disks of diameter clearance that overlap an earlier one); returns how many. The grid must
 * have been built with the same pos and n and a range of at least clearance. With `changed` (the
 * nchanged robots that moved since a check that flagged no others; NULL: all), only the pairs
 * with a changed robot are measured: the same flags, for the cost of the changed robots. */
uint32_t ps_grid_crowded(const ps_grid *g, const float *pos, uint32_t n, float clearance, const uint32_t *changed,
                         uint32_t nchanged, uint8_t *flags);

/* The cells that hold every robot within `reach` of (x, y): columns span[0] .. span[2], rows
 * span[1] .. span[3] (inclusive, clamped to the grid; a little wider than reach, for rounding). */
void ps_grid_cells(const ps_grid *g, float x, float y, float reach, uint32_t span[4]);

#endif
