/* emulator.c: emulated SwarmBots under unicorn (emulator.h), and their seam into the world.
 *
 * unicorn is the unicorn Python package's own shared library, loaded once (ps_emu_open), so the
 * extension needs no link-time dependency and the process holds one copy of it. Its header
 * comes from the same package at build time (bindings/ffi_build.py).
 */
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <math.h>
#include <stddef.h>
#include <string.h>
#include <unicorn/unicorn.h>

#include "emulator.h"
#include "regs.h"
#include "stats.h"

/* the unicorn calls this file makes, resolved from the library */
static struct {
    uc_err (*open)(uc_arch, uc_mode, uc_engine **);
    uc_err (*close)(uc_engine *);
    uc_err (*ctl)(uc_engine *, uc_control_type, ...);
    uc_err (*mem_map_ptr)(uc_engine *, uint64_t, size_t, uint32_t, void *);
    uc_err (*reg_write)(uc_engine *, int, const void *);
    uc_err (*reg_read)(uc_engine *, int, void *);
    uc_err (*emu_start)(uc_engine *, uint64_t, uint64_t, uint64_t, size_t);
    uc_err (*emu_stop)(uc_engine *);
    uc_err (*hook_add)(uc_engine *, uc_hook *, int, void *, void *, uint64_t, uint64_t, ...);
    uc_err (*mmio_map)(uc_engine *, uint64_t, size_t, uc_cb_mmio_read_t, void *, uc_cb_mmio_write_t, void *);
    uc_err (*context_alloc)(uc_engine *, uc_context **);
    uc_err (*context_save)(uc_engine *, uc_context *);
    uc_err (*context_restore)(uc_engine *, uc_context *);
    uc_err (*context_free)(uc_context *);
    const char *(*strerror)(uc_err);
} U;

/* a translation buffer per engine: the firmware is a few KB of code, and a thousand engines
 * with unicorn's default buffer would reserve gigabytes */
#define TCG_BUFFER_BYTES (1u << 20)

const char *ps_emu_open(const char *path) {
    static const char *const names[] = {"uc_open", "uc_close", "uc_ctl", "uc_mem_map_ptr", "uc_reg_write",
                                        "uc_reg_read", "uc_emu_start", "uc_emu_stop", "uc_hook_add", "uc_mmio_map",
                                        "uc_context_alloc", "uc_context_save", "uc_context_restore",
                                        "uc_context_free", "uc_strerror"};
    void *slots[sizeof names / sizeof names[0]];
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    size_t k;
    typedef char one_slot_per_function[sizeof U == sizeof slots ? 1 : -1];
    (void)sizeof(one_slot_per_function);
    if (!lib) return dlerror();
    for (k = 0; k < sizeof names / sizeof names[0]; k++)
        if (!(slots[k] = dlsym(lib, names[k]))) return "the unicorn library lacks a function this emulator calls";
    memcpy(&U, slots, sizeof U);  /* the table's fields are the functions above, in order */
    return NULL;
}

const char *ps_emu_strerror(int32_t error) {
    return U.strerror ? U.strerror((uc_err)error) : "unicorn is not loaded";
}

static uint32_t rd32(const uint8_t *p) {
    uint32_t v;
    memcpy(&v, p, 4);
    return v;
}

static void wr32(uint8_t *p, uint32_t v) {
    memcpy(p, &v, 4);
}

static void wrf(uint8_t *p, float v) {
    memcpy(p, &v, 4);
}

/* unicorn takes hook callbacks as void *: the bits of a function pointer (same size on every host) */
typedef void (*any_fn)(void);
static void *callback(any_fn f) {
    void *p;
    memcpy(&p, &f, sizeof p);
    return p;
}

/* The register page is MMIO: every access to it is a call here, and only those. (A memory
 * hook, however narrow its range, makes unicorn send every load and store of the whole core
 * through its slow path.) Registers live in r->periph; a store to SYS_SLEEP stops the core
 * (unicorn stops it at the store, fw_sleep), to SYS_HALT halts it, to UART_DATA sends a byte. */
static uint64_t reg_read(uc_engine *uc, uint64_t off, unsigned size, void *ud) {
    const ps_emu_robot *r = ud;
    uint32_t v = 0;
    (void)uc;
    if (off + size <= PS_R_TX_RING) memcpy(&v, r->periph + off, size);  /* little-endian host and core */
    return v;
}

