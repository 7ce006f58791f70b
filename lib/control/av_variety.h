/* av_variety: does the controller play a variety of motion, or a loop?
 *
 * A real person never loops, and a controller that has found one cheap cycle
 * of segments plays it for a minute (issue 19 measured 4 segments looped 35
 * times). Two figures over a sequence of plays (segment indices with start
 * times):
 *   - distinct share: distinct segments / plays, overall and for the worst
 *     window of `window_s` seconds (at least 40 % wanted over any minute);
 *   - the longest loop: the most times in a row that a cycle of 1..6
 *     segments repeats (a → b → a → b → a → b is period 2 repeated 3 times);
 *     more than 2 is a loop a viewer sees.
 */
#ifndef AV_VARIETY_H
#define AV_VARIETY_H

#define AV_VARIETY_MAX_PERIOD 6

typedef struct av_variety {
    int plays;
    double distinct_share;       /* over all plays */
    double worst_window_share;   /* the lowest share over any window (1 if none full) */
    int loop_repeats;            /* most repetitions in a row of one cycle (1: none) */
    int loop_period;             /* its length in segments */
} av_variety;

/* segments[i] starts at start_s[i] (sorted). */
void av_variety_measure(const int *segments, const double *start_s, int n, double window_s,
                        av_variety *out);

#endif
