/* world.c: the tick and its phases (see world.h), robots split into one chunk per thread. */
#include <math.h>
#include <string.h>
#include "sim_internal.h"

static void run_phase(ps_world *w, ps_pool_fn fn);
static void chunk(const ps_world *w, uint32_t part, uint32_t parts, uint32_t *lo, uint32_t *hi);

/* Each robot's VM, radio ring and light: on the threads, since at millions of robots this first
 * touch of every page is seconds. */
static void phase_init(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    uint32_t i, lo, hi;
    chunk(w, part, parts, &lo, &hi);
    for (i = lo; i < hi; i++) {
        (void)ps_vm_init(w->vm_mem + (size_t)i * w->vm_stride, w->vm_stride, w->prog, i, w->seed);  /* fits: as 0 */
        w->status[i] = PS_OK;
        w->pc[i] = 0;
        w->drops[i] = 0;
        ps_radio_init(w, i);
        if (w->nlights) ps_motion_light(w, i);
    }
}

ps_status ps_world_init(ps_world *w) {
    uint32_t i;
    if (w->vm_stride < ps_vm_size(w->prog) || w->msg_stride < ps_world_msg_stride(w->history, w->prog->nexport) ||
        w->history < 1 || w->msg_stride % 4u != 0 || w->vm_stride % PS_ALIGN != 0 || w->nworkers < 1 ||
        w->nworkers != ps_pool_threads(w->pool))
        return PS_ERR_MEMORY;
    /* whether a VM fits its stride (and is aligned) depends on the program and the stride alone:
     * robot 0 answers for all */
    if (w->n && (uint8_t *)(void *)ps_vm_init(w->vm_mem, w->vm_stride, w->prog, 0, w->seed) != w->vm_mem)
        return PS_ERR_MEMORY;
    run_phase(w, phase_init);
    for (i = 0; w->machine && i < w->n; i++) {
        const ps_status st = w->machine->reset(w->machine_host, i, w->seed);
        if (st != PS_OK) return st;
    }
    w->refused = 0;
    w->now_us = 0;
    w->ticks = 0;
    w->grid_valid = 0;
    w->csr_valid = 0;
    w->csr_needed = 0;
    w->lists_exact = 1;
    w->list_builds = 0;  /* counts_valid stays: the count of ps_world_max_degree before init */
    w->failed = 0;
    w->failed_rounds = 0;
    w->process_drops = 0;
    w->fast = w->all_fresh = 0;
    return PS_OK;
}

void ps_world_reset_robot(ps_world *w, uint32_t i) {
    uint8_t *mem = w->vm_mem + (size_t)i * w->vm_stride;
    const uint32_t seed = ps_hash4(w->seed, i, (uint32_t)w->now_us, PS_SALT_REBOOT);
    (void)ps_vm_init(mem, w->vm_stride, w->prog, i, seed);  /* fits: ps_world_init checked it */
    if (w->status[i] != PS_OK) w->failed--;
    w->status[i] = PS_OK;
    w->pc[i] = 0;
    w->drops[i] = 0;
    w->next_us[i] = ps_clock_phase(w, i, w->now_us, PS_SALT_REBOOT);
    w->velocity[2 * (size_t)i] = w->velocity[2 * (size_t)i + 1] = 0.0f;
    if (w->avoid) w->avoid[2 * (size_t)i] = 0.0f;
    w->rgb[3 * (size_t)i] = w->rgb[3 * (size_t)i + 1] = w->rgb[3 * (size_t)i + 2] = 0.0f;
    memset(w->outputs + (size_t)i * w->prog->out_width, 0, w->prog->out_width * sizeof(float));
    if (w->machine) {
        const ps_status st = w->machine->reset(w->machine_host, i, seed);
        if (st != PS_OK) {  /* it does not start: every round fails as it did */
            w->status[i] = (int32_t)st;
            w->failed++;
        }
    }
}

/* A phase over every robot: on the pool's threads, or all its parts here for a small world. */
static void run_phase(ps_world *w, ps_pool_fn fn) {
    (w->n < PS_POOL_MIN_ROBOTS ? ps_pool_run_here : ps_pool_run)(w->pool, fn, w);
}

