/* test_cli_keywords: `avatar keywords --json` on speech with known words.
 * espeak-ng's "hello ... river ..." as a 22.05 kHz WAV: the JSON list holds
 * {word, start, end} for both, in spoken order, inside the file; a word's own
 * threshold can switch it off; an unknown word and a missing --words fail
 * with their messages. */
#include "kws_fixture.h"
#include "cli_run.h"

#include <jansson.h>

static json_t *run_json(const char *args, const char *wav, int *status)
{
    char cmd[9000];
    static char out[65536];
    snprintf(cmd, sizeof cmd, "'%s' keywords --json %s '%s'", cli_bin(), args, wav);
    *status = av_test_run(cmd, out, sizeof out);
    return json_loads(out, 0, NULL);
}

static const json_t *find(const json_t *list, const char *word)
{
    size_t i;
    json_t *v;
    json_array_foreach(list, i, v)
        if (strcmp(json_string_value(json_object_get(v, "word")), word) == 0)
            return v;
    return NULL;
}

static double num(const json_t *o, const char *k) { return json_number_value(json_object_get(o, k)); }

static void keywords_command(void)
{
    kws_require_spotter();
    char wav[4200];
    snprintf(wav, sizeof wav, "%s/hello.wav", av_test_tmpdir());
    kws_espeak("hello. we walked to the river. goodbye.", wav);

    int st;
    json_t *list = run_json("--words hello,river,table", wav, &st);
    CHECK(st == 0 && json_is_array(list), "avatar keywords --json prints a list (exit %d)", st);
    const json_t *he = find(list, "hello"), *ri = find(list, "river");
    CHECK(he && ri, "'hello' and 'river' are listed");
    CHECK(!find(list, "table"), "'table' is not said, and not listed");
    if (he && ri) {
        CHECK(num(he, "start") >= 0 && num(he, "start") < num(he, "end") &&
                  num(he, "end") < num(ri, "start") && num(ri, "end") < 4.0,
              "hello %.2f-%.2f, then river %.2f-%.2f, inside the 3.5 s file", num(he, "start"),
              num(he, "end"), num(ri, "start"), num(ri, "end"));
        size_t i;
        json_t *v;
        double prev = -1;
        int ordered = 1;
        json_array_foreach(list, i, v) {
            ordered &= num(v, "start") >= prev;
            prev = num(v, "start");
        }
        CHECK(ordered, "the list is in spoken order");
    }
    json_decref(list);

    /* A threshold of 1e50 can never be reached: the word's own threshold wins. */
    list = run_json("--words hello=1e50,river", wav, &st);
    CHECK(st == 0 && !find(list, "hello") && find(list, "river"),
          "hello=1e50 switches 'hello' off, 'river' stays");
    json_decref(list);

    char cmd[9000], out[4096];
    snprintf(cmd, sizeof cmd, "'%s' keywords --words hello,qzxvword '%s' 2>&1", cli_bin(), wav);
    CHECK(av_test_run(cmd, out, sizeof out) == 1, "an unknown word fails");
    CHECK_ERR(out, "'qzxvword' (in 'qzxvword') is not in the dictionary");
    snprintf(cmd, sizeof cmd, "'%s' keywords '%s' 2>&1", cli_bin(), wav);
    CHECK(av_test_run(cmd, out, sizeof out) == 2, "no --words is a usage error");
    CHECK_ERR(out, "--words is required");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(keywords_command)};
    return AV_TEST_RUN(argc, argv, cases);
}
