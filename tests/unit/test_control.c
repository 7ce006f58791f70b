/* test_control: the control layer on cases small enough to know by hand or by
 * brute force: δ quadrature against a Monte-Carlo reference, the MDP's policy
 * on a two-state, two-segment library, culling never changing a decision, and
 * the offline DP against exhaustive search. */
#include "av_test.h"
#include "av_dpsynth.h"
#include "av_mdp.h"

#include <float.h>
#include <math.h>

static unsigned long rng = 12345;
static double urand(void)
{
    rng = rng * 6364136223846793005UL + 1442695040888963407UL;
    return (rng >> 11) * (1.0 / 9007199254740992.0);
}

/* A one-clip library: segments of the given frame counts, one frame per step
 * (15 fps, Δ = 1/15 s); two effector joints whose poses are random or zero. */
static void make_library(av_library *lib, int n, const int *frames, int random_poses)
{
    memset(lib, 0, sizeof *lib);
    lib->name = strdup("tiny");
    lib->nclips = 1;
    lib->clips = calloc(1, sizeof *lib->clips);
    av_clip *c = &lib->clips[0];
    int total = 0;
    for (int a = 0; a < n; a++)
        total += frames[a];
    c->name = strdup("clip");
    c->nframes = total;
    c->frame_time = 1.0 / 15;
    c->njoints = 2;
    c->pose_dim = 6;
    c->neff = 2;
    c->effector[0] = 0;
    c->effector[1] = 1;
    c->joint_parent = malloc(2 * sizeof(int));
    c->joint_parent[0] = -1;
    c->joint_parent[1] = 0;
    c->pose = calloc((size_t)total * 6, sizeof(float));
    for (int q = 0; random_poses && q < total * 6; q++)
        c->pose[q] = (float)(0.3 * urand());
    c->nsegments = n;
    lib->nsegments = n;
    lib->segments = calloc((size_t)n, sizeof *lib->segments);
    int f = 0;
    for (int a = 0; a < n; a++) {
        av_lib_segment *g = &lib->segments[a];
        g->clip = 0;
        g->first = f;
        g->last = f + frames[a] - 1;
        av_interruption_frames(g->first, g->last, g->interrupt);
        g->prev = a - 1;
        g->next = a + 1 < n ? a + 1 : -1;
        g->raw[AV_P_T] = log((frames[a] - 1) / 15.0 + 1e-3);
        for (int p = 0; p < AV_NPARAMS; p++)
            g->param[p] = 2 * urand() - 1;
        f += frames[a];
    }
}

/* ==== δ ==== */

static void test_delta(void)
{
    double mu[2 * 6], cov[2 * 36] = {0};
    for (int i = 0; i < 2; i++)
        for (int r = 0; r < 6; r++) {
            mu[i * 6 + r] = urand() - 0.5;
            for (int c = 0; c < 6; c++)
                cov[i * 36 + r * 6 + c] = (r == c ? 0.6 + 0.5 * i : 0.15);
        }
    av_states st = {2, 6, mu, cov, NULL};
    double y[3 * 6];
    for (int q = 0; q < 18; q++)
        y[q] = 2 * urand() - 1;
    y[0] = mu[0]; /* one target at a state's mean, where the norm is least smooth */
    double out[3 * 2];
    av_error err;
    CHECK(av_delta_compute(&st, y, 3, AV_DELTA_POINTS, out, &err) == 0, "delta: %s", err.msg);
    for (int a = 0; a < 3; a++)
        for (int i = 0; i < 2; i++) {
            double ref = av_delta_reference(&st, i, y + a * 6, 1000000, 7 + a * 2 + i);
            double rel = fabs(out[a * 2 + i] - ref) / ref;
            CHECK(rel < 0.01, "delta(%d,%d) = %g, reference %g: %.3f%% off", a, i,
                  out[a * 2 + i], ref, 100 * rel);
        }
    cov[0] = -1;
    CHECK(av_delta_compute(&st, y, 3, 0, out, &err) == -1, "a non-PD covariance is refused");
    CHECK_ERR(err.msg, "state 0");
}

/* ==== MDP on a case known by hand ==== */

/* Two states that persist (T = I); segment A suits state 0, B state 1.
 * Identical poses: the only transition costs are the signature difference
 * (|ΔV| = 2 → 1) and the missing-neighbour costs, so S(A→B) = 0 (its true
 * successor), S(A→A) = S(B→B) = S(B→A) = 2, and interrupting costs 2. */
