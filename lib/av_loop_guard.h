/* av_loop_guard: the online controller never loops.
 *
 * A deterministic policy on a belief that changes slowly (a steady voice, a
 * long silence) finds the cheapest cycle through the library and plays it
 * again and again; a real person never does. The guard remembers the last
 * segments the controller entered and names, before each switch, the
 * segments that would make a cycle of 1 .. AV_LOOP_MAX_PERIOD segments repeat
 * more than AV_LOOP_MAX_REPEATS times in a row; the policy then takes its best
 * choice among the others (av_policy_decide_avoiding). At most one segment
 * per period is named, so the choice is never empty while the library has
 * more than AV_LOOP_MAX_PERIOD segments or a continue is open. Continuing a
 * segment is not an entry: it plays on, it does not repeat.
 *
 * Owned by one av_gesture; fixed size, no allocation.
 */
#ifndef AV_LOOP_GUARD_H
#define AV_LOOP_GUARD_H

#define AV_LOOP_MAX_PERIOD 6
#define AV_LOOP_MAX_REPEATS 2
#define AV_LOOP_HISTORY (AV_LOOP_MAX_PERIOD * (AV_LOOP_MAX_REPEATS + 1))

typedef struct av_loop_guard {
    int recent[AV_LOOP_HISTORY]; /* ring of entered segments */
    int n;                       /* entries so far (the ring holds the last ones) */
} av_loop_guard;

void av_loop_guard_reset(av_loop_guard *lg);
void av_loop_guard_enter(av_loop_guard *lg, int segment);
/* Writes to out (room for AV_LOOP_MAX_PERIOD) the segments whose entry next
 * would repeat a cycle too often; returns how many. */
int av_loop_guard_banned(const av_loop_guard *lg, int *out);

#endif
