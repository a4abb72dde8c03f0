/* board.ld (cortex-m0): flash 32 KB at 0, RAM 8 KB at 0x20000000 (board.h). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 32K
    RAM (rwx)  : ORIGIN = 0x20000000, LENGTH = 8K
}
__stack_size = 768;
INCLUDE sections.ld
