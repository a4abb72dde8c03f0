/* board.h (swarmbot): the iRobot SwarmBot: ARM7TDMI (ARMv4T, Thumb code), 40 MHz, no FPU.
 *
 * Memory map (board.ld): flash 64 KB at 0x00000000, RAM 16 KB at 0x40000000, the peripheral
 * block (regs.h) at 0xE0000000. The paper gives the core and clock; the memory sizes are this
 * port's choice of a part in that class.
 */
#ifndef PS_FW_BOARD_H
#define PS_FW_BOARD_H

#define PS_BOARD_NAME "swarmbot"
#define PS_BOARD_CPU_HZ 40000000u
/* PS_BOARD_VM_CYCLES: the most cycles one VM instruction takes on this core, with a margin. The
 * costliest measured is a runaway recursion of pow (the dearest maths in soft-float): 544 cycles
 * an instruction in benchmarks/firmware_cycles.py's ARM7TDMI model (docs/firmware.md). A round's
 * default budget is the round's cycles over it (main.c's round_budget): a program that runs
 * away stops inside its round. */
#define PS_BOARD_VM_CYCLES 600u
#define PS_PERIPH_BASE 0xE0000000

#endif
