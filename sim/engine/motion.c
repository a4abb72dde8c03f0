/* motion.c: the physical world: movement, walls, obstacles, robot-robot contact, scripted
 * robots and lights.
 *
 * A tick's motion is two passes over the robots, so that it is the same whatever the threads:
 *   1. propose: each alive robot's goal is where its velocity goal (robot frame, turned by its
 *      heading, clamped to max_speed) carries it in one tick (and, with turn_rate, the robot
 *      turns towards that goal for the tick's next one), or where its script puts it at the
 *      tick's end (driven robots, at most max_speed * tick away when max_speed > 0). A goal whose
 *      disk would run into the arena's walls, an obstacle or another robot where it stands
 *      slides along it instead: the part of the move into it is taken away (the SwarmBot's bump
 *      skirt, its low-level obstacle avoidance), for up to two of them; a goal straight into one,
 *      or into a third, stays where it is. Either raises bump. Only the end point is tested: a
 *      robot faster than an obstacle's size per tick could pass through it.
 *   2. settle: robots are disks of `radius` that do not overlap. Robot i takes its goal unless
 *      its disk there would overlap another robot j's, either where j is or where j's goal is,
 *      *and* be closer to it than i is now; then i stays and its bump is raised, like a wall.
 *      Every decision reads only the positions at the tick's start and the goals, and writes
 *      only robot i's own row. Two robots that did not overlap never come to overlap: if both
 *      take their goals, each tested the other's goal; if one stays, the other tested where it
 *      is. (Robots placed overlapping may move apart, never closer.) A failed robot is still a
 *      disk in the way, and so is a robot yet to arrive, where it will start.
 */
#include <math.h>
#include "sim_internal.h"

static float clampf(float v, float lo, float hi) {
    return v < lo ? lo : v > hi ? hi : v;
}

/* Whether a disk of the robots' radius at (x, y) would overlap the arena's walls or an obstacle;
 * if so, u is the unit normal of the first it overlaps, pointing away from it as seen from o
 * (where the robot stands), or (0, 0) when o is inside it. */
static int wall(const ps_world *w, float x, float y, const float *o, float *u) {
    const float r = w->radius;
    uint32_t k;
    u[0] = u[1] = 0.0f;
    if (w->has_arena) {
        if (x - r < w->arena[0]) u[0] = 1.0f;
        else if (x + r > w->arena[2]) u[0] = -1.0f;
        else if (y - r < w->arena[1]) u[1] = 1.0f;
        else if (y + r > w->arena[3]) u[1] = -1.0f;
        if (u[0] != 0.0f || u[1] != 0.0f) return 1;
    }
    for (k = 0; k < w->ncircles; k++) {
        const float *c = w->circles + 3 * (size_t)k;
        const float dx = x - c[0], dy = y - c[1], rr = c[2] + r;
        if (dx * dx + dy * dy < rr * rr) {
            const float ex = o[0] - c[0], ey = o[1] - c[1], len = sqrtf(ex * ex + ey * ey);
            if (len > 0.0f) {
                u[0] = ex / len;
                u[1] = ey / len;
            }
            return 1;
        }
    }
    for (k = 0; k < w->nrects; k++) {
        const float *q = w->rects + 4 * (size_t)k;
        const float dx = x - clampf(x, q[0], q[2]), dy = y - clampf(y, q[1], q[3]);
        if ((x > q[0] && x < q[2] && y > q[1] && y < q[3]) || dx * dx + dy * dy < r * r) {
            const float ex = o[0] - clampf(o[0], q[0], q[2]), ey = o[1] - clampf(o[1], q[1], q[3]);
            const float len = sqrtf(ex * ex + ey * ey);
            if (len > 0.0f) {
                u[0] = ex / len;
                u[1] = ey / len;
            }
            return 1;
        }
    }
    return 0;
}

/* Whether robot i, moving from (ox, oy) to (nx, ny), would newly overlap a disk at q: overlap it
 * and be closer to it than now. */
