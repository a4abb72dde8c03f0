/* fw_radio.c: libFuzzer harness for the SwarmBot firmware's packet path, firmware_port/radio.c
 * built for the host (board.h here puts the peripheral block in an array), fed through its
 * receive ring as the radio co-processor feeds it (regs.h). docs/reliability.md "Fuzzing".
 *
 * Input: byte 0 the program's export count (mod 23: a packet fits PS_RADIO_MAX), byte 1 the
 * robot's own id, byte 2 the table's capacity (1 + b mod FW_NBR_CAP); then ticks, each a count
 * of entries (mod 33) and the entries: a length byte, a flags byte and that many payload bytes
 * (a length above PS_RADIO_MAX is the co-processor misbehaving; only PS_RADIO_MAX are stored).
 * Flags, so that packets get past the decoder's checks: bit 0 writes the program's hash,
 * bit 1 its export count, bit 2 reseals the CRC (after the others), bit 3 makes the sender the
 * robot itself, bits 4-7 (when not 0) a small sender id, so that senders collide.
 *
 * What must hold after each tick, against a model written here from radio.c's comment: the
 * table is the lowest `cap` distinct ids of the packets the decoder accepted this tick, other
 * than the robot's own, in increasing id, each with its latest packet's exports and its
 * entry's measurements; the ring is consumed; refused packets are counted as corrupt or
 * foreign. The ring's counters start near 2^32, so they wrap.
 */
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "../../../firmware_port/fw.h"
#include "fuzz_common.h"

#define MAX_ENTRIES 32u
#define FUZZ_HASH 0xC0FFEE11u

uint64_t fuzz_periph_words[PS_PERIPH_SIZE / 8];   /* word-aligned, as the board's block */
#define fuzz_periph ((uint8_t *)fuzz_periph_words)
fw_stats ps_fw_stats;

static void wr32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static void wrf(uint8_t *p, float f)
{
    uint32_t v;
    memcpy(&v, &f, 4);
    wr32(p, v);
}

/* one accepted packet, as the model keeps it */
typedef struct heard {
    uint32_t sender;
    float range, x, y, age, heading;
    float exports[22];
} heard;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    ps_program prog;
    fw_nbrs t;
    ps_nbr_table table;
    void *mem;
    size_t pos = 3;
    uint32_t cap, self, tick = 0, head = 0xFFFFFFF0u, serial = 0;

    if (size < 3 || size > 1u << 16) return 0;
    memset(&prog, 0, sizeof prog);
    prog.hash = FUZZ_HASH;
    prog.nexport = data[0] % 23u;
    FUZZ_CHECK(ps_packet_size(&prog) <= PS_RADIO_MAX);
    self = data[1];
    cap = 1u + data[2] % FW_NBR_CAP;
    memset(fuzz_periph, 0, PS_PERIPH_SIZE);
    memset(&ps_fw_stats, 0, sizeof ps_fw_stats);
    PS_REG(PS_R_RX_HEAD) = PS_REG(PS_R_RX_TAIL) = head;
    mem = fuzz_alloc(fw_nbrs_size(&prog, cap));
    fw_nbrs_init(&t, mem, &prog, cap, self);

    while (pos < size) {
        heard model[MAX_ENTRIES];
        uint32_t nmodel = 0, count = data[pos++] % (MAX_ENTRIES + 1u), refused = 0, k, j;
        uint32_t before = ps_fw_stats.rx_corrupt + ps_fw_stats.rx_foreign;
        for (k = 0; k < count && pos + 2 <= size; k++) {
            uint8_t *e = fuzz_periph + PS_R_RX_RING + (head % PS_RX_SLOTS) * PS_RADIO_ENTRY, *pkt;
            uint32_t len = data[pos], flags = data[pos + 1], stored, sender;
            float decoded[22];
            pos += 2;
            stored = len < PS_RADIO_MAX ? len : PS_RADIO_MAX;
            if (stored > size - pos) stored = len = (uint32_t)(size - pos);
            pkt = e + PS_RADIO_PAYLOAD;
            memset(pkt, 0, PS_RADIO_MAX);
            memcpy(pkt, data + pos, stored);
            pos += stored;
            if ((flags & 1u) && stored >= 5) wr32(pkt + 1, FUZZ_HASH);
            if ((flags & 2u) && stored >= 13) {
                pkt[11] = (uint8_t)prog.nexport;
                pkt[12] = 0;
            }
            if ((flags & 8u) && stored >= 9) wr32(pkt + 5, self);
            else if ((flags >> 4) && stored >= 9) wr32(pkt + 5, flags >> 4);
            if ((flags & 4u) && stored >= 2) {
                uint16_t c = fuzz_crc16(pkt, stored - 2);
                pkt[stored - 2] = (uint8_t)c;
                pkt[stored - 1] = (uint8_t)(c >> 8);
            }
            wr32(e + PS_RX_LEN, len);
            wr32(e + PS_RX_TICK, tick);
            serial++;
            wrf(e + PS_RX_RANGE, 0.5f + (float)serial);
            wrf(e + PS_RX_BEARING, 0.25f * (float)serial);
            wrf(e + PS_RX_X, 1.0f + (float)serial);
            wrf(e + PS_RX_Y, -1.0f - (float)serial);
            wrf(e + PS_RX_AGE, 0.01f * (float)serial);
            wrf(e + PS_RX_HEADING, -0.5f * (float)serial);
            head++;
            /* the model: what radio.c's comment promises */
            if (len > PS_RADIO_MAX || ps_packet_decode(&prog, pkt, len, &sender, NULL, decoded) != PS_OK) {
                refused++;
                continue;
            }
            if (sender == self) continue;
            for (j = 0; j < nmodel && model[j].sender != sender; j++) {}
            if (j == nmodel) nmodel++;
            model[j].sender = sender;
            model[j].range = 0.5f + (float)serial;
            model[j].x = 1.0f + (float)serial;
            model[j].y = -1.0f - (float)serial;
            model[j].age = 0.01f * (float)serial;
            model[j].heading = -0.5f * (float)serial;
            memcpy(model[j].exports, decoded, 4u * prog.nexport);
        }
        PS_REG(PS_R_RX_HEAD) = head;
        fw_radio_receive(&t, tick);
        FUZZ_CHECK(PS_REG(PS_R_RX_TAIL) == head);
        FUZZ_CHECK(ps_fw_stats.rx_corrupt + ps_fw_stats.rx_foreign - before == refused);

        /* the model's table: its lowest cap ids, ascending */
        for (k = 1; k < nmodel; k++) {
            heard h = model[k];
            for (j = k; j > 0 && model[j - 1].sender > h.sender; j--) model[j] = model[j - 1];
            model[j] = h;
        }
        if (nmodel > cap) nmodel = cap;
        fw_nbrs_table(&t, &table);
        FUZZ_CHECK(table.count == nmodel && t.count == nmodel);
        for (k = 0; k < nmodel; k++) {
            FUZZ_CHECK(t.id[k] == model[k].sender && t.tick[k] == tick);
            FUZZ_CHECK(table.range[k] == model[k].range && table.vec_x[k] == model[k].x);
            FUZZ_CHECK(table.vec_y[k] == model[k].y && table.lag[k] == model[k].age);
            FUZZ_CHECK(table.heading[k] == model[k].heading);
            FUZZ_CHECK(memcmp(table.exports[k], model[k].exports, 4u * prog.nexport) == 0);
        }
        tick++;
    }
    free(mem);
    return 0;
}
