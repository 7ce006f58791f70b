/* av_curve: keyframed curves, the way an animator times motion.
 *
 * Generated motion is authored as keys (a time and a vector of values, e.g.
 * one arm's joint angles) joined by cubic Hermite segments. A key is either
 * EASE, where the motion comes to rest (zero tangent: ease-out into the key,
 * ease-in out of it, as at the end of a stroke), or FLOW, where it passes
 * through with a monotone (Fritsch-Butland) tangent. Both kinds never
 * overshoot: between two keys every value stays between the two keys' values,
 * so joint limits that hold at the keys hold everywhere. The curve is C1.
 */
#ifndef AV_CURVE_H
#define AV_CURVE_H

#include "av_error.h"

enum av_key_mode { AV_KEY_EASE, AV_KEY_FLOW };

#define AV_CURVE_MAX_DIM 32

typedef struct av_curve {
    int dim, n, cap;
    double *t;          /* n key times, non-decreasing */
    double *v;          /* n × dim values */
    unsigned char *mode;
} av_curve;

void av_curve_init(av_curve *c, int dim);
void av_curve_free(av_curve *c);

/* Appends a key at time t (>= the last key's time; an equal time replaces
 * the last key's values). Returns -1 on bad input or out of memory. */
int av_curve_key(av_curve *c, double t, const double *v, int mode, av_error *err);

/* Values at time t; before the first key / after the last, the end keys.
 * An empty curve gives zeros. */
void av_curve_eval(const av_curve *c, double t, double *out);

/* The last key's time and values (the curve must have a key). */
double av_curve_end(const av_curve *c, double *out);

/* Ease profiles on u in [0, 1]: 0 -> 0, 1 -> 1, zero slope at both ends.
 * Smoothstep (cubic) peaks at 1.5x the mean speed; smootherstep (quintic)
 * also has zero acceleration at both ends. */
double av_ease_smooth(double u);
double av_ease_smoother(double u);

#endif
