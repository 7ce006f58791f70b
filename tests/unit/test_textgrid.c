/* test_textgrid: Praat TextGrids in the long and the short text format and
 * in UTF-16 read to the same tiers (intervals, points, quotes inside texts,
 * non-ASCII); damaged files fail with the file name, the line and what is
 * wrong; ARPAbet vowels are told from consonants. */
#include "av_test.h"
#include "av_fileio.h"
#include "av_textgrid.h"

#include <math.h>

static const char *LONG_TG =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "xmin = 0 \n"
    "xmax = 2.5 \n"
    "tiers? <exists> \n"
    "size = 2 \n"
    "item []: \n"
    "    item [1]:\n"
    "        class = \"IntervalTier\" \n"
    "        name = \"words\" \n"
    "        xmin = 0 \n"
    "        xmax = 2.5 \n"
    "        intervals: size = 3 \n"
    "        intervals [1]:\n"
    "            xmin = 0 \n"
    "            xmax = 1.2 \n"
    "            text = \"say \"\"hi\"\"\" \n"
    "        intervals [2]:\n"
    "            xmin = 1.2 \n"
    "            xmax = 2 \n"
    "            text = \"caf\xc3\xa9\" \n"
    "        intervals [3]:\n"
    "            xmin = 2 \n"
    "            xmax = 2.5 \n"
    "            text = \"\" \n"
    "    item [2]:\n"
    "        class = \"TextTier\" \n"
    "        name = \"beats\" \n"
    "        xmin = 0 \n"
    "        xmax = 2.5 \n"
    "        points: size = 2 \n"
    "        points [1]:\n"
    "            number = 0.5 \n"
    "            mark = \"a\" \n"
    "        points [2]:\n"
    "            number = 1.75 \n"
    "            mark = \"two\nlines\" \n";

static const char *SHORT_TG =
    "File type = \"ooTextFile\"\n"
    "Object class = \"TextGrid\"\n"
    "\n"
    "0\n2.5\n<exists>\n2\n"
    "\"IntervalTier\"\n\"words\"\n0\n2.5\n3\n"
    "0\n1.2\n\"say \"\"hi\"\"\"\n"
    "1.2\n2\n\"caf\xc3\xa9\"\n"
    "2\n2.5\n\"\"\n"
    "\"TextTier\"\n\"beats\"\n0\n2.5\n2\n"
    "0.5\n\"a\"\n"
    "1.75\n\"two\nlines\"\n";

static void check_grid(const av_textgrid *tg, const char *what)
{
    CHECK(tg->ntiers == 2 && tg->xmin == 0 && tg->xmax == 2.5, "%s: %d tiers, %g..%g", what,
          tg->ntiers, tg->xmin, tg->xmax);
    const av_tg_tier *w = av_textgrid_tier(tg, "words"), *b = av_textgrid_tier(tg, "beats");
    CHECK(w && b && !av_textgrid_tier(tg, "phones"), "%s: tiers by name", what);
    if (!w || !b)
        return;
    CHECK(!w->is_point && w->n == 3, "%s: words: %d intervals", what, w->n);
    CHECK(b->is_point && b->n == 2, "%s: beats: %d points", what, b->n);
    if (w->n == 3) {
        CHECK(strcmp(w->items[0].text, "say \"hi\"") == 0, "%s: quotes: '%s'", what,
              w->items[0].text);
        CHECK(strcmp(w->items[1].text, "caf\xc3\xa9") == 0, "%s: UTF-8: '%s'", what,
              w->items[1].text);
        CHECK(w->items[1].xmin == 1.2 && w->items[1].xmax == 2, "%s: interval 2 times", what);
        CHECK(w->items[2].text[0] == '\0', "%s: empty text", what);
    }
    if (b->n == 2) {
        CHECK(b->items[1].xmin == 1.75 && b->items[1].xmax == 1.75, "%s: point time", what);
        CHECK(strcmp(b->items[1].text, "two\nlines") == 0, "%s: multi-line text", what);
    }
}

static void test_formats(const char *dir)
{
    av_textgrid tg;
    av_error err;
    char path[4300];
    snprintf(path, sizeof path, "%s/long.TextGrid", dir);
    av_test_write(path, LONG_TG);
    CHECK(av_textgrid_load(&tg, path, &err) == 0, "long: %s", err.msg);
    check_grid(&tg, "long");
    av_textgrid_free(&tg);
    CHECK(av_textgrid_parse(&tg, SHORT_TG, strlen(SHORT_TG), "short", &err) == 0, "short: %s",
          err.msg);
    check_grid(&tg, "short");
    av_textgrid_free(&tg);
    /* UTF-16 little-endian with BOM, as Praat writes non-ASCII files. */
    size_t n = strlen(LONG_TG), k = 0;
    unsigned char *u16 = malloc(2 * n + 2);
    u16[k++] = 0xFF;
    u16[k++] = 0xFE;
    for (size_t i = 0; i < n; i++) {
        unsigned cp = (unsigned char)LONG_TG[i];
        if (cp == 0xC3) {   /* the one two-byte character: é */
            cp = 0xE9;
            i++;
        }
        u16[k++] = (unsigned char)(cp & 0xFF);
        u16[k++] = (unsigned char)(cp >> 8);
    }
    snprintf(path, sizeof path, "%s/utf16.TextGrid", dir);
    av_file_write_atomic(path, u16, k, &err);
    free(u16);
    CHECK(av_textgrid_load(&tg, path, &err) == 0, "UTF-16: %s", err.msg);
    check_grid(&tg, "UTF-16");
    av_textgrid_free(&tg);
}

