/* synth_corpus: a synthetic corpus with planted structure, for inference tests.
 *
 * A known hidden Markov chain (sticky: gesture phases last several steps)
 * drives both streams: each state has its own 6-D kinematic Gaussian and its
 * own prosody Gaussian and voicing rate. Kinematics are piecewise constant
 * over a dwell in a state, like segment parameters on the time grid. Prosody
 * may lead the motion by `lag` steps (x_t is drawn from the state at t+lag),
 * so a causal window of more than `lag` steps sees the state's own prosody.
 * Also a matching of learnt states to planted ones, for accuracies.
 */
#ifndef SYNTH_CORPUS_H
#define SYNTH_CORPUS_H

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include "av_rng.h"

typedef struct synth_corpus {
    int K, n, lag;
    int *q;        /* n: planted states */
    double *y;     /* n × 6 */
    double *x;     /* n × 3: log F0 (NAN unvoiced), dB, log length */
} synth_corpus;

/* Planted parameters, fixed per K and seed. */
typedef struct synth_model {
    int K;
    double stay;               /* self-transition probability */
    double ymean[32][6], ysd;
    double xmean[32][3], xsd[3], voiced[32];
} synth_model;

static inline void synth_model_init(synth_model *m, int K, uint64_t seed, double xsep)
{
    av_rng r;
    av_rng_seed(&r, seed);
    m->K = K;
    m->stay = 0.85;
    m->ysd = 0.35;
    /* Kinematic means on well separated random points. */
    for (int i = 0; i < K; i++)
        for (int a = 0; a < 6; a++)
            m->ymean[i][a] = 1.6 * av_rng_normal(&r);
    /* Prosody: log F0 around log 120 Hz, dB around 60, log length around
     * log 0.2 s; states differ by about `xsep` standard deviations. */
    m->xsd[0] = 0.08;
    m->xsd[1] = 3.0;
    m->xsd[2] = 0.25;
    for (int i = 0; i < K; i++) {
        m->xmean[i][0] = log(120) + xsep * m->xsd[0] * av_rng_normal(&r);
        m->xmean[i][1] = 60 + xsep * m->xsd[1] * av_rng_normal(&r);
        m->xmean[i][2] = log(0.2) + xsep * m->xsd[2] * av_rng_normal(&r);
        m->voiced[i] = 0.3 + 0.6 * av_rng_uniform(&r);
    }
}

static inline void synth_generate(const synth_model *m, int n, int lag, uint64_t seed,
                                  synth_corpus *c)
{
    av_rng r;
    av_rng_seed(&r, seed);
    c->K = m->K;
    c->n = n;
    c->lag = lag;
    c->q = malloc((size_t)(n + lag) * sizeof *c->q);
    c->y = malloc((size_t)n * 6 * sizeof *c->y);
    c->x = malloc((size_t)n * 3 * sizeof *c->x);
    int q = av_rng_int(&r, m->K);
    double yv[6];
    for (int t = 0; t < n + lag; t++) {
        int fresh = t == 0;
        if (t > 0 && av_rng_uniform(&r) > m->stay) {
            int nq = av_rng_int(&r, m->K - 1);
            q = nq >= q ? nq + 1 : nq;
            fresh = 1;
        }
        c->q[t] = q;
        if (fresh)
            for (int a = 0; a < 6; a++)
                yv[a] = m->ymean[q][a] + m->ysd * av_rng_normal(&r);
        if (t < n)
            memcpy(c->y + (size_t)t * 6, yv, sizeof yv);
    }
    for (int t = 0; t < n; t++) {
        int s = c->q[t + lag];
        double *x = c->x + (size_t)t * 3;
        for (int a = 0; a < 3; a++)
            x[a] = m->xmean[s][a] + m->xsd[a] * av_rng_normal(&r);
        if (av_rng_uniform(&r) > m->voiced[s])
            x[0] = NAN;
    }
}

static inline void synth_free(synth_corpus *c)
{
    free(c->q);
    free(c->y);
    free(c->x);
}

/* Best one-to-one map learnt → planted for the confusion matrix
 * conf[learnt][planted] (K <= 32; exhaustive search with pruning, quick for
 * the small K of the tests); returns the matched count. */
static inline double synth_match_rec(const double *conf, int K, int i, int *used, int *map,
                                     int *best_map, double acc, double *best)
{
    if (i == K) {
        if (acc > *best) {
            *best = acc;
            memcpy(best_map, map, (size_t)K * sizeof *map);
        }
        return *best;
    }
    double rest = 0; /* optimistic bound: every remaining row's maximum */
    for (int r = i; r < K; r++) {
        double m = 0;
        for (int j = 0; j < K; j++)
            m = conf[r * K + j] > m ? conf[r * K + j] : m;
        rest += m;
    }
    if (acc + rest <= *best)
        return *best;
    for (int j = 0; j < K; j++) {
        if (used[j])
            continue;
        used[j] = 1;
        map[i] = j;
        synth_match_rec(conf, K, i + 1, used, map, best_map, acc + conf[i * K + j], best);
        used[j] = 0;
    }
    return *best;
}

/* Accuracy of per-step beliefs p (n × K, learnt states) against the planted
 * states under the best matching; map (K) receives learnt → planted. */
static inline double synth_accuracy(const double *p, const int *q, int n, int K, int *map)
{
    double *conf = calloc((size_t)K * K, sizeof *conf);
    int used[32] = {0}, cur[32], best_map[32];
    for (int t = 0; t < n; t++) {
        int a = 0;
        for (int i = 1; i < K; i++)
            a = p[(size_t)t * K + i] > p[(size_t)t * K + a] ? i : a;
        conf[a * K + q[t]] += 1;
    }
    double best = -1;
    synth_match_rec(conf, K, 0, used, cur, best_map, 0, &best);
    if (map)
        memcpy(map, best_map, (size_t)K * sizeof *map);
    free(conf);
    return best / n;
}

/* Accuracy of beliefs under a given map. */
static inline double synth_accuracy_map(const double *p, const int *q, int n, int K,
                                        const int *map)
{
    int ok = 0;
    for (int t = 0; t < n; t++) {
        int a = 0;
        for (int i = 1; i < K; i++)
            a = p[(size_t)t * K + i] > p[(size_t)t * K + a] ? i : a;
        ok += map[a] == q[t];
    }
    return (double)ok / n;
}

#endif
