/* board.h (cortex-m0): a SwarmBot-compatible board on an ARMv6-M Cortex-M0, no FPU.
 *
 * Memory map (board.ld): flash 32 KB at 0x00000000, RAM 8 KB at 0x20000000, the same
 * peripheral block (regs.h) at 0x40000000 (the Cortex-M peripheral region).
 */
#ifndef PS_FW_BOARD_H
#define PS_FW_BOARD_H

#define PS_BOARD_NAME "cortex-m0"
#define PS_BOARD_CPU_HZ 40000000u
/* PS_BOARD_VM_CYCLES: the most cycles one VM instruction takes on this core, with a margin. The
 * costliest measured is a runaway recursion of tan (pow: 699), the dearest maths in ARMv6-M's
 * soft-float: 722 emulated instructions an instruction, counted at 1.6 cycles each (the ARM7TDMI
 * model's mix; the M0's loads take 2 cycles, not 3) (docs/firmware.md). A round's default budget
 * is the round's cycles over it (main.c's round_budget): a program that runs away stops inside
 * its round. */
#define PS_BOARD_VM_CYCLES 1200u
#define PS_PERIPH_BASE 0x40000000

#endif
