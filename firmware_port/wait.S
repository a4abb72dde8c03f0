/* wait.S: fw_wait_tick, the firmware's only idle loop, in Thumb code shared by every target.
 *
 *   uint32_t fw_wait_tick(uint32_t last);   returns TICK_COUNT once it differs from last
 *
 * It writes SYS_SLEEP (the core sleeps until the tick) and reads TICK_COUNT again. The label
 * fw_woke is where the core resumes. The emulator (firmware_port/emulator/) stops a robot at
 * its SYS_SLEEP store (fw_sleep), sets the tick's registers and resumes it at fw_woke.
 */
#include "board.h"
#include "regs.h"

    .syntax unified
    .thumb
    .text
    .global fw_wait_tick
    .global fw_sleep
    .global fw_woke
    .type fw_wait_tick, %function
    .thumb_func
fw_wait_tick:
    ldr r2, =(PS_PERIPH_BASE + PS_R_SYS_SLEEP)
    movs r1, #1
fw_sleep:
    str r1, [r2]
fw_woke:
    ldr r3, =(PS_PERIPH_BASE + PS_R_TICK_COUNT)
    ldr r1, [r3]
    cmp r1, r0
    beq fw_wait_tick
    movs r0, r1
    bx lr
    .size fw_wait_tick, . - fw_wait_tick
    .ltorg
