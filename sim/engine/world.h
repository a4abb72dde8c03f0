/* world.h: the simulated world, stepped one tick at a time over arrays the host owns.
 *
 * The host (protoswarm.sim, over numpy) allocates every array and fills a ps_world; the C here
 * allocates nothing but the thread pool (pool.h). ps_world_run advances the world tick by tick,
 * each tick [now_us, now_us + tick_us) in four phases (docs/simulator.md has the model):
 *   1. neighbours: if any position changed since the grid was built, rebuild the grid (motion
 *      and the robots that run this tick query it); if none changed since, build the neighbour
 *      lists once (CSR) and use them until a position changes. Robots that move keep lists
 *      with a skin instead (Verlet lists, skin > 0): everyone within comm_range + skin of where
 *      the robots were at the lists' build, rebuilt only once a robot has moved skin / 2, the
 *      rounds keeping those within comm_range now;
 *   2. rounds: every alive robot whose next round time falls in the tick runs one round: a
 *      native VM round (sim_hal.c), or with a machine (ps_machine_ops below) one round of the
 *      host's machine, which hears the same neighbours as packets. Either reads committed
 *      messages only, and writes its own rows and the pending slot of its own history ring;
 *   3. commit and move: each robot's pending message becomes visible; alive robots move by
 *      their velocity goal (or their script) for one tick, stopped by walls, obstacles and each
 *      other (motion.c: a pass that proposes each move, then one that settles contacts); lights
 *      are measured;
 *   4. now_us += tick_us.
 * Within a phase a robot writes only its own rows, so robots are split into contiguous chunks,
 * one per thread, and a run is bit-for-bit the same whatever the number of threads.
 *
 * A robot's history ring (msg + i * msg_stride) is laid out as
 *   u32 head, u32 count, u32 seq, u32 pending,  then history + 1 slots of
 *   { u32 sent_us (low 32 bits of the world time), u32 seq, f32 values[nexport] },
 * head the newest committed slot, count the committed ones (<= history), and the slot after
 * head the pending one written this tick. msg_stride >= 16 + (history + 1) * (8 + 4 * nexport).
 *
 * bindings/ffi_build.py reads this header for the Python bindings: keep it plain declarations.
 */
#ifndef PS_WORLD_H
#define PS_WORLD_H

#include <stdint.h>
#include "ps_vm.h"
#include "neighbours.h"
#include "pool.h"

/* One traced send or receive. receiver PS_TRACE_SEND for a send (to whoever hears it). */
typedef struct ps_trace_rec {
    uint64_t time_us;           /* world time of the sender's round (send) or receiver's round */
    uint32_t seq;               /* the message's sequence number: the sender's sends so far */
    uint32_t sender;
    uint32_t receiver;
    uint32_t lost;              /* 1: this receiver lost it (and used an older one, if any) */
} ps_trace_rec;

#define PS_TRACE_SEND 0xFFFFFFFFu
#define PS_NEVER (-4611686018427387904LL)  /* a send time older than any timeout */
/* Neighbour columns the program reads (the host scans its code for FRANGE, FVEC, FLAG,
 * FHEADING); the others are left stale, since the VM never looks at them. */
#define PS_USES_RANGE 1u
#define PS_USES_VEC 2u
#define PS_USES_LAG 4u
#define PS_USES_HEADING 8u

/* The seam for robots that are not native VMs (the emulated SwarmBots, firmware_port/emulator/):
 * for each due robot the world computes what its radio hears, exactly as for a native round
 * (delay, loss, timeout, noise, capacity), and hands it to the host's machine as packets with
 * their measurements; what the machine transmits comes back as bytes (ps_world_transmit). */
typedef struct ps_round_io {
    uint32_t robot;
    uint32_t clock_us;          /* the robot's own clock at this round (what its HAL clock reads) */
    uint32_t budget;            /* instructions per round */
    float light, button, bump;  /* its sensors */
    float x, y;                 /* its position (the overhead tracker's coord) */
    float comm_range;
    uint32_t heard;             /* neighbours heard this round, in increasing id */
    uint32_t packet_len;        /* bytes of each packet */
    const uint8_t *packets;     /* heard x packet_len: each neighbour's newest heard packet, as
                                 * vm/packet.c encodes it */
    const float *range;         /* heard each, as the localisation measured it (noise included) */
    const float *vec_x;         /* its position in the robot's frame */
    const float *vec_y;
    const float *lag;           /* seconds since that packet arrived, on the robot's clock */
    const float *heading;       /* its heading less the robot's, radians in [-pi, pi), as the
                                 * localisation measured it (filled when the program reads it) */
    uint32_t out_width;
    float *outputs;             /* the robot's rows, for its round to write (out_width floats) */
    float *velocity;
    float *rgb;
    uint32_t *pc;               /* where its round stopped, on an error */
    uint32_t *drops;            /* the processes its VM refused for want of room since it started */
    void *radio;                /* for ps_world_transmit */
} ps_round_io;

