/* motion.c: the physical world: movement, walls, obstacles, robot-robot contact, scripted
 * robots and lights.
 *
 * A tick's motion is two passes over the robots, so that it is the same whatever the threads:
 *   1. propose: each alive robot's goal is where its velocity goal (robot frame, turned by its
 *      heading, clamped to max_speed) carries it in one tick, or where its script puts it at the
 *      tick's end (driven robots, at most max_speed * tick away when max_speed > 0). A goal whose
 *      disk would overlap the arena's walls or an obstacle is refused (goal = where it is) and
 *      raises bump. Only the end point is tested: a robot faster than an obstacle's size per
 *      tick could pass through it.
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

static int overlaps(const ps_world *w, float x, float y) {
    const float r = w->radius;
    uint32_t k;
    if (w->has_arena && (x - r < w->arena[0] || y - r < w->arena[1] || x + r > w->arena[2] || y + r > w->arena[3]))
        return 1;
    for (k = 0; k < w->ncircles; k++) {
        const float *c = w->circles + 3 * (size_t)k;
        const float dx = x - c[0], dy = y - c[1], rr = c[2] + r;
        if (dx * dx + dy * dy < rr * rr) return 1;
    }
    for (k = 0; k < w->nrects; k++) {
        const float *q = w->rects + 4 * (size_t)k;
        const float dx = x - clampf(x, q[0], q[2]), dy = y - clampf(y, q[1], q[3]);
        if ((x > q[0] && x < q[2] && y > q[1] && y < q[3]) || dx * dx + dy * dy < r * r) return 1;
    }
    return 0;
}

/* Robot i's goal at (nx, ny), if finite and clear of walls and obstacles; its length, or 0. */
static float aim(ps_world *w, uint32_t i, float nx, float ny) {
    const float *p = w->pos + 2 * (size_t)i;
    float dx, dy;
    if (!isfinite(nx) || !isfinite(ny) || overlaps(w, nx, ny)) {
        w->bump[i] = 1.0f;
        return 0.0f;
    }
    w->goal[2 * (size_t)i] = nx;
    w->goal[2 * (size_t)i + 1] = ny;
    dx = nx - p[0];
    dy = ny - p[1];
    return sqrtf(dx * dx + dy * dy);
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
        if (speed > w->max_speed) {
            const float s = w->max_speed / speed;
            wx *= s;
            wy *= s;
        }
        step = aim(w, i, p[0] + wx * dt, p[1] + wy * dt);
        if (step > most) most = step;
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
        step = aim(w, i, p[0] + dx, p[1] + dy);
        if (step > most) most = step;
    }
    return most;
}

/* Whether robot i, moving from (ox, oy) to (nx, ny), would newly overlap a disk at q. */
static int blocks(float ox, float oy, float nx, float ny, const float *q, float d2) {
    const float ax = nx - q[0], ay = ny - q[1], bx = ox - q[0], by = oy - q[1];
    const float now = ax * ax + ay * ay;
    return now < d2 && now < bx * bx + by * by;
}

void ps_motion_settle(ps_world *w, uint32_t lo, uint32_t hi) {
    const ps_grid *g = &w->grid;
    const float *old = w->grid_pos, *goal = w->goal;  /* grid_pos: the positions at the tick's start */
    const float contact = 2.0f * w->radius, d2 = contact * contact;
    uint32_t i;
    for (i = lo; i < hi; i++) {
        const float ox = old[2 * (size_t)i], oy = old[2 * (size_t)i + 1];
        const float nx = goal[2 * (size_t)i], ny = goal[2 * (size_t)i + 1];
        float sx, sy;
        uint32_t span[4], cx, cy;
        int free = 1;
        if (nx == ox && ny == oy) continue;
        if (contact > 0.0f && g->cell_of[i] != PS_GRID_NOWHERE) {
            /* j can block i only within contact + i's step + the longest step of this tick */
            sx = nx - ox;
            sy = ny - oy;
            ps_grid_cells(g, ox, oy, contact + sqrtf(sx * sx + sy * sy) + w->max_step, span);
            for (cy = span[1]; cy <= span[3] && free; cy++)
                for (cx = span[0]; cx <= span[2] && free; cx++) {
                    const uint32_t c = cy * g->cols + cx;
                    uint32_t k;
                    for (k = g->cell_start[c]; k < g->cell_start[c + 1]; k++) {
                        const uint32_t j = g->order[k];
                        const float *qo = old + 2 * (size_t)j, *qn = goal + 2 * (size_t)j;
                        if (j == i) continue;
                        if (blocks(ox, oy, nx, ny, qo, d2) ||
                            ((qn[0] != qo[0] || qn[1] != qo[1]) && blocks(ox, oy, nx, ny, qn, d2))) {
                            free = 0;
                            break;
                        }
                    }
                }
        }
        if (free) {
            w->pos[2 * (size_t)i] = nx;
            w->pos[2 * (size_t)i + 1] = ny;
        } else {
            w->bump[i] = 1.0f;
        }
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
