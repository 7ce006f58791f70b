/* av_controller: a gesture controller file — everything the daemon needs to
 * choose segments for one library under one model.
 *
 * A controller binds a motion library to an inference model: it holds the δ
 * vectors of the library's segments under the model's states, the culled
 * value tables of the MDP (av_mdp.h), the parameters they were built with, and
 * the SHA-256 of the model file and of the library file it was built from. A
 * controller is refused with a clear error when used with another model (a
 * stale hash) or another library, and a library normalised with W, B other
 * than the model's is refused at build time (METHOD.md §2).
 *
 * File: av_binfile container, kind "CTRL", sections META (hashes, paths,
 * parameters), SEGS (end points, lengths), DELT (δ), VALU (U, continue
 * values), CAND (surviving candidates).
 */
#ifndef AV_CONTROLLER_H
#define AV_CONTROLLER_H

#include "av_hash.h"
#include "av_mdp.h"

#define AV_CONTROLLER_VERSION 1

typedef struct av_controller {
    char *library_path;              /* library directory, as given at build */
    char *library_name;
    char library_hash[AV_HASH_HEX];  /* SHA-256 of its library.avl */
    char model_hash[AV_HASH_HEX];    /* SHA-256 of the model file */
    av_succ_params succ;
    av_mdp_params mdp;
    int N, K;
    double *delta;                   /* N × K */
    av_policy policy;
} av_controller;

/* Checks that lib was normalised like the model (norm), computes δ, solves
 * the MDP. The library and model hashes are recorded as given. */
int av_controller_build(av_controller *ctl, const av_library *lib, const char *library_path,
                        const char *library_hash, const av_norm *model_norm,
                        const av_states *st, const char *model_hash,
                        const av_succ_params *succ, const av_mdp_params *mdp,
                        av_mdp_progress_fn progress, void *ud, av_error *err);

int av_controller_save(const av_controller *ctl, const char *path, av_error *err);
int av_controller_load(av_controller *ctl, const char *path, av_error *err);
void av_controller_free(av_controller *ctl);

/* Fails with a clear message unless the file at path has the recorded hash. */
int av_controller_check_model(const av_controller *ctl, const char *model_path, av_error *err);
int av_controller_check_library(const av_controller *ctl, const char *library_dir,
                                av_error *err);

/* The library directory the controller at ctl_path refers to: its recorded
 * path, taken relative to the controller file's directory unless absolute.
 * malloc'd, NULL when out of memory. */
char *av_controller_library_dir(const av_controller *ctl, const char *ctl_path);

/* 1 if two normalisations are the same to rounding. */
int av_norm_equal(const av_norm *a, const av_norm *b);

#endif
