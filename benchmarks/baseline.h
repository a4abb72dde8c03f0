/* baseline.h: the floor any simulator pays: distance-to written by hand in C over the same
 * neighbour lists (CSR) the world builds, with no VM, no radio and no clocks. Only
 * benchmarks/bench_sim.py uses it, to compare a world's round with the loop it must run.
 *
 * One round: next[i] = 0 for a source, else the least prev[j] + range[k] over i's listed
 * neighbours j (the k-th entries of list and range from start[i]), capped at cap neighbours;
 * infinity when there are none. ps_baseline_run runs `rounds` rounds on the pool's threads
 * (each on its chunk of robots, as the world's rounds), swapping a and b between rounds; the
 * result is in a when rounds is even, else in b.
 *
 * benchmarks/baseline_build.py reads this header for its cffi module: keep it plain declarations.
 */
#ifndef PS_BASELINE_H
#define PS_BASELINE_H

#include <stdint.h>
#include "pool.h"

void ps_baseline_round(const uint32_t *start, const uint32_t *list, const float *range, uint32_t cap,
                       const uint8_t *source, const float *prev, float *next, uint32_t lo, uint32_t hi);

void ps_baseline_run(ps_pool *pool, uint32_t n, const uint32_t *start, const uint32_t *list, const float *range,
                     uint32_t cap, const uint8_t *source, float *a, float *b, uint32_t rounds);

/* The naive floor when robots move: ps_baseline_moving_run runs `rounds` rounds, each moving
 * every robot `step` metres in a direction drawn for it that round, building the cell grid
 * (cells of at least `range`, over x0, y0 .. cols x rows; robots outside are clamped into the
 * edge cells) from scratch, and computing distance-to over the robots within range through it
 * (no cap, one thread): what a simulator pays that rebuilds neighbours every round. */
typedef struct ps_moving_grid {
    uint32_t cols, rows;
    float x0, y0, cell;
    uint32_t *cell_start;       /* cols * rows + 1 */
    uint32_t *fill;             /* cols * rows */
    uint32_t *order;            /* n */
    uint32_t *cell_of;          /* n */
} ps_moving_grid;

void ps_baseline_moving_run(ps_moving_grid *g, uint32_t n, float *pos, float step, float range,
                            const uint8_t *source, float *a, float *b, uint32_t rounds);

#endif
