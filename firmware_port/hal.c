/* hal.c: the ps_hal of the SwarmBot, over the register map (regs.h). The context is the
 * robot's neighbour table (radio.c); sensors and actuators are registers. Values the VM asks
 * for beyond what a sensor has read 0; extra values it gives are ignored (as sim/engine/sim_hal.c).
 */
#include "fw.h"

static void hal_sense(void *ctx, ps_sensor which, float *out, uint32_t n)
{
    float v[2] = {0.0f, 0.0f};
    uint32_t k;
    (void)ctx;
    switch (which) {
    case PS_SENSE_LIGHT: v[0] = PS_REGF(PS_R_SENSE_LIGHT); break;
    case PS_SENSE_BUTTON: v[0] = (PS_REG(PS_R_SENSE_BUTTON) & 1u) ? 1.0f : 0.0f; break;
    case PS_SENSE_BUMP: v[0] = (PS_REG(PS_R_SENSE_BUMP) & 1u) ? 1.0f : 0.0f; break;
    case PS_SENSE_COORD:
        v[0] = PS_REGF(PS_R_TRACK_X);
        v[1] = PS_REGF(PS_R_TRACK_Y);
        break;
    case PS_SENSE_COMM_RANGE: v[0] = PS_REGF(PS_R_RADIO_RANGE); break;
    default: break;
    }
    for (k = 0; k < n; k++) out[k] = k < 2u ? v[k] : 0.0f;
}

static void put(uint32_t reg, uint32_t width, const float *values, uint32_t n)
{
    uint32_t k;
    for (k = 0; k < n && k < width; k++) PS_REGF(reg + 4u * k) = values[k];
}

static void hal_actuate(void *ctx, ps_actuator which, const float *values, uint32_t n)
{
    (void)ctx;
    switch (which) {
    case PS_ACT_MOV: put(PS_R_MOTOR_VX, 2u, values, n); break;
    case PS_ACT_RGB: put(PS_R_LED_R, 3u, values, n); break;
    case PS_ACT_RED: put(PS_R_LED_R, 1u, values, n); break;
    case PS_ACT_GREEN: put(PS_R_LED_G, 1u, values, n); break;
    case PS_ACT_BLUE: put(PS_R_LED_B, 1u, values, n); break;
    default: break;
    }
}

static uint32_t hal_clock_us(void *ctx)
{
    (void)ctx;
    return PS_REG(PS_R_TICK_STAMP_US);
}

static void hal_neighbours(void *ctx, ps_nbr_table *table)
{
    fw_nbrs_table(ctx, table);
}

static void hal_send(void *ctx, const float *exports, uint32_t n)
{
    fw_radio_send(ctx, exports, n);
}

/* probes are for the simulator's tools: the robot has no host to show them to */
static void hal_probe(void *ctx, uint32_t probe, const float *values, uint32_t n)
{
    (void)ctx;
    (void)probe;
    (void)values;
    (void)n;
}

const ps_hal fw_hal = {hal_sense, hal_actuate, hal_clock_us, hal_neighbours, hal_send, hal_probe};
