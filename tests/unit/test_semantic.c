/* test_semantic: semantic labels and tones on the embedded default (the
 * committed model, the generated humanoid library with its named gestures,
 * the controller the build makes with gestures and tones):
 *  - a requested gesture is chosen at the very next decision, entered at
 *    f'_start (inside its window, at the entry table's frame), its stroke
 *    reported where it lands, and the label resets after it;
 *  - C_sem never lets a non-member satisfy a label (random label sets,
 *    requests and keywords);
 *  - the controller file keeps gestures and tones across a save/load, and a
 *    version-1 file is refused.
 * Tones fitted from the real Bandai-Namco styles are checked by
 * test_motion_realdata (the licensed mocap). */
#include "av_test.h"
#include "av_audio_file.h"
#include "av_binfile.h"
#include "av_gesture.h"
#include "av_synth.h"

#include <math.h>

static unsigned long rng = 7;
static double urand(void)
{
    rng = rng * 6364136223846793005UL + 1442695040888963407UL;
    return (rng >> 11) * (1.0 / 9007199254740992.0);
}

typedef struct fixture {
    av_controller ctl;
    av_model model;
    av_library lib;
    char *libdir;
} fixture;

/* ==== The label mechanism ==== */

static int gesture_of_segment(const fixture *f, int seg, char *name, size_t cap)
{
    av_sem_clip_gesture(f->lib.clips[f->lib.segments[seg].clip].name, name, cap);
    return av_controller_gesture_find(&f->ctl, name);
}

/* Checks an event that served a label of `set`. */
static void check_served(fixture *f, const av_gesture_event *ev, const int *set, int n,
                         unsigned source)
{
    char name[AV_SEM_NAME_MAX];
    int member = gesture_of_segment(f, ev->segment, name, sizeof name), in_set = 0;
    for (int i = 0; i < n; i++)
        in_set |= ev->gesture == set[i];
    unsigned want = source == AV_GESTURE_SRC_REQUEST ? AV_GESTURE_EV_REQUESTED
                                                      : AV_GESTURE_EV_KEYWORD;
    CHECK(in_set && member == ev->gesture && (ev->flags & want),
          "a label is served by a member only: segment %d (%s), gesture %d, flags %#x",
          ev->segment, name, ev->gesture, ev->flags);
    if (!in_set)
        return;
    const av_semantic *sem = &f->ctl.sem;
    int q = -1;
    for (int i = sem->inst_start[ev->gesture]; i < sem->inst_start[ev->gesture + 1]; i++)
        if (sem->inst[i].clip == f->lib.segments[ev->segment].clip)
            q = i;
    CHECK(q >= 0, "an instance of the gesture");
    if (q < 0)
        return;
    int frame = f->lib.segments[ev->segment].first + ev->frame;
    double ft = f->lib.clips[sem->inst[q].clip].frame_time;
    CHECK(frame >= sem->inst[q].window_first && frame <= sem->inst[q].stroke_frame,
          "entered at f'_start %d inside the window %d..%d", frame, sem->inst[q].window_first,
          sem->inst[q].stroke_frame);
    CHECK(fabs(ev->stroke_s - ev->start_s - (sem->inst[q].stroke_frame - frame) * ft) < 1e-9,
          "stroke time %.3f = entry %.3f + frames to the stroke", ev->stroke_s, ev->start_s);
}

/* Silence, decisions every 20 ms, a label after `warm` seconds: a request
 * is served by the first event after it; a keyword by at most one. Returns
 * 1 if every check passed. */
static int request_once(fixture *f, const int *set, int n, unsigned source, double warm)
{
    int failures = av_test_failures;
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    av_error err;
    av_gesture *g = av_gesture_new(&f->model, &f->ctl, &f->lib, &go, &err);
    if (!g) {
        CHECK(0, "gesture: %s", err.msg);
        return 0;
    }
    av_gesture_event ev[16];
    double t = 0;
    for (; t < warm; t += 0.02)
        av_gesture_advance(g, t, ev, 16);
    int ok = av_gesture_request(g, set, n, source, t, &err) == 0;
    CHECK(ok && av_gesture_label_pending(g), "request accepted: %s", ok ? "" : err.msg);
    int served = 0, before = 0, after = 0;
    for (double end = t + 5; ok && t < end && after < 3; t += 0.02) {
        int ne = av_gesture_advance(g, t, ev, 16);
        for (int e = 0; e < ne; e++) {
            if (ev[e].gesture < 0 && !(ev[e].flags & (AV_GESTURE_EV_REQUESTED |
                                                      AV_GESTURE_EV_KEYWORD))) {
                before += !served;
                after += served;
                continue;
            }
            CHECK(++served == 1, "one label, one gesture");
            check_served(f, &ev[e], set, n, source);
            CHECK(!av_gesture_label_pending(g), "the label reset");
        }
    }
    if (source == AV_GESTURE_SRC_REQUEST)
        CHECK(served == 1 && before == 0, "the requested gesture is the next choice (%d plain "
              "choices before it)", before);
    av_gesture_free(g);
    return av_test_failures == failures;
}