static void phase_rounds(void *arg, uint32_t part, uint32_t parts);

/* The rounds: as any phase, but a machine's round (an emulated core's, ~100 us) is worth the
 * threads however few the robots. */
static void run_rounds(ps_world *w) {
    (w->n < PS_POOL_MIN_ROBOTS && !w->machine ? ps_pool_run_here : ps_pool_run)(w->pool, phase_rounds, w);
}

static void chunk(const ps_world *w, uint32_t part, uint32_t parts, uint32_t *lo, uint32_t *hi) {
    *lo = (uint32_t)((uint64_t)w->n * part / parts);
    *hi = (uint32_t)((uint64_t)w->n * (part + 1u) / parts);
}

static void phase_count(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    uint32_t lo, hi;
    chunk(w, part, parts, &lo, &hi);
    ps_csr_count(w, lo, hi);
}

static void phase_fill(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    uint32_t lo, hi;
    chunk(w, part, parts, &lo, &hi);
    ps_csr_fill(w, lo, hi);
}

/* The neighbour lists: exact ones (exact: the positions have stayed put for a tick), or a
 * moving world's, with the skin, from the positions now. */
static void build_csr(ps_world *w, int exact) {
    uint64_t total = 0;
    uint32_t i;
    w->lists_exact = (uint32_t)exact;
    if (!exact) {
        memcpy(w->list_pos, w->pos, 2 * (size_t)w->n * sizeof(float));
        ps_grid_build(&w->list_grid, w->list_pos, w->n, w->comm_range + w->skin);
    }
    if (exact && w->csr_vec_x) memcpy(w->list_heading, w->heading, (size_t)w->n * sizeof(float));
    if (!(exact && w->counts_valid)) run_phase(w, phase_count);  /* ps_world_max_degree may have */
    w->counts_valid = 0;  /* csr_start becomes offsets */
    w->csr_start[0] = 0;
    for (i = 0; i < w->n; i++) {
        total += w->csr_start[i + 1];
        if (total > w->csr_cap) {
            for (; i + 1 < w->n; i++) total += w->csr_start[i + 2];
            w->csr_needed = total;  /* the host grows csr_list and clears csr_needed */
            return;
        }
        w->csr_start[i + 1] = (uint32_t)total;
    }
    run_phase(w, phase_fill);
    w->csr_valid = 1;
    w->list_builds++;
}

/* Whether no robot has moved 0.49 skin since the lists were built, so no pair has come within
 * range unlisted (the margin below a half covers float rounding). */
static int within_skin(const ps_world *w) {
    const float lim = 0.49f * w->skin, lim2 = lim * lim;
    const float *p = w->pos, *q = w->list_pos;
    uint32_t i;
    for (i = 0; i < 2 * w->n; i += 2) {
        const float dx = p[i] - q[i], dy = p[i + 1] - q[i + 1];
        if (!(dx * dx + dy * dy <= lim2)) return 0;
    }
    return 1;
}

/* Rebuild the grid if a position changed since it was built; 1 if it did. */
static int regrid(ps_world *w) {
    const size_t bytes = 2 * (size_t)w->n * sizeof(float);
    const int same = (w->grid_valid || w->counts_valid) && memcmp(w->pos, w->grid_pos, bytes) == 0;
    if (w->grid_valid && same) return 0;
    if (!same) w->counts_valid = 0;  /* counted at other positions */
    memcpy(w->grid_pos, w->pos, bytes);
    ps_grid_build(&w->grid, w->grid_pos, w->n, w->comm_range);
    if (w->contact_grid.cell_start)  /* a contact reaches 2 radius plus a step of each robot */
        ps_grid_build(&w->contact_grid, w->grid_pos, w->n,
                      2.0f * w->radius + 2.0f * w->max_speed * (float)w->tick_us * 1e-6f);
    w->grid_valid = 1;
    if (!(w->csr_valid && !w->lists_exact && within_skin(w))) w->csr_valid = 0;
    return 1;
}

void ps_world_regrid(ps_world *w) {
    (void)regrid(w);
}

/* A machine's round: what its radio hears (the native round's table, as packets), its sensors;
 * its rows are written by the machine. */
