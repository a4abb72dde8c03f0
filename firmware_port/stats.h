/* stats.h: ps_fw_stats, everything the firmware counts, at a fixed symbol in RAM: what a
 * debugger reads, and the emulator (firmware_port/emulator/) and its host read from the RAM
 * they give the robot. Only uint32 fields, so the layout is the same on the robot and the host.
 * bindings/ffi_build.py reads this header.
 */
#ifndef PS_FW_STATS_H
#define PS_FW_STATS_H

#include <stdint.h>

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
    uint32_t round_budget;    /* VM instructions the latest round could run (SYS_BUDGET, or main.c's
                               * round_budget when that is 0) */
    uint32_t proc_drops;      /* processes the VM refused for want of room since it started (ps_vm_drops) */
} fw_stats;

#endif
