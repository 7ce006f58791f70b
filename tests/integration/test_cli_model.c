/* test_cli_model: `avatar model train/eval/info` as a user runs them, on a
 * synthetic pair the test writes itself: a BVH take whose arms beat hard in
 * some phrases and drift in others, and a WAV of syllable-like harmonic tone
 * bursts (loud, quick and high while the arms beat; quiet, slow and low
 * otherwise) with a few noise bursts (unvoiced syllables). It checks the
 * info keys, the eval shape (5 finite numbers per model, the online CRF
 * equal to the CRF with its window, and above the prosody-blind one: the
 * speech was made to predict the motion), the manifest route, and the
 * messages and exit codes of bad inputs, and progress shown on a terminal only. */
#include "av_test.h"
#include "cli_run.h"
#include "zeggs_fixture.h"

#include <jansson.h>
#include <math.h>
#include <sndfile.h>

#define FPS 30
#define SECONDS 24
#define RATE 16000
#define PHRASE_S 3.0

/* Phrase p is "busy" (beats, loud speech) when p is even. */
static int busy(double t)
{
    return ((int)(t / PHRASE_S)) % 2 == 0;
}

static void write_bvh(const char *path, int seconds)
{
    FILE *f = fopen(path, "w");
    cli_bvh_header(f, seconds * FPS, 1.0 / FPS);
    for (int i = 0; i < seconds * FPS; i++) {
        double t = (double)i / FPS;
        /* Busy: a 0.5 s beat of 35 degrees with 0.2 s still; calm: a slow
         * 8 degree sway with a period of 2 s. */
        double a = busy(t) ? (fmod(t, 0.7) < 0.5 ? 35 * sin(M_PI * fmod(t, 0.7) / 0.5) : 0)
                           : 8 * sin(2 * M_PI * t / 2.0);
        fprintf(f, "0 100 0 0 0 0 %g 0 %g %g 0 %g\n", -60 + a, 0.3 * a, 60 - a, -0.3 * a);
    }
    fclose(f);
}

/* The same performance as a ZEGGS .npy at 60 fps: the shoulders and elbows
 * beat in the busy phrases and sway in the calm ones. */
static void arm_angles(int f, int j, double *x, double *y, double *z)
{
    double t = f / 60.0;
    double a = busy(t) ? (fmod(t, 0.7) < 0.5 ? 35 * sin(M_PI * fmod(t, 0.7) / 0.5) : 0)
                       : 8 * sin(2 * M_PI * t / 2.0);
    *x = *y = *z = 0;
    if (j == 3 || j == 6) /* shoulders: arms down, raised by the beat */
        *z = j == 3 ? 160 - a : -160 + a;
    if (j == 4 || j == 7)
        *x = 0.6 * a;
}

/* ZEGGS .npy as a first-class motion input: coupling, a library and a model
 * from npy and BVH mixed, with a motion-only take, and a malformed file. */
static void check_npy(const char *bin, const char *dir, const char *bvh, const char *wav);

/* One burst: raised-cosine envelope over `len` s from t0, harmonic tone at
 * f0 Hz (or noise when f0 = 0), peak amplitude amp. */
static void burst(float *pcm, long n, double t0, double len, double f0, double amp,
                  unsigned *rng)
{
    long a = (long)(t0 * RATE), b = (long)((t0 + len) * RATE);
    for (long i = a; i < b && i < n; i++) {
        double u = (double)(i - a) / (b - a), env = 0.5 - 0.5 * cos(2 * M_PI * u);
        double s = 0;
        if (f0 > 0) {
            for (int h = 1; h <= 12; h++)
                s += sin(2 * M_PI * f0 * h * i / RATE) / h;
            s *= 0.5;
        } else {
            *rng = *rng * 1103515245u + 12345u;
            s = ((*rng >> 8) & 0xffff) / 32768.0 - 1.0;
        }
        pcm[i] += (float)(amp * env * s);
    }
}

