/* av_style: tones of motion — happy, sad, tired, active — learned from real
 * styled performances.
 *
 * The same words said happily move more, and faster (paper §8; lib/README.md,
 * "Additional inputs"). A tone m is learned from motion performed in that style
 * against the same content performed neutrally: one Gaussian N(μ_m, L_m L_mᵀ)
 * over the segment parameters of the toned motion, one N(μ_0, L_0 L_0ᵀ) over the
 * neutral, and the map between them
 *     T_m(y) = μ_m + L_m L_0⁻¹ (y − μ_0).
 * The controller then prices a segment under state i by how far it lies from
 * where a toned speaker's motion would be, δ^m_a(i) = E‖T_m y − y_a‖ with
 * y ~ N(μ_i, Σ_i) — and since T_m is affine, T_m y is again Gaussian, so the
 * same quadrature (av_delta.h) does it on transformed states. One value table
 * per tone follows; at run time the policy blends them (av_mdp.h).
 *
 * Fits are kept in raw (log-scale) parameter space, measured with the model's
 * rest height, so a tone file serves any model normalised from a similar
 * corpus: av_style_states maps it into a model's normalised space.
 *
 * Data: the Bandai-Namco sets (file names DATASET_CONTENT_STYLE_NNN.bvh). The
 * default tones (AV_STYLE_DEFAULT_TONES) are the styles present in both sets,
 * or — happy, sad, angry — in dataset-1 with one take per content; each tone
 * is compared with the "normal" takes of the same datasets only, so that the
 * content mix of the two sides is the same. Aliases: dataset-2's "exhausted"
 * is tired, "elderly" is old.
 *
 * Tone file (JSON): {"format": "avatar-tones", "version": 1, "h_rest",
 * "provenance", "tones": [{"name", "files", "segments", "neutral_files",
 * "neutral_segments", "mu": [6], "chol": [36], "neutral_mu": [6],
 * "neutral_chol": [36]}]}.
 */
#ifndef AV_STYLE_H
#define AV_STYLE_H

#include "av_delta.h"
#include "av_library.h"

#define AV_STYLE_DEFAULT_TONES "active,tired,old,happy,sad,angry"
#define AV_TONE_NAME_MAX 32

typedef struct av_tone {
    char name[AV_TONE_NAME_MAX];
    int files, segments;                 /* toned data */
    int neutral_files, neutral_segments; /* the neutral data it is compared with */
    double mu[AV_NPARAMS], chol[AV_NPARAMS * AV_NPARAMS];   /* raw space */
    double mu0[AV_NPARAMS], chol0[AV_NPARAMS * AV_NPARAMS]; /* neutral, raw space */
} av_tone;

typedef struct av_toneset {
    int n;
    av_tone *tones;
    double h_rest;       /* rest height the raw parameters were measured with */
    char *provenance;    /* free text: data and command */
} av_toneset;

typedef void (*av_style_progress_fn)(void *ud, const char *what);

/* Fits the tones named in `tones` (comma-separated; NULL = the default list)
 * from the BVH files under `dirs`, measured with norm (its rest height; the
 * W, B do not matter for the raw fit). */
int av_style_fit(const char *const *dirs, int ndirs, const char *tones, const av_norm *norm,
                 av_style_progress_fn progress, void *ud, av_toneset *out, av_error *err);

/* Gaussian over weighted rows (n × AV_NPARAMS): mean and Cholesky factor of
 * the covariance (a small ridge keeps it positive definite). */
int av_style_gaussian(const double *rows, const double *weight, int n, double *mu,
                      double *chol, av_error *err);

int av_toneset_save(const av_toneset *ts, const char *path, av_error *err);
int av_toneset_load(av_toneset *ts, const char *path, av_error *err);
void av_toneset_free(av_toneset *ts);

/* The model's states as a toned speaker's motion would follow them, in the
 * normalised space of norm: mu' = T(μ_i), Σ' = A Σ_i Aᵀ. out_mu: K × dim,
 * out_cov: K × dim × dim; *out gets pointers to them and st's T. */
void av_style_states(const av_tone *t, const av_norm *norm, const av_states *st,
                     double *out_mu, double *out_cov, av_states *out);

/* T in normalised space as y' = A y + b (A: dim × dim, b: dim), from the raw
 * fit and norm. */
void av_style_affine(const av_tone *t, const av_norm *norm, double *A, double *b);

#endif
