/* Keyword spotting (lib/audio/av_keywords.h) on real speech with known words:
 * PocketSphinx's "go forward ten meters" and espeak-ng's "hello ... bye".
 * Word order and rough place, packet streaming against one block, stream
 * time placement of spurts, end of talk, and the errors that name inputs. */
#include "kws_fixture.h"

#ifdef AV_HAVE_KEYWORDS
#include "av_audio_file.h"
#include "av_keywords.h"

#include <math.h>

#define MAXHITS 64

/* Runs the spotter over x in packets of `packet` samples from stream time t0. */
static int spot(const av_keywords_set *set, const float *x, size_t n, size_t packet, double t0,
                int end_of_talk, av_keyword_hit *hits)
{
    av_error err;
    av_keywords *k = av_keywords_new(set, &err);
    CHECK(k != NULL, "decoder: %s", err.msg);
    if (!k)
        return 0;
    int nh = 0;
    for (size_t i = 0; i < n; i += packet) {
        size_t m = n - i < packet ? n - i : packet;
        int r = av_keywords_feed(k, x + i, m, t0 + (double)i / AV_KEYWORDS_RATE, hits + nh,
                                 MAXHITS - nh, &err);
        CHECK(r >= 0, "feed: %s", err.msg);
        nh += r > 0 ? r : 0;
    }
    int r = end_of_talk ? av_keywords_end_of_talk(k, hits + nh, MAXHITS - nh, &err)
                        : av_keywords_finish(k, hits + nh, MAXHITS - nh, &err);
    CHECK(r >= 0, "end: %s", err.msg);
    nh += r > 0 ? r : 0;
    av_keywords_free(k);
    return nh;
}

static int find(const av_keyword_hit *h, int n, int word)
{
    for (int i = 0; i < n; i++)
        if (h[i].word == word)
            return i;
    return -1;
}

static void test_goforward(void)
{
    size_t n;
    float *x = kws_goforward(&n);
    double dur = (double)n / AV_KEYWORDS_RATE;
    av_keyword_spec words[] = {{"forward", 0}, {"Meters", 1e-20}, {"hello", 0}};
    av_error err;
    av_keywords_set *set = av_keywords_set_new(words, 3, NULL, &err);
    CHECK(set != NULL, "set: %s", err.msg);
    if (!set) {
        free(x);
        return;
    }
    CHECK(av_keywords_set_count(set) == 3 && strcmp(av_keywords_set_word(set, 1), "Meters") == 0,
          "the set keeps the words as configured");

    av_keyword_hit block[MAXHITS], pk[MAXHITS], late[MAXHITS];
    int nb = spot(set, x, n, n, 0, 0, block);
    int fw = find(block, nb, 0), me = find(block, nb, 1);
    CHECK(fw >= 0 && me >= 0, "'forward' and 'meters' are spotted (%d hits)", nb);
    CHECK(find(block, nb, 2) < 0, "'hello' is not said, and not spotted");
    if (fw >= 0 && me >= 0) {
        const av_keyword_hit *f = &block[fw], *m = &block[me];
        CHECK(f->start_s > 0.2 && f->end_s < m->start_s && m->end_s <= dur + 0.05,
              "'go' before 'forward' (%.2f-%.2f) before 'meters' (%.2f-%.2f), within %.2f s",
              f->start_s, f->end_s, m->start_s, m->end_s, dur);
        CHECK(f->end_s - f->start_s > 0.2 && f->end_s - f->start_s < 1.0,
              "'forward' lasts like a word: %.2f s", f->end_s - f->start_s);
    }

    /* 20 ms packets, as the daemon feeds, against 100 ms ones: the same words
     * in the same order; each final shortly after it ends (not only at the
     * end of the stream). A word's end may still move while it is recent, so
     * the streamed ends agree within a few frames, not exactly. */
    av_keyword_hit big[MAXHITS];
    int np = spot(set, x, n, 320, 0, 1, pk), ng = spot(set, x, n, 1600, 0, 1, big);
    CHECK(np == ng && np >= 2, "20 ms packets give %d hits, 100 ms ones %d", np, ng);
    for (int i = 0; i < np && i < ng; i++)
        CHECK(pk[i].word == big[i].word && fabs(pk[i].end_s - big[i].end_s) < 0.3,
              "hit %d: word %d ends %.3f in 20 ms packets, word %d %.3f in 100 ms ones", i,
              pk[i].word, pk[i].end_s, big[i].word, big[i].end_s);
    int pf = find(pk, np, 0);
    if (pf >= 0)
        CHECK(pk[pf].heard_s > pk[pf].end_s && pk[pf].heard_s < pk[pf].end_s + 0.6 &&
              pk[pf].heard_s < dur - 0.3,
              "'forward' (end %.2f) is final %.2f s after it ends, before the stream ends",
              pk[pf].end_s, pk[pf].heard_s - pk[pf].end_s);

    /* The same talk at stream time 100 s, closed by end of talk: same words,
     * shifted by 100 s; end of talk makes the last word final. */
    int nl = spot(set, x, n, 320, 100.0, 1, late);
    CHECK(nl == np, "end of talk finalises every word: %d hits, %d before", nl, np);
    for (int i = 0; i < nl && i < np; i++)
        CHECK(fabs(late[i].start_s - 100.0 - pk[i].start_s) < 1e-6,
              "hit %d is placed on the stream clock (%.3f vs %.3f + 100)", i, late[i].start_s,
              pk[i].start_s);
    free(x);
    av_keywords_set_free(set);
}

/* Two spurts of the same talk 10 s apart on one decoder: each spurt's
 * words land in that spurt; nothing is reported twice. */
