/* av_motion_stats: motion statistics for evaluation (see av_motion_stats.h). */
#include "av_motion_stats.h"
#include "av_kinematics.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static double hand_speed(const av_traj *t, int f, int e)
{
    const double *a = &t->pos[((size_t)f * t->neff + e) * 3];
    const double *b = &t->pos[((size_t)(f + 1) * t->neff + e) * 3];
    double dx = b[0] - a[0], dy = b[1] - a[1], dz = b[2] - a[2];
    return sqrt(dx * dx + dy * dy + dz * dz) / t->dt;
}

void av_motion_stats_compute(const av_traj *t, int first, int last, av_motion_stats *out)
{
    memset(out, 0, sizeof *out);
    out->frames = last - first + 1;
    out->seconds = out->frames * t->dt;
    long n = 0, nj = 0;
    double jerk = 0;
    for (int f = first; f < last; f++)
        for (int e = 0; e < t->neff; e++) {
            double s = hand_speed(t, f, e);
            int b = (int)(s / AV_SPEED_BIN_WIDTH);
            out->speed_hist[b < AV_SPEED_BINS ? b : AV_SPEED_BINS - 1] += 1;
            out->mean_speed += s;
            double jump = s * t->dt;
            out->max_jump_m = jump > out->max_jump_m ? jump : out->max_jump_m;
            n++;
            if (f + 3 <= last) { /* third difference of position */
                double j2 = 0;
                for (int k = 0; k < 3; k++) {
                    const double *p = &t->pos[((size_t)f * t->neff + e) * 3 + k];
                    size_t st = (size_t)t->neff * 3;
                    double d3 = p[3 * st] - 3 * p[2 * st] + 3 * p[st] - p[0];
                    j2 += d3 * d3;
                }
                jerk += sqrt(j2) / (t->dt * t->dt * t->dt);
                nj++;
            }
        }
    for (int b = 0; b < AV_SPEED_BINS && n; b++)
        out->speed_hist[b] /= n;
    out->mean_speed = n ? out->mean_speed / n : 0;
    out->mean_jerk = nj ? jerk / nj : 0;
}

double av_hellinger(const double *p, const double *q, int n)
{
    double bc = 0;
    for (int i = 0; i < n; i++)
        bc += sqrt(p[i] * q[i]);
    return sqrt(fmax(0, 1 - bc));
}

int av_motion_beats(const av_traj *t, int first, int last, double **times)
{
    int n = last - first;
    *times = NULL;
    if (n < 3)
        return 0;
    double *s = malloc((size_t)n * sizeof *s), *sm = malloc((size_t)n * sizeof *sm);
    double *out = malloc((size_t)n * sizeof *out);
    if (!s || !sm || !out) {
        free(s); free(sm); free(out);
        return 0;
    }
    for (int f = 0; f < n; f++) {
        s[f] = 0;
        for (int e = 0; e < t->neff; e++)
            s[f] += hand_speed(t, first + f, e) / t->neff;
    }
    av_smooth_gaussian(s, sm, n, 1, 0.05 / t->dt);
    /* A beat: a local minimum after a rise of at least 2x from it, peak above 0.2 m/s. */
    int nb = 0;
    double peak = 0;
    for (int f = 1; f + 1 < n; f++) {
        peak = sm[f] > peak ? sm[f] : peak;
        if (sm[f] <= sm[f - 1] && sm[f] < sm[f + 1]) {
            if (peak > 0.2 && peak > 2 * sm[f])
                out[nb++] = f * t->dt;
            peak = 0;
        }
    }
    free(s);
    free(sm);
    *times = out;
    return nb;
}

double av_beat_alignment(const double *beats, int nbeats, const double *onsets, int nonsets,
                         double sigma)
{
    if (nbeats == 0 || nonsets == 0)
        return 0;
    double score = 0;
    for (int b = 0; b < nbeats; b++) {
        double best = INFINITY;
        for (int o = 0; o < nonsets; o++)
            best = fmin(best, fabs(beats[b] - onsets[o]));
        score += exp(-best * best / (2 * sigma * sigma));
    }
    return score / nbeats;
}
