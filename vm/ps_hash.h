/* ps_hash.h: lowbias32, the one 32-bit integer hash of the project: the VM's random generator
 * (docs/bytecode.md, RND) and every random decision of the simulated world (sim/engine/) mix with
 * it, so a seed means the same on every backend. */
#ifndef PS_HASH_H
#define PS_HASH_H

#include <stdint.h>

static inline uint32_t ps_hash32(uint32_t x)
{
    x ^= x >> 16;
    x *= 0x7FEB352Du;
    x ^= x >> 15;
    x *= 0x846CA68Bu;
    x ^= x >> 16;
    return x;
}

#endif