static ps_status machine_round(ps_world *w, ps_worker *wk, ps_sim_ctx *ctx) {
    const uint32_t i = ctx->id, len = ps_packet_size(w->prog);
    ps_nbr_table table;
    ps_round_io io;
    uint32_t k;
    ps_radio_gather(ctx, &table);  /* the slow path (no fast path with a machine): ring entries */
    for (k = 0; k < table.count; k++)
        (void)ps_packet_encode(w->prog, wk->nbr_index[k], (uint16_t)ps_radio_seq(table.exports[k]),
                               table.exports[k], wk->packets + (size_t)k * len, len);
    io.robot = i;
    io.clock_us = ps_clock_us(w, i, ctx->t_us);
    io.budget = w->budget;
    io.light = w->light[i];
    io.button = w->button[i];
    io.bump = w->bump[i];
    io.x = w->pos[2 * (size_t)i];
    io.y = w->pos[2 * (size_t)i + 1];
    io.comm_range = w->comm_range;
    io.heard = table.count;
    io.packet_len = len;
    io.packets = wk->packets;
    io.range = table.range;
    io.vec_x = table.vec_x;
    io.vec_y = table.vec_y;
    io.lag = table.lag;
    io.heading = table.heading;
    io.out_width = w->prog->out_width;
    io.outputs = w->outputs + (size_t)i * w->prog->out_width;
    io.velocity = w->velocity + 2 * (size_t)i;
    io.rgb = w->rgb + 3 * (size_t)i;
    io.pc = &w->pc[i];
    io.drops = &w->drops[i];
    io.radio = ctx;
    return w->machine->round(w->machine_host, &io);
}

/* A native VM's round, its output copied to the robot's row. */
static inline ps_status native_round(ps_world *w, ps_scratch *scratch, ps_sim_ctx *ctx, uint32_t budget) {
    const uint32_t i = ctx->id, ow = w->prog->out_width;
    ps_vm *vm = ps_vm_of(w, i);
    const float *out;
    float *row;
    uint32_t k;
    ps_status st;
#if defined(__GNUC__)
    /* the ring the round's send writes, fetched while the round computes */
    __builtin_prefetch(w->msg + (size_t)i * w->msg_stride, 1);
#endif
    st = ps_vm_round(vm, scratch, &ps_sim_hal, ctx, budget);
    (void)ps_vm_status(vm, &w->pc[i]);
    if (w->prog->nproc) w->drops[i] = ps_vm_drops(vm);
    out = ps_vm_output(vm);
    row = w->outputs + (size_t)i * ow;
    if (ow == 1)
        row[0] = out[0];
    else
        for (k = 0; k < ow; k++) row[k] = out[k];
    return st;
}

static void phase_rounds(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    ps_worker *wk = &w->workers[part];
    const uint64_t now = w->now_us, tick_end = now + w->tick_us, period_us = w->period_us;
    const uint32_t budget = w->budget;
    const uint8_t *alive = w->alive;
    uint64_t *next_us = w->next_us;
    ps_scratch *scratch = wk->scratch;
    uint32_t lo, hi, i, rounds = 0, failed_rounds = 0, drops = 0;
    int32_t failed_delta = 0;
    uint64_t latest = 0;
    ps_sim_ctx ctx;
    chunk(w, part, parts, &lo, &hi);
    ctx.w = w;
    ctx.wk = wk;
    wk->refused = 0;
    for (i = lo; i < hi; i++) {
        uint64_t t = next_us[i];
        uint32_t dropped;
        ps_status st;
        if (!alive[i] || t >= tick_end) {
            if (t > latest) latest = t;
            continue;
        }
        if (t < now) t = now;  /* a robot that fell behind runs at the tick's start */
        ctx.id = i;
        ctx.t_us = t;
        dropped = w->drops[i];   /* 0 and left so without processes */
        st = w->machine ? machine_round(w, wk, &ctx) : native_round(w, scratch, &ctx, budget);
        drops += w->drops[i] - dropped;
        if ((w->status[i] != PS_OK) != (st != PS_OK)) failed_delta += st != PS_OK ? 1 : -1;
        failed_rounds += st != PS_OK;
        w->status[i] = (int32_t)st;
        w->bump[i] = 0.0f;  /* the round has read it */
        t = period_us ? t + period_us : ps_clock_next(w, i, t);
        next_us[i] = t;
        if (t > latest) latest = t;
        rounds++;
    }
    wk->latest_next = latest;
    wk->rounds = rounds;
    wk->failed_delta = failed_delta;
    wk->failed_rounds = failed_rounds;
    wk->drops = drops;
}