static int blocks(float ox, float oy, float nx, float ny, const float *q, float d2) {
    const float ax = nx - q[0], ay = ny - q[1], bx = ox - q[0], by = oy - q[1];
    const float now = ax * ax + ay * ay;
    return now < d2 && now < bx * bx + by * by;
}

/* The first robot (in the neighbour grid's order: by its cell there, then by index) whose disk
 * robot i's move from o to (nx, ny) would newly overlap: where it stands (at[] = grid_pos) and,
 * when goals is not NULL, where its goal is; or PS_GRID_NOWHERE. `beyond` is how far the others
 * may move this tick (0 for where they stand). Every robot that blocks is within the reach
 * below, so the contact grid's few candidates give the same first one as the neighbour grid's
 * cells in order. */
static uint32_t blocker(const ps_world *w, uint32_t i, const float *o, float nx, float ny, const float *goals,
                        float beyond) {
    const int fine = w->contact_grid.cell_start != NULL;
    const ps_grid *g = fine ? &w->contact_grid : &w->grid;
    const uint32_t *order_cell = w->grid.cell_of;
    const float *at = w->grid_pos;
    uint32_t best = PS_GRID_NOWHERE, best_cell = PS_GRID_NOWHERE;
    const float contact = 2.0f * w->radius, d2 = contact * contact, dx = nx - o[0], dy = ny - o[1];
    uint32_t span[4], cx, cy, k;
    if (g->cell_of[i] == PS_GRID_NOWHERE) return PS_GRID_NOWHERE;
    ps_grid_cells(g, o[0], o[1], contact + sqrtf(dx * dx + dy * dy) + beyond, span);
    for (cy = span[1]; cy <= span[3]; cy++)
        for (cx = span[0]; cx <= span[2]; cx++) {
            const uint32_t c = cy * g->cols + cx;
            for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                const uint32_t j = g->order[k];
                const float *q = at + 2 * (size_t)j;
                int hit;
                if (j == i) continue;
                hit = blocks(o[0], o[1], nx, ny, q, d2);
                if (!hit && goals) {
                    const float *qg = goals + 2 * (size_t)j;
                    hit = (qg[0] != q[0] || qg[1] != q[1]) && blocks(o[0], o[1], nx, ny, qg, d2);
                }
                if (!hit) continue;
                if (!fine) return j;  /* the neighbour grid's cells in order: the first is it */
                if (order_cell[j] < best_cell || (order_cell[j] == best_cell && j < best)) {
                    best_cell = order_cell[j];
                    best = j;
                }
            }
        }
    return best;
}

/* Robot i's move by (dx, dy), slid along what it would run into (robots where they stand, walls,
 * obstacles: the part of the move into each taken away, up to two of them; a third, or a move
 * straight into one, and it stays): its goal, and its length. *stuck is set when robots stopped
 * it dead, or all but (under a tenth of the move left). */
static float aim(ps_world *w, uint32_t i, float dx, float dy, int *stuck) {
    const float *o = w->grid_pos + 2 * (size_t)i;  /* where it stands: pos, unmoved this tick */
    const float want = dx * dx + dy * dy;
    float nx = o[0] + dx, ny = o[1] + dy;
    int slides, robot = 0;
    for (slides = 0;; slides++) {
        const uint32_t j = w->radius > 0.0f ? blocker(w, i, o, nx, ny, NULL, 0.0f) : PS_GRID_NOWHERE;
        float u[2], along;
        if (!isfinite(nx) || !isfinite(ny)) {
            w->bump[i] = 1.0f;
            return 0.0f;
        }
        if (j != PS_GRID_NOWHERE) {
            const float ux = o[0] - w->grid_pos[2 * (size_t)j], uy = o[1] - w->grid_pos[2 * (size_t)j + 1];
            const float len = sqrtf(ux * ux + uy * uy);
            u[0] = len > 0.0f ? ux / len : 0.0f;
            u[1] = len > 0.0f ? uy / len : 0.0f;
            robot = 1;
        } else if (!wall(w, nx, ny, o, u)) {
            break;
        }
        w->bump[i] = 1.0f;
        along = dx * u[0] + dy * u[1];
        if (slides == 2 || (u[0] == 0.0f && u[1] == 0.0f) || along >= 0.0f) {
            *stuck = robot;
            return 0.0f;
        }
        dx -= along * u[0];  /* only the part of the move along its edge is left */
        dy -= along * u[1];
        nx = o[0] + dx;
        ny = o[1] + dy;
    }
    /* slid to under a tenth of the move (into a robot within 6 degrees of head on): dead */
    if (robot && dx * dx + dy * dy < 0.01f * want) *stuck = 1;
    w->goal[2 * (size_t)i] = nx;
    w->goal[2 * (size_t)i + 1] = ny;
    return sqrtf(dx * dx + dy * dy);
}

