/* avatar model: train the inference layer on (motion, speech) pairs, measure
 * it on their held-out ends, and describe a model file.
 *
 *   avatar model train -o MODEL [options] --pair MOTION.bvh AUDIO.wav ... | --manifest F
 *   avatar model eval [--json] MODEL [--pair MOTION.bvh AUDIO.wav ... | --manifest F]
 *   avatar model info [--json] MODEL
 *
 * The corpus (pairs on the time grid, the held-out split) is lib/av_corpus.h,
 * training and the Fig. 4 evaluation lib/av_train.h, the file lib/av_model.h.
 */
#include "cli.h"
#include "av_corpus.h"
#include "av_model.h"
#include "av_train.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Defaults chosen on the 63 s BEAT2 take by a held-out sweep over K, C, ρ
 * and seeds (configs/default/PROVENANCE.md): they suit about a minute of
 * data. The paper's 25 states are for 12 minutes. More HMM restarts than
 * the library's default: on so little data the EM optima differ a lot. */
#define DEFAULT_STATES 4
#define DEFAULT_CLUSTERS 3
#define DEFAULT_WINDOW 4
#define DEFAULT_HOLDOUT 0.25
#define DEFAULT_SEED 1
#define DEFAULT_RESTARTS 16
#define DEFAULT_RIDGE 1e-2
#define DEFAULT_RHO 0.03

/* ==== Shared: pairs, progress, JSON ==== */

typedef struct pair_list {
    av_pair *v;
    int n, cap;
} pair_list;

static int pairs_push(pair_list *l, char *motion, char *audio)
{
    if (l->n == l->cap) {
        int cap = l->cap ? 2 * l->cap : 8;
        av_pair *v = realloc(l->v, (size_t)cap * sizeof *v);
        if (!v)
            return -1;
        l->v = v;
        l->cap = cap;
    }
    l->v[l->n++] = (av_pair){motion, audio};
    return 0;
}

/* Takes every "--pair MOTION AUDIO" out of argv (getopt cannot take two
 * values), leaving the other arguments in order in argv[0..*argc). */
static int extract_pairs(const char *cmd, int *argc, char **argv, pair_list *pairs)
{
    int out = 0;
    for (int i = 0; i < *argc; i++) {
        if (strcmp(argv[i], "--") == 0) {
            while (i < *argc)
                argv[out++] = argv[i++];
            break;
        }
        if (strcmp(argv[i], "--motion") == 0) { /* a motion-only take */
            if (i + 1 >= *argc || argv[i + 1][0] == '-')
                return cli_usage_error(cmd, "--motion takes a file: MOTION.bvh|.npy");
            if (pairs_push(pairs, argv[i + 1], NULL) != 0)
                return cli_usage_error(cmd, "out of memory");
            i++;
            continue;
        }
        if (strcmp(argv[i], "--pair") != 0) {
            argv[out++] = argv[i];
            continue;
        }
        if (i + 2 >= *argc || argv[i + 1][0] == '-' || argv[i + 2][0] == '-')
            return cli_usage_error(cmd, "--pair takes two files: MOTION.bvh AUDIO.wav");
        if (pairs_push(pairs, argv[i + 1], argv[i + 2]) != 0)
            return cli_usage_error(cmd, "out of memory");
        i += 2;
    }
    *argc = out;
    argv[out] = NULL;
    return 0;
}

static void corpus_progress(void *ud, const char *stage, int done, int total,
                            const char *what)
{
    (void)ud;
    cli_progress((void *)stage, done, total, what);
}

static void train_progress(void *ud, const char *stage, int done, int total)
{
    (void)ud;
    cli_progress("training", done, total, stage);
}

/* A number, or null for NAN/inf (JSON has no NAN). */
static json_t *num(double v)
{
    return isfinite(v) ? json_real(v) : json_null();
}