static void test_policy_by_hand(void)
{
    int frames[2] = {4, 4};
    av_library lib;
    make_library(&lib, 2, frames, 0);
    lib.segments[1].raw[AV_P_V] = 2;
    av_succ succ;
    av_error err;
    av_succ_params sp = {0.5, 10.0, 0.5, 2.0, 1.0}; /* the costs below are worked out for these */
    if (av_succ_init(&succ, &lib, &sp, &err) != 0) {
        CHECK(0, "succ: %s", err.msg);
        return;
    }
    CHECK(fabs(av_succ_switch(&succ, 0, succ.nend[0] - 1, 1)) < 1e-9, "S(A->B) = 0");
    CHECK(fabs(av_succ_switch(&succ, 0, succ.nend[0] - 1, 0) - 2) < 1e-6, "S(A->A) = 2");
    CHECK(fabs(av_succ_switch(&succ, 1, succ.nend[1] - 1, 0) - 2) < 1e-6, "S(B->A) = 2");
    CHECK(fabs(av_succ_switch(&succ, 0, 0, 1) - 2) < 1e-6, "interrupting costs 2");
    double mu[12] = {0}, cov[72] = {0}, T[4] = {1, 0, 0, 1};
    for (int i = 0; i < 2; i++)
        for (int r = 0; r < 6; r++)
            cov[i * 36 + r * 7] = 1;
    av_states st = {2, 6, mu, cov, T};
    double delta[4] = {0, 4, 4, 0}; /* δ_A = (0, 4), δ_B = (4, 0) */
    av_mdp_params p = AV_MDP_DEFAULTS;
    p.threads = 2;
    av_policy pol;
    if (av_mdp_solve(&succ, &st, delta, &p, NULL, NULL, &pol, &err) != 0) {
        CHECK(0, "solve: %s", err.msg);
        return;
    }
    double e0[2] = {1, 0}, e1[2] = {0, 1};
    int lastA = pol.nend[0] - 1, lastB = pol.nend[1] - 1;
    CHECK(pol.nend[0] == 3, "A (4 frames) ends at frames 1, 2 and 3: %d end points", pol.nend[0]);
    CHECK(av_policy_decide(&pol, 0, lastA, e0).segment == 0, "state 0 after A: A again");
    CHECK(av_policy_decide(&pol, 0, lastA, e1).segment == 1, "state 1 after A: B");
    CHECK(av_policy_decide(&pol, 1, lastB, e0).segment == 0, "state 0 after B: A");
    CHECK(av_policy_decide(&pol, 1, lastB, e1).segment == 1, "state 1 after B: B again");
    av_decision d = av_policy_decide(&pol, 0, 0, e0);
    CHECK(d.segment == 0 && d.continues && d.end_point == 1, "state 0 inside A: continue");
    d = av_policy_decide(&pol, 0, 0, e1);
    CHECK(d.segment == 1 && !d.continues, "state 1 inside A: interrupt (2 < 4 eta) into B");
    CHECK(av_policy_start(&pol, e1).segment == 1, "start in state 1: B");
    /* Values: in state 0 from the end of A, playing A forever costs 2 per
     * 4-step loop: V = 2 / (1 - eta^4) with the δ all 0. */
    double v = av_policy_decide(&pol, 0, lastA, e0).value;
    CHECK(fabs(v - 2 / (1 - pow(0.9, 4))) < 1e-3, "value %g, by hand %g", v, 2 / (1 - pow(0.9, 4)));
    CHECK(pol.sweeps > 1 && pol.residual < p.tolerance, "converged in %d sweeps", pol.sweeps);
    av_policy_free(&pol);
    av_succ_free(&succ);
    av_library_free(&lib);
}

/* ==== Culling keeps every argmin ==== */

static void random_states(int K, double *mu, double *cov, double *T)
{
    for (int i = 0; i < K; i++) {
        double z = 0;
        for (int r = 0; r < 6; r++) {
            mu[i * 6 + r] = 2 * urand() - 1;
            for (int c = 0; c < 6; c++)
                cov[i * 36 + r * 6 + c] = r == c ? 0.3 + urand() : 0;
        }
        for (int j = 0; j < K; j++)
            z += T[i * K + j] = urand() + (i == j ? 3 : 0);
        for (int j = 0; j < K; j++)
            T[i * K + j] /= z;
    }
}