static void write_wav(const char *path, int seconds)
{
    long n = (long)seconds * RATE;
    float *pcm = calloc((size_t)n, sizeof *pcm);
    unsigned rng = 7;
    int k = 0;
    for (double t = 0.1; t < seconds - 0.5; k++) {
        int b = busy(t);
        double len = b ? 0.16 : 0.32, gap = b ? 0.08 : 0.25;
        double f0 = k % 7 == 3 ? 0 : (b ? 190 + 20 * (k % 3) : 110 + 10 * (k % 2));
        burst(pcm, n, t, len, f0, b ? 0.5 : 0.08, &rng);
        t += len + gap;
    }
    /* A faint noise floor, so silence is not digital zero. */
    for (long i = 0; i < n; i++) {
        rng = rng * 1103515245u + 12345u;
        pcm[i] += (float)(1e-4 * (((rng >> 8) & 0xffff) / 32768.0 - 1.0));
    }
    SF_INFO info = {.samplerate = RATE, .channels = 1, .format = SF_FORMAT_WAV | SF_FORMAT_FLOAT};
    SNDFILE *f = sf_open(path, SFM_WRITE, &info);
    if (!f || sf_writef_float(f, pcm, n) != n) {
        fprintf(stderr, "%s: %s\n", path, sf_strerror(f));
        exit(1);
    }
    sf_close(f);
    free(pcm);
}

/* ==== Checks ==== */

static char cmd[1 << 17], out[1 << 17];

static json_t *run_json(const char *what)
{
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "%s: exit %d: %s", what, rc, out);
    json_error_t je;
    json_t *o = json_loads(out, 0, &je);
    CHECK(o != NULL, "%s: JSON on stdout: %s (%s)", what, je.text, out);
    return o;
}

/* Returns the training steps. */
static int check_info(json_t *o, int K, int C)
{
    const char *keys[] = {"K", "C", "W", "step", "holdout", "silence_db", "eval_windows",
                          "sources", "training"};
    for (int i = 0; i < 9; i++)
        CHECK(json_object_get(o, keys[i]) != NULL, "info key %s", keys[i]);
    CHECK(json_integer_value(json_object_get(o, "K")) == K, "K = %d", K);
    CHECK(json_integer_value(json_object_get(o, "C")) == C, "C = %d", C);
    CHECK(json_integer_value(json_object_get(o, "W")) == 4, "W = 4 by default");
    CHECK(fabs(json_real_value(json_object_get(o, "step")) - 1.0 / 15) < 1e-7, "step 1/15");
    CHECK(json_real_value(json_object_get(o, "holdout")) == 0.25, "holdout 0.25");
    json_t *src = json_object_get(o, "sources");
    CHECK(json_array_size(src) == 2, "two sources");
    const char *roles[] = {"motion", "audio"};
    for (size_t i = 0; i < json_array_size(src) && i < 2; i++) {
        json_t *s = json_array_get(src, i);
        CHECK(strcmp(json_string_value(json_object_get(s, "role")), roles[i]) == 0, "role");
        const char *h = json_string_value(json_object_get(s, "sha256"));
        CHECK(h && strlen(h) == 64, "a SHA-256 per source");
        CHECK(json_integer_value(json_object_get(s, "bytes")) > 0, "source bytes");
    }
    json_t *tr = json_object_get(o, "training");
    int steps = (int)json_integer_value(json_object_get(tr, "steps"));
    CHECK(steps > 0.7 * SECONDS * 15 && steps < 0.76 * SECONDS * 15,
          "three quarters of %d s at 15 steps/s: %d", SECONDS, steps);
    CHECK(isfinite(json_real_value(json_object_get(tr, "hmm_loglik_per_step"))), "hmm ll");
    CHECK(isfinite(json_real_value(json_object_get(tr, "crf_expected_ll_per_step"))), "crf ll");
    return steps;
}