/* Whether anything can move: robots with a speed, or scripted ones. */
static int moving(const ps_world *w) {
    return w->max_speed > 0.0f || w->ndriven > 0;
}

/* Each robot's proposed move when anything moves (lights wait for the moves to settle), else its
 * light: its own rows only. */
static void propose_chunk(ps_world *w, ps_worker *wk, uint32_t lo, uint32_t hi) {
    uint32_t i;
    if (moving(w))
        wk->max_step = ps_motion_propose(w, lo, hi);
    else if (w->nlights)
        for (i = lo; i < hi; i++) ps_motion_light(w, i);
}

static void phase_commit(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    uint32_t lo, hi;
    chunk(w, part, parts, &lo, &hi);
    /* each robot's commit and proposed move touch only its own rows: one loop each */
    w->workers[part].oldest_sent = ps_radio_commit_chunk(w, lo, hi, w->now_us + w->tick_us);
    propose_chunk(w, &w->workers[part], lo, hi);
}

static void phase_settle(void *arg, uint32_t part, uint32_t parts) {
    ps_world *w = arg;
    uint32_t lo, hi, i;
    chunk(w, part, parts, &lo, &hi);
    ps_motion_settle(w, lo, hi);
    if (w->nlights)
        for (i = lo; i < hi; i++) ps_motion_light(w, i);
}

/* Once every velocity goal is proposed: the scripted robots' goals, then the contacts (which
 * reach as far as the longest step), then the lights where the robots ended. */
static void settle(ps_world *w) {
    float most;
    uint32_t k;
    if (!moving(w)) return;
    most = ps_motion_drive(w);
    for (k = 0; k < w->nworkers; k++)
        if (w->workers[k].max_step > most) most = w->workers[k].max_step;
    w->max_step = most;
    run_phase(w, phase_settle);
}

/* The facts of the world a run can count on until the host next has control: a perfect radio,
 * and one interval for everyone. */
static void run_facts(ps_world *w) {
    uint32_t i, one = 1;
    w->perfect = !(w->loss > 0.0f || w->loss_growth > 0.0f || w->delay_us || w->traced || w->noise != 0.0f);
    for (i = 0; i < w->n && one; i++)
        one = w->period[i] == w->period[0] && w->jitter[i] == 0.0f && w->drift[i] == 0.0f;
    w->period_us = one && w->n ? ps_clock_next(w, 0, 0) : 0;   /* the same for every robot, then */
    /* the host may have moved rounds (phases, reboots) or reset robots' rings since the
     * latest tick */
    w->latest_next = 0;
    w->oldest_sent = INT64_MAX;
    for (i = 0; i < w->n; i++) {
        if (w->next_us[i] > w->latest_next) w->latest_next = w->next_us[i];
        if (w->pub_sent[i] < w->oldest_sent) w->oldest_sent = w->pub_sent[i];
    }
}

