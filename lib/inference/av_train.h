/* av_train: training and evaluating the inference layer from gridded data.
 *
 * The two-stage training (paper §6.2; lib/README.md, "Inference layer") on
 * sequences already on the time grid (av_timegrid): a GMM on the pooled prosody x
 * (φ), an HMM on the pooled kinematics y (γ, ξ), then the remapped CRF on (φ, γ, ξ)
 * by L-BFGS. For evaluation it also trains the CRFs for windows 0..eval_windows (0
 * is the prosody-blind baseline: transitions alone, trained the same way) and fits
 * the remapped-HMM baseline for windows 1..eval_windows.
 *
 * Evaluation (paper Fig. 4): on held-out sequences, the mean over steps of
 * log Σ_i P(q_t = i | X_1..t) N(Y_t; μ_i, Σ_i), the filtered (online)
 * belief of each model against the HMM's kinematic Gaussians.
 */
#ifndef AV_TRAIN_H
#define AV_TRAIN_H

#include "av_model.h"

typedef struct av_train_seq {
    int n;
    const double *x;   /* n × AV_NX; NULL: motion only, for the HMM alone */
    const double *y;   /* n × AV_NPARAMS */
} av_train_seq;

typedef struct av_train_options {
    int K, C, W;
    int eval_windows;       /* evaluation CRFs/baselines up to this window (0: none) */
    av_hmm_options hmm;     /* .K is taken from K */
    av_gmm_options gmm;     /* .C is taken from C */
    av_crf_options crf;
    double remap_pseudo;    /* pseudo-count of the remapped HMM's emission tables */
} av_train_options;

#define AV_EVAL_MAXW 8

#define AV_TRAIN_OPTIONS_DEFAULT                                                        \
    {8, 6, 4, 5, AV_HMM_OPTIONS_DEFAULT, AV_GMM_OPTIONS_DEFAULT, AV_CRF_OPTIONS_DEFAULT, \
     0.01}

/* stage: "prosody clusters", "kinematic HMM", "CRF" ...; done of total stages. */
typedef void (*av_train_progress_fn)(void *ud, const char *stage, int done, int total);

/* Fills m's K, C, W, hmm, gmm, crf, variants, remap, T and info (training
 * statistics and options). The caller sets m->grid, m->norm, the sources and
 * info.holdout, before or after. m must not hold trained parts already; on
 * failure it may hold some, and av_model_free() releases them. */
int av_train_model(av_model *m, const av_train_seq *seqs, int nseq,
                   const av_train_options *opt, av_train_progress_fn progress, void *ud,
                   av_error *err);

typedef struct av_eval_result {
    long steps;
    int nwindows;              /* windows 1..nwindows evaluated */
    double crf[AV_EVAL_MAXW];  /* log-likelihood per step, CRF with window w + 1 */
    double hmm[AV_EVAL_MAXW];  /* the same for the remapped HMM */
    double blind;              /* prosody-blind CRF (NAN if the model has none) */
    double online;             /* the model's own CRF, window m->W */
} av_eval_result;

int av_model_evaluate(const av_model *m, const av_train_seq *seqs, int nseq,
                      av_eval_result *res, av_error *err);

/* φ for a whole sequence: n × m->C. */
int av_model_phi(const av_model *m, const double *x, int n, double *phi, av_error *err);

#endif
