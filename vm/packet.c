/* packet.c: radio packets, one robot's export per round (ps_vm.h, docs/bytecode.md):
 *   0 u8 0xA5   1 u32 hash   5 u32 sender   9 u16 seq   11 u16 n   13 n x f32   crc16
 * all little-endian, sealed by CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection)
 * of everything before it. Decoding refuses anything that is not exactly right.
 */
#include <string.h>

#include "ps_internal.h"

#define PS_PACKET_MARKER 0xA5u

/* Four bits at a time from a 16-entry table: 32 bytes of flash, and half the work of a robot's
 * round was the bitwise loop's. */
static uint16_t crc16(const uint8_t *p, uint32_t n)
{
    static const uint16_t nibble[16] = {
        0x0000u, 0x1021u, 0x2042u, 0x3063u, 0x4084u, 0x50A5u, 0x60C6u, 0x70E7u,
        0x8108u, 0x9129u, 0xA14Au, 0xB16Bu, 0xC18Cu, 0xD1ADu, 0xE1CEu, 0xF1EFu,
    };
    uint32_t crc = 0xFFFFu, i;
    for (i = 0; i < n; i++) {
        crc = ((crc << 4) & 0xFFFFu) ^ nibble[(crc >> 12) ^ (p[i] >> 4)];
        crc = ((crc << 4) & 0xFFFFu) ^ nibble[(crc >> 12) ^ (p[i] & 0x0Fu)];
    }
    return (uint16_t)crc;
}

static void wr16(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v & 0xFFu);
    p[1] = (uint8_t)((v >> 8) & 0xFFu);
}

static void wr32(uint8_t *p, uint32_t v)
{
    wr16(p, v & 0xFFFFu);
    wr16(p + 2, v >> 16);
}

uint32_t ps_packet_size(const ps_program *prog)
{
    return PS_PACKET_OVERHEAD + 4u * prog->nexport;
}

uint32_t ps_packet_encode(const ps_program *prog, uint32_t sender, uint16_t seq,
                          const float *exports, uint8_t *out, uint32_t cap)
{
    uint32_t size = ps_packet_size(prog), i;
    if (!out || cap < size || (prog->nexport && !exports)) return 0;
    out[0] = PS_PACKET_MARKER;
    wr32(out + 1, prog->hash);
    wr32(out + 5, sender);
    wr16(out + 9, seq);
    wr16(out + 11, prog->nexport);
    for (i = 0; i < prog->nexport; i++) {
        uint32_t bits;
        memcpy(&bits, &exports[i], 4);
        wr32(out + 13 + 4 * i, bits);
    }
    wr16(out + size - 2, crc16(out, size - 2));
    return size;
}

ps_status ps_packet_decode(const ps_program *prog, const uint8_t *packet, uint32_t len,
                           uint32_t *sender, uint16_t *seq, float *exports_out)
{
    uint32_t size = ps_packet_size(prog), i;
    if (!packet || len != size) return PS_ERR_PACKET;
    if (packet[0] != PS_PACKET_MARKER) return PS_ERR_PACKET;
    if (ps_rd32(packet + 1) != prog->hash) return PS_ERR_PACKET;
    if (ps_rd16(packet + 11) != prog->nexport) return PS_ERR_PACKET;
    if (ps_rd16(packet + size - 2) != crc16(packet, size - 2)) return PS_ERR_PACKET;
    if (sender) *sender = ps_rd32(packet + 5);
    if (seq) *seq = (uint16_t)ps_rd16(packet + 9);
    if (exports_out) {
        for (i = 0; i < prog->nexport; i++) {
            uint32_t bits = ps_rd32(packet + 13 + 4 * i);
            memcpy(&exports_out[i], &bits, 4);
        }
    }
    return PS_OK;
}
