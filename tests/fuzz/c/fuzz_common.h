/* fuzz_common.h: what the libFuzzer harnesses share: a check that aborts (libFuzzer saves the
 * input as a crash), exact-size allocation (so an overrun of the memory the VM was given
 * trips AddressSanitizer), the program hash, and the packets' CRC. Header-only: each harness is one file.
 */
#ifndef PS_FUZZ_COMMON_H
#define PS_FUZZ_COMMON_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>

#define FUZZ_CHECK(cond)                                                                     \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            fprintf(stderr, "%s:%d: fuzz check failed: %s\n", __FILE__, __LINE__, #cond);    \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

static inline void *fuzz_alloc(size_t n)
{
    void *p = malloc(n ? n : 1);
    FUZZ_CHECK(p != NULL);
    return p;
}

static inline uint32_t fuzz_fnv1a(const uint8_t *p, size_t n)
{
    uint32_t h = 0x811C9DC5u;
    size_t i;
    for (i = 0; i < n; i++) h = (h ^ p[i]) * 0x01000193u;
    return h;
}

/* CRC-16/CCITT-FALSE bit by bit: an implementation apart from vm/packet.c's table, so the
 * harnesses check the decoder against a second reading of the rule */
static inline uint16_t fuzz_crc16(const uint8_t *p, size_t n)
{
    uint32_t crc = 0xFFFFu;
    size_t i;
    int bit;
    for (i = 0; i < n; i++) {
        crc ^= (uint32_t)p[i] << 8;
        for (bit = 0; bit < 8; bit++) crc = (crc & 0x8000u) ? ((crc << 1) ^ 0x1021u) & 0xFFFFu : (crc << 1) & 0xFFFFu;
    }
    return (uint16_t)crc;
}

#endif
