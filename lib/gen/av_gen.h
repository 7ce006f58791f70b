/* av_gen: generated motion libraries, the project's own default content.
 *
 * The real mocap the method is trained on cannot be shipped (its licences),
 * so the embedded default library is authored in code (issue 7), the way the
 * paper's octopus library was made by an artist. A preset ("humanoid",
 * "tentacles") turns a seed into a set of named BVH clips, deterministically:
 * the same seed gives the same bytes, on any machine (own PRNG, no rand()).
 * Each clip is labelled with what it shows (kind, hand, the frames of its
 * strokes) so later work can map keywords and requested gestures to clips.
 *
 * On disk (av_gen_write), beside the library built from the clips:
 *   DIR/src/NAME.bvh   the generated clips
 *   DIR/gestures.json  {"format": "avatar-gestures", "version": 1, "preset",
 *                       "seed", "fps", "effectors", "gestures": {NAME: {"kind",
 *                       "hand", "amplitude"?, "speed"?, "height"?, "frames",
 *                       "stroke": [first, last], "strokes": [[first, last],
 *                       ...]}}}; frames are 0-based and inclusive, "stroke" is
 *                       the main one (absent for idle clips).
 */
#ifndef AV_GEN_H
#define AV_GEN_H

#include <stdint.h>
#include "av_bvh.h"
#include "av_library.h"

#define AV_GEN_MAX_STROKES 32
#define AV_GEN_DEFAULT_SEED 1
#define AV_GEN_DEFAULT_MINUTES 6.0

typedef struct av_gen_clip {
    char name[64];      /* e.g. beat_right_small_fast_03, wave_left_01, idle_02 */
    char kind[16];      /* idle, beat, present, spread, point, wave, shrug, nod, ... */
    char hand[8];       /* left, right, both, none (the tentacles: which ones, "1,4") */
    char amplitude[8];  /* small, medium, large, or "" */
    char speed[8];      /* slow, fast, or "" */
    char height[8];     /* low, mid, high, or "" */
    int nstrokes;
    int strokes[AV_GEN_MAX_STROKES][2]; /* frames, inclusive */
    av_bvh bvh;
} av_gen_clip;

typedef struct av_gen_set {
    char preset[16];
    uint64_t seed;
    int nclips, cap;
    av_gen_clip *clips;
    char effectors[256]; /* the effector list to build with ("" = find the hands) */
} av_gen_set;

typedef struct av_gen_options {
    uint64_t seed;
    double minutes;      /* at least this much motion (the presets' fixed sets may exceed it) */
} av_gen_options;

/* The presets by name, for usage text: "humanoid", "tentacles". */
extern const char *const av_gen_presets[];

/* Generates a preset's clips. */
int av_gen_generate(const char *preset, const av_gen_options *opt, av_gen_set *set,
                    av_error *err);
void av_gen_set_free(av_gen_set *set);
double av_gen_seconds(const av_gen_set *set);

/* Writes DIR/src/NAME.bvh for every clip and DIR/gestures.json. */
int av_gen_write(const av_gen_set *set, const char *dir, av_error *err);

/* Library build options for the set's clips: defaults, plus its effectors and
 * units (centimetres). `opt->traj.effectors` points into `set`. */
void av_gen_library_options(const av_gen_set *set, av_library_options *opt);

/* Writes the set (av_gen_write), builds its library from DIR/src with
 * av_gen_library_options, and saves it into DIR (av_library_save), keeping it
 * in *lib. `name` NULL: "library". `norm` NULL: W, B fitted on the library
 * itself; else those (a model's, to build a controller for it). Everything but library.avl is the same
 * wherever DIR is; library.avl records the clips' paths (DIR/src/NAME.bvh) as
 * their provenance, so it is byte-identical when regenerated into the same DIR. */
int av_gen_build(const av_gen_set *set, const char *dir, const char *name,
                 const av_norm *norm, av_progress_fn progress, void *ud, av_library *lib,
                 av_error *err);

/* The gestures.json document, for av_gen_write and the tests. */
char *av_gen_index_json(const av_gen_set *set);

/* ==== For the presets ==== */

/* Appends a clip named "<base>_NN" (NN counting clips of that base from 01);
 * returns it with an empty bvh, or NULL (err set). */
av_gen_clip *av_gen_add_clip(av_gen_set *set, const char *base, av_error *err);

/* A per-clip seed from the set's seed, the clip's index and an attempt
 * number, so that clips are independent of each other. */
uint64_t av_gen_clip_seed(uint64_t seed, int index, int attempt);

#endif