static void test_labels(fixture *f)
{
    int G = av_controller_gesture_count(&f->ctl);
    CHECK(G >= 7, "the default controller has the humanoid gestures (%d)", G);
    const char *want[] = {"wave", "point", "spread", "shake", "nod", "shrug", "present"};
    for (size_t i = 0; i < sizeof want / sizeof want[0]; i++)
        CHECK(av_controller_gesture_find(&f->ctl, want[i]) >= 0, "gesture %s", want[i]);
    CHECK(av_controller_gesture_find(&f->ctl, "idle") < 0 &&
          av_controller_gesture_find(&f->ctl, "beat") < 0, "idle and beat are not semantic");
    int shake = av_controller_gesture_find(&f->ctl, "shake");
    request_once(f, &shake, 1, AV_GESTURE_SRC_REQUEST, 2.0);
    int fails = 0;
    for (int trial = 0; trial < 24; trial++) {
        int set[3], n = 1 + (int)(urand() * 3);
        for (int i = 0; i < n; i++)
            set[i] = (int)(urand() * G);
        unsigned src = trial % 3 == 2 ? AV_GESTURE_SRC_KEYWORD : AV_GESTURE_SRC_REQUEST;
        fails += !request_once(f, set, n, src, 0.5 + urand() * 4);
    }
    CHECK(fails == 0, "random labels: %d of 24 failed", fails);
    av_error err;
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    av_gesture *g = av_gesture_new(&f->model, &f->ctl, &f->lib, &go, &err);
    int bad = G;
    CHECK(av_gesture_request(g, &bad, 1, AV_GESTURE_SRC_REQUEST, 0, &err) != 0, "bad index");
    CHECK_ERR(err.msg, "out of range");
    CHECK(av_gesture_request(g, &shake, 0, AV_GESTURE_SRC_REQUEST, 0, &err) != 0, "empty set");
    CHECK_ERR(err.msg, "1 to");
    double w[64] = {0};
    w[0] = -1;
    CHECK(av_gesture_set_style(g, w, av_controller_tone_count(&f->ctl), &err) != 0, "negative");
    CHECK_ERR(err.msg, ">= 0");
    CHECK(av_gesture_set_style(g, w, 99, &err) != 0, "wrong count");
    CHECK_ERR(err.msg, "tones");
    av_gesture_free(g);
}

/* ==== The file ==== */

static void test_file(fixture *f)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/ctl.avc", av_test_tmpdir());
    av_error err;
    av_controller back;
    CHECK(av_controller_save(&f->ctl, path, &err) == 0, "save: %s", err.msg);
    if (av_controller_load(&back, path, &err) != 0) {
        CHECK(0, "load: %s", err.msg);
        return;
    }
    CHECK(av_controller_tone_count(&back) == av_controller_tone_count(&f->ctl) &&
          av_controller_gesture_count(&back) == av_controller_gesture_count(&f->ctl),
          "tones and gestures kept");
    for (int m = 0; m < av_controller_tone_count(&back); m++)
        CHECK(strcmp(av_controller_tone_name(&back, m), av_controller_tone_name(&f->ctl, m)) == 0,
              "tone %d name", m);
    const av_semantic *a = &f->ctl.sem, *b = &back.sem;
    CHECK(a->ninst == b->ninst &&
          memcmp(a->entry_frame, b->entry_frame, (size_t)a->nrows * a->ninst * 4) == 0 &&
          memcmp(a->entry_S, b->entry_S, (size_t)a->nrows * a->ninst * 4) == 0,
          "entry table kept");
    int M = av_controller_tone_count(&back), same = 1;
    double mix[64];
    for (int trial = 0; trial < 200; trial++) {
        double al[64], s = 0, ms = 0;
        for (int i = 0; i < back.K; i++)
            s += al[i] = urand();
        for (int i = 0; i < back.K; i++)
            al[i] /= s;
        for (int m = 0; m <= M; m++)
            ms += mix[m] = urand();
        for (int m = 0; m <= M; m++)
            mix[m] /= ms;
        int seg = (int)(urand() * back.N), k = (int)(urand() * back.policy.nend[seg]);
        av_decision x = av_policy_decide_mix(&f->ctl.policy, seg, k, al, mix);
        av_decision y = av_policy_decide_mix(&back.policy, seg, k, al, mix);
        same &= x.segment == y.segment && x.continues == y.continues && x.value == y.value;
    }
    CHECK(same, "blended decisions the same after reloading");
    av_controller_free(&back);
    /* A version-1 controller is refused with a clear message. */
    av_bfw w;
    av_bfw_init(&w, AV_FOURCC('C', 'T', 'R', 'L'), 1);
    av_bfw_section(&w, AV_FOURCC('M', 'E', 'T', 'A'));
    av_bfw_i32(&w, 0);
    CHECK(av_bfw_commit(&w, path, &err) == 0, "write v1: %s", err.msg);
    CHECK(av_controller_load(&back, path, &err) != 0, "a version-1 file is refused");
    CHECK_ERR(err.msg, "version 1");
}

/* ==== A tone whose T is known ==== */