/* The SwarmBot's low-level obstacle avoidance: a robot that other robots stop dead turns aside,
 * moving at an angle the seed picks between 135 and 180 degrees from its velocity goal (mostly
 * backing off), to either side, for the next 4 radius of travel, then goes on as its program says;
 * stopped while aside, it goes on at once. avoid[2i] is the distance still to go aside (0: none),
 * avoid[2i + 1] the angle. */
static float turn_aside(ps_world *w, uint32_t i, float dx, float dy) {
    float *aside = w->avoid + 2 * (size_t)i, step;
    int stuck = 0;
    if (aside[0] > 0.0f) {
        const float c = cosf(aside[1]), s = sinf(aside[1]), t = dx;
        dx = c * t - s * dy;
        dy = s * t + c * dy;
    }
    step = aim(w, i, dx, dy, &stuck);
    if (aside[0] > 0.0f) {
        aside[0] = stuck ? 0.0f : aside[0] - step;
        if (!(aside[0] > 0.0f)) aside[0] = 0.0f;
    } else if (stuck) {
        const uint32_t h = ps_hash4(w->seed, i, (uint32_t)w->now_us, PS_SALT_AVOID);
        const float turn = 3.1415927f * (1.0f - 0.25f * ps_unit(h));  /* (3 pi/4, pi] */
        aside[0] = 4.0f * w->radius;
        aside[1] = h & 1u ? turn : -turn;
    }
    return step;
}

float ps_motion_propose(ps_world *w, uint32_t lo, uint32_t hi) {
    const float dt = (float)w->tick_us * 1e-6f;
    float most = 0.0f;
    uint32_t i;
    for (i = lo; i < hi; i++) {
        const float *p = w->pos + 2 * (size_t)i;
        const float vx = w->velocity[2 * (size_t)i], vy = w->velocity[2 * (size_t)i + 1];
        const float h = w->heading[i];
        float cs, sn, wx, wy, speed, step;
        w->goal[2 * (size_t)i] = p[0];
        w->goal[2 * (size_t)i + 1] = p[1];
        if (!w->alive[i] || (w->driven && w->driven[i]) || !(w->max_speed > 0.0f) || (vx == 0.0f && vy == 0.0f) ||
            !isfinite(vx) || !isfinite(vy))
            continue;
        cs = h == 0.0f ? 1.0f : cosf(h);
        sn = h == 0.0f ? 0.0f : sinf(h);
        wx = cs * vx - sn * vy;
        wy = sn * vx + cs * vy;
        speed = sqrtf(wx * wx + wy * wy);
        if (!isfinite(speed)) {  /* too fast to square in float: its direction, at top speed */
            const float m = fabsf(wx) > fabsf(wy) ? fabsf(wx) : fabsf(wy);
            wx /= m;
            wy /= m;
            speed = sqrtf(wx * wx + wy * wy);
        }
        if (speed > w->max_speed) {
            const float s = w->max_speed / speed;
            wx *= s;
            wy *= s;
        }
        step = turn_aside(w, i, wx * dt, wy * dt);
        if (step > most) most = step;
        if (w->turn_rate > 0.0f) {
            /* then it turns towards the goal, at turn_rate times the sine of the angle to it (a
             * differential drive: the goal's sideways part turns it), by the goal in its frame */
            const float m = fabsf(vx) > fabsf(vy) ? fabsf(vx) : fabsf(vy), ux = vx / m, uy = vy / m;
            w->heading[i] = ps_wrap_pi(h + w->turn_rate * dt * (uy / sqrtf(ux * ux + uy * uy)));
        }
    }
    return most;
}