typedef struct ps_machine_ops {
    /* Run robot io->robot's round; its status (PS_OK, or why the round failed). */
    ps_status (*round)(void *host, ps_round_io *io);
    /* (Re)start robot i with a fresh generator seed: at ps_world_init and at each reboot. PS_OK,
     * or the status that kept it from starting (the robot then fails every round). */
    ps_status (*reset)(void *host, uint32_t robot, uint32_t seed);
} ps_machine_ops;

/* What one thread needs: VM scratch, one neighbour table, its trace ring and its counters. */
typedef struct ps_worker {
    ps_scratch *scratch;        /* from ps_scratch_init for the world's program and nbr_capacity */
    uint32_t *nbr_index;        /* nbr_capacity entries each */
    float *nbr_range;
    float *nbr_vec_x;
    float *nbr_vec_y;
    float *nbr_lag;
    float *nbr_heading;
    const float **nbr_exports;
    float *nbr_d2;              /* nbr_capacity: squared distances while gathering */
    uint8_t *packets;           /* with a machine: nbr_capacity x ps_packet_size bytes, the heard
                                 * packets of a round */
    float *decoded;             /* with a machine: nexport floats, a transmitted packet's values */
    uint32_t refused;           /* packets a machine transmitted that did not decode as its own */
    ps_trace_rec *trace;        /* trace_cap records, or NULL */
    float *trace_values;        /* trace_cap x nexport */
    uint32_t trace_cap;
    uint32_t trace_len;         /* records written (the host empties the ring) */
    uint32_t trace_dropped;     /* records that did not fit */
    int32_t failed_delta;       /* the change in failed robots of this chunk in the latest tick */
    uint32_t failed_rounds;     /* rounds of this chunk that failed in the latest tick */
    uint32_t drops;             /* processes this chunk's rounds refused in the latest tick */
    uint32_t rounds;            /* rounds this worker ran in the latest tick */
    int64_t oldest_sent;        /* the least pub_sent of this chunk after the latest commit */
    float max_step;             /* the longest move this chunk proposed in the latest tick */
    uint64_t latest_next;       /* the greatest next_us of this chunk after the latest rounds */
} ps_worker;

