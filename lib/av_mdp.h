/* av_mdp: the control layer's value iteration, culling and run-time policy.
 *
 * Online, the controller must choose the next segment before the speech that
 * it accompanies is known, from the belief α_t alone (paper §7.2, appendix A,
 * METHOD.md §6). The choice is an MDP whose states are (segment a, end point
 * k, hidden state i): a has just reached its k-th end point (an interruption
 * frame or its last frame) and the belief is e_i. Offline, value iteration
 * finds, for every such state, the value Q(a', a, k, i) of each choice a'
 * (switch into a', or continue a); at run time the policy is
 *     a* = argmin_a' Σ_i α(i) Q(a', a, k, i).
 *
 * Structure used (METHOD.md §6): a switch's value splits as
 * Q = S(a, f_k, a') + U(a', i) with U independent of (a, k), so a sweep needs
 * Ū_ℓ = U·(P^ℓ)ᵀ once per distinct sub-segment length ℓ and then a min-plus
 * product over (rows) × (candidates) × K, in which candidates are visited in
 * increasing S and the scan stops exactly when no later one can win. Rows are
 * shared among threads. After convergence, choices that some other choice
 * beats for every belief are culled; only the survivors are kept, with U and
 * the continue values, which is all the run-time policy needs.
 */
#ifndef AV_MDP_H
#define AV_MDP_H

#include <stdint.h>
#include "av_delta.h"
#include "av_successor.h"

typedef struct av_mdp_params {
    double eta;          /* discount per inference step (default 0.9) */
    double step_s;       /* inference step Δ in seconds (default 1/15) */
    double tolerance;    /* stop when max |ΔW| < tolerance (default 1e-4) */
    int max_sweeps;      /* safety bound (default 2000) */
    int threads;         /* 0 = number of online CPUs */
} av_mdp_params;

#define AV_MDP_DEFAULTS {0.9, 1.0 / 15, 1e-4, 2000, 0}

/* What value iteration produces and the run-time policy reads. A "row" is
 * (segment a, end point k): row index a * AV_MAX_ENDPOINTS + k. */
typedef struct av_policy {
    int N, K;
    int ntables;          /* value tables: 1 (neutral) + one per tone (av_style.h) */
    int *nend;            /* N: end points per segment */
    int *end_frame;       /* N × AV_MAX_ENDPOINTS: clip frames of the end points */
    int *ell;             /* N × AV_MAX_ENDPOINTS: sub-segment lengths in steps */
    float *U;             /* ntables × N × K: value of switching into a' (without S) */
    float *cont;          /* ntables × rows × K: value of continuing (unused for last
                           * end points) */
    uint8_t *cont_ok;     /* rows: continuing survived culling (in some table) */
    int64_t *row_start;   /* rows + 1: offsets into cand / cand_S */
    int32_t *cand;        /* surviving switch targets a' per row: the union over the
                           * tables of each table's survivors */
    float *cand_S;        /* their S(a, f_k, a') */
    /* statistics of the build */
    int sweeps;
    double residual;      /* last max |ΔW| */
    double seconds;
    long entries_before, entries_after; /* choices before / after culling */
} av_policy;

typedef void (*av_mdp_progress_fn)(void *ud, int sweep, double residual);

/* delta: N × K (av_delta_compute on the library's normalised parameters). */
int av_mdp_solve(const av_succ *succ, const av_states *st, const double *delta,
                 const av_mdp_params *params, av_mdp_progress_fn progress, void *ud,
                 av_policy *pol, av_error *err);
void av_policy_free(av_policy *pol);

/* A decision: the segment to play next and the end point it will stop at
 * first (0 = its first end point). For a switch, playing starts at the
 * segment's first frame; for a continue, right after end point k. */
typedef struct av_decision {
    int segment;
    int continues;        /* 1: kept playing the same segment */
    int end_point;        /* the end point at which the next decision falls */
    double value;         /* Σ α Q of the choice */
} av_decision;

/* Run-time choice at (a, k) for belief alpha (K values summing to 1), on the
 * neutral table (table 0). */
av_decision av_policy_decide(const av_policy *pol, int a, int k, const double *alpha);
/* First choice of a stream (no segment playing): argmin α · U. */
av_decision av_policy_start(const av_policy *pol, const double *alpha);

/* The same on the blend V = Σ_m mix(m) V^m of the tables (mix: ntables
 * weights summing to 1; NULL = the neutral table). Candidates are the union
 * of every table's survivors, so for a single table (mix = e_m) the choice
 * is exactly that table's; for a blend it is the best of those survivors
 * (a choice culled in every table by different rivals could in principle win
 * a blend; it is not considered). */
av_decision av_policy_decide_mix(const av_policy *pol, int a, int k, const double *alpha,
                                 const double *mix);
av_decision av_policy_start_mix(const av_policy *pol, const double *alpha, const double *mix);
/* av_policy_decide_mix without switching into any of the navoid segments in
 * avoid (continuing is always allowed); when every choice is avoided, the
 * choice av_policy_decide_mix makes. */
av_decision av_policy_decide_avoiding(const av_policy *pol, int a, int k, const double *alpha,
                                      const double *mix, const int *avoid, int navoid);

/* α · V for the value of switching into b (without S), or, when k >= 0, of
 * continuing b after its end point k, on the blend mix (NULL = neutral). */
double av_policy_value(const av_policy *pol, int b, int k, const double *alpha,
                       const double *mix);

/* Joins single-table policies built for the same succ (the neutral one
 * first) into one multi-table policy; the inputs are freed. */
int av_policy_merge(av_policy *tables, int n, av_policy *out, av_error *err);
/* The same choice over every candidate, unculled (for tests): needs succ. */
av_decision av_policy_decide_full(const av_policy *pol, const av_succ *succ, int a, int k,
                                  const double *alpha);

#endif
