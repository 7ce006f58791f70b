/* test_model: training the whole inference layer on a planted corpus, the
 * model file round trip (every number, the provenance hashes), evaluation
 * of the loaded model, and the errors for damaged, truncated, wrong-version
 * and inconsistent files. */
#include "av_test.h"
#include "synth_corpus.h"
#include "av_fileio.h"
#include "av_train.h"

#include <math.h>

enum { K = 4, C = 6, W = 2, EW = 3, N = 1200 };

static char model_path[4200];

static void train_planted(av_model *m, synth_corpus *test)
{
    synth_model sm;
    synth_model_init(&sm, K, 21, 2.0);
    synth_corpus tr[2];
    av_train_seq seqs[2];
    for (int s = 0; s < 2; s++) {
        synth_generate(&sm, N, 0, 40 + s, &tr[s]);
        seqs[s] = (av_train_seq){N, tr[s].x, tr[s].y};
    }
    synth_generate(&sm, N, 0, 99, test);
    av_train_options opt = AV_TRAIN_OPTIONS_DEFAULT;
    opt.K = K;
    opt.C = C;
    opt.W = W;
    opt.eval_windows = EW;
    memset(m, 0, sizeof *m);
    m->grid = (av_grid_options)AV_GRID_OPTIONS_DEFAULT;
    m->grid.silence_db = 41.5;
    m->norm.h_rest = 0.7;
    for (int p = 0; p < AV_NPARAMS; p++) {
        m->norm.W[p] = 1.0 + p;
        m->norm.B[p] = -0.5 * p;
    }
    m->info.holdout = 0.25;
    av_error err;
    int rc = av_train_model(m, seqs, 2, &opt, NULL, NULL, &err);
    CHECK(rc == 0, "train: %s", err.msg);
    CHECK(m->nvariants == EW + 1 && m->remap.W == EW, "evaluation parts trained");
    CHECK(m->info.train_steps == 2 * N, "train steps %d", m->info.train_steps);
    for (int s = 0; s < 2; s++)
        synth_free(&tr[s]);
}

static void add_sources(av_model *m, const char *dir)
{
    char a[4200], b[4200];
    snprintf(a, sizeof a, "%s/motion.bvh", dir);
    snprintf(b, sizeof b, "%s/audio.wav", dir);
    av_test_write(a, "abc");
    av_test_write(b, "");
    av_error err;
    CHECK(av_model_add_source(m, "motion", a, &err) == 0, "%s", err.msg);
    CHECK(av_model_add_source(m, "audio", b, &err) == 0, "%s", err.msg);
    static const char abc[] =
        "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad";
    static const char empty[] =
        "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855";
    CHECK(strcmp(m->sources[0].sha256, abc) == 0,
          "SHA-256 of 'abc': %s", m->sources[0].sha256);
    CHECK(strcmp(m->sources[1].sha256, empty) == 0,
          "SHA-256 of the empty file: %s", m->sources[1].sha256);
    CHECK(m->sources[0].bytes == 3, "size recorded");
    CHECK(av_model_add_source(m, "audio", "/nonexistent/x.wav", &err) != 0, "missing source");
    CHECK_ERR(err.msg, "/nonexistent/x.wav");
}

#define SAME(a, b, n) (memcmp((a), (b), (size_t)(n) * sizeof *(a)) == 0)

static void check_equal(const av_model *a, const av_model *b)
{
    CHECK(a->K == b->K && a->C == b->C && a->W == b->W, "sizes");
    CHECK(a->grid.dt == b->grid.dt && a->grid.silence_db == b->grid.silence_db, "grid");
    CHECK(memcmp(&a->norm, &b->norm, sizeof a->norm) == 0, "W/B normalisation");
    CHECK(SAME(a->hmm.pi, b->hmm.pi, K) && SAME(a->hmm.A, b->hmm.A, K * K) &&
              SAME(a->hmm.mean, b->hmm.mean, K * 6) && SAME(a->hmm.cov, b->hmm.cov, K * 36),
          "HMM");
    CHECK(SAME(a->gmm.weight, b->gmm.weight, C) && SAME(a->gmm.mean, b->gmm.mean, C * 3) &&
              SAME(a->gmm.cov, b->gmm.cov, C * 9), "GMM");
    CHECK(SAME(a->crf.theta, b->crf.theta, a->crf.ntheta), "CRF weights");
    CHECK(SAME(a->T, b->T, K * K), "T");
    CHECK(a->nvariants == b->nvariants, "variants");
    for (int v = 0; v < a->nvariants && v < b->nvariants; v++)
        CHECK(SAME(a->variants[v].theta, b->variants[v].theta, a->variants[v].ntheta),
              "variant %d", v);
    CHECK(a->remap.W == b->remap.W && SAME(a->remap.w, b->remap.w, K * EW * C), "remap");
    CHECK(a->nsources == b->nsources, "sources");
    for (int i = 0; i < a->nsources && i < b->nsources; i++)
        CHECK(strcmp(a->sources[i].path, b->sources[i].path) == 0 &&
                  strcmp(a->sources[i].sha256, b->sources[i].sha256) == 0 &&
                  strcmp(a->sources[i].role, b->sources[i].role) == 0 &&
                  a->sources[i].bytes == b->sources[i].bytes, "source %d", i);
    CHECK(a->info.holdout == b->info.holdout && a->info.seed == b->info.seed &&
              a->info.train_seconds == b->info.train_seconds, "training info");
}

