/* main.c: the SwarmBot firmware. Boot loads and verifies the linked-in program, lays the
 * robot out in the RAM arena between .bss and the stack (no malloc), then runs one VM round
 * per timer tick: drain the receive ring into the neighbour table, run the round (with the
 * budget the host commissioned, or the one that fits the board's round), send.
 * Failures are told on the debug UART and counted in ps_fw_stats.
 */
#include "fw.h"

#define ALIGN8(n) (((n) + 7u) & ~7u)

extern const uint8_t ps_fw_program[], ps_fw_program_end[];
extern uint8_t __arena_start[], __arena_end[];

fw_stats ps_fw_stats;

static ps_program prog;
static fw_nbrs nbrs;

static void halt(uint32_t code)
{
    ps_fw_stats.halt = code;
    for (;;) PS_REG(PS_R_SYS_HALT) = code;
}

/* The budget of a round the host set none for (SYS_BUDGET 0): the VM instructions one tick's
 * cycles pay for at PS_BOARD_VM_CYCLES each (board.h), floor(period_us * MHz / cycles) in 32 bits,
 * so a program that runs away stops inside its round. 100 ms at 40 MHz: 6,666 on the SwarmBot. */
static uint32_t round_budget(void)
{
    const uint32_t us = PS_REG(PS_R_TICK_PERIOD_US), mhz = PS_BOARD_CPU_HZ / 1000000u;
    const uint32_t n = us / PS_BOARD_VM_CYCLES * mhz + us % PS_BOARD_VM_CYCLES * mhz / PS_BOARD_VM_CYCLES;
    return n ? n : 1u;
}

/* "program needs <need> <what>, the board has <have>", then halt: it does not fit */
static void too_big(uint32_t need, const char *what, uint32_t have)
{
    fw_puts("program needs ");
    fw_putu(need);
    fw_puts(what);
    fw_putu(have);
    fw_puts("\n");
    halt(PS_HALT_MEMORY);
}

int main(void)
{
    ps_error err;
    ps_vm *vm;
    ps_scratch *scratch;
    uint8_t *at = __arena_start;
    uint32_t arena = (uint32_t)(__arena_end - __arena_start), need, tick = 0, budget;
    uint32_t len = (uint32_t)(ps_fw_program_end - ps_fw_program);
    ps_status st;

    ps_fw_stats.magic = FW_STATS_MAGIC;
    ps_fw_stats.nbr_capacity = FW_NBR_CAP;
    ps_fw_stats.ram_arena = arena;
    fw_puts("protoswarm " PS_BOARD_NAME "\n");
    if (PS_REG(PS_R_SYS_MAGIC) != PS_SYS_MAGIC_VALUE) halt(PS_HALT_BOARD);

    st = ps_program_load(&prog, ps_fw_program, len, &err);
    ps_fw_stats.load_status = (uint32_t)st;
    if (st != PS_OK) {
        ps_fw_stats.load_offset = err.offset;
        fw_puts("program refused: ");
        fw_puts(err.message);
        fw_puts(" at byte ");
        fw_putu(err.offset);
        fw_puts("\n");
        halt(PS_HALT_LOAD);
    }

    if (ps_packet_size(&prog) > PS_RADIO_MAX)
        too_big(ps_packet_size(&prog), " byte packets, the radio has ", PS_RADIO_MAX);
    ps_fw_stats.ram_vm = ALIGN8(ps_vm_size(&prog));
    ps_fw_stats.ram_scratch = ALIGN8(ps_scratch_size(&prog, FW_NBR_CAP));
    ps_fw_stats.ram_table = fw_nbrs_size(&prog, FW_NBR_CAP);
    need = ps_fw_stats.ram_vm + ps_fw_stats.ram_scratch + ps_fw_stats.ram_table;
    if (ps_fw_stats.ram_vm == 0u || ps_fw_stats.ram_scratch == 0u || need > arena)
        too_big(need, " bytes of RAM, the arena has ", arena);
    vm = ps_vm_init(at, ps_fw_stats.ram_vm, &prog, PS_REG(PS_R_SYS_ROBOT_ID), PS_REG(PS_R_SYS_SEED));
    at += ps_fw_stats.ram_vm;
    scratch = ps_scratch_init(at, ps_fw_stats.ram_scratch, &prog, FW_NBR_CAP);
    at += ps_fw_stats.ram_scratch;
    fw_nbrs_init(&nbrs, at, &prog, FW_NBR_CAP, PS_REG(PS_R_SYS_ROBOT_ID));
    if (!vm || !scratch) halt(PS_HALT_MEMORY);
    ps_fw_stats.output = (uint32_t)(uintptr_t)ps_vm_output(vm);
    ps_fw_stats.out_width = prog.out_width;
    fw_puts("ready\n");

    for (;;) {
        tick = fw_wait_tick(tick);
        fw_radio_receive(&nbrs, tick);
        budget = PS_REG(PS_R_SYS_BUDGET);
        ps_fw_stats.round_budget = budget = budget ? budget : round_budget();
        st = ps_vm_round(vm, scratch, &fw_hal, &nbrs, budget);
        ps_fw_stats.round_status = (uint32_t)ps_vm_status(vm, &ps_fw_stats.round_pc);
        ps_fw_stats.proc_drops = ps_vm_drops(vm);
        ps_fw_stats.rounds++;
        (void)st;
    }
}
