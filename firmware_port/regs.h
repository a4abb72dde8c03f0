/* regs.h: the SwarmBot's memory-mapped register map, as the firmware sees it.
 *
 * One peripheral block at PS_PERIPH_BASE (board.h says where, per target). Every register is a
 * 32-bit word; "f32" registers hold IEEE-754 single floats (the sensor and motor co-processors
 * work in calibrated SI units), "u32" plain integers. README.md has the same map as a table.
 *
 *   offset  name              access  meaning
 *   0x000   SYS_MAGIC         r  u32  0x31425753 'SWB1': a SwarmBot register block is here
 *   0x004   SYS_ROBOT_ID      r  u32  this robot's id (set when the robot is commissioned)
 *   0x008   SYS_SEED          r  u32  the run seed for the VM's random generator
 *   0x00C   SYS_SLEEP         w  u32  write 1: sleep until the next timer tick
 *   0x010   SYS_HALT          w  u32  write a code: stop the processor (fatal error)
 *   0x014   SYS_BUDGET        r  u32  VM instructions a round may run (0: what fits the round)
 *   0x020   TICK_COUNT        r  u32  timer ticks since reset; one tick per round
 *   0x024   TICK_PERIOD_US    r  u32  microseconds per tick
 *   0x028   TICK_STAMP_US     r  u32  the microsecond clock latched at the latest tick (wraps)
 *   0x02C   TICK_PERIOD_S     r  f32  seconds per tick (TICK_PERIOD_US as a float)
 *   0x040   SENSE_LIGHT       r  f32  light level, 0 (dark) .. 1 (lit)
 *   0x044   SENSE_BUTTON      r  u32  bit 0: the button is pressed
 *   0x048   SENSE_BUMP        r  u32  bit 0: the bump skirt touches something
 *   0x04C   TRACK_X           r  f32  global x from the overhead tracker (lab only; 0 elsewhere)
 *   0x050   TRACK_Y           r  f32  global y
 *   0x060   MOTOR_VX          w  f32  velocity goal, m/s, robot frame (the motor controller
 *   0x064   MOTOR_VY          w  f32    turns it into wheel speeds)
 *   0x070   LED_R             w  f32  RGB LED intensities 0 .. 1
 *   0x074   LED_G             w  f32
 *   0x078   LED_B             w  f32
 *   0x080   RADIO_RANGE       r  f32  the IR radio's nominal range, metres
 *   0x084   RX_HEAD           r  u32  entries the receiver has written since reset
 *   0x088   RX_TAIL           rw u32  entries the firmware has consumed since reset
 *   0x08C   RX_OVERRUN        r  u32  entries lost because the ring was full
 *   0x090   TX_HEAD           rw u32  packets the firmware has queued since reset
 *   0x094   TX_TAIL           r  u32  packets the transmitter has sent since reset
 *   0x0A0   UART_DATA         w  u32  debug UART: write a byte to send it (115200 8N1)
 *   0x0A4   UART_STATUS       r  u32  bit 0: ready for a byte
 *   0x1000  TX ring           w       PS_TX_SLOTS entries of PS_RADIO_ENTRY bytes
 *   0x2000  RX ring           r       PS_RX_SLOTS entries of PS_RADIO_ENTRY bytes
 *   (the block is PS_PERIPH_SIZE bytes)
 *
 * Rings are indexed by count mod slots: the firmware writes TX entry TX_HEAD % PS_TX_SLOTS and
 * then increments TX_HEAD; it reads RX entry RX_TAIL % PS_RX_SLOTS while RX_TAIL != RX_HEAD.
 * A radio entry: u32 length (payload bytes), then for RX: u32 rx_tick (TICK_COUNT of the tick
 * it is reported for), f32 range (m), f32 bearing (rad, counter-clockwise from the robot's
 * heading), f32 x, f32 y (the same position in the robot's frame), f32 age (seconds since the
 * packet arrived, on the robot's clock), f32 heading (the sender's heading less the robot's,
 * rad in [-pi, pi)), then the payload from PS_RADIO_PAYLOAD. TX entries use
 * length and payload only.
 *
 * The radio and localisation co-processor keeps the newest packet it heard from each neighbour
 * and, at every tick, reports each neighbour it still hears (within its timeout) with the
 * neighbour's position and heading measured then: so a round's table is the entries of its own
 * tick.
 */
#ifndef PS_FW_REGS_H
#define PS_FW_REGS_H

/* PS_PERIPH_BASE comes from the board's board.h, included first. */
#ifndef __ASSEMBLER__
#include <stdint.h>

#define PS_REG(off) (*(volatile uint32_t *)(PS_PERIPH_BASE + (off)))
#define PS_REGF(off) (*(volatile float *)(PS_PERIPH_BASE + (off)))
#endif

#define PS_R_SYS_MAGIC 0x000
#define PS_R_SYS_ROBOT_ID 0x004
#define PS_R_SYS_SEED 0x008
#define PS_R_SYS_SLEEP 0x00C
#define PS_R_SYS_HALT 0x010
#define PS_R_SYS_BUDGET 0x014
#define PS_R_TICK_COUNT 0x020
#define PS_R_TICK_PERIOD_US 0x024
#define PS_R_TICK_STAMP_US 0x028
#define PS_R_TICK_PERIOD_S 0x02C
#define PS_R_SENSE_LIGHT 0x040
#define PS_R_SENSE_BUTTON 0x044
#define PS_R_SENSE_BUMP 0x048
#define PS_R_TRACK_X 0x04C
#define PS_R_TRACK_Y 0x050
#define PS_R_MOTOR_VX 0x060
#define PS_R_MOTOR_VY 0x064
#define PS_R_LED_R 0x070
#define PS_R_LED_G 0x074
#define PS_R_LED_B 0x078
#define PS_R_RADIO_RANGE 0x080
#define PS_R_RX_HEAD 0x084
#define PS_R_RX_TAIL 0x088
#define PS_R_RX_OVERRUN 0x08C
#define PS_R_TX_HEAD 0x090
#define PS_R_TX_TAIL 0x094
#define PS_R_UART_DATA 0x0A0
#define PS_R_UART_STATUS 0x0A4
#define PS_R_TX_RING 0x1000
#define PS_R_RX_RING 0x2000

#define PS_SYS_MAGIC_VALUE 0x31425753
#define PS_PERIPH_SIZE 0x10000  /* bytes of the register block, rings included */
#define PS_RADIO_ENTRY 136      /* bytes per ring entry */
#define PS_RADIO_PAYLOAD 32     /* payload offset inside an entry */
#define PS_RADIO_MAX (PS_RADIO_ENTRY - PS_RADIO_PAYLOAD)   /* 104 bytes: 22 exports */
#define PS_TX_SLOTS 4
#define PS_RX_SLOTS 256         /* entries the receiver reports in one tick, at most */

/* RX entry fields (byte offsets) */
#define PS_RX_LEN 0
#define PS_RX_TICK 4
#define PS_RX_RANGE 8
#define PS_RX_BEARING 12
#define PS_RX_X 16
#define PS_RX_Y 20
#define PS_RX_AGE 24
#define PS_RX_HEADING 28

/* halt codes */
#define PS_HALT_LOAD 1          /* the linked-in program failed to load or verify */
#define PS_HALT_MEMORY 2        /* it does not fit in RAM */
#define PS_HALT_BOARD 3         /* no SwarmBot register block */

#endif