static void reg_write(uc_engine *uc, uint64_t off, unsigned size, uint64_t value, void *ud) {
    ps_emu_robot *r = ud;
    const uint32_t v = (uint32_t)value;
    if (off + size > PS_R_TX_RING) return;
    memcpy(r->periph + off, &v, size);
    switch (off) {
    case PS_R_SYS_SLEEP: U.emu_stop(uc); break;
    case PS_R_SYS_HALT:
        r->halted = v ? v : 0xFFFFFFFFu;
        U.emu_stop(uc);
        break;
    case PS_R_UART_DATA:
        if (r->uart_len < r->uart_cap) r->uart[r->uart_len++] = (char)(v & 0xFF);
        break;
    default: break;
    }
}

/* Instructions in the basic block at addr: Thumb (16- or 32-bit each) unless the ARM core is in
 * ARM state (32-bit each). */
static void on_block(uc_engine *uc, uint64_t addr, uint32_t size, void *ud) {
    ps_emu_robot *r = ud;
    const ps_emu_image *img = r->image;
    uint32_t cpsr = 0x20, k = 0, n = 0;
    if (img->core == PS_EMU_ARM7TDMI) U.reg_read(uc, UC_ARM_REG_CPSR, &cpsr);
    if (!(cpsr & 0x20)) {
        r->instructions += size / 4u;
        return;
    }
    if (addr < img->flash_base || addr - img->flash_base + size > img->flash_size) {
        r->instructions += size / 2u;  /* code outside flash: count halfwords */
        return;
    }
    while (k < size) {
        const uint8_t *p = img->flash + (addr - img->flash_base) + k;
        const uint32_t hw = k + 1 < size ? (uint32_t)p[0] | (uint32_t)p[1] << 8 : 0;
        k += (hw >> 11) >= 0x1Du ? 4u : 2u;  /* 0b11101, 0b11110, 0b11111: a 32-bit Thumb-2 */
        n++;
    }
    r->instructions += n;
}

int32_t ps_emu_init(ps_emu_robot *r, const ps_emu_image *img) {
    const int m0 = img->core == PS_EMU_CORTEX_M0;
    uc_engine *uc = NULL;
    uc_context *ctx = NULL;
    uc_hook hook;
    uc_err e;
    r->image = img;
    r->uc = r->reset_state = NULL;
    if (!U.open) return UC_ERR_HANDLE;
    e = U.open(UC_ARCH_ARM, m0 ? (uc_mode)(UC_MODE_THUMB | UC_MODE_MCLASS) : UC_MODE_ARM, &uc);
    if (e) return e;
    r->uc = uc;
    /* the ARMv4T core: the TI925T is unicorn's ARMv4T, the ARM7TDMI's architecture */
    if ((e = U.ctl(uc, UC_CTL_WRITE(UC_CTL_CPU_MODEL, 1), m0 ? UC_CPU_ARM_CORTEX_M0 : UC_CPU_ARM_TI925T)) ||
        (e = U.ctl(uc, UC_CTL_WRITE(UC_CTL_TCG_BUFFER_SIZE, 1), (uint32_t)TCG_BUFFER_BYTES)) ||
        (e = U.mem_map_ptr(uc, img->flash_base, img->flash_size, UC_PROT_READ | UC_PROT_EXEC, (void *)img->flash)) ||
        (e = U.mem_map_ptr(uc, img->ram_base, img->ram_size, UC_PROT_READ | UC_PROT_WRITE, r->ram)) ||
        (e = U.mmio_map(uc, img->periph_base, PS_R_TX_RING, reg_read, r, reg_write, r)) ||
        (e = U.mem_map_ptr(uc, img->periph_base + PS_R_TX_RING, PS_PERIPH_SIZE - PS_R_TX_RING,
                           UC_PROT_READ | UC_PROT_WRITE, r->periph + PS_R_TX_RING)))
        return e;
    if (r->counting && (e = U.hook_add(uc, &hook, UC_HOOK_BLOCK, callback((any_fn)on_block), r, 1, 0))) return e;
    /* no stop address: runs stop at the sleep store (reg_write). unicorn retranslates the code
     * at a stop address after every run, which cost as much as the round itself */
    if ((e = U.ctl(uc, UC_CTL_WRITE(UC_CTL_UC_USE_EXITS, 1), 1))) return e;
    if ((e = U.context_alloc(uc, &ctx))) return e;
    r->reset_state = ctx;
    return U.context_save(uc, ctx);
}