static void print_json(json_t *o)
{
    json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(8));
    putchar('\n');
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* The pairs from --pair or a --manifest (not both); *man is filled when used. */
static int gather_pairs(const char *cmd, pair_list *pairs, const char *manifest,
                        av_manifest *man, int required)
{
    memset(man, 0, sizeof *man);
    man->holdout = man->step = NAN;
    man->states = man->clusters = man->window = -1;
    man->seed = -1;
    if (manifest && pairs->n > 0)
        return cli_usage_error(cmd, "give --pair or --manifest, not both");
    if (manifest) {
        av_error err;
        if (av_manifest_load(man, manifest, &err) != 0) {
            fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
            return CLI_FAIL;
        }
        for (int i = 0; i < man->npairs; i++)
            if (pairs_push(pairs, man->pairs[i].motion, man->pairs[i].audio) != 0)
                return cli_usage_error(cmd, "out of memory");
    }
    if (required && pairs->n == 0)
        return cli_usage_error(cmd, "give training data: --pair MOTION.bvh AUDIO.wav ... or "
                               "--manifest FILE.json");
    return CLI_OK;
}

/* ==== model train ==== */

static void train_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar model train -o MODEL [options] --pair MOTION.bvh AUDIO.wav ...\n"
        "       avatar model train -o MODEL [options] --manifest FILE.json\n"
        "\n"
        "Trains the inference layer (METHOD.md sections 4-5) on pairs of a BVH take and\n"
        "the recording of its speech: the six kinematic parameters of the motion's\n"
        "gesture phases and the syllables of the speech (PCM pitch tracker) on one time\n"
        "grid; a GMM on the prosody, an HMM on the kinematics, the remapped CRF from\n"
        "one to the other, and for evaluation the CRFs for windows 0..5 (0 = prosody-\n"
        "blind) and the remapped-HMM baseline. The last --holdout fraction of every\n"
        "pair is left out of training; `avatar model eval` measures on it. W, B (the\n"
        "parameters' normalisation) are fitted on all the motion and kept in MODEL.\n"
        "\n"
        "MOTION is a BVH or a ZEGGS .npy. --motion adds a take without speech: the\n"
        "kinematic HMM learns from it too (and W, B cover it); the prosody clusters\n"
        "and the CRF learn from the pairs alone.\n"
        "\n"
        "A manifest is {\"pairs\": [{\"motion\": \"a.bvh\", \"audio\": \"a.wav\"}, ...]} with\n"
        "paths relative to its directory, and optionally \"holdout\", \"states\",\n"
        "\"clusters\", \"window\", \"step\", \"seed\" (the command line wins).\n"
        "\n"
        "Options:\n"
        "  -o, --output MODEL     model file to write (required)\n"
        "  --pair MOTION AUDIO    a training pair (repeatable)\n"
        "  --motion MOTION        a motion-only take for the kinematic HMM (repeatable)\n"
        "  --manifest FILE.json   the pairs (and settings) from a manifest\n"
        "  --states K             hidden states of the kinematic HMM (default %d)\n"
        "  --clusters C           prosody clusters (default %d)\n"
        "  --window W             the online CRF's causal window, steps (default %d)\n"
        "  --holdout F            fraction of each pair held out, at its end (default %g)\n"
        "  --step S               time step, seconds (default 1/15)\n"
        "  --seed N               seed of the k-means++ starts (default %d)\n"
        "  --restarts N           HMM EM restarts (default %d)\n"
        "  --ridge X              HMM covariance ridge, x pooled variance (default %g)\n"
        "  --rho X                CRF L2 weight per step (default %g)\n"
        "  --eval-windows N       evaluation CRFs/baselines up to this window (default 5;\n"
        "                         0: none, a smaller file that `eval` cannot compare)\n"
        "  --reproducible         store 0 as the training time, so that the same command\n"
        "                         gives the same bytes\n"
        "  --json                 print the model's info (as `model info --json`)\n"
        "  -h, --help             this text\n",
        DEFAULT_STATES, DEFAULT_CLUSTERS, DEFAULT_WINDOW, DEFAULT_HOLDOUT, DEFAULT_SEED,
        DEFAULT_RESTARTS, DEFAULT_RIDGE, DEFAULT_RHO);
}

typedef struct train_args {
    const char *out, *manifest;
    int K, C, W, restarts, eval_windows, reproducible, json;
    double holdout, step, ridge, rho;
    long long seed;
} train_args;

