/* av_model: a trained inference layer, in memory and on disk.
 *
 * What the daemon loads to turn a voice into a belief over gesture states,
 * and what the control layer plans with (lib/README.md, "Inference layer"): the
 * kinematic HMM (its K Gaussians are the belief basis), the prosody GMM (φ), the
 * remapped CRF and its normalised transition matrix T, the W/B/h_rest normalisation
 * of the training corpus (a motion library must be normalised with it), the time
 * grid's Δ and silence mapping, and for evaluation the CRFs for windows 0..5 (0 =
 * prosody-blind) and the remapped-HMM baseline. Provenance: every training file
 * with its role, size and SHA-256, and the training options.
 *
 * File: av_binfile container, kind "MODL", version AV_MODEL_VERSION, written
 * atomically. Loading checks sizes against the header's K, C, W, that every
 * number is finite, that probabilities sum to one and covariances are
 * positive definite, and fails with a message naming the file and the
 * section otherwise (wrong version, truncation and corruption are caught by
 * the container first). Each record is laid out by one field table in
 * av_model.c, which saving and loading both follow (av_binfile.h).
 */
#ifndef AV_MODEL_H
#define AV_MODEL_H

#include <stdint.h>
#include "av_crf.h"
#include "av_gmm.h"
#include "av_hmm.h"
#include "av_kinematics.h"
#include "av_remap.h"
#include "av_states.h"
#include "av_hash.h"
#include "av_timegrid.h"

#define AV_MODEL_VERSION 2 /* 2: prosody relative to the speaker (av_timegrid.h) */
#define AV_MODEL_MAX_STATES 512
#define AV_MODEL_MAX_CLUSTERS 512
#define AV_MODEL_MAX_WINDOW 32

typedef struct av_model_source {
    char *role;                 /* "motion" or "audio" */
    char *path;                 /* as given when training */
    char sha256[AV_HASH_HEX];
    uint64_t bytes;
} av_model_source;

/* How the model was trained: provenance, not needed for inference. */
typedef struct av_model_info {
    double holdout;             /* fraction of each pair held out, at its end */
    int train_steps;
    double train_seconds;       /* wall clock of av_train_model */
    double hmm_loglik;          /* per step */
    double gmm_loglik;          /* per step */
    double crf_expected_ll;     /* per step, E_HMM[log P_CRF(Q|X)] */
    int hmm_restarts, hmm_iterations, crf_iterations;
    double hmm_ridge, hmm_trans_prior, gmm_ridge, crf_rho, remap_pseudo;
    uint64_t seed;
} av_model_info;

typedef struct av_model {
    int K, C, W;
    av_grid_options grid;       /* dt and the resolved silence intensity */
    av_norm norm;
    av_hmm hmm;
    av_gmm gmm;
    av_crf crf;                 /* the online CRF, window W */
    double *T;                  /* K × K: how the belief moves on (below) */
    int nvariants;              /* evaluation CRFs for windows 0..nvariants-1 */
    av_crf *variants;
    av_remap remap;             /* remapped HMM, windows 1..remap.W (0: absent) */
    int nsources;
    av_model_source *sources;
    av_model_info info;
} av_model;

/* Records a training file: hashes it now. */
int av_model_add_source(av_model *m, const char *role, const char *path, av_error *err);

/* Computes T and checks that the parts agree on K, C, W (after training
 * fills the parts, and on load). */
int av_model_finish(av_model *m, av_error *err);

/* T, the transition matrix the control layer plans with and the online
 * controller carries the belief forward by (α · T^m). The paper takes the
 * row-softmax of the CRF's λ. We take the kinematic
 * HMM's A instead (lib/README.md, "Control layer"): λ is a log-potential that
 * shares the work of keeping a state with the observation features, so its
 * softmax keeps a state for ~2 steps (self-transitions 0.5-0.6 where the
 * HMM's are 0.94-0.99); planned with it, every belief looks uniform a
 * third of a second ahead and the policy stops listening to the speech
 * (held-out hand-speed coupling 0.07 -> 0.20 on the same controller,
 * tests/bench/bench_quality.c prints both). av_model_finish sets AV_T_HMM;
 * the bench switches to the paper's to measure it. */
typedef enum av_transitions { AV_T_HMM, AV_T_CRF_SOFTMAX } av_transitions;
void av_model_set_transitions(av_model *m, av_transitions source);

int av_model_save(const av_model *m, const char *path, av_error *err);
int av_model_load(av_model *m, const char *path, av_error *err);
void av_model_free(av_model *m);

/* What the control layer needs (av_states.h, for av_delta.h): K, the kinematic Gaussians
 * (μ_i, Σ_i) of the belief basis, and T. Points into m. */
av_states av_model_state_space(const av_model *m);

/* The CRF for window W: the online one, or an evaluation variant; NULL if
 * the model has neither. */
const av_crf *av_model_crf_for_window(const av_model *m, int W);

#endif
