/* motion.c: the physical world: movement, walls, obstacles and lights.
 *
 * Once per tick every alive robot moves by its velocity goal (robot frame, turned into the
 * world's by its heading, clamped to max_speed) times the tick. A move whose end point would
 * overlap the arena's walls or an obstacle (a disk of the robot's radius against a circle or a
 * rectangle) is not made and raises the robot's bump sensor. Robots do not collide with each
 * other. Only the end point is tested: a robot faster than an obstacle's size per tick could
 * pass through it.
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

void ps_motion_move(ps_world *w, uint32_t i) {
    float *p = w->pos + 2 * (size_t)i;
    const float vx = w->velocity[2 * (size_t)i], vy = w->velocity[2 * (size_t)i + 1];
    const float h = w->heading[i], dt = (float)w->tick_us * 1e-6f;
    float cs, sn, wx, wy, speed, nx, ny;
    if (!(w->max_speed > 0.0f) || (vx == 0.0f && vy == 0.0f) || !isfinite(vx) || !isfinite(vy)) return;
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
    nx = p[0] + wx * dt;
    ny = p[1] + wy * dt;
    if (!isfinite(nx) || !isfinite(ny) || overlaps(w, nx, ny)) {
        w->bump[i] = 1.0f;
        return;
    }
    p[0] = nx;
    p[1] = ny;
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
