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
#define PS_PERIPH_BASE 0xE0000000

#endif
