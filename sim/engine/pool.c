/* pool.c: the persistent thread pool (see pool.h), over POSIX threads. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdlib.h>
#include "pool.h"

typedef struct helper_arg {
    struct ps_pool *pool;
    uint32_t part;
} helper_arg;

struct ps_pool {
    pthread_mutex_t lock;
    pthread_cond_t go;          /* helpers wait here for a new generation */
    pthread_cond_t done;        /* the caller waits here for pending to reach 0 */
    ps_pool_fn fn;
    void *arg;
    uint32_t threads;
    uint32_t started;           /* helpers that started (joined on destroy) */
    uint32_t pending;           /* helpers still running the current generation */
    uint64_t generation;
    int stop;
    pthread_t *helpers;         /* threads - 1 */
    helper_arg *args;           /* threads: what each helper is told (entry 0 unused) */
};

static void *helper(void *p) {
    helper_arg *h = p;
    ps_pool *pool = h->pool;
    uint64_t seen = 0;
    for (;;) {
        ps_pool_fn fn;
        void *arg;
        pthread_mutex_lock(&pool->lock);
        while (!pool->stop && pool->generation == seen) pthread_cond_wait(&pool->go, &pool->lock);
        if (pool->stop) {
            pthread_mutex_unlock(&pool->lock);
            return NULL;
        }
        seen = pool->generation;
        fn = pool->fn;
        arg = pool->arg;
        pthread_mutex_unlock(&pool->lock);
        fn(arg, h->part, pool->threads);
        pthread_mutex_lock(&pool->lock);
        if (--pool->pending == 0) pthread_cond_signal(&pool->done);
        pthread_mutex_unlock(&pool->lock);
    }
}

ps_pool *ps_pool_create(uint32_t threads) {
    ps_pool *pool;
    helper_arg *args;
    uint32_t k;
    if (threads < 1) threads = 1;
    pool = calloc(1, sizeof *pool);
    if (!pool) return NULL;
    pool->threads = threads;
    pool->helpers = calloc(threads, sizeof *pool->helpers);
    pool->args = args = calloc(threads, sizeof *args);
    if (!pool->helpers || !args || pthread_mutex_init(&pool->lock, NULL) != 0) {
        free(pool->helpers);
        free(args);
        free(pool);
        return NULL;
    }
    pthread_cond_init(&pool->go, NULL);
    pthread_cond_init(&pool->done, NULL);
    for (k = 1; k < threads; k++) {
        args[k].pool = pool;
        args[k].part = k;
        if (pthread_create(&pool->helpers[k - 1], NULL, helper, &args[k]) != 0) break;
        pool->started++;
    }
    if (pool->started != threads - 1) {
        ps_pool_destroy(pool);
        return NULL;
    }
    return pool;
}

void ps_pool_run(ps_pool *pool, ps_pool_fn fn, void *arg) {
    if (!pool || pool->threads == 1) {
        fn(arg, 0, 1);
        return;
    }
    pthread_mutex_lock(&pool->lock);
    pool->fn = fn;
    pool->arg = arg;
    pool->pending = pool->threads - 1;
    pool->generation++;
    pthread_cond_broadcast(&pool->go);
    pthread_mutex_unlock(&pool->lock);
    fn(arg, 0, pool->threads);
    pthread_mutex_lock(&pool->lock);
    while (pool->pending) pthread_cond_wait(&pool->done, &pool->lock);
    pthread_mutex_unlock(&pool->lock);
}

void ps_pool_run_here(ps_pool *pool, ps_pool_fn fn, void *arg) {
    const uint32_t parts = ps_pool_threads(pool);
    uint32_t k;
    for (k = 0; k < parts; k++) fn(arg, k, parts);
}

uint32_t ps_pool_threads(const ps_pool *pool) {
    return pool ? pool->threads : 1;
}

void ps_pool_destroy(ps_pool *pool) {
    uint32_t k;
    if (!pool) return;
    pthread_mutex_lock(&pool->lock);
    pool->stop = 1;
    pthread_cond_broadcast(&pool->go);
    pthread_mutex_unlock(&pool->lock);
    for (k = 0; k < pool->started; k++) pthread_join(pool->helpers[k], NULL);
    pthread_cond_destroy(&pool->go);
    pthread_cond_destroy(&pool->done);
    pthread_mutex_destroy(&pool->lock);
    free(pool->helpers);
    free(pool->args);
    free(pool);
}
