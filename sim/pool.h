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
uint32_t ps_pool_threads(const ps_pool *pool);
/* Stop and join the helpers and free the pool (NULL is allowed). */
void ps_pool_destroy(ps_pool *pool);

#endif