static void check_eval(json_t *o, int train_steps)
{
    const char *lists[] = {"crf", "hmm"};
    for (int k = 0; k < 2; k++) {
        json_t *a = json_object_get(o, lists[k]);
        CHECK(json_array_size(a) == 5, "%s: 5 numbers", lists[k]);
        for (size_t w = 0; w < json_array_size(a); w++)
            CHECK(json_is_real(json_array_get(a, w)) &&
                  isfinite(json_real_value(json_array_get(a, w))), "%s[%zu] finite",
                  lists[k], w);
    }
    CHECK(json_is_real(json_object_get(o, "blind")), "blind present");
    CHECK(json_is_real(json_object_get(o, "online")), "online present");
    int held = (int)json_integer_value(json_object_get(o, "steps")), all = held + train_steps;
    CHECK(held == (int)floor(0.25 * all + 0.5), "held out: the last quarter of %d steps, "
          "the part training left out (%d)", all, held);
    double online = json_real_value(json_object_get(o, "online"));
    double blind = json_real_value(json_object_get(o, "blind"));
    CHECK(online == json_real_value(json_array_get(json_object_get(o, "crf"), 3)),
          "the online CRF is the W = 4 CRF");
    /* The speech was made to tell busy phrases from calm ones: a CRF that
     * hears it must beat one that does not (unless the streams are misaligned). */
    CHECK(online > blind + 0.1, "prosody helps on the planted pair: CRF %.3f, blind %.3f",
          online, blind);
}

static void expect_fail(int want, const char *fragment, const char *what)
{
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == want && strstr(out, fragment), "%s: want exit %d and '%s', got %d: %s", what,
          want, fragment, rc, out);
}

static const char *bin, *dir;
static char bvh[4200], wav[4200], model[4200], shortwav[4200], man[4200];

/* A take (motion and audio), a short recording and a model trained on the take. */
static void setup(void)
{
    bin = cli_bin();
    dir = av_test_tmpdir();
    snprintf(bvh, sizeof bvh, "%s/take.bvh", dir);
    snprintf(wav, sizeof wav, "%s/take.wav", dir);
    snprintf(shortwav, sizeof shortwav, "%s/short.wav", dir);
    snprintf(model, sizeof model, "%s/m.avm", dir);
    write_bvh(bvh, SECONDS);
    write_wav(wav, SECONDS);
    write_wav(shortwav, 6);
    /* Train, describe, evaluate. */
    snprintf(cmd, sizeof cmd, "%s model train -o %s --states 2 --clusters 2 --pair %s %s 2>&1",
             bin, model, bvh, wav);
    int rc = av_test_run(cmd, out, sizeof out);
    CHECK(rc == 0, "train: exit %d: %s", rc, out);
}

static void help(void)
{
    snprintf(cmd, sizeof cmd, "%s model --help 2>&1", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "train") && strstr(out, "eval"),
          "model --help lists its subcommands");
    snprintf(cmd, sizeof cmd, "%s model train --help", bin);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "--manifest"), "train --help");

}

static void progress(void)
{
    /* Progress: on a terminal (script(1) gives it one), none through a pipe. */
    snprintf(cmd, sizeof cmd, "script -qec \"%s model train -o %s/tty.avm --states 2 "
             "--clusters 2 --pair %s %s\" /dev/null 2>&1", bin, dir, bvh, wav);
    av_test_run(cmd, out, sizeof out);
    CHECK(strstr(out, "\r\033[Ktraining ") != NULL, "train on a terminal shows its progress: %s",
          out);
    snprintf(cmd, sizeof cmd, "%s model train -o %s/piped.avm --states 2 --clusters 2 "
             "--pair %s %s 2>&1 | cat", bin, dir, bvh, wav);
    av_test_run(cmd, out, sizeof out);
    CHECK(strstr(out, "\033[K") == NULL && strchr(out, '\r') == NULL,
          "train piped shows no progress: %s", out);
}

