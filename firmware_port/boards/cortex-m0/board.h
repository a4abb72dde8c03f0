/* board.h (cortex-m0): a SwarmBot-compatible board on an ARMv6-M Cortex-M0, no FPU.
 *
 * Memory map (board.ld): flash 32 KB at 0x00000000, RAM 8 KB at 0x20000000, the same
 * peripheral block (regs.h) at 0x40000000 (the Cortex-M peripheral region).
 */
#ifndef PS_FW_BOARD_H
#define PS_FW_BOARD_H

#define PS_BOARD_NAME "cortex-m0"
#define PS_BOARD_CPU_HZ 40000000u
#define PS_PERIPH_BASE 0x40000000

#endif
