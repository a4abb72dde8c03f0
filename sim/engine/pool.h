/* pool.h: a persistent pool of worker threads for the world's phases.
 *
 * ps_pool_create starts threads - 1 helper threads once; each ps_pool_run then runs fn on parts
 * 0 .. threads - 1 (part 0 on the calling thread) and returns when all are done, so a tick's
 * phases cost two wake-ups each, not thread creation. The pool is the only memory the
 * simulator's C allocates.
 *
 * bindings/ffi_build.py reads this header for the Python bindings: keep it plain declarations.
 */
#ifndef PS_POOL_H
#define PS_POOL_H

#include <stdint.h>

typedef struct ps_pool ps_pool;
typedef void (*ps_pool_fn)(void *arg, uint32_t part, uint32_t parts);

/* A pool of `threads` (>= 1) threads counting the caller, or NULL if threads could not start. */
ps_pool *ps_pool_create(uint32_t threads);
/* Run fn(arg, part, parts) for every part, each on its own thread; wait for all. */
void ps_pool_run(ps_pool *pool, ps_pool_fn fn, void *arg);
/* The same parts, one after another on the calling thread: the same results, no wake-ups. */
void ps_pool_run_here(ps_pool *pool, ps_pool_fn fn, void *arg);
/* Below this many robots the world and the baseline run their parts here: waking the helpers
 * and waiting for them costs more than the work (about 65 us a phase on a shared 2-core machine,
 * where a tick of 1,000 robots of distance-to is about 55 us). docs/performance.md */
#define PS_POOL_MIN_ROBOTS 4096
uint32_t ps_pool_threads(const ps_pool *pool);
/* Stop and join the helpers and free the pool (NULL is allowed). */
void ps_pool_destroy(ps_pool *pool);

#endif