/* Describe, evaluate. */
static void info_and_eval(void)
{
    snprintf(cmd, sizeof cmd, "%s model info --json %s", bin, model);
    json_t *info = run_json("info");
    int train_steps = info ? check_info(info, 2, 2) : 0;
    json_decref(info);
    snprintf(cmd, sizeof cmd, "%s model eval --json %s --pair %s %s", bin, model, bvh, wav);
    json_t *ev = run_json("eval");
    if (ev)
        check_eval(ev, train_steps);
    /* Without pairs, eval uses the model's own (hash-checked) sources. */
    snprintf(cmd, sizeof cmd, "%s model eval --json %s", bin, model);
    json_t *ev2 = run_json("eval on recorded sources");
    CHECK(ev && ev2 && json_equal(ev, ev2), "same figures from the recorded sources");
    json_decref(ev);
    json_decref(ev2);

}

static void manifest(void)
{
    /* The same through a manifest with relative paths and settings. */
    snprintf(man, sizeof man, "%s/corpus.json", dir);
    av_test_write(man, "{\"pairs\": [{\"motion\": \"take.bvh\", \"audio\": \"take.wav\"}],"
                       " \"states\": 3, \"clusters\": 2}");
    snprintf(cmd, sizeof cmd, "%s model train -o %s/m3.avm --manifest %s --json 2>/dev/null",
             bin, dir, man);
    json_t *info = run_json("train --manifest --json");
    if (info)
        check_info(info, 3, 2);
    json_decref(info);

}

/* Ends by truncating the model. */
static void bad_inputs(void)
{
    snprintf(man, sizeof man, "%s/corpus.json", dir);
    /* Bad inputs: the file named, exit 1; bad usage, exit 2. */
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --pair %s/none.bvh %s 2>&1", bin, dir,
             dir, wav);
    expect_fail(1, "none.bvh: No such file", "missing motion file");
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --pair %s %s 2>&1", bin, dir, bvh,
             shortwav);
    expect_fail(1, "short.wav", "mismatched pair (24 s of motion, 6 s of audio)");
    CHECK(strstr(out, "not the same take"), "the mismatch explained: %s", out);
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --pair %s %s 2>&1", bin, dir, wav,
             bvh);
    expect_fail(1, "take.wav", "swapped pair: the audio read as BVH is named");
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --pair %s 2>&1", bin, dir, bvh);
    expect_fail(2, "--pair takes two files", "--pair with one file");
    snprintf(cmd, sizeof cmd, "%s model train --pair %s %s 2>&1", bin, bvh, wav);
    expect_fail(2, "-o MODEL is required", "no -o");
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --holdout 1.5 --pair %s %s 2>&1", bin,
             dir, bvh, wav);
    expect_fail(2, "--holdout", "holdout out of range");
    av_test_write(man, "{\"pairs\": [{\"motion\": \"take.bvh\"}]}");
    snprintf(cmd, sizeof cmd, "%s model train -o %s/x.avm --manifest %s 2>&1", bin, dir, man);
    expect_fail(1, "corpus.json: pairs[0] needs", "manifest pair without audio");
    av_test_write(man, "{\"pairs\": [}");
    expect_fail(1, "corpus.json:1:", "manifest that is not JSON");
    av_test_write(man, "{\"pairs\": [{\"motion\": \"take.bvh\", \"audio\": \"take.wav\"}], "
                       "\"states\": \"many\"}");
    expect_fail(1, "\"states\" must be", "manifest with a bad setting");
    snprintf(cmd, sizeof cmd, "%s model info %s/none.avm 2>&1", bin, dir);
    expect_fail(1, "none.avm", "info on a missing model");
    snprintf(cmd, sizeof cmd, "truncate -s 200 %s && %s model eval %s 2>&1", model, bin, model);
    expect_fail(1, "m.avm", "eval on a truncated model");
}

static void npy_takes(void) { check_npy(bin, dir, bvh, wav); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(help), AV_CASE(progress), AV_CASE(info_and_eval),
                                         AV_CASE(manifest), AV_CASE(bad_inputs),
                                         AV_CASE(npy_takes)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}

/* ==== ZEGGS .npy ==== */

