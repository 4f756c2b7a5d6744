/* The thread pool: wl_parallel_run (the caller is worker 0, the others pthreads, joined before
 * it returns), wl_parallel_start/join (all workers in the background) and the default worker
 * count. A thread that cannot be started has its share run inline, so the work always happens. */
#define _POSIX_C_SOURCE 200809L
#include <pthread.h>
#include <stdlib.h>
#include <unistd.h>

#include "core/parallel.h"

typedef struct par_arg {
    void (*fn)(void *, unsigned);
    void *shared;
    unsigned k;
} par_arg;

static void *par_main(void *p)
{
    par_arg *a = p;
    a->fn(a->shared, a->k);
    return NULL;
}

#define WL_MAX_THREADS 64

void wl_parallel_run(unsigned threads, void (*fn)(void *shared, unsigned k), void *shared)
{
    if (threads < 1) threads = 1;
    if (threads > WL_MAX_THREADS) threads = WL_MAX_THREADS;
    pthread_t tid[WL_MAX_THREADS];
    par_arg args[WL_MAX_THREADS];
    int started[WL_MAX_THREADS] = {0};
    for (unsigned k = 1; k < threads; k++) {
        args[k] = (par_arg){fn, shared, k};
        started[k] = pthread_create(&tid[k], NULL, par_main, &args[k]) == 0;
    }
    fn(shared, 0);
    for (unsigned k = 1; k < threads; k++) {
        if (started[k])
            pthread_join(tid[k], NULL);
        else
            fn(shared, k);
    }
}

typedef struct par_impl {
    pthread_t tid[WL_MAX_THREADS];
    par_arg args[WL_MAX_THREADS];
    int started[WL_MAX_THREADS];
} par_impl;

wl_result wl_parallel_start(wl_parallel *p, unsigned threads, void (*fn)(void *shared, unsigned k),
                            void *shared)
{
    if (threads < 1) threads = 1;
    if (threads > WL_MAX_THREADS) threads = WL_MAX_THREADS;
    par_impl *im = calloc(1, sizeof *im);
    p->impl = im;
    p->threads = threads;
    if (!im) return WL_ERROR_OUT_OF_MEMORY;
    for (unsigned k = 0; k < threads; k++) {
        im->args[k] = (par_arg){fn, shared, k};
        im->started[k] = pthread_create(&im->tid[k], NULL, par_main, &im->args[k]) == 0;
        if (!im->started[k]) fn(shared, k);
    }
    return WL_OK;
}

void wl_parallel_join(wl_parallel *p)
{
    par_impl *im = p->impl;
    if (!im) return;
    for (unsigned k = 0; k < p->threads; k++)
        if (im->started[k]) pthread_join(im->tid[k], NULL);
    free(im);
    p->impl = NULL;
}

unsigned wl_default_threads(void)
{
    long c = sysconf(_SC_NPROCESSORS_ONLN);
    return c < 1 ? 1u : c > WL_MAX_THREADS ? WL_MAX_THREADS : (unsigned)c;
}
