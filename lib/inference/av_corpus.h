/* av_corpus: a training corpus of (motion, speech) pairs on the time grid.
 *
 * What `avatar model train` and `avatar model eval` read (lib/README.md, "Time
 * grid" and "Inference layer"): each pair is one BVH take and the recording of the
 * speech it goes with. Loading a corpus
 *   - builds one motion library of all the takes (av_library: one clip per
 *     pair, in the order given), normalised with the W, B the caller gives or
 *     else fitted on the whole corpus — the model stores them;
 *   - runs the prosody front-end offline over each recording (PCM pitch
 *     tracker, the front-end's default options) to get its syllables;
 *   - splits each pair's steps: the first (1 − holdout) train, the LAST
 *     `holdout` fraction is held out for evaluation (av_corpus_split: the
 *     same formula for training and evaluation, so they agree);
 *   - resolves the silence intensity on the training part only (unless the
 *     caller fixes it, as evaluation does with the model's);
 *   - puts both streams on the grid (av_grid_build).
 * The normalisation W, B is a z-score over all segments of all takes,
 * held-out part included: it is a fixed affine rescaling of Y, not a fit
 * that could favour one model over another in the evaluation.
 *
 * A motion-only take (audio NULL) adds motion the kinematic HMM, which needs
 * no speech, learns from (lib/README.md, "Inference layer"): its grid has y and no
 * x, all of it in the training part; the prosody clusters and the CRF never see it,
 * and evaluation skips it. At least one pair must have speech.
 *
 * A pair whose motion and audio durations disagree by more than
 * max(1 s, mismatch_fraction × the longer) is rejected: the two files are
 * probably not of the same take.
 *
 * Manifest (JSON), paths relative to the manifest's directory:
 *   {"pairs": [{"motion": "a.bvh", "audio": "a.wav"}, ...],
 *    "holdout": 0.25, "states": 6, "clusters": 4, "window": 4,
 *    "step": 0.0667, "seed": 1}          -- all but "pairs" optional
 */
#ifndef AV_CORPUS_H
#define AV_CORPUS_H

#include "av_library.h"
#include "av_prosody.h"
#include "av_timegrid.h"
#include "av_train.h"

typedef struct av_pair {
    char *motion;  /* a motion file (BVH or ZEGGS .npy) */
    char *audio;   /* a recording av_audio_file reads; NULL: a motion-only take */
} av_pair;

typedef struct av_corpus_options {
    av_grid_options grid;       /* silence_db NAN: resolved on the training part */
    double holdout;             /* 0..1 (1: all held out, for evaluation) */
    double mismatch_fraction;   /* see above */
    const av_norm *norm;        /* NULL: fit W, B on the corpus */
    av_prosody_options prosody; /* .f0 must be AV_F0_PCM or AV_F0_NONE */
} av_corpus_options;

#define AV_CORPUS_OPTIONS_DEFAULT \
    {AV_GRID_OPTIONS_DEFAULT, 0.25, 0.1, NULL, AV_PROSODY_OPTIONS_DEFAULT}

typedef struct av_corpus_pair {
    av_grid grid;          /* all steps of the pair */
    int ntrain;            /* steps 0..ntrain-1 train, ntrain..n-1 are held out */
    int nsyllables;
    double motion_seconds, audio_seconds;
} av_corpus_pair;

typedef struct av_corpus {
    int npairs;
    av_corpus_pair *pairs;
    av_library lib;        /* clip i is pair i's motion */
    av_grid_options grid;  /* silence_db resolved */
    double holdout;
} av_corpus;

/* done of total pairs; `what` names the file being read. */
typedef void (*av_corpus_progress_fn)(void *ud, const char *stage, int done, int total,
                                      const char *what);

int av_corpus_load(av_corpus *c, const av_pair *pairs, int npairs,
                   const av_corpus_options *opt, av_corpus_progress_fn progress, void *ud,
                   av_error *err);
void av_corpus_free(av_corpus *c);

/* Steps kept for training out of n: n − round(holdout · n). */
int av_corpus_split(int n, double holdout);

/* Views of the training / held-out parts: seqs must hold npairs entries;
 * returns how many were filled (pairs with an empty part are skipped). */
int av_corpus_train_seqs(const av_corpus *c, av_train_seq *seqs);
int av_corpus_heldout_seqs(const av_corpus *c, av_train_seq *seqs);

/* The syllables of a whole recording (offline run of the streaming front-end
 * at opt->rate); *syl is malloc'd, *seconds the recording's length. */
int av_corpus_syllables(const char *audio, const av_prosody_options *opt, av_syllable **syl,
                        int *nsyl, double *seconds, av_error *err);

/* ==== Manifest ==== */

typedef struct av_manifest {
    int npairs;
    av_pair *pairs;            /* resolved against the manifest's directory */
    /* Optional settings: NAN / -1 when absent. */
    double holdout, step;
    int states, clusters, window;
    long long seed;
} av_manifest;

int av_manifest_load(av_manifest *m, const char *path, av_error *err);
void av_manifest_free(av_manifest *m);

#endif