static double coupling_r(const char *bin, const char *motion, const char *wav)
{
    snprintf(cmd, sizeof cmd, "%s eval coupling --json %s %s", bin, motion, wav);
    json_t *o = run_json("eval coupling");
    double r = o ? json_real_value(json_object_get(o, "r")) : NAN;
    CHECK(o && json_integer_value(json_object_get(o, "null_shifts")) >= 5,
          "eval coupling reports its null");
    json_decref(o);
    return r;
}

static void check_npy(const char *bin, const char *dir, const char *bvh, const char *wav)
{
    char npy[4200], bad[4200];
    snprintf(npy, sizeof npy, "%s/zeggs.npy", dir);
    snprintf(bad, sizeof bad, "%s/bad.npy", dir);
    zf_write(npy, SECONDS * 60, arm_angles);
    /* The arms beat while the speech is loud: both files couple with it. */
    double rn = coupling_r(bin, npy, wav), rb = coupling_r(bin, bvh, wav);
    CHECK(rn > 0.5 && rb > 0.5, "the take follows its speech: r %.3f (npy), %.3f (bvh)", rn, rb);
    /* A library of npy and BVH mixed: its npy clip is written as BVH. */
    snprintf(cmd, sizeof cmd, "%s library build -o %s/mixed %s %s 2>&1 && test -s "
             "%s/mixed/clips/zeggs.bvh && head -c 9 %s/mixed/clips/zeggs.bvh", bin, dir, npy, bvh,
             dir, dir);
    CHECK(av_test_run(cmd, out, sizeof out) == 0 && strstr(out, "HIERARCHY"),
          "library build from npy + bvh: %s", out);
    /* A model from npy and BVH pairs and a motion-only take. */
    snprintf(cmd, sizeof cmd, "%s model train -o %s/npy.avm --states 2 --clusters 2 --pair %s %s "
             "--pair %s %s --motion %s --json 2>/dev/null", bin, dir, npy, wav, bvh, wav, npy);
    json_t *info = run_json("train on npy");
    json_t *src = info ? json_object_get(info, "sources") : NULL;
    CHECK(json_array_size(src) == 5, "two pairs and one motion-only take: %zu sources",
          json_array_size(src));
    const char *role = json_string_value(json_object_get(json_array_get(src, 4), "role"));
    CHECK(role && strcmp(role, "motion only") == 0, "the motion-only take is recorded as such");
    json_decref(info);
    snprintf(cmd, sizeof cmd, "%s model eval --json %s/npy.avm --pair %s %s", bin, dir, npy, wav);
    json_t *ev = run_json("eval on npy");
    CHECK(ev && isfinite(json_real_value(json_object_get(ev, "online"))), "eval on npy");
    json_decref(ev);
    /* synth --json reports the coupling and the variety. */
    snprintf(cmd, sizeof cmd, "%s controller build -o %s/npy.avc --model %s/npy.avm --library "
             "%s/mixed --gestures none >/dev/null 2>&1 && %s synth --json --online --controller "
             "%s/npy.avc --model %s/npy.avm %s", bin, dir, dir, dir, bin, dir, dir, wav);
    json_t *sy = run_json("synth --json");
    json_t *cp = sy ? json_object_get(sy, "coupling") : NULL, *va = sy ? json_object_get(sy, "variety") : NULL;
    CHECK(cp && fabs(json_real_value(json_object_get(cp, "r"))) <= 1 &&
              va && json_integer_value(json_object_get(va, "loop_repeats")) >= 1 &&
              json_real_value(json_object_get(va, "distinct_share")) > 0,
          "synth --json: coupling and variety");
    json_decref(sy);
    /* A truncated .npy is named, exit 1. */
    snprintf(cmd, sizeof cmd, "head -c 5000 %s > %s && %s model train -o %s/x.avm --pair %s %s "
             "2>&1", npy, bad, bin, dir, bad, wav);
    expect_fail(1, "bad.npy: truncated", "a truncated .npy");
}
