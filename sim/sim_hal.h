/* sim_hal.h: the simulator's HAL, over a ps_swarm's arrays (internal to sim/). */
#ifndef PS_SIM_HAL_H
#define PS_SIM_HAL_H

#include "swarm.h"

/* The per-robot context the VM hands back to every HAL call. */
typedef struct ps_sim_ctx {
    ps_swarm *sw;
    ps_worker *w;
    uint32_t id;
    uint32_t round;   /* the round being run, from 1 */
} ps_sim_ctx;

extern const ps_hal ps_sim_hal;

#endif
