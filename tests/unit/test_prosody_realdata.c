/* test_prosody_realdata: the prosody front-end on real speech.
 *
 *   - syllables vs the phone alignment of the BEAT2 take: peaks within
 *     ±60 ms of a vowel centre, F1 >= 0.75, on the PCM and the Opus path;
 *   - the Opus decoder's pitch vs our tracker, on the BEAT2 take and two
 *     AMI meeting excerpts: of the hops voiced in both, >= 90 % agree within
 *     10 % (the benchmark prints the figure over all the AMI excerpts);
 *   - the real recording fed whole and in 20 ms chunks: identical syllables.
 * Skips without ../shared/data (fails under CI=true).
 */
#include "av_test.h"
#include "prosody_eval.h"

static const char *AMI_SUBSET[] = {"dev00", "trn09"};

static void test_syllables_vs_vowels(const pe_run r[2])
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
    const char *path[2] = {"pcm", "opus"};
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
    free(vowels);
    av_textgrid_free(&tg);
}

/* Both paths on one recording (PCM in 20 ms chunks); r[0] PCM, r[1] Opus. */
static int run_both(const char *rel, pe_run r[2], float **pcm, size_t *n)
{
    av_error err;
    av_opus_stream s;
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    int rc = av_audio_read_all(av_test_data(rel), PE_RATE, pcm, n, NULL, &err);
    if (rc == 0 && (rc = av_opus_encode(*pcm, *n, &oo, &s, &err)) == 0) {
        rc = pe_run_pcm(*pcm, *n, 320, &r[0], &err);
        if (rc == 0)
            rc = pe_run_opus(&s, &r[1], &err);
        av_opus_stream_free(&s);
    }
    CHECK(rc == 0, "%s: %s", rel, err.msg);
    if (rc == 0)
        CHECK(labs(r[0].nhops - r[1].nhops) <= 2, "%s: hops: %ld pcm vs %ld opus", rel,
              r[0].nhops, r[1].nhops);
    return rc;
}

/* The same recording fed whole gives what it gave in 20 ms chunks. */
static void test_chunking(const float *pcm, size_t n, const pe_run *chunked)
{
    pe_run a;
    av_error err;
    CHECK(pe_run_pcm(pcm, n, n, &a, &err) == 0, "%s", err.msg);
    CHECK(a.nsyl == chunked->nsyl && a.nsyl > 0 &&
          memcmp(a.syl, chunked->syl, sizeof *a.syl * (size_t)a.nsyl) == 0 &&
          a.nhops == chunked->nhops &&
          memcmp(a.f0, chunked->f0, sizeof *a.f0 * (size_t)a.nhops) == 0,
          "whole (%d syllables) vs 20 ms chunks (%d) differ", a.nsyl, chunked->nsyl);
    pe_run_free(&a);
}

/* Opus's pitch against our tracker's on one corpus: at least 90 % agree. */
static void check_agreement(const char *corpus, long both, long agree)
{
    double share = both ? (double)agree / both : 0;
    printf("Opus pitch vs our tracker, %s: %ld hops voiced in both, %.1f %% within 10 %%\n",
           corpus, both, 100 * share);
    CHECK(share >= 0.90, "%s: pitch agreement %.3f < 0.90", corpus, share);
}

static void beat2_take(void)
{
    long both = 0, agree = 0;
    pe_run r[2];
    float *pcm = NULL;
    size_t n;
    if (run_both("cospeech/beat2_scott_0_1_1.wav", r, &pcm, &n) == 0) {
        test_syllables_vs_vowels(r);
        test_chunking(pcm, n, &r[0]);
        pe_pitch_agreement(&r[0], &r[1], &both, &agree);
    }
    free(pcm);
    pe_run_free(&r[0]);
    pe_run_free(&r[1]);
    check_agreement("BEAT2 take", both, agree);
}

static void ami_subset(void)
{
    long both = 0, agree = 0;
    pe_run r[2];
    float *pcm = NULL;
    size_t n;
    for (int i = 0; i < (int)(sizeof AMI_SUBSET / sizeof *AMI_SUBSET); i++) {
        char rel[64];
        snprintf(rel, sizeof rel, "speech/ami/%s.wav", AMI_SUBSET[i]);
        pcm = NULL;
        if (run_both(rel, r, &pcm, &n) == 0)
            pe_pitch_agreement(&r[0], &r[1], &both, &agree);
        free(pcm);
        pe_run_free(&r[0]);
        pe_run_free(&r[1]);
    }
    check_agreement("AMI dev00, trn09", both, agree);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(beat2_take), AV_CASE(ami_subset)};
    return AV_TEST_RUN(argc, argv, cases);
}
