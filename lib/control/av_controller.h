/* av_controller: a gesture controller file — everything the daemon needs to
 * choose segments for one library under one model.
 *
 * A controller binds a motion library to an inference model: it holds the δ
 * vectors of the library's segments under the model's states, the culled
 * value tables of the MDP (av_mdp.h), the parameters they were built with, and
 * the SHA-256 of the model file and of the library file it was built from. A
 * controller is refused with a clear error when used with another model (a
 * stale hash) or another library, and a library normalised with W, B other
 * than the model's is refused at build time (lib/README.md, "Motion").
 *
 * Beyond prosody (lib/README.md, "Additional inputs"), a controller may carry named
 * semantic gestures (av_semantic.h: which gestures a keyword or a request can call
 * for, their instances, and where each can be entered from every end point) and
 * tones (av_style.h: one extra value table per tone, blended at run time). Both are
 * added after the neutral build.
 *
 * File (version 2): av_binfile container, kind "CTRL", sections META (hashes,
 * paths, parameters), TONE (tone names, their δ), SEGS (end points, lengths),
 * DELT (δ), VALU (U, continue values of every table), CAND (surviving
 * candidates, the union over tables), GEST (gesture names, instances, the
 * entry table). Version 1 files are refused: rebuild them. Each record is
 * laid out by one field table in av_controller.c, which saving and loading
 * both follow (av_binfile.h).
 */
#ifndef AV_CONTROLLER_H
#define AV_CONTROLLER_H

#include "av_hash.h"
#include "av_mdp.h"
#include "av_semantic.h"
#include "av_style.h"

#define AV_CONTROLLER_VERSION 2

typedef struct av_controller {
    char *library_path;              /* library directory, as given at build */
    char *library_name;
    char library_hash[AV_HASH_HEX];  /* SHA-256 of its library.avl */
    char model_hash[AV_HASH_HEX];    /* SHA-256 of the model file */
    av_succ_params succ;
    av_mdp_params mdp;
    int N, K;
    double *delta;                   /* N × K */
    av_policy policy;                /* policy.ntables = 1 + ntones */
    int ntones;
    char (*tone_names)[AV_TONE_NAME_MAX];
    double *tone_delta;              /* ntones × N × K: δ^m */
    av_semantic sem;                 /* sem.ngestures = 0: none */
} av_controller;

/* Normalises lib's raw segment parameters with the model's W, B (norm; NULL:
 * the library's own), computes δ, solves the MDP. The library and model hashes are recorded as given. */
int av_controller_build(av_controller *ctl, const av_library *lib, const char *library_path,
                        const char *library_hash, const av_norm *model_norm,
                        const av_states *st, const char *model_hash,
                        const av_succ_params *succ, const av_mdp_params *mdp,
                        av_mdp_progress_fn progress, void *ud, av_error *err);

/* Adds the semantic gestures `list` ("all" or comma-separated names; see
 * av_sem_parse_list) to a built controller for the same library. Strokes:
 * per clip or NULL; window_fraction <= 0: the default. Replaces any. */
int av_controller_add_gestures(av_controller *ctl, const av_library *lib, const char *list,
                               const int *stroke_frame, double window_fraction,
                               av_error *err);

/* Adds one value table per tone of ts (δ^m on the toned states, value
 * iteration, joint candidates) to a built neutral controller. model_norm: the
 * normalisation of the model's states (the library's). */
int av_controller_add_tones(av_controller *ctl, const av_library *lib, const av_states *st,
                            const av_norm *model_norm, const av_toneset *ts,
                            av_mdp_progress_fn progress, void *ud, av_error *err);

int av_controller_tone_count(const av_controller *ctl);
const char *av_controller_tone_name(const av_controller *ctl, int m); /* NULL out of range */
int av_controller_tone_find(const av_controller *ctl, const char *name); /* -1: none */
int av_controller_gesture_count(const av_controller *ctl);
const char *av_controller_gesture_name(const av_controller *ctl, int g);
int av_controller_gesture_find(const av_controller *ctl, const char *name);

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

#endif
