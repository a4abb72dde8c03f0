/* fw.h: what the SwarmBot firmware's files share: the robot (program, VM, neighbour table)
 * and the counters a debugger or the emulated HAL reads from RAM (ps_fw_stats).
 */
#ifndef PS_FW_H
#define PS_FW_H

#include <stdint.h>
#include "../vm/ps_vm.h"
#include "board.h"
#include "regs.h"

/* FW_NBR_CAP: the most neighbours the table keeps (the lowest ids win, as in the simulator). */
#ifndef FW_NBR_CAP
#define FW_NBR_CAP 16u
#endif
#include "stats.h"

extern fw_stats ps_fw_stats;
extern const ps_hal fw_hal;

/* radio.c: the neighbour table, fed from the receive ring. */
typedef struct fw_nbrs {
    const ps_program *prog;
    uint32_t cap, count, self, now;
    uint32_t *id, *tick;      /* entries 0 .. count-1, in increasing id */
    float *range, *vx, *vy, *lag, *heading;
    const float **exp_of;     /* exp_of[k] = exports + k * nexport */
    float *exports;
    float *decoded;           /* one packet's exports while it is checked */
    uint16_t seq;
} fw_nbrs;

uint32_t fw_nbrs_size(const ps_program *prog, uint32_t cap);
void fw_nbrs_init(fw_nbrs *t, void *mem, const ps_program *prog, uint32_t cap, uint32_t self);
void fw_radio_receive(fw_nbrs *t, uint32_t now);
void fw_nbrs_table(fw_nbrs *t, ps_nbr_table *table);
void fw_radio_send(fw_nbrs *t, const float *exports, uint32_t n);

/* uart.c */
void fw_puts(const char *s);
void fw_putu(uint32_t v);

/* wait.S */
uint32_t fw_wait_tick(uint32_t last);

#endif
