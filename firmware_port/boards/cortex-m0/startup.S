/* startup.S (cortex-m0): the ARMv6-M vector table and reset. The core loads the stack pointer
 * and the reset address from the table; reset copies .data, clears .bss, paints the stack so
 * its high-water mark can be measured, and calls main. Every fault halts.
 */
#include "board.h"
#include "regs.h"

    .syntax unified
    .cpu cortex-m0
    .thumb
    .section .vectors, "a"
    .word __stack_top
    .word ps_reset
    .word ps_fault          /* NMI */
    .word ps_fault          /* HardFault */

    .text
    .thumb_func
    .global ps_reset
ps_reset:
    ldr r0, =__data_load
    ldr r1, =__data_start
    ldr r2, =__data_end
1:  cmp r1, r2
    bhs 2f
    ldr r3, [r0]
    str r3, [r1]
    adds r0, r0, #4
    adds r1, r1, #4
    b 1b
2:  ldr r1, =__bss_start
    ldr r2, =__bss_end
    movs r3, #0
3:  cmp r1, r2
    bhs 4f
    str r3, [r1]
    adds r1, r1, #4
    b 3b
4:  ldr r1, =__stack_limit
    mov r2, sp
    ldr r3, =0x5AC5AC5A
5:  cmp r1, r2
    bhs 6f
    str r3, [r1]
    adds r1, r1, #4
    b 5b
6:  bl main
    .thumb_func
ps_fault:
    ldr r0, =(PS_PERIPH_BASE + PS_R_SYS_HALT)
    movs r1, #4
    str r1, [r0]
    b ps_fault
    .ltorg
