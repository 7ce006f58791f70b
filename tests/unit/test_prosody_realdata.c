/* test_prosody_realdata: the prosody front-end on real speech.
 *
 *   - syllables vs the phone alignment of the BEAT2 take: peaks within
 *     ±60 ms of a vowel centre, F1 >= 0.75, on the PCM and the Opus path;
 *   - the Opus decoder's pitch vs our tracker, on the BEAT2 take and three
 *     AMI meeting excerpts: of the hops voiced in both, >= 90 % agree within
 *     10 % (the benchmark prints the figure over all the AMI excerpts);
 *   - the real recording fed whole and in 20 ms chunks: identical syllables.
 * Skips without ../shared/data (fails under CI=true).
 */
#include "av_test.h"
#include "prosody_eval.h"

static const char *AMI_SUBSET[] = {"dev00", "trn03", "trn09"};

static int load(const char *rel, float **pcm, size_t *n)
{
    av_error err;
    int rc = av_audio_read_all(av_test_data(rel), PE_RATE, pcm, n, NULL, &err);
    CHECK(rc == 0, "%s", err.msg);
    return rc;
}

static int encode(const float *pcm, size_t n, av_opus_stream *s)
{
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    av_error err;
    int rc = av_opus_encode(pcm, n, &oo, s, &err);
    CHECK(rc == 0, "encode: %s", err.msg);
    return rc;
}

static void test_syllables_vs_vowels(const float *pcm, size_t n, const av_opus_stream *s)
{
    av_textgrid tg;
    av_error err;
    int rc = av_textgrid_load(&tg, av_test_data("cospeech/beat2_scott_0_1_1.TextGrid"), &err);
    CHECK(rc == 0, "%s", err.msg);
    if (rc)
        return;
    const av_tg_tier *phones = av_textgrid_tier(&tg, "phones");
    CHECK(phones != NULL, "no phones tier");
    int nv = 0;
    double *vowels = phones ? pe_vowel_centres(phones, &nv) : NULL;
    CHECK(nv > 200, "%d vowels in the phone tier", nv);
    pe_run r[2];
    const char *path[2] = {"pcm", "opus"};
    CHECK(pe_run_pcm(pcm, n, 320, &r[0], &err) == 0, "pcm: %s", err.msg);
    CHECK(pe_run_opus(s, &r[1], &err) == 0, "opus: %s", err.msg);
    for (int k = 0; k < 2 && vowels; k++) {
        double p, rec, f1;
        pe_match(&r[k], vowels, nv, 0.060, &p, &rec, &f1);
        printf("syllables (%s pitch) vs %d vowels: %d peaks, precision %.3f, recall %.3f, "
               "F1 %.3f\n", path[k], nv, r[k].nsyl, p, rec, f1);
        CHECK(f1 >= 0.75, "%s path: F1 %.3f < 0.75", path[k], f1);
        int voiced = 0;
        for (int i = 0; i < r[k].nsyl; i++)
            voiced += !isnan(r[k].syl[i].f0_hz);
        CHECK(voiced > r[k].nsyl * 0.8, "%s path: only %d of %d syllables voiced", path[k],
              voiced, r[k].nsyl);
    }
    pe_run_free(&r[0]);
    pe_run_free(&r[1]);
    free(vowels);
    av_textgrid_free(&tg);
}

static void agreement(const float *pcm, size_t n, const av_opus_stream *s, long *both,
                      long *agree)
{
    pe_run a, b;
    av_error err;
    if (pe_run_pcm(pcm, n, 4096, &a, &err) == 0 && pe_run_opus(s, &b, &err) == 0) {
        CHECK(labs(a.nhops - b.nhops) <= 2, "hops: %ld pcm vs %ld opus", a.nhops, b.nhops);
        pe_pitch_agreement(&a, &b, both, agree);
    } else {
        CHECK(0, "%s", err.msg);
    }
    pe_run_free(&a);
    pe_run_free(&b);
}

static void test_chunking(const float *pcm, size_t n)
{
    pe_run a, b;
    av_error err;
    CHECK(pe_run_pcm(pcm, n, n, &a, &err) == 0, "%s", err.msg);
    CHECK(pe_run_pcm(pcm, n, 320, &b, &err) == 0, "%s", err.msg);
    CHECK(a.nsyl == b.nsyl && a.nsyl > 0 &&
          memcmp(a.syl, b.syl, sizeof *a.syl * (size_t)a.nsyl) == 0 &&
          a.nhops == b.nhops && memcmp(a.f0, b.f0, sizeof *a.f0 * (size_t)a.nhops) == 0,
          "whole (%d syllables) vs 20 ms chunks (%d) differ", a.nsyl, b.nsyl);
    pe_run_free(&a);
    pe_run_free(&b);
}

int main(void)
{
    float *pcm;
    size_t n;
    av_opus_stream s;
    if (load("cospeech/beat2_scott_0_1_1.wav", &pcm, &n) || encode(pcm, n, &s))
        return av_test_end();
    test_syllables_vs_vowels(pcm, n, &s);
    test_chunking(pcm, n);
    long both[2] = {0}, agree[2] = {0};
    agreement(pcm, n, &s, &both[0], &agree[0]);
    av_opus_stream_free(&s);
    free(pcm);
    for (int i = 0; i < 3; i++) {
        char rel[64];
        snprintf(rel, sizeof rel, "speech/ami/%s.wav", AMI_SUBSET[i]);
        if (load(rel, &pcm, &n) == 0 && encode(pcm, n, &s) == 0) {
            agreement(pcm, n, &s, &both[1], &agree[1]);
            av_opus_stream_free(&s);
        }
        free(pcm);
    }
    const char *corpus[2] = {"BEAT2 take", "AMI dev00, trn03, trn09"};
    for (int c = 0; c < 2; c++) {
        double share = both[c] ? (double)agree[c] / both[c] : 0;
        printf("Opus pitch vs our tracker, %s: %ld hops voiced in both, %.1f %% within 10 %%\n",
               corpus[c], both[c], 100 * share);
        CHECK(share >= 0.90, "%s: pitch agreement %.3f < 0.90", corpus[c], share);
    }
    return av_test_end();
}
