/* Private to the library: the thread pool of the host-side loops (precompute, reference,
 * environment filtering, vertex views): fn(shared, k) on k = 0 .. threads - 1, pthreads, no
 * queue. Needs no ray tracer. */
#ifndef WL_PARALLEL_H
#define WL_PARALLEL_H

#include "wavelight.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Runs fn(shared, k) for k = 0 .. threads - 1, k = 0 on the calling thread, the others on
 * pthreads (inline, in order, when a thread cannot be started); returns when all are done. */
void wl_parallel_run(unsigned threads, void (*fn)(void *shared, unsigned k), void *shared);
/* The same started in the background: wl_parallel_join waits for it. Where a thread cannot be
 * started its share runs inline in wl_parallel_start. */
typedef struct wl_parallel {
    unsigned threads;
    void *impl;
} wl_parallel;
wl_result wl_parallel_start(wl_parallel *p, unsigned threads, void (*fn)(void *shared, unsigned k),
                            void *shared);
void wl_parallel_join(wl_parallel *p);
/* Worker threads for `threads` = 0: the online cores, at most 64. */
unsigned wl_default_threads(void);

#ifdef __cplusplus
}
#endif

#endif
