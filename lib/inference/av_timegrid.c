/* av_timegrid: both streams on one step Δ (see av_timegrid.h). */
#include "av_timegrid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define MIN_LENGTH_S 1e-3 /* keeps log L finite for degenerate syllables */

int av_grid_steps(double seconds, double dt)
{
    if (!(seconds > 0) || !(dt > 0))
        return 0;
    return (int)floor(seconds / dt + 1e-9);
}

double av_grid_silence_db(const av_syllable *syl, int nsyl, const av_grid_options *opt)
{
    if (!isnan(opt->silence_db))
        return opt->silence_db;
    double lo = INFINITY, x[AV_NX];
    for (int i = 0; i < nsyl; i++) {
        av_grid_syllable_x(&syl[i], x);
        if (isfinite(x[AV_X_I]) && x[AV_X_I] < lo)
            lo = x[AV_X_I];
    }
    return isfinite(lo) ? lo - opt->silence_margin_db : NAN;
}

void av_grid_syllable_x(const av_syllable *syl, double x[AV_NX])
{
    double len = syl->length > 0 ? syl->length : syl->end - syl->start;
    double ref = syl->f0_ref_hz > 0 ? syl->f0_ref_hz : 1.0;
    x[AV_X_F0] = syl->f0_hz > 0 ? log(syl->f0_hz / ref) : NAN;
    x[AV_X_I] = syl->intensity_db - syl->level_db;
    x[AV_X_L] = log(len > MIN_LENGTH_S ? len : MIN_LENGTH_S);
}

void av_grid_silence_x(double gap_s, double silence_db, const av_grid_options *opt,
                       double x[AV_NX])
{
    double len = gap_s < opt->max_gap_s ? gap_s : opt->max_gap_s;
    x[AV_X_F0] = NAN;
    x[AV_X_I] = silence_db;
    x[AV_X_L] = log(len > MIN_LENGTH_S ? len : MIN_LENGTH_S);
}

int av_grid_prosody(const av_syllable *syl, int nsyl, double silence_db,
                    const av_grid_options *opt, int n, double *x, av_error *err)
{
    if (!(opt->dt > 0) || n < 0)
        return av_error_set(err, "time grid: step %g s and %d steps", opt->dt, n);
    if (isnan(silence_db))
        return av_error_set(err, "time grid: the silence intensity is not resolved");
    for (int i = 0; i < nsyl; i++) {
        if (!(syl[i].end >= syl[i].start) || !isfinite(syl[i].intensity_db))
            return av_error_set(err, "time grid: syllable %d (%.3f-%.3f s) is malformed", i,
                                syl[i].start, syl[i].end);
        if (i > 0 && syl[i].start < syl[i - 1].start)
            return av_error_set(err, "time grid: syllable %d starts at %.3f s, before "
                                "syllable %d (%.3f s): not sorted", i, syl[i].start, i - 1,
                                syl[i - 1].start);
    }
    double total = n * opt->dt;
    int s = 0; /* first syllable that has not ended before the current instant */
    for (int t = 0; t < n; t++) {
        double tc = (t + 0.5) * opt->dt;
        while (s < nsyl && syl[s].end <= tc)
            s++;
        double *xt = x + (size_t)t * AV_NX;
        if (s < nsyl && syl[s].start <= tc) {
            av_grid_syllable_x(&syl[s], xt);
            continue;
        }
        double gap_start = s > 0 ? syl[s - 1].end : 0.0;
        double gap_end = s < nsyl ? syl[s].start : total;
        av_grid_silence_x(gap_end - gap_start, silence_db, opt, xt);
    }
    return 0;
}

int av_grid_kinematics(const av_library *lib, int clip, const av_grid_options *opt, int n,
                       double *y, int *segment, av_error *err)
{
    if (clip < 0 || clip >= lib->nclips)
        return av_error_set(err, "time grid: clip %d not in library '%s'", clip, lib->name);
    const av_clip *c = &lib->clips[clip];
    if (!(opt->dt > 0) || n < 0 || n > av_grid_steps(c->nframes * c->frame_time, opt->dt))
        return av_error_set(err, "time grid: %d steps of %g s do not fit in clip '%s' "
                            "(%.2f s)", n, opt->dt, c->name, c->nframes * c->frame_time);
    int g = c->first_segment, end = c->first_segment + c->nsegments;
    for (int t = 0; t < n; t++) {
        int f = (int)floor((t + 0.5) * opt->dt / c->frame_time);
        f = f < c->nframes ? f : c->nframes - 1;
        while (g < end && lib->segments[g].last < f)
            g++;
        if (g >= end || lib->segments[g].first > f)
            return av_error_set(err, "time grid: frame %d of clip '%s' is in no segment", f,
                                c->name);
        memcpy(y + (size_t)t * AV_NPARAMS, lib->segments[g].param,
               AV_NPARAMS * sizeof *y);
        if (segment)
            segment[t] = g;
    }
    return 0;
}

int av_grid_build(av_grid *g, const av_library *lib, int clip, const av_syllable *syl,
                  int nsyl, double audio_seconds, double silence_db,
                  const av_grid_options *opt, av_error *err)
{
    memset(g, 0, sizeof *g);
    if (clip < 0 || clip >= lib->nclips)
        return av_error_set(err, "time grid: clip %d not in library '%s'", clip, lib->name);
    const av_clip *c = &lib->clips[clip];
    int nm = av_grid_steps(c->nframes * c->frame_time, opt->dt);
    int na = av_grid_steps(audio_seconds, opt->dt);
    int n = nm < na ? nm : na;
    if (n < 1)
        return av_error_set(err, "time grid: clip '%s' (%.2f s) and its audio (%.2f s) "
                            "overlap by less than one step", c->name,
                            c->nframes * c->frame_time, audio_seconds);
    g->n = n;
    g->dt = opt->dt;
    g->x = malloc((size_t)n * AV_NX * sizeof *g->x);
    g->y = malloc((size_t)n * AV_NPARAMS * sizeof *g->y);
    g->segment = malloc((size_t)n * sizeof *g->segment);
    if (!g->x || !g->y || !g->segment) {
        av_grid_free(g);
        return av_error_set(err, "time grid: out of memory for %d steps", n);
    }
    if (av_grid_prosody(syl, nsyl, silence_db, opt, n, g->x, err) != 0 ||
        av_grid_kinematics(lib, clip, opt, n, g->y, g->segment, err) != 0) {
        av_grid_free(g);
        return -1;
    }
    return 0;
}

void av_grid_free(av_grid *g)
{
    free(g->x);
    free(g->y);
    free(g->segment);
    memset(g, 0, sizeof *g);
}
