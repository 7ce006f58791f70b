/* av_parallel: a parallel for-loop over threads, for the offline builders.
 *
 * Value iteration and the transition-cost table are embarrassingly parallel
 * over rows whose costs differ a lot, so work is handed out in small blocks
 * from a shared counter (dynamic scheduling). The daemon does not use this:
 * its threading is its own (server/).
 */
#ifndef AV_PARALLEL_H
#define AV_PARALLEL_H

/* Calls fn(ctx, lo, hi) over [0, n) in blocks of `block`, on `threads`
 * threads (0 = the number of online CPUs; 1 = inline). */
void av_parallel_for(int threads, long n, long block, void (*fn)(void *ctx, long lo, long hi),
                     void *ctx);

int av_cpu_count(void);

#endif