typedef struct ps_world {
    const ps_program *prog;     /* loaded by the host; the bytes it points into outlive the world */
    uint32_t n;                 /* robots, ids 0 .. n-1 */
    uint32_t nbr_capacity;      /* the most neighbours a robot hears (the lowest ids win) */
    uint32_t vm_stride;         /* bytes from one robot's VM to the next, a multiple of PS_ALIGN */
    uint32_t budget;            /* instructions per robot per round */
    uint32_t seed;              /* the run seed: robots' generators, loss, noise, jitter */

    /* time */
    uint64_t now_us;            /* world time at the start of the next tick, microseconds */
    uint64_t ticks;             /* ticks completed */
    uint32_t tick_us;
    float *period;              /* n: seconds per round, counted on the robot's own clock */
    float *jitter;              /* n: each interval is period * (1 + jitter * u), u in [-1, 1) */
    float *drift;               /* n: the robot's clock runs at rate 1 + drift */
    uint64_t *next_us;          /* n: world time of each robot's next round (the host sets phases) */

    /* radio */
    float comm_range;           /* metres */
    float loss;                 /* lost with probability loss + loss_growth * (d / comm_range)^2 */
    float loss_growth;
    float noise;                /* metres, std of each axis of a measured relative position (and
                                 * noise / max(d, noise) radians of a relative heading at d) */
    uint32_t delay_us;          /* from sending to arrival */
    uint32_t timeout_us;        /* a neighbour whose newest arrived message is older is not heard */
    uint32_t history;           /* messages each ring keeps (it has history + 1 slots) */
    uint32_t msg_stride;        /* bytes per robot's ring, a multiple of 4 */
    uint8_t *msg;               /* n * msg_stride */
    float *pub;                 /* n x nexport: each ring's newest committed values (the fast path) */
    int64_t *pub_sent;          /* n: their send time, or PS_NEVER */
    uint32_t uses;              /* PS_USES_*: which neighbour columns the program reads */
    const uint8_t *traced;      /* n flags (1: trace this robot's messages), or NULL: no tracing */

    /* robots */
    uint8_t *vm_mem;            /* n * vm_stride bytes, PS_ALIGN-aligned: each robot's ps_vm */
    uint8_t *alive;             /* n: 0 failed (no rounds, no sends, no moves), 1 alive */
    float *pos;                 /* n x 2: x, y in metres */
    float *heading;             /* n: radians; the robot's frame is the world's turned by it */
    float *light;               /* n sensor readings */
    float *button;
    float *bump;                /* set by a refused move, cleared after the robot's next round */
    float *outputs;             /* n x prog->out_width: each robot's latest output */
    float *rgb;                 /* n x 3 */
    float *velocity;            /* n x 2: the velocity goal, robot frame, m/s */
    float *probes;              /* n x probe_stride */
    uint32_t probe_stride;
    const uint32_t *probe_offset;  /* prog->nprobe: the column of probe p's first value */
    const uint32_t *probe_width;   /* prog->nprobe: how many values probe p keeps */
    int32_t *status;            /* n: the ps_status of each robot's latest round */
    uint32_t *pc;               /* n: the pc where that round stopped, on an error */
    uint32_t *drops;            /* n: the processes each robot's VM refused for want of room since it
                                 * (re)started (ps_vm_drops) */

    /* the world */
    float radius;               /* metres */
    float max_speed;            /* metres per second */
    float turn_rate;            /* radians per second a robot turns towards its velocity goal at
                                 * right angles (times the sine of the angle); 0: it never turns */
    uint32_t has_arena;
    float arena[4];             /* x0, y0, x1, y1 */
    const float *circles;       /* ncircles x 3: x, y, r */
    uint32_t ncircles;
    const float *rects;         /* nrects x 4: x0, y0, x1, y1 */
    uint32_t nrects;
    const float *lights;        /* nlights x 5: kind (0 disk, 1 point), x, y, r, level */
    uint32_t nlights;           /* 0: light is whatever the host writes */
    float *goal;                /* n x 2: where each robot's move of the tick would end (motion.c's
                                 * own; needed when max_speed > 0 or robots are driven) */
    float *avoid;               /* n x 2: how far each robot still turns aside after robots stopped
                                 * it dead, and at what angle (motion.c; 0 at the start) */
    /* scripted robots (the paper's radio-controlled leader): robot drive_robot[k] heads for its
     * waypoints drive_path[3 * drive_start[k] ..] to drive_start[k + 1]: (t seconds, strictly
     * increasing; x; y) each, at most max_speed fast when max_speed > 0. Its program still runs;
     * its velocity goal moves nothing. */
    uint32_t ndriven;
    const uint32_t *drive_robot;  /* ndriven */
    const uint32_t *drive_start;  /* ndriven + 1 */
    const float *drive_path;      /* drive_start[ndriven] waypoints of 3 floats */
    const uint8_t *driven;        /* n flags (1: robot i is scripted), or NULL when ndriven is 0 */

    /* contact: with cell_start given (moving disks), the robots binned by cells as wide as a
     * contact can reach, so a move tests the few robots near it; else contact reads grid */
    ps_grid contact_grid;

    /* neighbours */
    ps_grid grid;               /* the host gives its arrays (n, n and cap_cells + 1 entries) */
    float *grid_pos;            /* n x 2: the positions the grid was built from */
    uint32_t grid_valid;
    uint32_t *csr_start;        /* n + 1: robot i's neighbours are csr_list[csr_start[i] ..] */
    uint32_t *csr_list;         /* csr_cap entries */
    float *csr_range;           /* csr_cap entries: the distance to each listed neighbour */
    float *csr_vec_x;           /* csr_cap entries, or NULL: each listed neighbour's position in the */
    float *csr_vec_y;           /* robot's frame, in exact lists (for programs that read nbr-vec) */
    float *list_heading;        /* n, with csr_vec_x: the headings those were turned by */
    uint32_t csr_cap;
    uint32_t csr_valid;
    uint64_t csr_needed;        /* entries the lists needed when they did not fit (host: grow) */
    /* moving robots' lists (Verlet lists): with skin > 0 and list_pos, lists built while robots
     * move hold every robot within comm_range + skin of list_pos (the positions at the build,
     * binned in list_grid, whose arrays the host gives as grid's); a round keeps the listed
     * robots within comm_range now, which are all of them while no robot has moved skin / 2 */
    float skin;                 /* metres; 0: while robots move, the rounds query the grid */
    float *list_pos;            /* n x 2, or NULL */
    ps_grid list_grid;
    uint32_t lists_exact;       /* the lists hold exactly the robots within comm_range (still robots) */
    uint32_t counts_valid;      /* csr_start[i + 1] holds robot i's degree at grid_pos (counted, unbuilt) */
    uint64_t list_builds;       /* lists built so far */

    /* threads */
    ps_worker *workers;         /* nworkers, one per thread */
    uint32_t nworkers;
    ps_pool *pool;              /* nworkers threads, or NULL: the caller runs every chunk */
    uint32_t failed;            /* robots whose latest round failed */
    uint64_t failed_rounds;     /* robot-rounds that failed since ps_world_init */
    uint64_t process_drops;     /* processes refused for want of room since ps_world_init, all robots */

    /* machines: NULL, every robot a native VM; else every robot is one of the host's machines */
    const ps_machine_ops *machine;
    void *machine_host;
    uint64_t refused;           /* packets machines transmitted that the radio refused, so far */

    /* what ps_world_run derives for itself at each call and tick (the host leaves them be) */
    uint32_t perfect;           /* a perfect radio: no loss, delay, noise or tracing */
    uint32_t fast;              /* this tick: a perfect radio over valid lists (the fast path) */
    uint32_t all_fresh;         /* this tick: every robot's newest message is within the timeout */
    uint64_t period_us;         /* every robot's interval in world us (one period, no jitter or
                                 * drift), or 0: each is computed from its own clock */
    int64_t oldest_sent;        /* the least pub_sent after the latest commit */
    float max_step;             /* the longest move proposed this tick (how far contact can reach) */
    uint64_t latest_next;       /* the greatest next_us of any robot (so no round of the next
                                 * tick is later than it, or than the tick's start) */
} ps_world;

