/* startup.S (swarmbot): the ARM7TDMI's reset. The core starts in ARM state at 0 with the
 * exception vectors; reset sets the stack (one stack: no interrupts are used, the firmware
 * sleeps on SYS_SLEEP between ticks), copies .data, clears .bss, paints the stack so its
 * high-water mark can be measured, and enters main in Thumb state. Any other exception halts.
 */
#include "board.h"
#include "regs.h"

    .syntax unified
    .arm
    .section .vectors, "ax"
    .global ps_reset
ps_vectors:
    b ps_reset              /* reset */
    b ps_fault              /* undefined instruction */
    b ps_fault              /* software interrupt */
    b ps_fault              /* prefetch abort */
    b ps_fault              /* data abort */
    nop                     /* reserved */
    b ps_fault              /* IRQ */
    b ps_fault              /* FIQ */

ps_reset:
    ldr sp, =__stack_top
    ldr r0, =__data_load
    ldr r1, =__data_start
    ldr r2, =__data_end
1:  cmp r1, r2
    ldrlo r3, [r0], #4
    strlo r3, [r1], #4
    blo 1b
    ldr r1, =__bss_start
    ldr r2, =__bss_end
    mov r3, #0
2:  cmp r1, r2
    strlo r3, [r1], #4
    blo 2b
    ldr r1, =__stack_limit
    ldr r2, =__stack_top
    ldr r3, =0x5AC5AC5A
3:  cmp r1, r2
    strlo r3, [r1], #4
    blo 3b
    ldr r0, =main
    mov lr, pc
    bx r0                   /* main is Thumb: ARMv4T interworks with bx */
ps_fault:
    ldr r0, =(PS_PERIPH_BASE + PS_R_SYS_HALT)
    mov r1, #4
    str r1, [r0]
    b ps_fault
    .ltorg