void ps_emu_close(ps_emu_robot *r) {
    if (r->reset_state) U.context_free(r->reset_state);
    if (r->uc) U.close(r->uc);
    r->uc = r->reset_state = NULL;
}

/* Run from begin (a Thumb address unless the ARM core boots in ARM state) until the core
 * sleeps: 0 when it stopped at `until` (fw_sleep), its halt code, or -1. */
static int32_t run(ps_emu_robot *r, uint64_t begin, uint64_t until) {
    uint32_t pc = 0;
    const uc_err e = U.emu_start(r->uc, begin, until, 0, 0);
    U.reg_read(r->uc, UC_ARM_REG_PC, &pc);
    r->stop_pc = pc;
    if (r->halted) return (int32_t)r->halted;
    if (e) r->error = e;
    return e || pc != until ? -1 : 0;
}

int32_t ps_emu_boot(ps_emu_robot *r, uint32_t id, uint32_t seed, uint32_t period_us, float comm_range,
                    uint32_t budget) {
    const ps_emu_image *img = r->image;
    uint8_t *p = r->periph;
    uint64_t begin;
    uc_err e;
    if ((e = U.context_restore(r->uc, r->reset_state))) {
        r->error = e;
        return -1;
    }
    memset(r->ram, 0, img->ram_size);
    memset(p, 0, PS_PERIPH_SIZE);
    r->uart_len = 0;
    r->halted = r->booted = r->tick = r->rx_written = r->tx_read = 0;
    r->error = 0;
    wr32(p + PS_R_SYS_MAGIC, PS_SYS_MAGIC_VALUE);
    wr32(p + PS_R_SYS_ROBOT_ID, id);
    wr32(p + PS_R_SYS_SEED, seed);
    wr32(p + PS_R_SYS_BUDGET, budget);
    wr32(p + PS_R_TICK_PERIOD_US, period_us);
    wrf(p + PS_R_TICK_PERIOD_S, (float)period_us * 1e-6f);
    wrf(p + PS_R_RADIO_RANGE, comm_range);
    wr32(p + PS_R_UART_STATUS, 1);
    if (img->core == PS_EMU_CORTEX_M0) {  /* the vector table: initial SP, then the reset vector */
        const uint32_t sp = rd32(img->flash), reset = rd32(img->flash + 4);
        U.reg_write(r->uc, UC_ARM_REG_SP, &sp);
        begin = reset | 1u;
    } else {
        begin = img->flash_base;  /* ARM state, the reset vector */
    }
    {
        const int32_t st = run(r, begin, img->sleep);
        r->booted = st == 0;
        r->instructions = r->round_instructions = r->most_instructions = 0;  /* rounds only */
        r->most_tick = 0;
        return st;
    }
}

int32_t ps_emu_deliver(ps_emu_robot *r, const uint8_t *payload, uint32_t len, float range, float bearing,
                       float x, float y, float age, float heading) {
    uint8_t *p = r->periph, *e;
    const uint32_t tail = rd32(p + PS_R_RX_TAIL);
    if (r->rx_written - tail >= PS_RX_SLOTS) {
        wr32(p + PS_R_RX_OVERRUN, rd32(p + PS_R_RX_OVERRUN) + 1u);
        return 0;
    }
    e = p + PS_R_RX_RING + (r->rx_written % PS_RX_SLOTS) * PS_RADIO_ENTRY;
    wr32(e + PS_RX_LEN, len);
    wr32(e + PS_RX_TICK, r->tick + 1u);
    wrf(e + PS_RX_RANGE, range);
    wrf(e + PS_RX_BEARING, bearing);
    wrf(e + PS_RX_X, x);
    wrf(e + PS_RX_Y, y);
    wrf(e + PS_RX_AGE, age);
    wrf(e + PS_RX_HEADING, heading);
    memcpy(e + PS_RADIO_PAYLOAD, payload, len < PS_RADIO_MAX ? len : PS_RADIO_MAX);  /* longer: cut, len says so */
    wr32(p + PS_R_RX_HEAD, ++r->rx_written);
    return 1;
}

void ps_emu_sense(ps_emu_robot *r, float light, float button, float bump, float x, float y) {
    uint8_t *p = r->periph;
    wrf(p + PS_R_SENSE_LIGHT, light);
    wr32(p + PS_R_SENSE_BUTTON, button != 0.0f);
    wr32(p + PS_R_SENSE_BUMP, bump != 0.0f);
    wrf(p + PS_R_TRACK_X, x);
    wrf(p + PS_R_TRACK_Y, y);
}

