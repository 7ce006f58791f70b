/* test_rttm: the RTTM reader on a file written here (several recordings,
 * comments, other row types, unsorted rows), on the real AMI turn files,
 * and on malformed rows, whose errors name the file and the line. */
#include "av_test.h"
#include "speech_fixture.h"
#include "av_rttm.h"

#include <math.h>

static char path[4200];

static int read_text(const char *text, const char *id, av_rttm *r, av_error *err)
{
    av_test_write(path, text);
    return av_rttm_read(path, id, r, err);
}

static void written_file(void)
{
    av_rttm r;
    av_error err;
    int rc = read_text(";; a comment\n"
                       "SPKR-INFO mtg 1 <NA> <NA> <NA> unknown alice <NA>\n"
                       "SPEAKER mtg 1 2.50 1.00 <NA> <NA> bob <NA> <NA>\n"
                       "SPEAKER other 1 0.00 9.00 <NA> <NA> carol <NA> <NA>\n"
                       "\n"
                       "SPEAKER\tmtg 1   0.04 0.06 <NA> <NA> alice <NA> <NA>\n"
                       "SPEAKER mtg 1 3.00 0.50 <NA> <NA> alice <NA> <NA>\n"
                       "SPEAKER mtg 1 4.00 0 <NA> <NA> alice <NA> <NA>\n",
                       "mtg", &r, &err);
    CHECK(rc == 0, "%s", err.msg);
    if (rc)
        return;
    CHECK(r.nspeakers == 2, "%d speakers", r.nspeakers);
    CHECK(r.nturns == 3, "%d turns (a zero-length one is dropped)", r.nturns);
    CHECK(strcmp(r.speakers[0], "bob") == 0 && strcmp(r.speakers[1], "alice") == 0,
          "names in order of appearance");
    CHECK(fabs(r.turns[0].start - 0.04) < 1e-9 && fabs(r.turns[0].end - 0.10) < 1e-9 &&
              r.turns[0].speaker == 1, "first turn sorted first: %g..%g", r.turns[0].start,
          r.turns[0].end);
    CHECK(fabs(r.turns[1].start - 2.5) < 1e-9 && r.turns[1].speaker == 0, "bob's turn second");
    /* 20 ms frames: alice's 0.04..0.10 covers frames 2,3,4; 3.00..3.50 covers 150..174 */
    unsigned char mask[200];
    int n = av_rttm_mask(&r, 1, 0.02, 200, mask);
    CHECK(n == 3 + 25, "alice: %d frames marked", n);
    CHECK(mask[1] == 0 && mask[2] == 1 && mask[4] == 1 && mask[5] == 0, "turn edges");
    CHECK(mask[149] == 0 && mask[150] == 1 && mask[174] == 1 && mask[175] == 0, "second turn");
    n = av_rttm_mask(&r, 0, 0.02, 200, mask);
    CHECK(n == 50 && mask[124] == 0 && mask[125] == 1 && mask[174] == 1, "bob: %d", n);
    av_rttm_free(&r);

    rc = read_text("SPEAKER a 1 0 1 <NA> <NA> x <NA> <NA>\nSPEAKER b 1 0 1 <NA> <NA> y <NA> <NA>\n",
                   "c", &r, &err);
    CHECK(rc == -1, "no rows for the id");
    if (rc) {
        CHECK_ERR(err.msg, "no SPEAKER rows for file id 'c'");
        CHECK_ERR(err.msg, "a, b");
    }
}

static void malformed(void)
{
    static const struct { const char *text, *fragment; } cases[] = {
        {"SPEAKER m 1 0 1 <NA> <NA> x <NA> <NA>\nSPEAKER m 1 0.5\n", ":2: SPEAKER row has 4 fields"},
        {"\n\nSPEAKER m 1 zero 1 <NA> <NA> x <NA> <NA>\n", ":3: SPEAKER row: start 'zero' is not a number"},
        {"SPEAKER m 1 1 -2 <NA> <NA> x <NA> <NA>\n", ":1: SPEAKER row: duration -2 is negative"},
        {"SPEAKER m 1 1 nan <NA> <NA> x <NA> <NA>\n", ":1: SPEAKER row: duration 'nan' is not a number"},
        /* found by fuzz_rttm: a huge start overflowed the frame mask */
        {"SPEAKER m 1 13.E0152 1 <NA> <NA> x <NA> <NA>\n", ":1: SPEAKER row: start 13.E0152 s is beyond"},
        {"SPEAKER m 1 1 2 <NA> <NA> x <NA> <NA> 1 2 3 4 5 6 7 8\n", ":1: SPEAKER row has"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        av_rttm r;
        av_error err;
        int rc = read_text(cases[i].text, "m", &r, &err);
        CHECK(rc == -1, "case %zu accepted", i);
        if (rc) {
            CHECK_ERR(err.msg, cases[i].fragment);
            CHECK_ERR(err.msg, "rttm");
        }
    }
    av_rttm r;
    av_error err;
    CHECK(av_rttm_read("/nonexistent/x.rttm", "m", &r, &err) == -1, "missing file");
}

static void file_ids(void)
{
    char id[64];
    av_rttm_file_id("../shared/data/speech/ami/trn00.wav", id, sizeof id);
    CHECK(strcmp(id, "trn00") == 0, "%s", id);
    av_rttm_file_id("a.b/c.d.wav", id, sizeof id);
    CHECK(strcmp(id, "c.d") == 0, "%s", id);
    av_rttm_file_id("plain", id, sizeof id);
    CHECK(strcmp(id, "plain") == 0, "%s", id);
}

/* The RTTM of the real-speech fixture (speech_fixture.h): written from the
 * recording's own sentence times, read back as the load tool reads it. */
static void real_file(void)
{
    av_rttm r;
    av_error err;
    int rc = av_rttm_read(speech_rttm(), "librivox", &r, &err);
    CHECK(rc == 0, "%s", err.msg);
    if (rc)
        return;
    CHECK(r.nspeakers == 2 && r.nturns == SPEECH_TURNS, "%d speakers, %d turns", r.nspeakers,
          r.nturns);
    for (int t = 0; t < r.nturns; t++) {
        CHECK(r.turns[t].start >= 0 && r.turns[t].end <= 30 && r.turns[t].end > r.turns[t].start,
              "turn %d: %g..%g", t, r.turns[t].start, r.turns[t].end);
        CHECK(t == 0 || r.turns[t].start >= r.turns[t - 1].end, "turn %d follows the last", t);
    }
    av_rttm_free(&r);
    CHECK(av_rttm_read(speech_rttm(), "trn00", &r, &err) != 0 && strstr(err.msg, "trn00"),
          "a file id with no rows is refused, naming it: %s", err.msg);
}

static void setup(void) { snprintf(path, sizeof path, "%s/t.rttm", av_test_tmpdir()); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(written_file), AV_CASE(malformed),
                                         AV_CASE(file_ids), AV_CASE(real_file)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