static int parse_train(int argc, char **argv, train_args *a)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'}, {"manifest", required_argument, 0, 'M'},
        {"states", required_argument, 0, 'K'}, {"clusters", required_argument, 0, 'C'},
        {"window", required_argument, 0, 'W'}, {"holdout", required_argument, 0, 'H'},
        {"step", required_argument, 0, 'S'}, {"seed", required_argument, 0, 's'},
        {"restarts", required_argument, 0, 'r'}, {"ridge", required_argument, 0, 'R'},
        {"rho", required_argument, 0, 'p'}, {"eval-windows", required_argument, 0, 'E'},
        {"reproducible", no_argument, 0, 'D'}, {"json", no_argument, 0, 'j'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "model train";
    int c, seed = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        int *ip = NULL;
        double *dp = NULL;
        const char *name = NULL;
        switch (c) {
        case 'o': a->out = optarg; break;
        case 'M': a->manifest = optarg; break;
        case 'K': ip = &a->K; name = "--states"; break;
        case 'C': ip = &a->C; name = "--clusters"; break;
        case 'W': ip = &a->W; name = "--window"; break;
        case 'r': ip = &a->restarts; name = "--restarts"; break;
        case 'E': ip = &a->eval_windows; name = "--eval-windows"; break;
        case 's': ip = &seed; name = "--seed"; break;
        case 'H': dp = &a->holdout; name = "--holdout"; break;
        case 'S': dp = &a->step; name = "--step"; break;
        case 'R': dp = &a->ridge; name = "--ridge"; break;
        case 'p': dp = &a->rho; name = "--rho"; break;
        case 'D': a->reproducible = 1; break;
        case 'j': a->json = 1; break;
        case 'h': train_usage(stdout); return -1;
        default: return cli_usage_error(cmd, "unknown option");
        }
        if (ip && cli_parse_int(cmd, name, optarg, ip) != 0)
            return CLI_USAGE;
        if (dp && cli_parse_double(cmd, name, optarg, dp) != 0)
            return CLI_USAGE;
        if (c == 's') {
            if (seed < 0)
                return cli_usage_error(cmd, "--seed must be >= 0");
            a->seed = seed;
        }
    }
    if (optind != argc)
        return cli_usage_error(cmd, "unexpected argument '%s' (pairs are given as --pair "
                               "MOTION.bvh AUDIO.wav)", argv[optind]);
    if (!a->out)
        return cli_usage_error(cmd, "-o MODEL is required");
    return CLI_OK;
}

/* Manifest settings where the command line left them unset, then defaults;
 * then the ranges. */
static int settle_train(train_args *a, const av_manifest *m)
{
    const char *cmd = "model train";
    if (a->K < 0)
        a->K = m->states >= 0 ? m->states : DEFAULT_STATES;
    if (a->C < 0)
        a->C = m->clusters >= 0 ? m->clusters : DEFAULT_CLUSTERS;
    if (a->W < 0)
        a->W = m->window >= 0 ? m->window : DEFAULT_WINDOW;
    if (isnan(a->holdout))
        a->holdout = isnan(m->holdout) ? DEFAULT_HOLDOUT : m->holdout;
    if (isnan(a->step))
        a->step = isnan(m->step) ? 1.0 / 15 : m->step;
    if (a->seed < 0)
        a->seed = m->seed >= 0 ? m->seed : DEFAULT_SEED;
    if (a->K < 1 || a->K > AV_MODEL_MAX_STATES)
        return cli_usage_error(cmd, "--states %d: must be 1..%d", a->K, AV_MODEL_MAX_STATES);
    if (a->C < 1 || a->C > AV_MODEL_MAX_CLUSTERS)
        return cli_usage_error(cmd, "--clusters %d: must be 1..%d", a->C,
                               AV_MODEL_MAX_CLUSTERS);
    if (a->W < 0 || a->W > AV_MODEL_MAX_WINDOW)
        return cli_usage_error(cmd, "--window %d: must be 0..%d", a->W, AV_MODEL_MAX_WINDOW);
    if (a->eval_windows < 0 || a->eval_windows > AV_EVAL_MAXW)
        return cli_usage_error(cmd, "--eval-windows %d: must be 0..%d", a->eval_windows,
                               AV_EVAL_MAXW);
    if (!(a->holdout >= 0 && a->holdout < 1))
        return cli_usage_error(cmd, "--holdout %g: must be in [0, 1)", a->holdout);
    if (!(a->step > 0 && a->step <= 1))
        return cli_usage_error(cmd, "--step %g: must be in (0, 1] seconds", a->step);
    if (a->restarts < 1 || !(a->ridge >= 0) || !(a->rho >= 0))
        return cli_usage_error(cmd, "--restarts must be >= 1, --ridge and --rho >= 0");
    return CLI_OK;
}

