/* sections.ld: the sections every target lays out the same way; board.ld gives MEMORY and
 * __stack_size and includes this. Flash holds the vectors, code, constants, the initial .data
 * and the linked-in program (.program, from program.S); RAM holds .data, .bss, the arena
 * (the VM's robot state, scratch and the neighbour table, carved at boot by main.c: no
 * malloc) and the stack at the top.
 */
ENTRY(ps_reset)

SECTIONS
{
    .text : {
        KEEP(*(.vectors))
        *(.text .text.*)
        *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
        . = ALIGN(4);
    } > FLASH
    .rodata : {
        *(.rodata .rodata.*)
        . = ALIGN(4);
    } > FLASH
    .ARM.exidx : { *(.ARM.exidx*) } > FLASH
    .program : {
        __program_start = .;
        KEEP(*(.program))
        __program_end = .;
        . = ALIGN(4);
    } > FLASH
    .data : {
        . = ALIGN(8);
        __data_start = .;
        *(.data .data.*)
        . = ALIGN(8);
        __data_end = .;
    } > RAM AT > FLASH
    __data_load = LOADADDR(.data);
    .bss (NOLOAD) : {
        . = ALIGN(8);
        __bss_start = .;
        *(.bss .bss.* COMMON)
        . = ALIGN(8);
        __bss_end = .;
    } > RAM
    __arena_start = __bss_end;
    __stack_top = ORIGIN(RAM) + LENGTH(RAM);
    __stack_limit = __stack_top - __stack_size;
    __arena_end = __stack_limit;
    ASSERT(__arena_start <= __arena_end, "RAM overflowed: .data, .bss and the stack do not fit")
    /DISCARD/ : { *(.comment) *(.ARM.attributes.discard) }
}