static void test_two_spurts(void)
{
    size_t n;
    float *x = kws_goforward(&n);
    av_keyword_spec words[] = {{"forward", 0}};
    av_error err;
    av_keywords_set *set = av_keywords_set_new(words, 1, NULL, &err);
    av_keywords *k = set ? av_keywords_new(set, &err) : NULL;
    CHECK(k != NULL, "decoder: %s", err.msg);
    if (!k) {
        av_keywords_set_free(set);
        free(x);
        return;
    }
    av_keyword_hit h[MAXHITS];
    int nh = 0;
    for (int spurt = 0; spurt < 2; spurt++) {
        for (size_t i = 0; i < n; i += 320) {
            size_t m = n - i < 320 ? n - i : 320;
            int r = av_keywords_feed(k, x + i, m, spurt * 10.0 + (double)i / AV_KEYWORDS_RATE,
                                     h + nh, MAXHITS - nh, &err);
            nh += r > 0 ? r : 0;
        }
        int r = av_keywords_end_of_talk(k, h + nh, MAXHITS - nh, &err);
        nh += r > 0 ? r : 0;
    }
    CHECK(nh == 2, "one 'forward' per spurt: %d", nh);
    if (nh == 2)
        CHECK(h[0].end_s < 3 && fabs(h[1].end_s - h[0].end_s - 10.0) < 0.02,
              "the second spurt's word ends 10 s after the first's (%.3f, %.3f)", h[0].end_s,
              h[1].end_s);
    CHECK(av_keywords_finish(k, h, MAXHITS, &err) == 0, "nothing left at the end");
    CHECK(av_keywords_feed(k, x, 320, 30, h, MAXHITS, &err) < 0, "no audio after the end");
    CHECK_ERR(err.msg, "after the end");
    av_keywords_free(k);
    av_keywords_set_free(set);
    free(x);
}

/* espeak-ng (its Klatt voice, which PocketSphinx's model hears best) says
 * "hello", then "river": both, in that order, from a WAV at 22.05 kHz read
 * at 16 kHz; "table" is not said. */
static void test_espeak(void)
{
    char wav[4200];
    snprintf(wav, sizeof wav, "%s/hello.wav", av_test_tmpdir());
    kws_espeak("hello. we walked to the river. goodbye.", wav);
    float *x;
    size_t n;
    int rate;
    av_error err;
    CHECK(av_audio_read_all(wav, AV_KEYWORDS_RATE, &x, &n, &rate, &err) == 0, "%s", err.msg);
    av_keyword_spec words[] = {{"hello", 0}, {"river", 0}, {"table", 0}};
    av_keywords_set *set = av_keywords_set_new(words, 3, NULL, &err);
    CHECK(set != NULL, "set: %s", err.msg);
    if (set && x) {
        av_keyword_hit h[MAXHITS];
        int nh = spot(set, x, n, 320, 0, 1, h);
        int he = find(h, nh, 0), ri = find(h, nh, 1);
        CHECK(he >= 0 && ri >= 0, "espeak's 'hello' and 'river' are spotted (%d hits)", nh);
        if (he >= 0 && ri >= 0)
            CHECK(h[he].end_s < 1.0 && h[he].end_s < h[ri].start_s && h[ri].start_s < 2.5,
                  "'hello' (end %.2f) first, then 'river' (start %.2f)", h[he].end_s,
                  h[ri].start_s);
        CHECK(find(h, nh, 2) < 0, "'table' is not said");
    }
    av_keywords_set_free(set);
    free(x);
}

static void test_errors(void)
{
    av_error err;
    av_keyword_spec unknown[] = {{"hello", 0}, {"qzxvwords", 0}};
    CHECK(av_keywords_set_new(unknown, 2, NULL, &err) == NULL, "an unknown word fails");
    CHECK_ERR(err.msg, "'qzxvwords'");
    CHECK_ERR(err.msg, "not in the dictionary");
    av_keyword_spec slash[] = {{"a/b", 0}};
    CHECK(av_keywords_set_new(slash, 1, NULL, &err) == NULL, "a '/' in a word fails");
    CHECK_ERR(err.msg, "'a/b'");
    av_keyword_spec twice[] = {{"hello", 0}, {"Hello", 0}};
    CHECK(av_keywords_set_new(twice, 2, NULL, &err) == NULL, "a word listed twice fails");
    CHECK_ERR(err.msg, "twice");
    av_keyword_spec thr[] = {{"hello", -1}};
    CHECK(av_keywords_set_new(thr, 1, NULL, &err) == NULL, "a negative threshold fails");
    CHECK_ERR(err.msg, "threshold of 'hello'");
    av_keywords_options opt = AV_KEYWORDS_OPTIONS_DEFAULT;
    opt.model_dir = "/nonexistent/model";
    av_keyword_spec ok[] = {{"hello", 0}};
    CHECK(av_keywords_set_new(ok, 1, &opt, &err) == NULL, "a missing model fails");
    CHECK_ERR(err.msg, "/nonexistent/model");
    CHECK(av_keywords_set_new(ok, 0, NULL, &err) == NULL, "no words fails");
    /* a phrase of dictionary words is a keyword */
    av_keyword_spec phrase[] = {{"go forward", 1e-20}};
    av_keywords_set *s = av_keywords_set_new(phrase, 1, NULL, &err);
    CHECK(s != NULL, "a phrase: %s", err.msg);
    av_keywords_set_free(s);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_errors), AV_CASE(test_goforward),
                                         AV_CASE(test_two_spurts), AV_CASE(test_espeak)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, kws_require_spotter, NULL);
}
#else
int main(void)
{
    kws_require_spotter();
    return 0;
}
#endif