/* Writes a damaged copy of the model file and expects a load error. */
static void expect_load_error(const char *dir, const char *name, size_t keep, long flip_at,
                              int set_version, const char *fragment)
{
    char *data;
    size_t len;
    av_error err;
    if (av_file_read_all(model_path, &data, &len, &err) != 0) {
        CHECK(0, "%s", err.msg);
        return;
    }
    if (keep && keep < len)
        len = keep;
    if (flip_at >= 0)
        data[flip_at] ^= 0x5A;
    if (set_version)
        data[12] = (char)set_version;
    char path[4300];
    snprintf(path, sizeof path, "%s/%s", dir, name);
    CHECK(av_file_write_atomic(path, data, len, &err) == 0, "%s", err.msg);
    free(data);
    av_model m;
    CHECK(av_model_load(&m, path, &err) != 0, "%s must not load", name);
    CHECK_ERR(err.msg, fragment);
    CHECK_ERR(err.msg, name);
}

static void save_load_and_views(void)
{
    const char *dir = av_test_tmpdir();
    snprintf(model_path, sizeof model_path, "%s/model.avm", dir);
    av_model m, l;
    synth_corpus test;
    av_error err;
    train_planted(&m, &test);
    add_sources(&m, dir);
    CHECK(av_model_save(&m, model_path, &err) == 0, "save: %s", err.msg);
    int rc = av_model_load(&l, model_path, &err);
    CHECK(rc == 0, "load: %s", err.msg);
    if (rc != 0)
        return;
    check_equal(&m, &l);

    /* The control layer's view. */
    av_states st = av_model_state_space(&l);
    CHECK(st.K == K && st.dim == AV_NPARAMS && st.mu == l.hmm.mean && st.T == l.T,
          "state space view");
    for (int i = 0; i < K; i++) {
        double s = 0;
        for (int j = 0; j < K; j++)
            s += st.T[i * K + j];
        CHECK(fabs(s - 1) < 1e-12, "T row %d sums to 1", i);
    }
    CHECK(av_model_crf_for_window(&l, 3) == &l.variants[3] &&
              av_model_crf_for_window(&l, 9) == NULL, "CRF by window");

    /* Evaluation: same numbers from the saved and the loaded model; the CRF
     * beats the prosody-blind baseline on this planted corpus. */
    av_train_seq hs = {N, test.x, test.y};
    av_eval_result ra, rb;
    CHECK(av_model_evaluate(&m, &hs, 1, &ra, &err) == 0, "%s", err.msg);
    CHECK(av_model_evaluate(&l, &hs, 1, &rb, &err) == 0, "%s", err.msg);
    CHECK(memcmp(&ra, &rb, sizeof ra) == 0, "evaluation identical after the round trip");
    CHECK(ra.nwindows == EW && ra.steps == N, "windows %d, steps %ld", ra.nwindows, ra.steps);
    CHECK(ra.online == ra.crf[W - 1], "the online CRF is the W=%d variant", W);
    for (int w = 0; w < EW; w++) {
        printf("W=%d: CRF %.3f, remapped HMM %.3f (blind %.3f)\n", w + 1, ra.crf[w],
               ra.hmm[w], ra.blind);
        CHECK(ra.crf[w] > ra.blind + 0.5, "W=%d: CRF %.3f vs blind %.3f", w + 1, ra.crf[w],
              ra.blind);
    }

    /* Damaged files. */
    struct stat sb;
    stat(model_path, &sb);
    expect_load_error(dir, "truncated.avm", (size_t)sb.st_size - 9, -1, 0, "truncated");
    expect_load_error(dir, "flipped.avm", 0, sb.st_size / 2, 0, "checksum mismatch");
    expect_load_error(dir, "version.avm", 0, -1, 99, "version 99");
    expect_load_error(dir, "kind.avm", 0, 9, 0, "not a model file");
    expect_load_error(dir, "short.avm", 20, -1, 0, "not a model file");
    /* Consistent container, inconsistent content: a transition row that does
     * not sum to 1 is caught by the model's own checks. */
    l.hmm.A[1] += 0.1;
    char bad[4300];
    snprintf(bad, sizeof bad, "%s/rows.avm", dir);
    CHECK(av_model_save(&l, bad, &err) == 0, "%s", err.msg);
    av_model x;
    CHECK(av_model_load(&x, bad, &err) != 0, "non-stochastic A must not load");
    CHECK_ERR(err.msg, "HMM_: probabilities do not sum to 1");
    CHECK(av_model_load(&x, "/nonexistent/model.avm", &err) != 0, "missing file");
    CHECK_ERR(err.msg, "/nonexistent/model.avm");

    av_model_free(&l);
    av_model_free(&m);
    synth_free(&test);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(save_load_and_views)};
    return AV_TEST_RUN(argc, argv, cases);
}