/* Lay out every robot's VM and ring (with a machine: start each machine), clear the run state,
 * measure lights. PS_ERR_MEMORY when vm_stride or msg_stride is too small or vm_mem misaligned;
 * a machine's reset status when one does not start. */
ps_status ps_world_init(ps_world *w);

/* Advance `ticks` ticks (see above). Returns how many robots' latest round has failed. */
uint32_t ps_world_run(ps_world *w, uint32_t ticks);

/* Reboot robot i: a fresh VM (generator seeded from the seed and the time), its next round
 * within one period, its actuators cleared. Its ring stays: messages already sent stay sent. */
void ps_world_reset_robot(ps_world *w, uint32_t i);

/* Rebuild the neighbour grid if a position changed since it was built. */
void ps_world_regrid(ps_world *w);

/* Robot i's neighbours by position alone (no radio), up to cap, increasing index, with their
 * distances. With idx NULL: how many there are, uncapped. Calls ps_world_regrid. */
uint32_t ps_world_neighbours(ps_world *w, uint32_t i, uint32_t *idx, float *range, uint32_t cap);

/* The links between live robots by position now (no radio): each pair i < j within comm_range
 * of each other, as the grid finds them (squared float distances, as the VM sees them), the
 * first `cap` written to pairs (two indices each), in increasing i, then j. idx and d2 are the
 * caller's scratch of n entries each. Returns how many links there are (more than cap: call
 * again with room). Calls ps_world_regrid. */
uint64_t ps_world_links(ps_world *w, uint32_t *pairs, uint64_t cap, uint32_t *idx, float *d2);

/* The largest and the total neighbour count (by position, uncapped): from valid exact lists, or
 * counted (with no lists, on the pool's threads into csr_start). Calls ps_world_regrid. */
uint32_t ps_world_max_degree(ps_world *w, uint64_t *total);

/* Build the exact neighbour lists of the positions now (if they fit csr_cap), so a world's first
 * round reads lists rather than querying the grid; the host calls it after ps_world_init. */
void ps_world_lists(ps_world *w);

/* A machine's transmission (ps_round_io.radio): a packet in vm/packet.c's format from the robot
 * itself goes out as its round's message; anything else is counted in refused and dropped. */
void ps_world_transmit(void *radio, const uint8_t *packet, uint32_t len);

/* Robot i's VM, for the host's accessors (ps_vm_output, ps_vm_rounds, ...). */
const ps_vm *ps_world_vm(const ps_world *w, uint32_t i);

/* The ring layout: bytes of one robot's ring for a history and an export width. */
uint32_t ps_world_msg_stride(uint32_t history, uint32_t nexport);

#endif