int32_t ps_emu_round(ps_emu_robot *r, uint32_t stamp_us) {
    const ps_emu_image *img = r->image;
    int32_t st;
    const uint64_t before = r->instructions;
    if (!r->booted) return r->halted ? (int32_t)r->halted : -1;
    wr32(r->periph + PS_R_TICK_STAMP_US, stamp_us);
    wr32(r->periph + PS_R_TICK_COUNT, ++r->tick);
    st = run(r, img->woke | 1u, img->sleep);  /* it slept at fw_sleep: it wakes just after */
    r->round_instructions = r->instructions - before;
    if (r->round_instructions > r->most_instructions) {
        r->most_instructions = r->round_instructions;
        r->most_tick = r->tick;
    }
    return st;
}

const uint8_t *ps_emu_take_sent(ps_emu_robot *r, uint32_t *len) {
    uint8_t *p = r->periph, *e;
    uint32_t n;
    if (r->tx_read == rd32(p + PS_R_TX_HEAD)) return NULL;
    e = p + PS_R_TX_RING + (r->tx_read % PS_TX_SLOTS) * PS_RADIO_ENTRY;
    n = rd32(e);
    *len = n < PS_RADIO_MAX ? n : PS_RADIO_MAX;
    wr32(p + PS_R_TX_TAIL, ++r->tx_read);
    return e + PS_RADIO_PAYLOAD;
}

/* the seam */

static const fw_stats *stats_of(const ps_emu_swarm *s, const ps_emu_robot *r) {
    return (const fw_stats *)(const void *)(r->ram + s->stats_offset);
}

/* What a firmware that stopped says, as a status: why it did not load, that it does not fit. */
static ps_status halt_status(const ps_emu_swarm *s, const ps_emu_robot *r, int32_t st) {
    if (st == PS_HALT_LOAD) return (ps_status)stats_of(s, r)->load_status;
    if (st == PS_HALT_BOARD) return PS_ERR_MAGIC;
    return PS_ERR_MEMORY;  /* PS_HALT_MEMORY, or a core that stopped elsewhere */
}

static ps_status emu_reset(void *host, uint32_t i, uint32_t seed) {
    ps_emu_swarm *s = host;
    ps_emu_robot *r = &s->robots[i];
    const int32_t st = ps_emu_boot(r, i, seed, s->period_us, s->comm_range, s->budget);
    return st ? halt_status(s, r, st) : PS_OK;
}

static ps_status emu_round(void *host, ps_round_io *io) {
    ps_emu_swarm *s = host;
    ps_emu_robot *r = &s->robots[io->robot];
    const fw_stats *fs = stats_of(s, r);
    const uint8_t *p = r->periph, *pkt;
    uint32_t k, len, ow;
    int32_t st;
    for (k = 0; k < io->heard; k++)
        (void)ps_emu_deliver(r, io->packets + (size_t)k * io->packet_len, io->packet_len, io->range[k],
                             atan2f(io->vec_y[k], io->vec_x[k]), io->vec_x[k], io->vec_y[k], io->lag[k],
                             io->heading[k]);
    ps_emu_sense(r, io->light, io->button, io->bump, io->x, io->y);
    wr32(r->periph + PS_R_SYS_BUDGET, io->budget);
    if ((st = ps_emu_round(r, io->clock_us))) return halt_status(s, r, st);
    while ((pkt = ps_emu_take_sent(r, &len))) ps_world_transmit(io->radio, pkt, len);
    memcpy(io->velocity, p + PS_R_MOTOR_VX, 2 * sizeof(float));
    memcpy(io->rgb, p + PS_R_LED_R, 3 * sizeof(float));
    /* the VM's output, where the firmware says it is (inside RAM: it is the VM's own) */
    ow = fs->out_width < io->out_width ? fs->out_width : io->out_width;
    if (fs->output >= r->image->ram_base && fs->output - r->image->ram_base + 4u * (uint64_t)ow <= r->image->ram_size)
        memcpy(io->outputs, r->ram + (fs->output - r->image->ram_base), 4u * ow);
    *io->pc = fs->round_pc;
    *io->drops = fs->proc_drops;
    return (ps_status)fs->round_status;
}

const ps_machine_ops *ps_emu_machines(void) {
    static const ps_machine_ops ops = {emu_round, emu_reset};
    return &ops;
}
