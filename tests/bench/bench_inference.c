/* bench_inference: what the inference layer costs, online and offline.
 *
 * 1. The online CRF filter at the paper's size (K = 25 states, C = 10
 *    clusters, window W = 4): microseconds per pushed step, against two
 *    baselines measured in the same run: the GMM posterior φ_t that feeds it
 *    (the other per-step cost of the live path) and the offline forward pass
 *    per step. Target (issue 4): <= 2 µs per step.
 * 2. Training HMM + GMM + CRF on a synthetic 12-minute corpus at Δ = 1/15 s
 *    (10 800 steps, a planted 25-state chain), per stage, with and without
 *    the evaluation variants (CRFs for W = 0..5 and the remapped HMM).
 *    Target: <= 60 s for 12 minutes.
 * A benchmark, not a test: it prints figures and never fails on speed.
 */
#include "av_test.h"
#include "synth_corpus.h"
#include "av_train.h"

#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* ==== Online filter ==== */

static void bench_filter(const av_model *m, const synth_corpus *c)
{
    int n = c->n, K = m->K, C = m->C;
    double *phi = malloc(sizeof(double) * n * C), *alpha = malloc(sizeof(double) * n * K);
    av_error err;
    av_crf_filter f;
    av_crf_filter_init(&f, &m->crf, &err);
    double best_f = 1e9, best_g = 1e9, best_o = 1e9, sink = 0;
    for (int rep = 0; rep < 5; rep++) {
        double t0 = now();
        for (int t = 0; t < n; t++)
            av_gmm_posterior(&m->gmm, c->x + t * 3, phi + t * C);
        double t1 = now();
        for (int r = 0; r < 10; r++) {
            av_crf_filter_reset(&f);
            for (int t = 0; t < n; t++)
                sink += av_crf_filter_push(&f, phi + t * C)[0];
        }
        double t2 = now();
        av_crf_posteriors(&m->crf, phi, n, alpha, NULL, NULL, &err);
        double t3 = now();
        best_g = fmin(best_g, (t1 - t0) / n);
        best_f = fmin(best_f, (t2 - t1) / (10.0 * n));
        best_o = fmin(best_o, (t3 - t2) / n);
    }
    printf("online filter, K=%d C=%d W=%d: %.3f us/step (target <= 2 us)\n", K, C, m->W,
           best_f * 1e6);
    printf("  baseline GMM posterior phi_t:  %.3f us/step (filter = %.2fx)\n", best_g * 1e6,
           best_f / best_g);
    printf("  baseline offline forward pass: %.3f us/step (filter = %.2fx)\n", best_o * 1e6,
           best_f / best_o);
    printf("  that is %.0fx real time at 15 steps/s (checksum %.3g)\n", 1 / (best_f * 15),
           sink);
    av_crf_filter_free(&f);
    free(phi);
    free(alpha);
}

/* ==== Training ==== */

typedef struct stage_clock {
    double last;
    char name[64];
    double seconds[16];
    char names[16][64];
    int n;
} stage_clock;

static void on_stage(void *ud, const char *stage, int done, int total)
{
    (void)done;
    (void)total;
    stage_clock *s = ud;
    double t = now();
    if (s->name[0]) {
        int i = 0; /* accumulate per stage name */
        while (i < s->n && strcmp(s->names[i], s->name) != 0)
            i++;
        if (i == s->n && s->n < 16)
            snprintf(s->names[s->n++], 64, "%s", s->name);
        if (i < 16)
            s->seconds[i] += t - s->last;
    }
    snprintf(s->name, sizeof s->name, "%s", stage);
    s->last = t;
}

static double train(av_model *m, const synth_corpus *c, int eval_windows)
{
    av_train_options opt = AV_TRAIN_OPTIONS_DEFAULT;
    opt.K = 25;
    opt.C = 10;
    opt.W = 4;
    opt.eval_windows = eval_windows;
    av_train_seq seq = {c->n, c->x, c->y};
    stage_clock clk = {.last = now()};
    memset(m, 0, sizeof *m);
    av_error err;
    double t0 = now();
    if (av_train_model(m, &seq, 1, &opt, on_stage, &clk, &err) != 0) {
        fprintf(stderr, "training failed: %s\n", err.msg);
        exit(1);
    }
    double total = now() - t0;
    printf("training, 12 min (%d steps), K=25 C=10 W=4, evaluation windows %d: %.2f s\n",
           c->n, eval_windows, total);
    for (int i = 0; i < clk.n; i++)
        printf("  %-20s %6.2f s\n", clk.names[i], clk.seconds[i]);
    printf("  HMM %d iterations x %d restarts, loglik/step %.3f; CRF %d L-BFGS iterations, "
           "E[log P(Q|X)]/step %.3f\n", m->info.hmm_iterations, m->info.hmm_restarts,
           m->info.hmm_loglik, m->info.crf_iterations, m->info.crf_expected_ll);
    return total;
}

int main(void)
{
    synth_model sm;
    synth_model_init(&sm, 25, 4, 1.0);
    synth_corpus c;
    int n = 12 * 60 * 15;
    synth_generate(&sm, n, 0, 8, &c);
    av_model m;
    train(&m, &c, 0);
    bench_filter(&m, &c);
    av_model_free(&m);
    train(&m, &c, 5);
    av_model_free(&m);
    synth_free(&c);
    return 0;
}
