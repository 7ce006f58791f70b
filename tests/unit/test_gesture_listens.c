/* test_gesture_listens: the online controller hears the speech as it comes.
 *
 * Three properties the held-out coupling depends on (lib/README.md,
 * "Departures"), on the embedded default controller and model:
 *   - a pause inside a talk spurt (the client keeps sending audio, now
 *     silent) moves the belief while it lasts, before any later syllable
 *     ends: the front-end says up to where everything is final
 *     (av_prosody_settled_s). Before, the belief froze on the last syllable
 *     until the next one ended;
 *   - the belief in that pause is the model's silence belief: the same as
 *     after the speaker stopped sending (the grace path);
 *   - the same voice 20 dB quieter (another microphone) gives syllables
 *     whose features differ by little: intensity is taken relative to the
 *     speaker's running level.
 */
#include "gesture_fixture.h"
#include "av_timegrid.h"
#include "av_prosody.h"

static double l1(const double *a, const double *b, int K)
{
    double d = 0;
    for (int i = 0; i < K; i++)
        d += fabs(a[i] - b[i]);
    return d;
}

/* Talks for 2 s, then feeds silent packets for 4 s (still "talking"). */
static void pause_inside_spurt(files *f)
{
    av_gesture_options go = AV_GESTURE_OPTIONS_DEFAULT;
    go.pitch_from_opus = 0;
    av_error err;
    av_gesture *g = av_gesture_new(&f->model, &f->ctl, &f->lib, &go, &err);
    av_gesture *quiet = av_gesture_new(&f->model, &f->ctl, &f->lib, &go, &err);
    if (!g || !quiet) {
        CHECK(0, "controllers: %s", err.msg);
        return;
    }
    int K = 0;
    float pcm[320];
    double talk_belief[64], pause_belief[64];
    for (double t = 0; t < 6.0; t += 0.02) {
        if (t < 2.0)
            voice(pcm, t);
        else
            for (int i = 0; i < 320; i++)
                pcm[i] = (float)(1e-4 * sin(i * 0.7)); /* room noise, far below the voice */
        CHECK(av_gesture_feed_pcm(g, pcm, 320, t, &err) == 0, "feed: %s", err.msg);
        if (t < 2.0)
            CHECK(av_gesture_feed_pcm(quiet, pcm, 320, t, &err) == 0, "feed: %s", err.msg);
        av_gesture_event ev[16];
        av_gesture_advance(g, t + 0.02, ev, 16);
        av_gesture_advance(quiet, t + 0.02, ev, 16);
        if (fabs(t - 1.98) < 1e-9) {
            const double *b = av_gesture_belief(g, &K);
            memcpy(talk_belief, b, (size_t)K * sizeof(double));
        }
    }
    const double *b = av_gesture_belief(g, &K);
    memcpy(pause_belief, b, (size_t)K * sizeof(double));
    const double *stopped = av_gesture_belief(quiet, &K);
    CHECK(l1(talk_belief, pause_belief, K) > 0.2,
          "the belief moves during a pause fed as audio (L1 %.3f)", l1(talk_belief, pause_belief, K));
    CHECK(l1(pause_belief, stopped, K) < 0.05,
          "a pause fed as audio ends where a speaker who stopped sending does (L1 %.3f)",
          l1(pause_belief, stopped, K));
    av_gesture_free(g);
    av_gesture_free(quiet);
}

static void collect(void *user, const av_syllable *s)
{
    av_syllable_list_add(user, s);
}

static void level_invariance(void)
{
    av_syllable_list loud = {0}, soft = {0};
    av_prosody_options po = AV_PROSODY_OPTIONS_DEFAULT;
    av_error err;
    av_prosody *a = av_prosody_new(&po, collect, &loud, &err);
    av_prosody *b = av_prosody_new(&po, collect, &soft, &err);
    float pcm[320], low[320];
    for (double t = 0; t < 6.0; t += 0.02) {
        voice(pcm, t);
        for (int i = 0; i < 320; i++) {
            pcm[i] *= (float)(0.6 + 0.4 * sin(t * 1.7)); /* louder and softer syllables */
            low[i] = 0.1f * pcm[i];
        }
        av_prosody_feed_pcm(a, pcm, 320, &err);
        av_prosody_feed_pcm(b, low, 320, &err);
    }
    av_prosody_flush(a);
    av_prosody_flush(b);
    CHECK(loud.n > 15 && loud.n == soft.n, "the same syllables at both levels (%d, %d)", loud.n,
          soft.n);
    double worst = 0, spread = 0, lo = 1e9, hi = -1e9, absdiff = 0;
    for (int i = 5; i < loud.n && i < soft.n; i++) { /* after the level has settled */
        double xa[AV_NX], xb[AV_NX];
        av_grid_syllable_x(&loud.v[i], xa);
        av_grid_syllable_x(&soft.v[i], xb);
        worst = fmax(worst, fabs(xa[AV_X_I] - xb[AV_X_I]));
        lo = fmin(lo, xa[AV_X_I]);
        hi = fmax(hi, xa[AV_X_I]);
        absdiff += (loud.v[i].intensity_db - soft.v[i].intensity_db) / (loud.n - 5);
    }
    spread = hi - lo;
    CHECK(absdiff > 15, "the quiet voice is quieter: %.1f dB on average", absdiff);
    CHECK(worst < 2.5 && spread > 8.0,
          "relative intensity is about the same at -20 dB (worst %.2f dB) and still tells loud "
          "from soft syllables (%.1f dB spread)", worst, spread);
    CHECK(loud.v[loud.n - 1].f0_ref_hz > 140 && loud.v[loud.n - 1].f0_ref_hz < 160,
          "the running median F0 of a 150 Hz voice: %.1f Hz", loud.v[loud.n - 1].f0_ref_hz);
    free(loud.v);
    free(soft.v);
    av_prosody_free(a);
    av_prosody_free(b);
}

static files f;

static void setup(void)
{
    if (load_fixture(&f) != 0)
        exit(av_test_end());
}

static void teardown(void) { unload(&f); }
static void pause_inside_a_spurt(void) { pause_inside_spurt(&f); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(pause_inside_a_spurt), AV_CASE(level_invariance)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
