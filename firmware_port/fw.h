/* fw.h: what the SwarmBot firmware's files share: the robot (program, VM, neighbour table)
 * and the counters a debugger or the emulated HAL reads from RAM (ps_fw_stats).
 */
#ifndef PS_FW_H
#define PS_FW_H

#include <stdint.h>
#include "../vm/ps_vm.h"
#include "regs.h"

/* FW_NBR_CAP: the most neighbours the table keeps (the lowest ids win, as in the simulator). */
#ifndef FW_NBR_CAP
#define FW_NBR_CAP 16u
#endif
/* FW_TIMEOUT_TICKS: a neighbour is heard while its newest packet is at most this many ticks
 * old; 1 is the simulator's default (round k sees round k-1). */
#ifndef FW_TIMEOUT_TICKS
#define FW_TIMEOUT_TICKS 1u
#endif
#define FW_STATS_MAGIC 0x57465350u   /* 'PSFW' */

/* Everything the firmware counts, at a fixed symbol (ps_fw_stats) in RAM. */
typedef struct fw_stats {
    uint32_t magic;           /* FW_STATS_MAGIC once main has started */
    uint32_t halt;            /* 0 running, else the PS_HALT_* code */
    uint32_t load_status;     /* ps_status of loading the linked-in program */
    uint32_t load_offset;     /* where loading failed */
    uint32_t ram_vm;          /* arena bytes: the robot's VM state */
    uint32_t ram_scratch;     /* the VM's round scratch */
    uint32_t ram_table;       /* the neighbour table */
    uint32_t ram_arena;       /* arena bytes available */
    uint32_t nbr_capacity;
    uint32_t rounds;          /* rounds run */
    uint32_t round_status;    /* ps_status of the latest round */
    uint32_t round_pc;        /* its pc, on an error */
    uint32_t output;          /* address of the VM's output floats */
    uint32_t out_width;
    uint32_t rx_accepted;     /* packets that reached the neighbour table */
    uint32_t rx_corrupt;      /* refused by ps_packet_decode: length, marker, count or CRC */
    uint32_t rx_foreign;      /* refused: another program's hash */
    uint32_t rx_table_full;   /* dropped or evicted: more neighbours than FW_NBR_CAP */
    uint32_t rx_overrun;      /* lost by the receiver, its ring full (RX_OVERRUN) */
    uint32_t tx_sent;         /* packets queued */
    uint32_t tx_dropped;      /* not queued: the transmit ring was full */
} fw_stats;

extern fw_stats ps_fw_stats;
extern const ps_hal fw_hal;

/* radio.c: the neighbour table, fed from the receive ring. */
typedef struct fw_nbrs {
    const ps_program *prog;
    uint32_t cap, count, self, now;
    float period_s;
    uint32_t *id, *tick;      /* entries 0 .. count-1, in increasing id */
    float *range, *vx, *vy, *lag;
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
