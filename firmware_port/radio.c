/* radio.c: the neighbour table, kept from the infra-red receive ring with a timeout.
 *
 * Each received entry is one packet (vm/packet.c) with the sender's range and position as the
 * localisation measured them. A packet that ps_packet_decode refuses (corrupt, malformed,
 * another program's) is counted and dropped. An accepted one replaces its sender's slot, or
 * takes a free or timed-out slot, or, when the table is full, the slot of the largest id if
 * that is larger than the sender's: the table keeps the lowest ids, as the simulator does.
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

static float rdf(const uint8_t *p)
{
    float v;
    memcpy(&v, p, 4);
    return v;
}

uint32_t fw_nbrs_size(const ps_program *prog, uint32_t cap)
{
    uint32_t n = ALIGN8(4u * cap) * 2u;               /* id, tick */
    n += ALIGN8(4u * cap) * 3u;                       /* range, vx, vy */
    n += ALIGN8(4u * cap * prog->nexport);            /* exports */
    n += ALIGN8(4u * cap) * 4u;                       /* the VM's range, vx, vy, lag */
    n += ALIGN8((uint32_t)sizeof(const float *) * cap);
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
    memset(mem, 0, fw_nbrs_size(prog, cap));
    t->prog = prog;
    t->cap = cap;
    t->self = self;
    t->now = 0;
    t->seq = 0;
    t->period_s = PS_REGF(PS_R_TICK_PERIOD_S);
    t->id = carve(&at, 4u * cap);
    t->tick = carve(&at, 4u * cap);
    t->range = carve(&at, 4u * cap);
    t->vx = carve(&at, 4u * cap);
    t->vy = carve(&at, 4u * cap);
    t->exports = carve(&at, 4u * cap * prog->nexport);
    t->t_range = carve(&at, 4u * cap);
    t->t_vx = carve(&at, 4u * cap);
    t->t_vy = carve(&at, 4u * cap);
    t->t_lag = carve(&at, 4u * cap);
    t->t_exports = carve(&at, (uint32_t)sizeof(const float *) * cap);
    t->decoded = carve(&at, 4u * prog->nexport);
}

static int fresh(const fw_nbrs *t, uint32_t k)
{
    return t->tick[k] != 0u && t->now - t->tick[k] <= FW_TIMEOUT_TICKS;
}

/* the slot for sender s: its own, a free or stale one, or the largest id's if larger */
static int slot_for(fw_nbrs *t, uint32_t s, uint32_t *slot)
{
    uint32_t k, free = t->cap, big = t->cap;
    for (k = 0; k < t->cap; k++) {
        if (!fresh(t, k)) {
            if (free == t->cap) free = k;
        } else if (t->id[k] == s) {
            *slot = k;
            return 1;
        } else if (big == t->cap || t->id[k] > t->id[big]) {
            big = k;
        }
    }
    if (free < t->cap) *slot = free;
    else if (big < t->cap && t->id[big] > s) *slot = big;
    else return 0;
    return 1;
}

void fw_radio_receive(fw_nbrs *t, uint32_t now)
{
    const ps_program *prog = t->prog;
    float *decoded = t->decoded;
    uint32_t head = PS_REG(PS_R_RX_HEAD), tail = PS_REG(PS_R_RX_TAIL);
    t->now = now;
    while (tail != head) {
        const uint8_t *e = RING(PS_R_RX_RING + (tail % PS_RX_SLOTS) * PS_RADIO_ENTRY);
        const uint8_t *pkt = e + PS_RADIO_PAYLOAD;
        uint32_t len = rd32(e + PS_RX_LEN), sender = 0, k;
        tail++;
        if (len > PS_RADIO_MAX || ps_packet_decode(prog, pkt, len, &sender, NULL, decoded) != PS_OK) {
            if (len >= 5u && len <= PS_RADIO_MAX &&
                (uint32_t)pkt[1] + ((uint32_t)pkt[2] << 8) + ((uint32_t)pkt[3] << 16) +
                ((uint32_t)pkt[4] << 24) != prog->hash)
                ps_fw_stats.rx_foreign++;
            else
                ps_fw_stats.rx_corrupt++;
            continue;
        }
        if (sender == t->self) continue;
        if (!slot_for(t, sender, &k)) {
            ps_fw_stats.rx_table_full++;
            continue;
        }
        if (fresh(t, k) && t->id[k] != sender) ps_fw_stats.rx_table_full++;   /* evicted */
        t->id[k] = sender;
        t->tick[k] = rd32(e + PS_RX_TICK);
        if (t->tick[k] == 0u) t->tick[k] = now;   /* a receiver that does not stamp */
        t->range[k] = rdf(e + PS_RX_RANGE);
        t->vx[k] = rdf(e + PS_RX_X);
        t->vy[k] = rdf(e + PS_RX_Y);
        memcpy(t->exports + k * prog->nexport, decoded, 4u * prog->nexport);
        ps_fw_stats.rx_accepted++;
    }
    PS_REG(PS_R_RX_TAIL) = tail;
    ps_fw_stats.rx_overrun = PS_REG(PS_R_RX_OVERRUN);
}

void fw_nbrs_table(fw_nbrs *t, ps_nbr_table *table)
{
    uint32_t order[FW_NBR_CAP];
    uint32_t m = 0, k, j;
    for (k = 0; k < t->cap && k < FW_NBR_CAP; k++) {
        if (!fresh(t, k)) continue;
        for (j = m; j > 0 && t->id[order[j - 1]] > t->id[k]; j--) order[j] = order[j - 1];
        order[j] = k;
        m++;
    }
    for (j = 0; j < m; j++) {
        k = order[j];
        t->t_range[j] = t->range[k];
        t->t_vx[j] = t->vx[k];
        t->t_vy[j] = t->vy[k];
        t->t_lag[j] = (float)(t->now - t->tick[k]) * t->period_s;
        t->t_exports[j] = t->exports + k * t->prog->nexport;
    }
    table->count = m;
    table->range = t->t_range;
    table->vec_x = t->t_vx;
    table->vec_y = t->t_vy;
    table->lag = t->t_lag;
    table->exports = t->t_exports;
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