/* Where robot k's script is at time t (seconds): its waypoints linearly interpolated, the first
 * before it starts and the last after it ends. */
static void script_at(const ps_world *w, uint32_t k, float t, float *x, float *y) {
    const float *path = w->drive_path;
    uint32_t lo = w->drive_start[k], hi = w->drive_start[k + 1] - 1u;
    const float *a, *b;
    float f;
    if (t <= path[3 * (size_t)lo] || lo == hi) {
        *x = path[3 * (size_t)lo + 1];
        *y = path[3 * (size_t)lo + 2];
        return;
    }
    if (t >= path[3 * (size_t)hi]) {
        *x = path[3 * (size_t)hi + 1];
        *y = path[3 * (size_t)hi + 2];
        return;
    }
    while (hi - lo > 1u) {  /* path[lo].t < t < path[hi].t */
        const uint32_t mid = lo + (hi - lo) / 2u;
        if (path[3 * (size_t)mid] < t) lo = mid; else hi = mid;
    }
    a = path + 3 * (size_t)lo;
    b = path + 3 * (size_t)hi;
    f = (t - a[0]) / (b[0] - a[0]);  /* the host keeps times increasing: b[0] > a[0] here */
    *x = a[1] + f * (b[1] - a[1]);
    *y = a[2] + f * (b[2] - a[2]);
}

float ps_motion_drive(ps_world *w) {
    const float dt = (float)w->tick_us * 1e-6f, reach = w->max_speed * dt;
    const float t_end = (float)((double)(w->now_us + w->tick_us) * 1e-6);
    float most = 0.0f;
    uint32_t k;
    for (k = 0; k < w->ndriven; k++) {
        const uint32_t i = w->drive_robot[k];
        const float *p = w->pos + 2 * (size_t)i;
        float x, y, dx, dy, len, step;
        int stuck = 0;  /* a script does not turn aside: it waits */
        if (!w->alive[i]) continue;
        script_at(w, k, t_end, &x, &y);
        dx = x - p[0];
        dy = y - p[1];
        len = sqrtf(dx * dx + dy * dy);
        if (len == 0.0f) continue;
        if (reach > 0.0f && len > reach) {  /* the script outruns the robot: as fast as it goes */
            dx *= reach / len;
            dy *= reach / len;
        }
        step = aim(w, i, dx, dy, &stuck);
        if (step > most) most = step;
    }
    return most;
}

void ps_motion_settle(ps_world *w, uint32_t lo, uint32_t hi) {
    const float *old = w->grid_pos, *goal = w->goal;  /* grid_pos: the positions at the tick's start */
    uint32_t i;
    for (i = lo; i < hi; i++) {
        const float *o = old + 2 * (size_t)i, *g = goal + 2 * (size_t)i;
        if (g[0] == o[0] && g[1] == o[1]) continue;
        /* another robot can block i only within contact + i's step + the tick's longest step */
        if (w->radius > 0.0f && blocker(w, i, o, g[0], g[1], goal, w->max_step) != PS_GRID_NOWHERE) {
            w->bump[i] = 1.0f;
            continue;
        }
        w->pos[2 * (size_t)i] = g[0];
        w->pos[2 * (size_t)i + 1] = g[1];
    }
}

void ps_motion_light(ps_world *w, uint32_t i) {
    const float x = w->pos[2 * (size_t)i], y = w->pos[2 * (size_t)i + 1];
    float best = 0.0f;
    uint32_t k;
    for (k = 0; k < w->nlights; k++) {
        const float *s = w->lights + 5 * (size_t)k;
        const float dx = x - s[1], dy = y - s[2], d2 = dx * dx + dy * dy, r2 = s[3] * s[3];
        const float v = s[0] == 0.0f ? (d2 <= r2 ? s[4] : 0.0f) : s[4] / (1.0f + d2 / r2);
        if (v > best) best = v;
    }
    w->light[i] = best < 1.0f ? best : 1.0f;
}
