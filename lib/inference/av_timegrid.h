/* av_timegrid: motion and prosody on one time step Δ.
 *
 * lib/README.md, "Time grid". The inference layer works on a fixed step Δ (default 1/15 s)
 * shared by both streams; step t covers [tΔ, (t+1)Δ) and takes the values
 * found at its centre (t + ½)Δ:
 *
 *   Y_t  the 6 normalised kinematic parameters of the motion segment
 *        covering that instant (av_library, one clip);
 *   x_t  the prosody features of the syllable covering it (av_syllable),
 *        relative to the speaker (its running references, av_syllable.h):
 *          x[AV_X_F0] = log(F0 / the speaker's running median F0), NAN when
 *                       unvoiced — NAN means "missing": the GMM
 *                       marginalises it (lib/README.md, "Prosody")
 *          x[AV_X_I]  = mean intensity − the speaker's running level, dB
 *          x[AV_X_L]  = log syllable length, seconds
 *        Logs because F0 and lengths are positive and skewed; the GMM then
 *        sees roughly symmetric clusters.
 *
 * Steps between syllables are silence, a value of their own: unvoiced (F0
 * NAN), intensity `silence_db`, and length the log of the gap's length,
 * capped at `max_gap_s` (a long pause looks like any long pause). With
 * silence_db = NAN ("auto"), training resolves it once, as the quietest
 * training syllable (relative to its level) minus `silence_margin_db`, and the model stores the
 * number so that live input is mapped the same way. Online, a gap that is
 * still open has the length elapsed so far.
 */
#ifndef AV_TIMEGRID_H
#define AV_TIMEGRID_H

#include "av_error.h"
#include "av_library.h"
#include "av_syllable.h"

enum { AV_X_F0, AV_X_I, AV_X_L, AV_NX };

typedef struct av_grid_options {
    double dt;                /* Δ, seconds */
    double silence_db;        /* intensity of a silent step; NAN: auto */
    double silence_margin_db; /* auto: this far below the quietest syllable */
    double max_gap_s;         /* silence lengths are capped here */
} av_grid_options;

#define AV_GRID_OPTIONS_DEFAULT {1.0 / 15, NAN, 6.0, 2.0}

/* The number of whole steps in `seconds`. */
int av_grid_steps(double seconds, double dt);

/* silence_db itself, or when NAN the auto value for these syllables
 * (NAN again if there are none). */
double av_grid_silence_db(const av_syllable *syl, int nsyl, const av_grid_options *opt);

/* The feature vector of one syllable, and of a silence of gap_s seconds. */
void av_grid_syllable_x(const av_syllable *syl, double x[AV_NX]);
void av_grid_silence_x(double gap_s, double silence_db, const av_grid_options *opt,
                       double x[AV_NX]);

/* x (n × AV_NX) for steps 0..n-1 from syllables sorted by start time;
 * silence_db must be resolved (not NAN). */
int av_grid_prosody(const av_syllable *syl, int nsyl, double silence_db,
                    const av_grid_options *opt, int n, double *x, av_error *err);

/* y (n × AV_NPARAMS) and, when not NULL, the covering segment's index for
 * steps 0..n-1 of one clip of a library. n must fit in the clip. */
int av_grid_kinematics(const av_library *lib, int clip, const av_grid_options *opt, int n,
                       double *y, int *segment, av_error *err);

/* Both streams of one (clip, recording) pair; n = the shorter of the two. */
typedef struct av_grid {
    int n;
    double dt;
    double *x;     /* n × AV_NX */
    double *y;     /* n × AV_NPARAMS */
    int *segment;  /* n */
} av_grid;

int av_grid_build(av_grid *g, const av_library *lib, int clip, const av_syllable *syl,
                  int nsyl, double audio_seconds, double silence_db,
                  const av_grid_options *opt, av_error *err);
void av_grid_free(av_grid *g);

#endif
