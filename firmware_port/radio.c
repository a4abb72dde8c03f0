/* radio.c: the neighbour table, kept from the infra-red receive ring.
 *
 * Each received entry is one packet (vm/packet.c) with the sender's range, position, relative
 * heading and the packet's age as the radio co-processor reports them at a tick (regs.h): a round's table is
 * the entries reported for its own tick. A packet that ps_packet_decode refuses (corrupt,
 * malformed, another program's) is counted and dropped. The table is kept in increasing id, so
 * the VM reads its arrays as they are: entries of earlier ticks leave at the start of a round;
 * an accepted packet replaces its sender's entry or inserts one, and when the table is full the
 * largest id leaves if the sender's is smaller: the table keeps the lowest ids, as the
 * simulator does.
 */
#include <string.h>
#include "fw.h"

#define RING(off) ((const uint8_t *)(uintptr_t)(PS_PERIPH_BASE + (off)))
#define ALIGN8(n) (((n) + 7u) & ~7u)

static uint32_t rd32(const uint8_t *p)
{
    uint32_t v;
    memcpy(&v, p, 4);         /* ring entries are word-aligned; the core is little-endian */
    return v;
}

static uint32_t rd32_bytes(const uint8_t *p)   /* unaligned */
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static float rdf(const uint8_t *p)
{
    float v;
    memcpy(&v, p, 4);
    return v;
}

uint32_t fw_nbrs_size(const ps_program *prog, uint32_t cap)
{
    uint32_t n = ALIGN8(4u * cap) * 7u;                /* id, tick, range, vx, vy, lag, heading */
    n += ALIGN8((uint32_t)sizeof(const float *) * cap);   /* the VM's export pointers */
    n += ALIGN8(4u * cap * prog->nexport);            /* exports */
    n += ALIGN8(4u * prog->nexport);                  /* a decoded packet */
    return n;
}

static void *carve(uint8_t **at, uint32_t bytes)
{
    void *p = *at;
    *at += ALIGN8(bytes);
    return p;
}

void fw_nbrs_init(fw_nbrs *t, void *mem, const ps_program *prog, uint32_t cap, uint32_t self)
{
    uint8_t *at = mem;
    uint32_t k;
    memset(mem, 0, fw_nbrs_size(prog, cap));
    t->prog = prog;
    t->cap = cap;
    t->count = 0;
    t->self = self;
    t->now = 0;
    t->seq = 0;
    t->id = carve(&at, 4u * cap);
    t->tick = carve(&at, 4u * cap);
    t->range = carve(&at, 4u * cap);
    t->vx = carve(&at, 4u * cap);
    t->vy = carve(&at, 4u * cap);
    t->lag = carve(&at, 4u * cap);
    t->heading = carve(&at, 4u * cap);
    t->exp_of = carve(&at, (uint32_t)sizeof(const float *) * cap);
    t->exports = carve(&at, 4u * cap * prog->nexport);
    t->decoded = carve(&at, 4u * prog->nexport);
    for (k = 0; k < cap; k++) t->exp_of[k] = t->exports + k * prog->nexport;
}

/* entry k := entry j (j > k or j < k, one at a time) */
static void move_entry(fw_nbrs *t, uint32_t k, uint32_t j)
{
    t->id[k] = t->id[j];
    t->tick[k] = t->tick[j];
    t->range[k] = t->range[j];
    t->vx[k] = t->vx[j];
    t->vy[k] = t->vy[j];
    t->lag[k] = t->lag[j];
    t->heading[k] = t->heading[j];
    memcpy(t->exports + k * t->prog->nexport, t->exports + j * t->prog->nexport, 4u * t->prog->nexport);
}

/* drop the entries of earlier ticks, keeping the order */
static void expire(fw_nbrs *t)
{
    uint32_t k, m = 0;
    for (k = 0; k < t->count; k++) {
        if (t->tick[k] != t->now) continue;
        if (m != k) move_entry(t, m, k);
        m++;
    }
    t->count = m;
}

