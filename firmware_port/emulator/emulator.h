/* emulator.h: emulated SwarmBots: a firmware image running under unicorn, one engine per robot,
 * its register block (firmware_port/regs.h) plain memory the host gives, so the host reads
 * counters, LEDs and RAM without a call.
 *
 * A robot's round: the firmware sleeps in fw_wait_tick (wait.S) by a store to SYS_SLEEP, where
 * the emulator stops the core (unicorn stops it at the store, fw_sleep); it sets the tick's
 * registers and resumes the core at fw_woke, just after the store, until it sleeps again: one
 * unicorn run per round. Only SYS_SLEEP,
 * SYS_HALT and the debug UART have hooks, and there is no stop address (unicorn would
 * retranslate the code there after every run), so translated blocks stay cached across rounds
 * and reboots (flash never changes).
 *
 * ps_emu_machines() is the world's seam (sim/engine/world.h ps_machine_ops) over ps_emu_swarm: a round
 * delivers what the world's radio hears into the receive ring, runs, and hands the transmit
 * ring's packets back to the world as bytes. bindings/ffi_build.py reads this header.
 */
#ifndef PS_EMULATOR_H
#define PS_EMULATOR_H

#include <stdint.h>
#include "world.h"

#define PS_EMU_ARM7TDMI 0u      /* boots in ARM state at the flash base (swarmbot) */
#define PS_EMU_CORTEX_M0 1u     /* boots from the vector table (cortex-m0) */

/* The image every robot runs, read from the ELF by the host. */
typedef struct ps_emu_image {
    uint32_t core;              /* PS_EMU_ARM7TDMI or PS_EMU_CORTEX_M0 */
    uint32_t flash_base;
    uint32_t flash_size;
    const uint8_t *flash;       /* flash_size bytes: every robot maps the same ones, read only */
    uint32_t ram_base;
    uint32_t ram_size;
    uint32_t periph_base;       /* the register block, PS_PERIPH_SIZE bytes (regs.h) */
    uint32_t sleep;             /* the addresses of fw_sleep and fw_woke (no Thumb bit) */
    uint32_t woke;
} ps_emu_image;

/* One robot. The host owns the struct and the memory it points at. */
typedef struct ps_emu_robot {
    const ps_emu_image *image;
    void *uc;                   /* its unicorn engine */
    void *reset_state;          /* the core at reset (a uc_context) */
    uint8_t *ram;               /* image->ram_size bytes */
    uint8_t *periph;            /* PS_PERIPH_SIZE bytes, 4-aligned: the register block */
    char *uart;                 /* uart_cap bytes: what it wrote on its debug UART (the rest is cut) */
    uint32_t uart_cap;
    uint32_t uart_len;
    uint32_t halted;            /* the code it wrote to SYS_HALT, or 0 */
    uint32_t booted;            /* 1 once it waits for its first tick */
    uint32_t tick;              /* TICK_COUNT of its latest round */
    uint32_t rx_written;        /* receive entries written since its boot */
    uint32_t tx_read;           /* transmit entries taken since its boot */
    uint32_t counting;          /* 1: count the instructions it executes (a block hook) */
    uint64_t instructions;      /* counted in its rounds since its boot */
    uint64_t round_instructions;  /* in its latest round */
    uint64_t most_instructions; /* in its longest round, and that round's tick */
    uint32_t most_tick;
    int32_t error;              /* the latest unicorn error (uc_err), 0 none */
    uint32_t stop_pc;           /* where its latest run stopped */
} ps_emu_robot;

/* Load unicorn from the shared library at path (the unicorn Python package's): NULL, or why
 * not. Every other call needs it. */
const char *ps_emu_open(const char *path);

/* Make robot r: an engine for the image's core, flash, RAM and register block mapped. 0, or the
 * unicorn error. ps_emu_close frees the engine (and is harmless on a robot never made). */
int32_t ps_emu_init(ps_emu_robot *r, const ps_emu_image *image);
void ps_emu_close(ps_emu_robot *r);
const char *ps_emu_strerror(int32_t error);

/* Reset the robot (core, RAM and registers cleared), commission it (id, seed, tick period,
 * radio range, round budget; 0: the firmware's default) and run it until it first waits for a
 * tick. 0, the halt code it stopped with (PS_HALT_*), or -1 (unicorn stopped it elsewhere). */
int32_t ps_emu_boot(ps_emu_robot *r, uint32_t id, uint32_t seed, uint32_t period_us, float comm_range,
                    uint32_t budget);

/* Put one entry in its receive ring for the next tick: 1, or 0 when the ring is full (counted in
 * RX_OVERRUN). A payload longer than PS_RADIO_MAX keeps its length and its first PS_RADIO_MAX
 * bytes, as a receiver that heard an overlong frame (the firmware counts it corrupt). */
int32_t ps_emu_deliver(ps_emu_robot *r, const uint8_t *payload, uint32_t len, float range, float bearing,
                       float x, float y, float age, float heading);

/* Its sensors for the next tick. */
void ps_emu_sense(ps_emu_robot *r, float light, float button, float bump, float x, float y);

/* One tick: TICK_STAMP_US := stamp_us, TICK_COUNT + 1, and the round it runs. 0, a halt code,
 * or -1 as ps_emu_boot. */
int32_t ps_emu_round(ps_emu_robot *r, uint32_t stamp_us);

/* The next packet it transmitted and the world has not taken, or NULL; *len its bytes. */
const uint8_t *ps_emu_take_sent(ps_emu_robot *r, uint32_t *len);

/* The robots of a world, for ps_emu_machines: how each is commissioned at a reset. */
typedef struct ps_emu_swarm {
    ps_emu_robot *robots;       /* one per world robot */
    uint32_t n;
    uint32_t period_us;
    float comm_range;
    uint32_t budget;
    uint32_t stats_offset;      /* where ps_fw_stats is in RAM (its address - ram_base) */
} ps_emu_swarm;

/* The seam's table, for ps_world.machine (with machine_host a ps_emu_swarm). */
const ps_machine_ops *ps_emu_machines(void);

#endif