static av_train_options train_options(const train_args *a)
{
    av_train_options o = AV_TRAIN_OPTIONS_DEFAULT;
    o.K = a->K;
    o.C = a->C;
    o.W = a->W;
    o.eval_windows = a->eval_windows;
    o.hmm.restarts = a->restarts;
    o.hmm.ridge = a->ridge;
    o.hmm.seed = (uint64_t)a->seed;
    o.gmm.seed = (uint64_t)a->seed;
    o.crf.rho = a->rho;
    return o;
}

/* The pairs first (motion, audio, ...: what `model eval` reads back), then
 * the motion-only takes. */
static int add_sources(av_model *m, const pair_list *pairs, av_error *err)
{
    for (int i = 0; i < pairs->n; i++)
        if (pairs->v[i].audio &&
            (av_model_add_source(m, "motion", pairs->v[i].motion, err) != 0 ||
             av_model_add_source(m, "audio", pairs->v[i].audio, err) != 0))
            return -1;
    for (int i = 0; i < pairs->n; i++)
        if (!pairs->v[i].audio && av_model_add_source(m, "motion only", pairs->v[i].motion, err))
            return -1;
    return 0;
}

static json_t *model_json(const av_model *m);

static int syllables(const av_corpus *c)
{
    int n = 0;
    for (int i = 0; i < c->npairs; i++)
        n += c->pairs[i].nsyllables;
    return n;
}