/* the entry for sender s, in increasing id: its own, or a new one (the largest id goes if the
 * table is full and s is smaller); returns cap if s does not get one */
static uint32_t entry_for(fw_nbrs *t, uint32_t s)
{
    uint32_t k = 0, j;
    while (k < t->count && t->id[k] < s) k++;
    if (k < t->count && t->id[k] == s) return k;
    if (k == t->cap) return t->cap;
    if (t->count == t->cap) {
        t->count--;                              /* evict the largest id */
        ps_fw_stats.rx_table_full++;
    }
    for (j = t->count; j > k; j--) move_entry(t, j, j - 1);
    t->count++;
    t->id[k] = s;
    return k;
}

void fw_radio_receive(fw_nbrs *t, uint32_t now)
{
    const ps_program *prog = t->prog;
    uint32_t head = PS_REG(PS_R_RX_HEAD), tail = PS_REG(PS_R_RX_TAIL);
    t->now = now;
    expire(t);
    while (tail != head) {
        const uint8_t *e = RING(PS_R_RX_RING + (tail % PS_RX_SLOTS) * PS_RADIO_ENTRY);
        const uint8_t *pkt = e + PS_RADIO_PAYLOAD;
        uint32_t len = rd32(e + PS_RX_LEN), sender = 0, k;
        tail++;
        if (len > PS_RADIO_MAX || ps_packet_decode(prog, pkt, len, &sender, NULL, t->decoded) != PS_OK) {
            if (len >= 5u && len <= PS_RADIO_MAX && rd32_bytes(pkt + 1) != prog->hash)
                ps_fw_stats.rx_foreign++;
            else
                ps_fw_stats.rx_corrupt++;
            continue;
        }
        if (sender == t->self) continue;
        k = entry_for(t, sender);
        if (k == t->cap) {
            ps_fw_stats.rx_table_full++;
            continue;
        }
        t->tick[k] = now;   /* reported now, whatever its stamp */
        t->range[k] = rdf(e + PS_RX_RANGE);
        t->vx[k] = rdf(e + PS_RX_X);
        t->vy[k] = rdf(e + PS_RX_Y);
        t->lag[k] = rdf(e + PS_RX_AGE);
        t->heading[k] = rdf(e + PS_RX_HEADING);
        memcpy(t->exports + k * prog->nexport, t->decoded, 4u * prog->nexport);
        ps_fw_stats.rx_accepted++;
    }
    PS_REG(PS_R_RX_TAIL) = tail;
    ps_fw_stats.rx_overrun = PS_REG(PS_R_RX_OVERRUN);
}

void fw_nbrs_table(fw_nbrs *t, ps_nbr_table *table)
{
    table->count = t->count;
    table->range = t->range;
    table->vec_x = t->vx;
    table->vec_y = t->vy;
    table->lag = t->lag;
    table->heading = t->heading;
    table->exports = t->exp_of;
}

void fw_radio_send(fw_nbrs *t, const float *exports, uint32_t n)
{
    uint32_t head = PS_REG(PS_R_TX_HEAD), len;
    uint8_t *e = (uint8_t *)(uintptr_t)(PS_PERIPH_BASE + PS_R_TX_RING + (head % PS_TX_SLOTS) * PS_RADIO_ENTRY);
    (void)n;
    if (head - PS_REG(PS_R_TX_TAIL) >= PS_TX_SLOTS) {
        ps_fw_stats.tx_dropped++;
        return;
    }
    len = ps_packet_encode(t->prog, t->self, t->seq, exports, e + PS_RADIO_PAYLOAD, PS_RADIO_MAX);
    if (!len) {
        ps_fw_stats.tx_dropped++;
        return;
    }
    memcpy(e, &len, 4);
    t->seq++;
    PS_REG(PS_R_TX_HEAD) = head + 1u;
    ps_fw_stats.tx_sent++;
}
