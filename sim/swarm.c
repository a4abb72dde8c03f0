/* swarm.c: the synchronous runner: every robot one round per call (see swarm.h). */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "sim_hal.h"

static ps_vm *vm_of(const ps_swarm *sw, uint32_t i) {
    /* ps_swarm_init checked that each robot's ps_vm sits at the start of its stride */
    return (ps_vm *)(void *)(sw->vm_mem + (size_t)i * sw->vm_stride);
}

ps_status ps_swarm_init(ps_swarm *sw) {
    uint32_t i;
    if (sw->vm_stride < ps_vm_size(sw->prog)) return PS_ERR_MEMORY;
    for (i = 0; i < sw->n; i++) {
        uint8_t *mem = sw->vm_mem + (size_t)i * sw->vm_stride;
        if ((uint8_t *)(void *)ps_vm_init(mem, sw->vm_stride, sw->prog, i, sw->seed) != mem) return PS_ERR_MEMORY;
        sw->status[i] = PS_OK;
        sw->pc[i] = 0;
        sw->published_round[i] = 0;
        sw->outbox_round[i] = 0;
    }
    sw->round = 0;
    return PS_OK;
}

void ps_swarm_regrid(ps_swarm *sw) {
    ps_grid_build(&sw->grid, sw->pos, sw->n, sw->comm_range);
}

uint32_t ps_swarm_step(ps_swarm *sw, ps_worker *w) {
    const uint32_t r = sw->round + 1, ow = sw->prog->out_width, nexport = sw->prog->nexport;
    uint32_t i, failed = 0;
    ps_swarm_regrid(sw);
    for (i = 0; i < sw->n; i++) {
        ps_sim_ctx ctx;
        ps_vm *vm = vm_of(sw, i);
        ps_status st;
        ctx.sw = sw;
        ctx.w = w;
        ctx.id = i;
        ctx.round = r;
        st = ps_vm_round(vm, w->scratch, &ps_sim_hal, &ctx, sw->budget);
        sw->status[i] = (int32_t)st;
        (void)ps_vm_status(vm, &sw->pc[i]);
        memcpy(sw->outputs + (size_t)i * ow, ps_vm_output(vm), ow * sizeof(float));
        if (st != PS_OK) failed++;
    }
    /* deliver: only after every robot ran, so this round saw only the previous round's exports */
    for (i = 0; i < sw->n; i++) {
        if (sw->outbox_round[i] != r) continue;
        memcpy(sw->published + (size_t)i * nexport, sw->outbox + (size_t)i * nexport, nexport * sizeof(float));
        sw->published_round[i] = r;
    }
    sw->round = r;
    return failed;
}

uint32_t ps_swarm_neighbours(const ps_swarm *sw, uint32_t i, uint32_t *idx, float *range, uint32_t cap) {
    uint32_t m = ps_grid_query(&sw->grid, sw->pos, i, sw->comm_range, NULL, NULL, cap, idx, range), k;
    if (idx)
        for (k = 0; k < m; k++) range[k] = sqrtf(range[k]);
    return m;
}

const ps_vm *ps_swarm_vm(const ps_swarm *sw, uint32_t i) {
    return vm_of(sw, i);
}

uint32_t ps_swarm_max_degree(const ps_swarm *sw) {
    uint32_t i, most = 0;
    for (i = 0; i < sw->n; i++) {
        uint32_t d = ps_grid_query(&sw->grid, sw->pos, i, sw->comm_range, NULL, NULL, 0, NULL, NULL);
        if (d > most) most = d;
    }
    return most;
}
