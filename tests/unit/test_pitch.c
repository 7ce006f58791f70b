/* test_pitch: the YIN tracker on signals whose F0 is known — harmonic tones
 * 80-400 Hz, a vowel-like spectrum with a dominant formant, glides up and
 * down, all with white noise at 20 dB SNR — must make gross pitch errors
 * (a voiced hop unvoiced, or more than 20 % off) on under 2 % of the voiced
 * hops; noise and silence must come out unvoiced; bad options are refused. */
#include "av_test.h"
#include "av_rng.h"
#include "av_pitch.h"

#include <math.h>

static av_rng rng; /* seeded at the start of main */

#define RATE 16000
#define HOP 160

/* Harmonics up to 4 kHz; amplitude 1/k, or shaped by a formant at
 * `formant` Hz when > 0. f0 follows an exponential glide f_a -> f_b. The
 * true F0 of every sample goes to truth[]. White noise at `snr_db`. */
static void synth(float *x, double *truth, int n, double fa, double fb, double formant,
                  double snr_db)
{
    double phase[64] = {0}, offs[64], power = 0;
    for (int k = 0; k < 64; k++)
        offs[k] = 2 * M_PI * av_rng_uniform(&rng);
    for (int i = 0; i < n; i++) {
        double f0 = fa * pow(fb / fa, (double)i / n), s = 0;
        truth[i] = f0;
        for (int k = 1; k < 64 && k * f0 < 4000; k++) {
            double a = 1.0 / k;
            if (formant > 0) {
                double d = (k * f0 - formant) / 120;
                a = 1 / (1 + d * d) + 0.05 / k;
            }
            phase[k] += 2 * M_PI * k * f0 / RATE;
            s += a * sin(phase[k] + offs[k]);
        }
        x[i] = (float)s;
        power += s * s;
    }
    double scale = 0.3 / sqrt(power / n + 1e-20);
    double noise = 0.3 * pow(10, -snr_db / 20);
    for (int i = 0; i < n; i++)
        x[i] = (float)(x[i] * scale + noise * av_rng_normal(&rng));
}

typedef struct collect {
    double f0[2000];
    int n;
} collect;

static void on_f0(void *user, double f0)
{
    collect *c = user;
    if (c->n < 2000)
        c->f0[c->n++] = f0;
}

static void track(const float *x, int n, int chunk, collect *c)
{
    av_pitch_options opt = AV_PITCH_OPTIONS_DEFAULT;
    av_pitch_tracker t;
    av_error err;
    c->n = 0;
    int rc = av_pitch_tracker_init(&t, RATE, HOP, &opt, &err);
    CHECK(rc == 0, "init: %s", err.msg);
    if (rc)
        return;
    for (int at = 0; at < n; at += chunk)
        av_pitch_tracker_push(&t, x + at, (size_t)(n - at < chunk ? n - at : chunk), on_f0, c);
    av_pitch_tracker_flush(&t, n / HOP, on_f0, c);
    av_pitch_tracker_free(&t);
}

/* Gross errors over the hops whose whole span lies inside the signal. */
static void check_case(const char *name, double fa, double fb, double formant, int *total,
                       int *gross)
{
    enum { N = RATE * 3 / 2 };
    static float x[N];
    static double truth[N];
    synth(x, truth, N, fa, fb, formant, 20);
    collect c;
    track(x, N, 317, &c);
    CHECK(c.n == N / HOP, "%s: %d hops reported, expected %d", name, c.n, N / HOP);
    int edge = 3, errs = 0, count = 0;
    for (int k = edge; k < c.n - edge; k++) {
        double f = truth[k * HOP + HOP / 2];
        count++;
        if (!(c.f0[k] > 0) || fabs(c.f0[k] / f - 1) > 0.2)
            errs++;
    }
    printf("%-28s %4d voiced hops, %3d gross errors (%.2f %%)\n", name, count, errs,
           100.0 * errs / count);
    *total += count;
    *gross += errs;
}

