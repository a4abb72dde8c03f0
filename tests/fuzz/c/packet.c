/* packet.c: libFuzzer harness for the radio packet decoder, vm/packet.c (docs/reliability.md
 * "Fuzzing").
 *
 * Input: byte 0 the program's export count (mod PS_FUZZ_MAX_EXPORT + 1), byte 1 fix-up flags,
 * then the packet. The decoder reads only a program's hash and export count, so the program
 * is those two fields (as firmware_port/emulated.py's encode_packet does). The flags make
 * packets that get past the cheap checks, which random bytes seldom do: bit 0 writes the
 * program's hash into the packet, bit 1 its export count, bit 2 reseals the CRC.
 *
 * What must hold: a packet the decoder accepts has exactly the program's size and encodes
 * back to the same bytes; the same bytes one shorter or one longer are refused; and the
 * packet's exports, encoded afresh under another sender and sequence, decode to the same bits.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "../../../vm/ps_vm.h"
#include "fuzz_common.h"

#define PS_FUZZ_MAX_EXPORT 40u
#define PS_FUZZ_HASH 0x5EEDC0DEu

static uint32_t rd32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ps_program prog;
    uint8_t *pkt, *again;
    float exports[PS_FUZZ_MAX_EXPORT + 1], back[PS_FUZZ_MAX_EXPORT + 1];
    uint32_t sender = 0, sender2 = 0, psize;
    uint16_t seq = 0, seq2 = 0;
    size_t n;
    ps_status st;

    if (size < 2 || size > 4096) return 0;
    memset(&prog, 0, sizeof prog);
    prog.hash = PS_FUZZ_HASH;
    prog.nexport = data[0] % (PS_FUZZ_MAX_EXPORT + 1u);
    psize = ps_packet_size(&prog);
    n = size - 2;
    /* exactly the packet's bytes, with one spare for the "one longer" check */
    pkt = fuzz_alloc(n + 1);
    memcpy(pkt, data + 2, n);
    pkt[n] = 0xA5u;
    if ((data[1] & 1u) && n >= 5) {
        pkt[1] = (uint8_t)PS_FUZZ_HASH;
        pkt[2] = (uint8_t)(PS_FUZZ_HASH >> 8);
        pkt[3] = (uint8_t)(PS_FUZZ_HASH >> 16);
        pkt[4] = (uint8_t)(PS_FUZZ_HASH >> 24);
    }
    if ((data[1] & 2u) && n >= 13) {
        pkt[11] = (uint8_t)prog.nexport;
        pkt[12] = (uint8_t)(prog.nexport >> 8);
    }
    if ((data[1] & 4u) && n >= 2) {
        uint16_t c = fuzz_crc16(pkt, n - 2);
        pkt[n - 2] = (uint8_t)c;
        pkt[n - 1] = (uint8_t)(c >> 8);
    }

    st = ps_packet_decode(&prog, pkt, (uint32_t)n, &sender, &seq, exports);
    FUZZ_CHECK(st == PS_OK || st == PS_ERR_PACKET);
    if (st == PS_OK) {
        FUZZ_CHECK(n == psize);
        FUZZ_CHECK(ps_packet_decode(&prog, pkt, (uint32_t)n - 1u, NULL, NULL, back) == PS_ERR_PACKET);
        FUZZ_CHECK(ps_packet_decode(&prog, pkt, (uint32_t)n + 1u, NULL, NULL, back) == PS_ERR_PACKET);
        FUZZ_CHECK(ps_packet_decode(&prog, pkt, (uint32_t)n, NULL, NULL, NULL) == PS_OK);
        again = fuzz_alloc(psize);
        FUZZ_CHECK(ps_packet_encode(&prog, sender, seq, exports, again, psize - 1u) == 0);
        FUZZ_CHECK(ps_packet_encode(&prog, sender, seq, exports, again, psize) == psize);
        FUZZ_CHECK(memcmp(again, pkt, psize) == 0);
        FUZZ_CHECK(ps_packet_encode(&prog, ~sender, (uint16_t)(seq + 1u), exports, again, psize) == psize);
        FUZZ_CHECK(ps_packet_decode(&prog, again, psize, &sender2, &seq2, back) == PS_OK);
        FUZZ_CHECK(sender2 == ~sender && seq2 == (uint16_t)(seq + 1u));
        FUZZ_CHECK(memcmp(back, exports, prog.nexport * sizeof(float)) == 0);
        free(again);
    } else {
        /* a refused packet breaks one of the rules (checked here as ps_vm.h states them) */
        FUZZ_CHECK(n != psize || pkt[0] != 0xA5u || rd32(pkt + 1) != prog.hash
                   || pkt[11] != (uint8_t)prog.nexport || pkt[12] != (uint8_t)(prog.nexport >> 8)
                   || fuzz_crc16(pkt, n - 2) != (uint16_t)(pkt[n - 2] | (pkt[n - 1] << 8)));
    }
    free(pkt);
    return 0;
}
