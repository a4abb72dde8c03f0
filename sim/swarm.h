/* swarm.h: a world of robots stepped in lockstep rounds, over arrays the host owns.
 *
 * The host (protoswarm.sim, over numpy) allocates every array and fills a ps_swarm; the C here
 * allocates nothing. ps_swarm_step runs one round of every robot:
 *   1. the neighbour grid is rebuilt from the positions (the host may have moved robots);
 *   2. each robot runs one VM round; its HAL (sim_hal.c) reads sensors and neighbours from the
 *      arrays, and writes actuators, probes and the export it sends (into the outbox);
 *   3. the outbox is delivered: what each robot sent becomes its published export.
 * So round k sees exactly the exports of round k-1 (LANGUAGE.md, --sync), and since a round
 * reads only `published` and writes only its own robot's rows, robots may be stepped in any
 * order, or split between workers (one ps_worker, i.e. one scratch, per thread).
 *
 * Rounds are numbered from 1; round 0 is "never" in the *_round stamps.
 * bindings/ffi_build.py reads this header for the Python bindings: keep it plain declarations.
 */
#ifndef PS_SWARM_H
#define PS_SWARM_H

#include <stdint.h>
#include "ps_vm.h"
#include "neighbours.h"

typedef struct ps_swarm {
    const ps_program *prog;     /* loaded by the host; the bytes it points into outlive the swarm */
    uint32_t n;                 /* robots, ids 0 .. n-1 */
    uint32_t nbr_capacity;      /* the most neighbours a robot hears (the lowest ids win) */
    uint32_t vm_stride;         /* bytes from one robot's VM to the next, a multiple of PS_ALIGN */
    uint32_t budget;            /* instructions per robot per round */
    uint32_t seed;              /* the run seed, mixed with the id by each robot's generator */
    uint32_t period_us;         /* the round period: robot clocks read (round - 1) * period_us */
    uint32_t timeout_us;        /* a neighbour whose latest export is older than this is dropped */
    uint32_t round;             /* rounds completed */
    float comm_range;           /* metres */

    uint8_t *vm_mem;            /* n * vm_stride bytes, PS_ALIGN-aligned: each robot's ps_vm */
    float *pos;                 /* n x 2: x, y in metres */
    const float *heading;       /* n: radians, or NULL for frames aligned with the world's */
    const float *light;         /* n sensor readings, each or NULL (reads 0) */
    const float *button;
    const float *bump;
    float *outputs;             /* n x prog->out_width: each robot's latest output */
    float *rgb;                 /* n x 3 */
    float *velocity;            /* n x 2: the velocity goal, robot frame, m/s */
    float *probes;              /* n x probe_stride */
    uint32_t probe_stride;
    const uint32_t *probe_offset;  /* prog->nprobe: the column of probe p's first value */
    const uint32_t *probe_width;   /* prog->nprobe: how many values probe p keeps */
    int32_t *status;            /* n: the ps_status of each robot's latest round */
    uint32_t *pc;               /* n: the pc where that round stopped, on an error */
    float *published;           /* n x prog->nexport: the latest export each robot delivered */
    uint32_t *published_round;  /* n: the round that export was sent in */
    float *outbox;              /* n x prog->nexport: exports sent during the current step */
    uint32_t *outbox_round;     /* n */
    ps_grid grid;               /* the host gives its arrays (n, n and cap_cells + 1 entries) */
} ps_swarm;

/* What one thread needs to step robots: VM scratch and one neighbour table. */
typedef struct ps_worker {
    ps_scratch *scratch;        /* from ps_scratch_init for the swarm's program and nbr_capacity */
    uint32_t *nbr_index;        /* nbr_capacity entries each */
    float *nbr_range;
    float *nbr_vec_x;
    float *nbr_vec_y;
    float *nbr_lag;
    const float **nbr_exports;
} ps_worker;

/* Lay out every robot's VM in vm_mem and clear the run state. PS_ERR_MEMORY when vm_stride
 * is too small or vm_mem misaligned. */
ps_status ps_swarm_init(ps_swarm *sw);

/* One lockstep round of every robot (see above). Returns how many robots' rounds failed. */
uint32_t ps_swarm_step(ps_swarm *sw, ps_worker *w);

/* Rebuild the neighbour grid from the positions (ps_swarm_step does it every round). */
void ps_swarm_regrid(ps_swarm *sw);

/* Robot i's neighbours by position alone (no freshness), up to cap, increasing index, with
 * their distances. With idx NULL: how many there are, uncapped. Needs a current grid. */
uint32_t ps_swarm_neighbours(const ps_swarm *sw, uint32_t i, uint32_t *idx, float *range, uint32_t cap);

/* The largest neighbour count (by position, uncapped) of any robot. Needs a current grid. */
uint32_t ps_swarm_max_degree(const ps_swarm *sw);

/* Robot i's VM, for the host's accessors (ps_vm_output, ps_vm_rounds, ...). */
const ps_vm *ps_swarm_vm(const ps_swarm *sw, uint32_t i);

#endif
