/* av_parallel: dynamic-scheduled parallel for (see av_parallel.h). */
#include "av_parallel.h"

#include <pthread.h>
#include <stdatomic.h>
#include <unistd.h>

typedef struct job {
    void (*fn)(void *, long, long);
    void *ctx;
    long n, block;
    atomic_long next;
} job;

static void *worker(void *arg)
{
    job *j = arg;
    for (;;) {
        long lo = atomic_fetch_add(&j->next, j->block);
        if (lo >= j->n)
            break;
        long hi = lo + j->block < j->n ? lo + j->block : j->n;
        j->fn(j->ctx, lo, hi);
    }
    return NULL;
}

int av_cpu_count(void)
{
    long n = sysconf(_SC_NPROCESSORS_ONLN);
    return n > 0 ? (int)n : 1;
}

void av_parallel_for(int threads, long n, long block, void (*fn)(void *ctx, long lo, long hi),
                     void *ctx)
{
    if (threads <= 0)
        threads = av_cpu_count();
    if (threads > 64)
        threads = 64;
    if (block < 1)
        block = 1;
    if (threads == 1 || n <= block) {
        if (n > 0)
            fn(ctx, 0, n);
        return;
    }
    job j = {.fn = fn, .ctx = ctx, .n = n, .block = block};
    atomic_init(&j.next, 0);
    pthread_t tid[64];
    int started = 0;
    for (int t = 1; t < threads; t++)
        if (pthread_create(&tid[started], NULL, worker, &j) == 0)
            started++;
    worker(&j); /* the calling thread works too */
    for (int t = 0; t < started; t++)
        pthread_join(tid[t], NULL);
}