static void test_synthetic(void)
{
    int total = 0, gross = 0;
    char name[64];
    const double f0s[] = {80, 100, 130, 170, 220, 280, 340, 400};
    for (int i = 0; i < 8; i++) {
        snprintf(name, sizeof name, "tone %.0f Hz", f0s[i]);
        check_case(name, f0s[i], f0s[i], 0, &total, &gross);
        snprintf(name, sizeof name, "vowel-like %.0f Hz", f0s[i]);
        check_case(name, f0s[i], f0s[i], 700, &total, &gross);
    }
    check_case("glide 80 -> 400 Hz", 80, 400, 0, &total, &gross);
    check_case("glide 400 -> 80 Hz", 400, 80, 0, &total, &gross);
    check_case("vowel-like glide 100 -> 300", 100, 300, 700, &total, &gross);
    check_case("vowel-like glide 250 -> 90", 250, 90, 1000, &total, &gross);
    double gpe = (double)gross / total;
    printf("synthetic, 20 dB SNR: gross pitch error %.2f %% of %d voiced hops\n", 100 * gpe,
           total);
    CHECK(gpe < 0.02, "gross pitch error %.2f %% >= 2 %%", 100 * gpe);
}

static void test_fine_accuracy(void)
{
    /* Without noise, the parabolic refinement gets within 0.5 %. */
    enum { N = RATE };
    static float x[N];
    static double truth[N];
    synth(x, truth, N, 123.4, 123.4, 0, 200);
    collect c;
    track(x, N, N, &c);
    double worst = 0;
    for (int k = 3; k < c.n - 3; k++)
        worst = fmax(worst, fabs(c.f0[k] / 123.4 - 1));
    CHECK(worst < 0.005, "clean 123.4 Hz tone: worst error %.3f %%", 100 * worst);
}

static void test_unvoiced(void)
{
    enum { N = RATE };
    static float x[N];
    for (int i = 0; i < N; i++)
        x[i] = (float)(0.1 * av_rng_normal(&rng));
    collect c;
    track(x, N, 160, &c);
    int voiced = 0;
    for (int k = 0; k < c.n; k++)
        voiced += c.f0[k] > 0;
    CHECK(voiced <= c.n / 20, "white noise: %d of %d hops voiced", voiced, c.n);
    for (int i = 0; i < N; i++)
        x[i] = 0;
    track(x, N, 1000, &c);
    voiced = 0;
    for (int k = 0; k < c.n; k++)
        voiced += c.f0[k] > 0;
    CHECK(voiced == 0, "silence: %d hops voiced", voiced);
}

static void test_other_rates(void)
{
    /* The same analysis at 8 and 48 kHz: a 200 Hz tone. */
    const int rates[] = {8000, 48000};
    for (int r = 0; r < 2; r++) {
        int rate = rates[r], n = rate / 2;
        float *x = malloc(sizeof *x * (size_t)n);
        for (int i = 0; i < n; i++)
            x[i] = (float)(0.3 * sin(2 * M_PI * 200 * i / rate) +
                           0.2 * sin(2 * M_PI * 400 * i / rate + 1));
        av_pitch p;
        av_pitch_options opt = AV_PITCH_OPTIONS_DEFAULT;
        av_error err;
        CHECK(av_pitch_init(&p, rate, &opt, &err) == 0, "init %d: %s", rate, err.msg);
        double ap;
        double f0 = av_pitch_estimate(&p, x + n / 4, &ap);
        CHECK(fabs(f0 - 200) < 1, "%d Hz: F0 %.2f, expected 200", rate, f0);
        CHECK(ap < 0.05, "%d Hz: aperiodicity %.3f of a clean tone", rate, ap);
        free(x);
    }
}

static void test_bad_options(void)
{
    av_pitch p;
    av_error err;
    av_pitch_options opt = AV_PITCH_OPTIONS_DEFAULT;
    opt.f0_min_hz = 10;
    CHECK(av_pitch_init(&p, RATE, &opt, &err) == -1, "F0 min 10 Hz refused");
    CHECK_ERR(err.msg, "F0 range");
    opt = (av_pitch_options)AV_PITCH_OPTIONS_DEFAULT;
    opt.threshold = 1.5;
    CHECK(av_pitch_init(&p, RATE, &opt, &err) == -1, "threshold 1.5 refused");
    CHECK_ERR(err.msg, "threshold");
    opt = (av_pitch_options)AV_PITCH_OPTIONS_DEFAULT;
    CHECK(av_pitch_init(&p, 100000, &opt, &err) == -1, "100 kHz refused");
    CHECK_ERR(err.msg, "100000 Hz");
}

static void setup(void) { av_rng_seed(&rng, 2); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_synthetic), AV_CASE(test_fine_accuracy),
                                         AV_CASE(test_unvoiced), AV_CASE(test_other_rates),
                                         AV_CASE(test_bad_options)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
