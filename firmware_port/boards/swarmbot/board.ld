/* board.ld (swarmbot): flash 64 KB at 0, RAM 16 KB at 0x40000000 (board.h). */
MEMORY
{
    FLASH (rx) : ORIGIN = 0x00000000, LENGTH = 64K
    RAM (rwx)  : ORIGIN = 0x40000000, LENGTH = 16K
}
__stack_size = 768;
INCLUDE sections.ld
