/* hal.h: the hardware abstraction layer, the only way the Protoswarm VM touches the world.
 *
 * Each target supplies one ps_hal (a table of functions, shared by every robot it hosts) and
 * one context pointer per robot, passed back on every call, so robot 17 and robot 18 in one
 * process are different robots. The simulator implements it in C over shared arrays
 * (sim/engine/sim_hal.c); the SwarmBot implements it over its registers (firmware_port/).
 *
 * The VM calls, per round, in this order: clock_us once; neighbours once (only if the program
 * has a neighbourhood operation); sense/actuate/probe as the program evaluates them; send once,
 * at the end of a round that completed.
 */
#ifndef PS_HAL_H
#define PS_HAL_H

#include <stdint.h>

/* Sensors, the `which` of sense(). Values are fixed: they cross the bindings. */
typedef enum ps_sensor {
    PS_SENSE_LIGHT = 0,      /* 1 value, the light level, 0 (dark) .. 1 (lit) */
    PS_SENSE_BUTTON = 1,     /* 1 value, 1 while the button is pressed */
    PS_SENSE_BUMP = 2,       /* 1 value, 1 while the bump skirt touches something */
    PS_SENSE_COORD = 3,      /* 2 values, global x, y in metres (the simulator only) */
    PS_SENSE_COMM_RANGE = 4  /* 1 value, the radio's nominal range in metres */
} ps_sensor;

/* Actuators, the `which` of actuate(). */
typedef enum ps_actuator {
    PS_ACT_MOV = 0,          /* 2 values: velocity goal vx, vy in m/s, in the robot's frame */
    PS_ACT_RGB = 1,          /* 3 values: LED red, green, blue, 0 .. 1 */
    PS_ACT_RED = 2,          /* 1 value: LED red only */
    PS_ACT_GREEN = 3,        /* 1 value */
    PS_ACT_BLUE = 4          /* 1 value */
} ps_actuator;

/* What the robot knows of its neighbours this round: parallel arrays of `count` entries, owned
 * by the HAL and valid until the round ends. Positions are in this robot's own frame. Only
 * neighbours whose latest message is fresh and carries this program's hash are listed. */
typedef struct ps_nbr_table {
    uint32_t count;
    const float *range;           /* metres */
    const float *vec_x;           /* metres, this robot's frame */
    const float *vec_y;
    const float *lag;             /* seconds since that neighbour's data arrived */
    const float *heading;         /* radians in [-pi, pi): that neighbour's heading less this
                                   * robot's, as the localisation measured it (noise included) */
    const float *const *exports;  /* exports[k] points at neighbour k's export values */
    /* Or, for a HAL that keeps every neighbour's export in one array (the simulator): when
     * export_index is not NULL (the VM sets it NULL before asking), neighbour k's export values
     * are at export_base + export_index[k] * export_stride and exports is not read. Only a VM
     * built with PS_NBR_INDEX (vm/ps_config.h; off under -Os) reads this form. */
    const float *export_base;
    const uint32_t *export_index;
    uint32_t export_stride;
} ps_nbr_table;

typedef struct ps_hal {
    void (*sense)(void *ctx, ps_sensor which, float *out, uint32_t n);
    void (*actuate)(void *ctx, ps_actuator which, const float *values, uint32_t n);
    uint32_t (*clock_us)(void *ctx);              /* free-running microseconds; may wrap */
    void (*neighbours)(void *ctx, ps_nbr_table *table);
    void (*send)(void *ctx, const float *exports, uint32_t n);  /* this round's export */
    void (*probe)(void *ctx, uint32_t probe, const float *values, uint32_t n);
} ps_hal;

#endif
