/* board.h (the fuzz harness fw_radio.c): firmware_port/radio.c built for the host, its
 * peripheral block an ordinary array the harness fills as the radio co-processor would.
 */
#ifndef PS_FW_BOARD_H
#define PS_FW_BOARD_H

#include <stdint.h>

#define PS_BOARD_NAME "fuzz"
#define PS_BOARD_CPU_HZ 40000000u
extern uint64_t fuzz_periph_words[];
#define PS_PERIPH_BASE ((uintptr_t)fuzz_periph_words)

#endif
