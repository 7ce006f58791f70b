/* av_semantic: named gestures and the semantic labels that call for them.
 *
 * Prosody says how much to move, not what to show. A keyword ("hello",
 * "this", "no") or a user's request calls for a gesture with a meaning — a
 * wave, a point, a head shake (paper §8; lib/README.md, "Additional inputs"). The
 * control layer takes it as a label w: a set of the library's named gestures. While
 * w is pending, C_sem(a', w) is large unless a' is one of w's gestures, and a
 * gesture may be entered not only at its first frame but at f'_start, the frame
 * that best matches the current pose among the frames up to a fixed fraction of the
 * gesture's length before its stroke — so the stroke lands close to the word. Once
 * a gesture satisfies w, w resets to none.
 *
 * Because w resets after one satisfying choice, the value of a choice under
 * label w is a one-step look-ahead on the neutral (no label) table:
 *     Q_w(a', a, k, i) = C_sem(a', w) + S'(a, f_k → a', f'_start)
 *                        + (value of playing a' on from f'_start, no label)
 * and the last term is the no-label table's value of the sub-segment that
 * f'_start falls in (U, or a continue value), so a decision with a pending
 * label costs one lookup per member instance. What has to be stored is
 * f'_start and S' for every (end point, instance): built here, kept in the
 * controller file.
 *
 * Gestures are named by their clips: the first `_`-separated token of the
 * clip name ("wave_right_01" → wave); a leading "dataset-N" token (the
 * Bandai-Namco files) is skipped ("dataset-1_bye_happy_001" → bye). Each clip
 * of a gesture is one instance; its stroke is the one recorded in the
 * library's gestures.json (generated libraries, av_gen.h) or else the start
 * of its fastest active segment.
 */
#ifndef AV_SEMANTIC_H
#define AV_SEMANTIC_H

#include <stdint.h>
#include "av_successor.h"

#define AV_SEM_NAME_MAX 32
#define AV_SEM_WINDOW_FRACTION 0.25 /* f'_start: at most this much of the clip before the stroke */

typedef struct av_sem_instance {
    int gesture;          /* index into names */
    int clip;
    int stroke_frame;     /* clip frame where its stroke starts */
    int stroke_segment;   /* the library segment that holds it */
    int window_first;     /* earliest clip frame f'_start may be */
} av_sem_instance;

typedef struct av_semantic {
    int ngestures;
    char (*names)[AV_SEM_NAME_MAX];
    int *inst_start;      /* ngestures + 1: instances of gesture g are inst_start[g].. */
    int ninst;
    av_sem_instance *inst;
    int nrows;            /* segments × AV_MAX_ENDPOINTS */
    int32_t *entry_frame; /* nrows × ninst: f'_start from that end point (clip frame) */
    float *entry_S;       /* nrows × ninst: S' of that entry */
    double window_fraction;
} av_semantic;

/* The gesture name of a clip (see above). */
void av_sem_clip_gesture(const char *clip_name, char *out, size_t cap);

/* The names of a list: "all" (every gesture of lib except idle and beat),
 * or comma-separated names, each of which must name at least one clip.
 * Writes a malloc'd array of names into *names. */
int av_sem_parse_list(const av_library *lib, const char *list,
                      char (**names)[AV_SEM_NAME_MAX], int *n, av_error *err);

/* Stroke frames per clip from DIR/gestures.json, -1 where unknown; a
 * missing file leaves them all -1 (not an error). */
int av_sem_read_strokes(const char *library_dir, const av_library *lib, int *stroke_frame,
                        av_error *err);

/* Builds the instances and the entry table. stroke_frame: per clip, or NULL
 * (fastest active segment). window_fraction <= 0: the default. */
int av_semantic_build(av_semantic *sem, const av_succ *succ, char (*names)[AV_SEM_NAME_MAX],
                      int n, const int *stroke_frame, double window_fraction, av_error *err);
void av_semantic_free(av_semantic *sem);

/* The segment of the clip that holds clip frame f, and the first end point
 * (index into end_frame, nend per segment) at or after it. */
void av_sem_locate(const av_library *lib, const int *nend, const int *end_frame, int clip,
                   int f, int *segment, int *end_point);

#endif