/* Replaces the first occurrence of `from` in the long grid with `to`. */
static void expect_error(const char *from, const char *to, const char *name,
                         const char *fragment)
{
    const char *at = strstr(LONG_TG, from);
    if (!at) {
        CHECK(0, "test bug: '%s' not in the grid", from);
        return;
    }
    size_t pre = (size_t)(at - LONG_TG);
    char text[4096];
    snprintf(text, sizeof text, "%.*s%s%s", (int)pre, LONG_TG, to, at + strlen(from));
    av_textgrid tg;
    av_error err = {{0}};
    CHECK(av_textgrid_parse(&tg, text, strlen(text), name, &err) == -1, "%s parsed", name);
    CHECK_ERR(err.msg, name);
    CHECK_ERR(err.msg, fragment);
    CHECK(tg.ntiers == 0 && tg.tiers == NULL, "%s: nothing left behind", name);
}

static void test_errors(const char *dir)
{
    expect_error("\"TextGrid\"", "\"Pitch\"", "class.TextGrid", "object class \"Pitch\"");
    expect_error("\"ooTextFile\"", "\"binary\"", "type.TextGrid", "not a Praat text file");
    expect_error("\"IntervalTier\"", "\"FancyTier\"", "tier.TextGrid",
                 "tier.TextGrid:10: tier 1 has class");
    expect_error("            xmin = 1.2 ", "            xmin = 0.7 ", "order.TextGrid",
                 "order.TextGrid:20: tier \"words\": interval 2");
    expect_error("xmax = 1.2 ", "xmax = 1.2.3 ", "number.TextGrid",
                 "number.TextGrid:17: '1.2.3' is not a number");
    expect_error("\"say ", "say ", "label.TextGrid", "label.TextGrid:18: expected a number");
    expect_error("mark = \"a\" ", "mark = \"a ", "unclosed.TextGrid", "not closed");
    expect_error("points: size = 2", "points: size = -2", "count.TextGrid", "not a count");
    expect_error("points: size = 2", "points: size = 9000000", "huge.TextGrid",
                 "bytes left in the file hold at most");
    expect_error("size = 2 \nitem", "size = 9999999 \nitem", "tiers.TextGrid",
                 "the number of tiers is 1e+07");
    expect_error("points: size = 2", "points: size = 3", "short.TextGrid",
                 "found the end of the file");
    expect_error("size = 2 \nitem", "size = 1 \nitem", "extra.TextGrid", "after the last tier");
    expect_error("tiers? <exists>", "tiers? <maybe>", "flag.TextGrid", "unknown flag");
    /* A truncated file and a missing one. */
    av_textgrid tg;
    av_error err;
    char path[4300];
    snprintf(path, sizeof path, "%s/cut.TextGrid", dir);
    char cut[400];
    snprintf(cut, sizeof cut, "%.*s", 380, LONG_TG);
    av_test_write(path, cut);
    CHECK(av_textgrid_load(&tg, path, &err) == -1, "truncated grid parsed");
    CHECK_ERR(err.msg, path);
    snprintf(path, sizeof path, "%s/none.TextGrid", dir);
    CHECK(av_textgrid_load(&tg, path, &err) == -1, "missing grid parsed");
    CHECK_ERR(err.msg, "none.TextGrid");
    /* No tiers at all is a valid grid. */
    const char *empty = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n0\n1\n<absent>\n";
    CHECK(av_textgrid_parse(&tg, empty, strlen(empty), "empty", &err) == 0 && tg.ntiers == 0,
          "a grid without tiers: %s", err.msg);
    av_textgrid_free(&tg);
}

static void test_vowels(void)
{
    const char *vowels[] = {"AH0", "IY1", "ER2", "AW1", "OY0"};
    const char *others[] = {"T", "NG", "", "sil", "sp", "AH", "3", "AH3", NULL};
    for (int i = 0; i < 5; i++)
        CHECK(av_arpabet_is_vowel(vowels[i]), "%s is a vowel", vowels[i]);
    for (int i = 0; i < 9; i++)
        CHECK(!av_arpabet_is_vowel(others[i]), "%s is not a vowel", others[i] ? others[i] : "NULL");
}

static const char *dir;

static void setup(void) { dir = av_test_tmpdir(); }
static void formats(void) { test_formats(dir); }
static void errors(void) { test_errors(dir); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(formats), AV_CASE(errors), AV_CASE(test_vowels)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
