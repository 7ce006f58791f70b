/* av_coupling: hand speed against loudness (see av_coupling.h). */
#include "av_coupling.h"
#include "av_fk.h"
#include "av_trajectory.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ==== The two series ==== */

int av_coupling_hand_speed(const av_bvh *b, const char *name, double **speed, av_error *err)
{
    int left, right;
    *speed = NULL;
    if (av_find_hands(b, &left, &right) != 0)
        return av_error_set(err, "%s: no two hands found by name", name);
    if (b->nframes < 2)
        return av_error_set(err, "%s: fewer than 2 frames", name);
    int root = 0;
    double scale = av_detect_unit_scale(b);
    double *s = malloc((size_t)b->nframes * sizeof *s);
    double (*pos)[3] = malloc((size_t)b->njoints * sizeof *pos);
    double (*rot)[9] = malloc((size_t)b->njoints * sizeof *rot);
    if (!s || !pos || !rot) {
        free(s);
        free(pos);
        free(rot);
        return av_error_set(err, "%s: out of memory", name);
    }
    double prev[2][3] = {{0}};
    for (int f = 0; f < b->nframes; f++) {
        av_fk_frame(b, f, pos, rot);
        double cur[2][3];
        const int hand[2] = {left, right};
        for (int h = 0; h < 2; h++) {
            cur[h][0] = scale * (pos[hand[h]][0] - pos[root][0]);
            cur[h][1] = scale * pos[hand[h]][1];
            cur[h][2] = scale * (pos[hand[h]][2] - pos[root][2]);
        }
        if (f > 0) {
            double v = 0;
            for (int h = 0; h < 2; h++) {
                double dx = cur[h][0] - prev[h][0], dy = cur[h][1] - prev[h][1],
                       dz = cur[h][2] - prev[h][2];
                v += sqrt(dx * dx + dy * dy + dz * dz) / b->frame_time / 2;
            }
            s[f] = v;
        }
        memcpy(prev, cur, sizeof prev);
    }
    s[0] = s[1];
    free(pos);
    free(rot);
    *speed = s;
    return 0;
}

void av_coupling_loudness(const float *pcm, size_t n, int rate, double frame_time, int nframes,
                          double *db)
{
    for (int f = 0; f < nframes; f++) {
        size_t a = (size_t)llround(f * frame_time * rate), e = (size_t)llround((f + 1) * frame_time * rate);
        double sum = 0;
        size_t k = 0;
        for (size_t i = a; i < e && i < n; i++, k++)
            sum += (double)pcm[i] * pcm[i];
        double d = k ? 10 * log10(sum / (double)k + 1e-300) : AV_COUPLING_FLOOR_DB;
        db[f] = d < AV_COUPLING_FLOOR_DB ? AV_COUPLING_FLOOR_DB : d;
    }
}

/* ==== Statistics ==== */

double av_pearson(const double *a, const double *b, int n)
{
    double ma = 0, mb = 0;
    for (int i = 0; i < n; i++) {
        ma += a[i];
        mb += b[i];
    }
    ma /= n;
    mb /= n;
    double sab = 0, saa = 0, sbb = 0;
    for (int i = 0; i < n; i++) {
        sab += (a[i] - ma) * (b[i] - mb);
        saa += (a[i] - ma) * (a[i] - ma);
        sbb += (b[i] - mb) * (b[i] - mb);
    }
    return saa > 0 && sbb > 0 ? sab / sqrt(saa * sbb) : NAN;
}

/* Near the ends the window is cut to what exists (the mean of fewer samples). */
void av_moving_average(const double *x, int n, int w, double *out)
{
    int h = w / 2;
    double sum = 0;
    int lo = 0, hi = -1; /* the window [lo, hi] */
    for (int i = 0; i < n; i++) {
        int want_lo = i - h < 0 ? 0 : i - h, want_hi = i + (w - 1 - h) >= n ? n - 1 : i + (w - 1 - h);
        while (hi < want_hi)
            sum += x[++hi];
        while (lo < want_lo)
            sum -= x[lo++];
        out[i] = sum / (hi - lo + 1);
    }
}

void av_coupling_measure(const double *speed, const double *db, int n, double frame_time,
                         av_coupling *out)
{
    memset(out, 0, sizeof *out);
    out->frames = n;
    out->r = out->null_mean = out->null_sd = out->z = NAN;
    if (n < 3)
        return;
    int w = (int)lround(AV_COUPLING_SMOOTH_S / frame_time);
    w = w < 1 ? 1 : w;
    double *s = malloc((size_t)n * sizeof *s), *d = malloc((size_t)n * sizeof *d),
           *shifted = malloc((size_t)n * sizeof *shifted);
    if (!s || !d || !shifted) {
        free(s);
        free(d);
        free(shifted);
        return;
    }
    av_moving_average(speed, n, w, s);
    av_moving_average(db, n, w, d);
    out->r = av_pearson(s, d, n);
    int first = (int)lround(5.0 / frame_time), stepf = (int)lround(2.0 / frame_time);
    double sum = 0, sum2 = 0;
    int k = 0;
    for (int sh = first; sh <= n - first; sh += stepf) {
        for (int i = 0; i < n; i++)
            shifted[i] = s[(i + sh) % n];
        double r = av_pearson(shifted, d, n);
        if (isnan(r))
            continue;
        sum += r;
        sum2 += r * r;
        k++;
    }
    out->null_shifts = k;
    if (k > 1) {
        out->null_mean = sum / k;
        double var = (sum2 - sum * sum / k) / (k - 1);
        out->null_sd = sqrt(var > 0 ? var : 0);
        out->z = out->null_sd > 0 ? (out->r - out->null_mean) / out->null_sd : NAN;
    }
    free(s);
    free(d);
    free(shifted);
}

int av_coupling_of(const av_bvh *b, const char *name, const float *pcm, size_t n, int rate,
                   av_coupling *out, av_error *err)
{
    double *speed;
    if (av_coupling_hand_speed(b, name, &speed, err) != 0)
        return -1;
    int frames = b->nframes;
    int audio_frames = (int)floor((double)n / rate / b->frame_time);
    if (audio_frames < frames)
        frames = audio_frames;
    double *db = malloc((size_t)(frames > 0 ? frames : 1) * sizeof *db);
    if (!db) {
        free(speed);
        return av_error_set(err, "%s: out of memory", name);
    }
    av_coupling_loudness(pcm, n, rate, b->frame_time, frames, db);
    av_coupling_measure(speed, db, frames, b->frame_time, out);
    free(speed);
    free(db);
    return 0;
}
