/* test_prosody_speech: the prosody front-end on real speech every clone has
 * (speech_fixture.h: LibriVox, one reader; the licensed takes are
 * test_prosody_realdata's). On the PCM path (our tracker) and the Opus path
 * (F0 from the decoder, as the daemon hears a client): the same hop count,
 * syllables at a reading pace, over two thirds voiced; of the hops voiced on both
 * paths, >= 90 % agree within 10 %; fed whole and in 20 ms chunks, the same
 * syllables and pitch track. */
#include "av_test.h"
#include "prosody_eval.h"
#include "speech_fixture.h"

static void prosody_of_real_speech(void)
{
    float *pcm = NULL;
    size_t n = 0;
    av_error err;
    if (av_audio_read_all(speech_wav(), PE_RATE, &pcm, &n, NULL, &err) != 0) {
        CHECK(0, "%s", err.msg);
        return;
    }
    av_opus_stream s;
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    pe_run r[2], whole;
    int rc = av_opus_encode(pcm, n, &oo, &s, &err);
    if (rc == 0)
        rc = pe_run_pcm(pcm, n, 320, &r[0], &err);
    if (rc == 0)
        rc = pe_run_opus(&s, &r[1], &err);
    if (rc == 0)
        rc = pe_run_pcm(pcm, n, n, &whole, &err);
    if (rc != 0) {
        CHECK(0, "%s", err.msg);
        return;
    }
    double seconds = (double)n / PE_RATE;
    CHECK(labs(r[0].nhops - r[1].nhops) <= 2, "hops: %ld pcm vs %ld opus", r[0].nhops,
          r[1].nhops);
    for (int k = 0; k < 2; k++) {
        int voiced = 0;
        for (int i = 0; i < r[k].nsyl; i++)
            voiced += !isnan(r[k].syl[i].f0_hz);
        double rate = r[k].nsyl / seconds;
        printf("%s path: %d syllables in %.1f s (%.2f/s), %d voiced\n", k ? "opus" : "pcm",
               r[k].nsyl, seconds, rate, voiced);
        CHECK(rate > 1.5 && rate < 6, "%s path: %.2f syllables/s, a reading pace",
              k ? "opus" : "pcm", rate);
        /* measured: 73 % (pcm) and 83 % (opus) of this reading's syllables */
        CHECK(3 * voiced > 2 * r[k].nsyl, "%s path: %d of %d syllables voiced", k ? "opus" : "pcm",
              voiced, r[k].nsyl);
    }
    long both = 0, agree = 0;
    pe_pitch_agreement(&r[0], &r[1], &both, &agree);
    double share = both ? (double)agree / both : 0;
    printf("Opus pitch vs our tracker: %ld hops voiced in both, %.1f %% within 10 %%\n", both,
           100 * share);
    CHECK(both > 500 && share >= 0.90, "pitch agreement %.3f over %ld hops", share, both);
    CHECK(whole.nsyl == r[0].nsyl && whole.nhops == r[0].nhops &&
              memcmp(whole.syl, r[0].syl, sizeof *whole.syl * (size_t)whole.nsyl) == 0 &&
              memcmp(whole.f0, r[0].f0, sizeof *whole.f0 * (size_t)whole.nhops) == 0,
          "whole (%d syllables) and 20 ms chunks (%d) give the same", whole.nsyl, r[0].nsyl);
    pe_run_free(&r[0]);
    pe_run_free(&r[1]);
    pe_run_free(&whole);
    av_opus_stream_free(&s);
    free(pcm);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(prosody_of_real_speech)};
    return AV_TEST_RUN(argc, argv, cases);
}