static int train_run(const train_args *a, const pair_list *pairs)
{
    double t0 = now();
    av_corpus_options co = AV_CORPUS_OPTIONS_DEFAULT;
    co.grid.dt = a->step;
    co.holdout = a->holdout;
    av_corpus corpus;
    av_model m;
    memset(&m, 0, sizeof m);
    av_error err;
    av_train_seq *seqs = NULL;
    int rc = av_corpus_load(&corpus, pairs->v, pairs->n, &co, corpus_progress, NULL, &err);
    if (rc != 0) {
        fprintf(stderr, "avatar model train: %s\n", err.msg);
        return CLI_FAIL;
    }
    seqs = malloc((size_t)corpus.npairs * sizeof *seqs);
    int nseq = seqs ? av_corpus_train_seqs(&corpus, seqs) : 0;
    m.grid = corpus.grid;
    m.norm = corpus.lib.norm;
    m.info.holdout = a->holdout;
    av_train_options to = train_options(a);
    if (!seqs)
        rc = av_error_set(&err, "out of memory");
    else if (nseq == 0)
        rc = av_error_set(&err, "no training steps: the pairs are too short for holdout %g",
                          a->holdout);
    if (rc == 0)
        rc = add_sources(&m, pairs, &err);
    if (rc == 0)
        rc = av_train_model(&m, seqs, nseq, &to, train_progress, NULL, &err);
    double train_s = m.info.train_seconds;
    if (rc == 0 && a->reproducible)
        m.info.train_seconds = 0;
    if (rc == 0)
        rc = av_model_save(&m, a->out, &err);
    if (rc == 0) {
        fprintf(stderr, "%s: %d states, %d clusters, window %d; %d training steps from %d "
                "pair(s), %d syllables; training %.2f s, in all %.2f s\n", a->out, m.K, m.C,
                m.W, m.info.train_steps, corpus.npairs, syllables(&corpus), train_s,
                now() - t0);
        if (a->json) {
            json_t *o = model_json(&m);
            print_json(o);
            json_decref(o);
        }
    }
    free(seqs);
    av_corpus_free(&corpus);
    av_model_free(&m);
    if (rc != 0) {
        fprintf(stderr, "avatar model train: %s\n", err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}

int cmd_model_train(int argc, char **argv)
{
    train_args a = {.K = -1, .C = -1, .W = -1, .restarts = DEFAULT_RESTARTS,
                    .eval_windows = 5, .holdout = NAN, .step = NAN, .ridge = DEFAULT_RIDGE,
                    .rho = DEFAULT_RHO, .seed = -1};
    pair_list pairs = {0};
    av_manifest man;
    memset(&man, 0, sizeof man);
    int rc = extract_pairs("model train", &argc, argv, &pairs);
    if (rc == 0)
        rc = parse_train(argc, argv, &a);
    if (rc == -1) { /* --help */
        free(pairs.v);
        return CLI_OK;
    }
    if (rc == 0)
        rc = gather_pairs("model train", &pairs, a.manifest, &man, 1);
    if (rc == 0)
        rc = settle_train(&a, &man);
    if (rc == 0)
        rc = train_run(&a, &pairs);
    av_manifest_free(&man);
    free(pairs.v);
    return rc;
}

/* ==== model eval ==== */

static void eval_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar model eval [--json] MODEL [--pair MOTION.bvh AUDIO.wav ... |\n"
        "                                         --manifest FILE.json]\n"
        "\n"
        "The paper's Figure 4 measure (METHOD.md section 5): on the held-out end of\n"
        "each pair (the same fraction MODEL was trained without), the mean over steps\n"
        "of log sum_i P(q_t = i | prosody up to t) N(Y_t; mu_i, Sigma_i), the filtered\n"
        "belief of each model against the kinematic HMM's Gaussians:\n"
        "  crf     the remapped CRF for windows W = 1..5\n"
        "  hmm     the remapped-HMM baseline (Brand 1999) for W = 1..5\n"
        "  blind   the prosody-blind CRF (transitions alone)\n"
        "  online  the model's own CRF (its window)\n"
        "  steps   held-out steps scored\n"
        "Higher is better. Without pairs, the model's own training files are used\n"
        "(as recorded in it; their SHA-256 must still match).\n"
        "\n"
        "Options:\n"
        "  --pair MOTION AUDIO    an evaluation pair (repeatable)\n"
        "  --manifest FILE.json   the pairs from a manifest\n"
        "  --holdout F            score the last F of each pair instead (e.g. 1 for\n"
        "                         pairs the model never saw)\n"
        "  --json                 one JSON object on stdout\n"
        "  -h, --help             this text\n");
}

/* The model's own training pairs, checked against their recorded hashes. */
static int recorded_pairs(const av_model *m, const char *model_path, pair_list *pairs)
{
    for (int i = 0; i + 1 < m->nsources; i += 2) {
        const av_model_source *s = &m->sources[i], *t = &m->sources[i + 1];
        if (strcmp(s->role, "motion") != 0 || strcmp(t->role, "audio") != 0)
            break;
        for (int k = 0; k < 2; k++) {
            const av_model_source *f = k ? t : s;
            char hex[AV_HASH_HEX];
            av_error err;
            if (av_sha256_file(f->path, hex, &err) != 0) {
                fprintf(stderr, "avatar model eval: %s's training file: %s\n", model_path,
                        err.msg);
                return CLI_FAIL;
            }
            if (strcmp(hex, f->sha256) != 0) {
                fprintf(stderr, "avatar model eval: %s changed since %s was trained on it "
                        "(SHA-256 differs)\n", f->path, model_path);
                return CLI_FAIL;
            }
        }
        if (pairs_push(pairs, s->path, t->path) != 0)
            return cli_usage_error("model eval", "out of memory");
    }
    if (pairs->n == 0) {
        fprintf(stderr, "avatar model eval: %s records no (motion, audio) pairs: give --pair\n",
                model_path);
        return CLI_FAIL;
    }
    return CLI_OK;
}

static json_t *eval_json(const av_eval_result *r, const av_model *m, double holdout)
{
    json_t *crf = json_array(), *hmm = json_array();
    for (int w = 0; w < r->nwindows; w++) {
        json_array_append_new(crf, num(r->crf[w]));
        json_array_append_new(hmm, num(r->hmm[w]));
    }
    json_t *o = json_object();
    json_object_set_new(o, "crf", crf);
    json_object_set_new(o, "hmm", hmm);
    json_object_set_new(o, "blind", num(r->blind));
    json_object_set_new(o, "online", num(r->online));
    json_object_set_new(o, "window", json_integer(m->W));
    json_object_set_new(o, "steps", json_integer(r->steps));
    json_object_set_new(o, "holdout", json_real(holdout));
    return o;
}

static void print_eval_text(const av_eval_result *r, const av_model *m, double holdout)
{
    printf("held-out log-likelihood per step of the kinematic parameters\n"
           "(%ld steps, the last %.0f%% of each pair; higher is better)\n", r->steps,
           100 * holdout);
    printf("%3s %12s %14s %10s\n", "W", "CRF", "remapped HMM", "CRF-HMM");
    for (int w = 0; w < r->nwindows; w++)
        printf("%3d %12.4f %14.4f %10.4f\n", w + 1, r->crf[w], r->hmm[w],
               r->crf[w] - r->hmm[w]);
    if (!isnan(r->blind))
        printf("prosody-blind CRF %.4f\n", r->blind);
    printf("online CRF (W = %d) %.4f\n", m->W, r->online);
}

static int eval_run(const char *model_path, const pair_list *given, double holdout, int json)
{
    const char *cmd = "model eval";
    av_model m;
    av_error err;
    if (av_model_load(&m, model_path, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    pair_list own = {0};
    const pair_list *pairs = given;
    int rc = CLI_OK;
    if (given->n == 0) {
        rc = recorded_pairs(&m, model_path, &own);
        pairs = &own;
    }
    if (isnan(holdout))
        holdout = m.info.holdout;
    if (rc == CLI_OK && !(holdout > 0)) {
        fprintf(stderr, "avatar %s: %s was trained on all of its pairs (holdout 0): give "
                "--holdout F to score the end of the pairs anyway\n", cmd, model_path);
        rc = CLI_FAIL;
    }
    av_corpus corpus;
    memset(&corpus, 0, sizeof corpus);
    av_train_seq *seqs = NULL;
    if (rc == CLI_OK) {
        av_corpus_options co = AV_CORPUS_OPTIONS_DEFAULT;
        co.grid = m.grid;
        co.norm = &m.norm;
        co.holdout = holdout;
        av_eval_result r;
        int fail = av_corpus_load(&corpus, pairs->v, pairs->n, &co, corpus_progress, NULL,
                                  &err);
        seqs = fail ? NULL : malloc((size_t)corpus.npairs * sizeof *seqs);
        if (!fail && !seqs)
            fail = av_error_set(&err, "out of memory");
        int nseq = seqs ? av_corpus_heldout_seqs(&corpus, seqs) : 0;
        if (!fail && nseq == 0)
            fail = av_error_set(&err, "no held-out steps in these pairs");
        if (!fail)
            fail = av_model_evaluate(&m, seqs, nseq, &r, &err);
        if (fail) {
            fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
            rc = CLI_FAIL;
        } else if (json) {
            json_t *o = eval_json(&r, &m, holdout);
            print_json(o);
            json_decref(o);
        } else {
            print_eval_text(&r, &m, holdout);
        }
    }
    free(seqs);
    av_corpus_free(&corpus);
    free(own.v);
    av_model_free(&m);
    return rc;
}

int cmd_model_eval(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'}, {"manifest", required_argument, 0, 'M'},
        {"holdout", required_argument, 0, 'H'}, {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "model eval", *manifest = NULL;
    double holdout = NAN;
    int json = 0, c;
    pair_list pairs = {0};
    av_manifest man;
    memset(&man, 0, sizeof man);
    int rc = extract_pairs(cmd, &argc, argv, &pairs);
    optind = 1;
    while (rc == 0 && (c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        if (c == 'j') {
            json = 1;
        } else if (c == 'M') {
            manifest = optarg;
        } else if (c == 'H') {
            if (cli_parse_double(cmd, "--holdout", optarg, &holdout) != 0)
                rc = CLI_USAGE;
            else if (!(holdout > 0 && holdout <= 1))
                rc = cli_usage_error(cmd, "--holdout %g: must be in (0, 1]", holdout);
        } else if (c == 'h') {
            eval_usage(stdout);
            free(pairs.v);
            return CLI_OK;
        } else {
            rc = cli_usage_error(cmd, "unknown option");
        }
    }
    if (rc == 0 && optind + 1 != argc)
        rc = cli_usage_error(cmd, "give exactly one model");
    if (rc == 0)
        rc = gather_pairs(cmd, &pairs, manifest, &man, 0);
    if (rc == 0)
        rc = eval_run(argv[optind], &pairs, holdout, json);
    av_manifest_free(&man);
    free(pairs.v);
    return rc;
}

/* ==== model info ==== */

static json_t *model_json(const av_model *m)
{
    const av_model_info *in = &m->info;
    json_t *src = json_array();
    for (int i = 0; i < m->nsources; i++) {
        const av_model_source *s = &m->sources[i];
        json_array_append_new(src, json_pack("{s:s, s:s, s:s, s:I}", "role", s->role, "path",
                                             s->path, "sha256", s->sha256, "bytes",
                                             (json_int_t)s->bytes));
    }
    json_t *tr = json_object();
    json_object_set_new(tr, "steps", json_integer(in->train_steps));
    /* 0: not recorded (--reproducible). */
    json_object_set_new(tr, "seconds", in->train_seconds > 0 ? num(in->train_seconds)
                                                              : json_null());
    json_object_set_new(tr, "hmm_loglik_per_step", num(in->hmm_loglik));
    json_object_set_new(tr, "gmm_loglik_per_step", num(in->gmm_loglik));
    json_object_set_new(tr, "crf_expected_ll_per_step", num(in->crf_expected_ll));
    json_object_set_new(tr, "hmm_restarts", json_integer(in->hmm_restarts));
    json_object_set_new(tr, "hmm_iterations", json_integer(in->hmm_iterations));
    json_object_set_new(tr, "crf_iterations", json_integer(in->crf_iterations));
    json_object_set_new(tr, "hmm_ridge", num(in->hmm_ridge));
    json_object_set_new(tr, "hmm_trans_prior", num(in->hmm_trans_prior));
    json_object_set_new(tr, "gmm_ridge", num(in->gmm_ridge));
    json_object_set_new(tr, "crf_rho", num(in->crf_rho));
    json_object_set_new(tr, "remap_pseudo", num(in->remap_pseudo));
    json_object_set_new(tr, "seed", json_integer((json_int_t)in->seed));
    json_t *o = json_object();
    json_object_set_new(o, "K", json_integer(m->K));
    json_object_set_new(o, "C", json_integer(m->C));
    json_object_set_new(o, "W", json_integer(m->W));
    json_object_set_new(o, "step", json_real(m->grid.dt));
    json_object_set_new(o, "holdout", json_real(in->holdout));
    json_object_set_new(o, "silence_db", num(m->grid.silence_db));
    json_object_set_new(o, "eval_windows", json_integer(m->remap.W));
    json_object_set_new(o, "h_rest_m", num(m->norm.h_rest));
    json_object_set_new(o, "sources", src);
    json_object_set_new(o, "training", tr);
    return o;
}

static void print_info_text(const av_model *m)
{
    const av_model_info *in = &m->info;
    printf("model: %d states, %d prosody clusters, CRF window %d, step %.4f s\n", m->K, m->C,
           m->W, m->grid.dt);
    printf("trained on %d steps (holdout %.2f of each pair); seed %llu; ", in->train_steps,
           in->holdout, (unsigned long long)in->seed);
    if (in->train_seconds > 0)
        printf("training took %.2f s\n", in->train_seconds);
    else
        printf("training time not recorded\n");
    printf("per step: HMM log-lik %.4f, GMM log-lik %.4f, CRF E[log P] %.4f\n",
           in->hmm_loglik, in->gmm_loglik, in->crf_expected_ll);
    printf("evaluation windows 1..%d%s\n", m->remap.W,
           m->nvariants > 0 ? ", prosody-blind CRF" : "");
    for (int i = 0; i < m->nsources; i++)
        printf("%-6s %s  %s (%llu bytes)\n", m->sources[i].role, m->sources[i].sha256,
               m->sources[i].path, (unsigned long long)m->sources[i].bytes);
}

int cmd_model_info(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "model info";
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        if (c == 'j') {
            json = 1;
        } else if (c == 'h') {
            printf("usage: avatar model info [--json] MODEL\n\n"
                   "Describes a model file: K (states), C (prosody clusters), W (CRF window),\n"
                   "step (s), holdout, silence_db, eval_windows, h_rest_m, the training files\n"
                   "with their SHA-256 (sources) and the training statistics (training).\n\n"
                   "Options:\n  --json      one JSON object on stdout\n"
                   "  -h, --help  this text\n");
            return CLI_OK;
        } else {
            return cli_usage_error(cmd, "unknown option");
        }
    }
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one model");
    av_model m;
    av_error err;
    if (av_model_load(&m, argv[optind], &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    if (json) {
        json_t *o = model_json(&m);
        print_json(o);
        json_decref(o);
    } else {
        print_info_text(&m);
    }
    av_model_free(&m);
    return CLI_OK;
}