/* Raw-space tone T(x) = m + diag(sc)·x (μ_0 = 0, L_0 = I): in the model's
 * normalised space y = W x + B it maps y to W m + sc (y − B) + B, so the
 * toned states are written by hand here, and a controller built on them
 * directly must equal the tone's table. */
static void test_toy_tone(fixture *f)
{
    enum { D = AV_NPARAMS };
    av_tone tone = {.name = "toy", .files = 1, .segments = 10};
    const double m[D] = {0.3, 0.5, 0.8, 0.6, -0.2, 0.1}, sc[D] = {1.2, 1.5, 0.8, 1.1, 0.9, 1.3};
    for (int p = 0; p < D; p++) {
        tone.mu[p] = m[p];
        tone.chol[p * D + p] = sc[p];
        tone.chol0[p * D + p] = 1;
    }
    av_toneset ts = {.n = 1, .tones = &tone};
    av_states ms = av_model_state_space(&f->model);
    const av_norm *nm = &f->model.norm;
    int K = ms.K;
    double *mu = malloc((size_t)K * D * sizeof *mu), *cov = malloc((size_t)K * D * D * sizeof *cov);
    for (int i = 0; i < K; i++)
        for (int p = 0; p < D; p++) {
            mu[i * D + p] = nm->W[p] * m[p] + sc[p] * (ms.mu[i * D + p] - nm->B[p]) + nm->B[p];
            for (int q = 0; q < D; q++)
                cov[(i * D + p) * D + q] = sc[p] * ms.cov[(i * D + p) * D + q] * sc[q];
        }
    av_states toned = {K, D, mu, cov, ms.T};
    av_controller a, b;
    av_error err;
    int rc = av_controller_build(&a, &f->lib, "", "", nm, &ms, "", NULL, NULL, NULL, NULL, &err);
    if (rc == 0)
        rc = av_controller_add_tones(&a, &f->lib, &ms, nm, &ts, NULL, NULL, &err);
    if (rc == 0) {
        rc = av_controller_build(&b, &f->lib, "", "", nm, &toned, "", NULL, NULL, NULL, NULL, &err);
        if (rc != 0)
            av_controller_free(&a);
    }
    free(mu);
    free(cov);
    if (rc != 0) {
        CHECK(0, "toy controllers: %s", err.msg);
        return;
    }
    double maxd = 0, scale = 0;
    for (size_t q = 0; q < (size_t)a.N * K; q++) {
        double d = fabs(a.tone_delta[q] - b.delta[q]);
        maxd = d > maxd ? d : maxd;
        scale = fabs(b.delta[q]) > scale ? fabs(b.delta[q]) : scale;
    }
    CHECK(maxd < 1e-6 * scale, "δ^m on the toned states = δ of the hand-made states (%g)", maxd);
    const double e1[2] = {0, 1};
    int same = 1;
    double worst = 0;
    for (int trial = 0; trial < 300; trial++) {
        double al[64], s = 0;
        for (int i = 0; i < K; i++)
            s += al[i] = urand();
        for (int i = 0; i < K; i++)
            al[i] /= s;
        int seg = (int)(urand() * a.N), k = (int)(urand() * a.policy.nend[seg]);
        double va = av_policy_value(&a.policy, seg, -1, al, e1);
        double vb = av_policy_value(&b.policy, seg, -1, al, NULL);
        worst = fabs(va - vb) > worst ? fabs(va - vb) : worst;
        av_decision x = av_policy_decide_mix(&a.policy, seg, k, al, e1);
        av_decision y = av_policy_decide(&b.policy, seg, k, al);
        same &= x.segment == y.segment && x.continues == y.continues;
    }
    CHECK(worst < 1e-3, "V for d = e_tone equals the table built on the toned states (%g)", worst);
    CHECK(same, "and so do the decisions");
    av_controller_free(&a);
    av_controller_free(&b);
}

static fixture f;

static void setup(void)
{
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    const char *model_path = getenv("AVATAR_FIXTURE_MODEL");
    if (!ctl_path || !model_path) {
        fprintf(stderr, "FAIL: run through meson (the fixture paths are unset)\n");
        exit(1);
    }
    av_error err;
    if (av_controller_load(&f.ctl, ctl_path, &err) != 0 ||
        av_model_load(&f.model, model_path, &err) != 0) {
        CHECK(0, "load: %s", err.msg);
        exit(av_test_end());
    }
    f.libdir = av_controller_library_dir(&f.ctl, ctl_path);
    if (av_library_load(&f.lib, f.libdir, &err) != 0) {
        CHECK(0, "library: %s", err.msg);
        exit(av_test_end());
    }
}

static void teardown(void)
{
    av_library_free(&f.lib);
    av_model_free(&f.model);
    av_controller_free(&f.ctl);
    free(f.libdir);
}

static void has_tones(void)
{
    CHECK(av_controller_tone_count(&f.ctl) >= 3, "the default controller has tones (%d)",
          av_controller_tone_count(&f.ctl));
}

static void labels(void) { test_labels(&f); }
static void file(void) { test_file(&f); }
static void toy_tone(void) { test_toy_tone(&f); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(has_tones), AV_CASE(labels), AV_CASE(file),
                                         AV_CASE(toy_tone)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
