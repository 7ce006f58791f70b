/* av_loop_guard: the online controller never loops (see av_loop_guard.h). */
#include "av_loop_guard.h"

void av_loop_guard_reset(av_loop_guard *lg) { lg->n = 0; }

void av_loop_guard_enter(av_loop_guard *lg, int segment)
{
    lg->recent[lg->n % AV_LOOP_HISTORY] = segment;
    lg->n++;
}

/* The i-th most recent entry (i = 1: the last). */
static int back(const av_loop_guard *lg, int i)
{
    return lg->recent[(lg->n - i) % AV_LOOP_HISTORY];
}

/* Entering b next completes REPEATS + 1 copies of a P-cycle exactly when the
 * last (REPEATS + 1) · P − 1 entries already have period P; b is then the
 * entry P back. */
int av_loop_guard_banned(const av_loop_guard *lg, int *out)
{
    int nb = 0;
    for (int P = 1; P <= AV_LOOP_MAX_PERIOD; P++) {
        int need = (AV_LOOP_MAX_REPEATS + 1) * P - 1;
        if (lg->n < need)
            break;
        int periodic = 1;
        for (int i = 1; i + P <= need && periodic; i++)
            periodic = back(lg, i) == back(lg, i + P);
        if (!periodic)
            continue;
        int b = back(lg, P), dup = 0;
        for (int j = 0; j < nb; j++)
            dup |= out[j] == b;
        if (!dup)
            out[nb++] = b;
    }
    return nb;
}