uint32_t ps_world_run(ps_world *w, uint32_t ticks) {
    uint32_t t, k;
    uint64_t last;
    run_facts(w);
    for (t = 0; t < ticks; t++) {
        /* still robots get exact lists, built once; moving ones lists with the skin, built again
         * once a robot has moved half of it (or, with no skin, they query the fresh grid) */
        int moved;
        if (w->csr_valid && w->lists_exact && w->csr_vec_x &&  /* the host turned a robot */
            memcmp(w->heading, w->list_heading, (size_t)w->n * sizeof(float)) != 0)
            w->csr_valid = 0;
        moved = regrid(w);
        if (w->csr_needed <= w->csr_cap && (!w->csr_valid || (!moved && !w->lists_exact))) {
            if (!moved)
                build_csr(w, 1);
            else if (w->skin > 0.0f && w->list_pos)
                build_csr(w, 0);
        }
        w->fast = w->perfect && w->csr_valid && !w->machine;
        /* the latest round of the tick is at tick_end - 1 at most, and at no robot's next
         * round time later than its start (a sync world: every round is at the start): if even
         * then the oldest message is fresh, every listed neighbour is heard */
        last = w->now_us + w->tick_us - 1u;
        if (w->latest_next < last) last = w->latest_next > w->now_us ? w->latest_next : w->now_us;
        w->all_fresh = w->fast && (int64_t)last - w->oldest_sent <= (int64_t)w->timeout_us;
        run_rounds(w);
        w->latest_next = 0;
        for (k = 0; k < w->nworkers; k++) {
            w->failed = (uint32_t)((int64_t)w->failed + w->workers[k].failed_delta);
            w->failed_rounds += w->workers[k].failed_rounds;
            w->process_drops += w->workers[k].drops;
            w->refused += w->workers[k].refused;
            if (w->workers[k].latest_next > w->latest_next) w->latest_next = w->workers[k].latest_next;
        }
        run_phase(w, phase_commit);
        settle(w);
        w->oldest_sent = INT64_MAX;
        for (k = 0; k < w->nworkers; k++)
            if (w->workers[k].oldest_sent < w->oldest_sent) w->oldest_sent = w->workers[k].oldest_sent;
        w->now_us += w->tick_us;
        w->ticks++;
    }
    return w->failed;
}

uint32_t ps_world_neighbours(ps_world *w, uint32_t i, uint32_t *idx, float *range, uint32_t cap) {
    uint32_t m, k;
    ps_world_regrid(w);
    m = ps_grid_query(&w->grid, w->grid_pos, i, w->comm_range, cap, idx, range);
    if (idx)
        for (k = 0; k < m; k++) range[k] = sqrtf(range[k]);
    return m;
}

uint64_t ps_world_links(ps_world *w, uint32_t *pairs, uint64_t cap, uint32_t *idx, float *d2) {
    uint64_t m = 0;
    uint32_t i, k;
    ps_world_regrid(w);
    for (i = 0; i < w->n; i++) {
        uint32_t d;
        if (!w->alive[i]) continue;
        d = ps_grid_query(&w->grid, w->grid_pos, i, w->comm_range, w->n, idx, d2);
        for (k = 0; k < d; k++) {
            const uint32_t j = idx[k];
            if (j <= i || !w->alive[j]) continue;
            if (m < cap) {
                pairs[2 * m] = i;
                pairs[2 * m + 1] = j;
            }
            m++;
        }
    }
    return m;
}

uint32_t ps_world_max_degree(ps_world *w, uint64_t *total) {
    uint32_t i, most = 0;
    uint64_t sum = 0;
    const int moved = regrid(w);
    if (!moved && w->csr_valid && w->lists_exact) {  /* the lists say it */
        for (i = 0; i < w->n; i++) {
            const uint32_t d = w->csr_start[i + 1] - w->csr_start[i];
            if (d > most) most = d;
        }
        sum = w->csr_start[w->n];
    } else if (w->csr_valid) {  /* a moving world's lists stay: count by the grid here */
        for (i = 0; i < w->n; i++) {
            const uint32_t d = ps_grid_query(&w->grid, w->grid_pos, i, w->comm_range, 0, NULL, NULL);
            if (d > most) most = d;
            sum += d;
        }
    } else {  /* no lists to keep: count into csr_start, on the pool's threads, for build_csr */
        w->lists_exact = 1;
        run_phase(w, phase_count);
        w->counts_valid = 1;
        for (i = 0; i < w->n; i++) {
            const uint32_t d = w->csr_start[i + 1];
            if (d > most) most = d;
            sum += d;
        }
    }
    if (total) *total = sum;
    return most;
}

void ps_world_lists(ps_world *w) {
    if (!regrid(w) && w->csr_valid) return;
    if (w->csr_needed <= w->csr_cap) build_csr(w, 1);
}

const ps_vm *ps_world_vm(const ps_world *w, uint32_t i) {
    return ps_vm_of(w, i);
}