static void test_culling(void)
{
    enum { N = 40, K = 5 };
    int frames[N];
    for (int a = 0; a < N; a++)
        frames[a] = 3 + (int)(urand() * 12);
    av_library lib;
    make_library(&lib, N, frames, 1);
    for (int a = 0; a < N; a++)
        for (int p = 0; p < AV_NPARAMS; p++)
            lib.segments[a].raw[p] += urand();
    av_succ succ;
    av_error err;
    av_succ_init(&succ, &lib, NULL, &err);
    double mu[K * 6], cov[K * 36], T[K * K], y[N * 6], delta[N * K];
    random_states(K, mu, cov, T);
    av_states st = {K, 6, mu, cov, T};
    for (int a = 0; a < N; a++)
        memcpy(y + a * 6, lib.segments[a].param, 6 * sizeof(double));
    av_delta_compute(&st, y, N, 0, delta, &err);
    av_policy pol;
    av_mdp_params p = AV_MDP_DEFAULTS;
    if (av_mdp_solve(&succ, &st, delta, &p, NULL, NULL, &pol, &err) != 0) {
        CHECK(0, "solve: %s", err.msg);
        return;
    }
    CHECK(pol.entries_after < pol.entries_before / 2, "culling removes most entries: %ld of %ld",
          pol.entries_after, pol.entries_before);
    int mismatches = 0;
    for (int trial = 0; trial < 3000; trial++) {
        int a = (int)(urand() * N), k = (int)(urand() * pol.nend[a]);
        double alpha[K], z = 0;
        for (int i = 0; i < K; i++)
            z += alpha[i] = pow(urand(), 3); /* include near-corner beliefs */
        for (int i = 0; i < K; i++)
            alpha[i] /= z;
        av_decision c = av_policy_decide(&pol, a, k, alpha);
        av_decision f = av_policy_decide_full(&pol, &succ, a, k, alpha);
        mismatches += fabs(c.value - f.value) > 1e-9 * (1 + fabs(f.value));
    }
    CHECK(mismatches == 0, "%d of 3000 random beliefs decided differently after culling",
          mismatches);
    av_policy_free(&pol);
    av_succ_free(&succ);
    av_library_free(&lib);
}

/* ==== DP = brute force ==== */

static double brute_best;

/* Tries every play sequence starting at step t; the cost is added by
 * av_dp_path_cost at the end. */
static void brute(const av_succ *succ, const double *delta, const int *ell, int K,
                  const double *gamma, int T, av_play *seq, int n, int t)
{
    if (t >= T) {
        double c = av_dp_path_cost(succ, delta, ell, K, gamma, T, seq, n);
        brute_best = c < brute_best ? c : brute_best;
        return;
    }
    for (int a = 0; a < succ->lib->nsegments; a++) {
        int steps = 0;
        for (int k = 0; k < succ->nend[a]; k++) {
            steps += ell[a * AV_MAX_ENDPOINTS + k];
            seq[n] = (av_play){a, succ->lib->segments[a].first,
                               succ->end_frame[a * AV_MAX_ENDPOINTS + k], t, t + steps - 1};
            brute(succ, delta, ell, K, gamma, T, seq, n + 1, t + steps);
        }
    }
}

static void test_dp(void)
{
    enum { N = 3, K = 2, T = 9 };
    int frames[N] = {2, 5, 3};
    av_library lib;
    make_library(&lib, N, frames, 1);
    av_succ succ;
    av_error err;
    av_succ_init(&succ, &lib, NULL, &err);
    int ell[N * AV_MAX_ENDPOINTS];
    av_succ_lengths(&succ, 1.0 / 15, ell);
    double delta[N * K], gamma[T * K];
    for (int trial = 0; trial < 5; trial++) {
        for (int q = 0; q < N * K; q++)
            delta[q] = 3 * urand();
        for (int t = 0; t < T; t++) {
            gamma[t * K] = urand();
            gamma[t * K + 1] = 1 - gamma[t * K];
        }
        av_play *plays;
        int np;
        double cost;
        if (av_dp_synthesize(&succ, delta, ell, K, gamma, T, &plays, &np, &cost, &err) != 0) {
            CHECK(0, "dp: %s", err.msg);
            continue;
        }
        av_play seq[64];
        brute_best = DBL_MAX;
        brute(&succ, delta, ell, K, gamma, T, seq, 0, 0);
        double own = av_dp_path_cost(&succ, delta, ell, K, gamma, T, plays, np);
        CHECK(fabs(cost - brute_best) < 1e-9, "trial %d: DP %g, brute force %g", trial, cost,
              brute_best);
        CHECK(fabs(own - cost) < 1e-9, "trial %d: the DP's path costs what it says (%g vs %g)",
              trial, own, cost);
        CHECK(plays[0].start_step == 0 && plays[np - 1].end_step == T - 1,
              "the path covers the recording");
        for (int q = 1; q < np; q++)
            CHECK(plays[q].start_step == plays[q - 1].end_step + 1, "plays are contiguous");
        free(plays);
    }
    av_succ_free(&succ);
    av_library_free(&lib);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_delta), AV_CASE(test_policy_by_hand),
                                         AV_CASE(test_culling), AV_CASE(test_dp)};
    return AV_TEST_RUN(argc, argv, cases);
}
