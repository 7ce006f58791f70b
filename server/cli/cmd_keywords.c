/* avatar keywords: the daemon's keyword spotter, run on a recording.
 *
 *   avatar keywords [--json] --words hello,bye=1e-20,... [--threshold T] FILE
 *
 * For tuning a room's keyword thresholds and for tests: the file is read at
 * 16 kHz (any rate and channels, mixed down) and fed to lib/av_keywords.h in
 * 20 ms packets, exactly as avatard feeds a speaker's decoded voice, and every
 * spotted keyword is printed with its start and end (seconds).
 */
#include "cli.h"
#include "av_config.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef AV_HAVE_KEYWORDS
#include "av_audio_file.h"
#include "av_keywords.h"
#endif

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar keywords [--json] --words W[=T],W[=T],... [options] FILE\n"
        "\n"
        "Spots keywords in a recording (WAV, FLAC, Ogg; any rate, mixed down to 16 kHz)\n"
        "with the daemon's spotter (PocketSphinx keyword search, fed in 20 ms packets)\n"
        "and prints each as word, start, end (seconds). A word may be a phrase of\n"
        "dictionary words; W=T gives it its own threshold.\n"
        "\n"
        "Options:\n"
        "  --words LIST     comma-separated keywords, each optionally =THRESHOLD\n"
        "  --threshold T    threshold of words without their own (default 1e-15;\n"
        "                   smaller spots more, with more false alarms)\n"
        "  --model DIR      acoustic model (default: Debian's pocketsphinx-en-us)\n"
        "  --dict FILE      pronunciation dictionary (default: cmudict-en-us.dict)\n"
        "  --json           a JSON list of {word, start, end} on stdout\n"
        "  -h, --help       this text\n");
}

#ifdef AV_HAVE_KEYWORDS

#define PACKET 320   /* 20 ms at 16 kHz, as a voice client sends */
#define MAXHITS 64

/* "a,b=1e-20,c" → specs pointing into the (modified) list. */
static int parse_words(char *list, av_keyword_spec *w, int *n)
{
    *n = 0;
    for (char *tok = strtok(list, ","); tok; tok = strtok(NULL, ",")) {
        if (*n == AV_KEYWORDS_MAX_WORDS)
            return cli_usage_error("keywords", "--words: more than %d words",
                                   AV_KEYWORDS_MAX_WORDS);
        char *eq = strchr(tok, '=');
        w[*n] = (av_keyword_spec){tok, 0};
        if (eq) {
            *eq = 0;
            if (cli_parse_double("keywords", "--words", eq + 1, &w[*n].threshold) != 0)
                return CLI_USAGE;
        }
        (*n)++;
    }
    return *n ? 0 : cli_usage_error("keywords", "--words: no words");
}

static int spot(const char *path, const av_keywords_set *set, json_t *list, av_error *err)
{
    float *pcm;
    size_t n;
    if (av_audio_read_all(path, AV_KEYWORDS_RATE, &pcm, &n, NULL, err) != 0)
        return -1;
    av_keywords *k = av_keywords_new(set, err);
    int rc = k ? 0 : -1;
    av_keyword_hit h[MAXHITS];
    for (size_t i = 0; rc == 0; i += PACKET) {
        int m = i < n ? av_keywords_feed(k, pcm + i, n - i < PACKET ? n - i : PACKET,
                                         (double)i / AV_KEYWORDS_RATE, h, MAXHITS, err)
                      : av_keywords_finish(k, h, MAXHITS, err);
        if (m < 0)
            rc = -1;
        for (int j = 0; j < m; j++)
            json_array_append_new(list, json_pack("{s:s,s:f,s:f}", "word",
                                                  av_keywords_set_word(set, h[j].word),
                                                  "start", h[j].start_s, "end", h[j].end_s));
        if (i >= n && m < MAXHITS)
            break;
    }
    av_keywords_free(k);
    free(pcm);
    return rc;
}

static int by_start(const void *a, const void *b)
{
    double x = json_real_value(json_object_get(*(json_t *const *)a, "start"));
    double y = json_real_value(json_object_get(*(json_t *const *)b, "start"));
    return (x > y) - (x < y);
}

/* Hits come out as they become final; a listing reads best in spoken order. */
static json_t *sorted(json_t *list)
{
    size_t n = json_array_size(list);
    json_t **v = malloc((n + 1) * sizeof *v);
    json_t *out = json_array();
    for (size_t i = 0; v && i < n; i++)
        v[i] = json_array_get(list, i);
    if (v)
        qsort(v, n, sizeof *v, by_start);
    for (size_t i = 0; v && i < n; i++)
        json_array_append(out, v[i]);
    free(v);
    json_decref(list);
    return out;
}

static void print_text(json_t *list)
{
    printf("%-20s %8s %8s\n", "word", "start", "end");
    size_t i;
    json_t *v;
    json_array_foreach(list, i, v)
        printf("%-20s %8.3f %8.3f\n", json_string_value(json_object_get(v, "word")),
               json_real_value(json_object_get(v, "start")),
               json_real_value(json_object_get(v, "end")));
    printf("%zu keywords\n", json_array_size(list));
}

static int run(char *words, const av_keywords_options *opt, int as_json, const char *path)
{
    av_keyword_spec w[AV_KEYWORDS_MAX_WORDS];
    int n, rc = parse_words(words, w, &n);
    if (rc != 0)
        return rc;
    av_error err;
    av_keywords_set *set = av_keywords_set_new(w, n, opt, &err);
    if (!set) {
        fprintf(stderr, "avatar keywords: %s\n", err.msg);
        return CLI_FAIL;
    }
    json_t *list = json_array();
    int spotted = spot(path, set, list, &err);
    list = sorted(list);
    if (spotted != 0) {
        fprintf(stderr, "avatar keywords: %s\n", err.msg);
        rc = CLI_FAIL;
    } else if (as_json) {
        json_dumpf(list, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
        putchar('\n');
    } else {
        print_text(list);
    }
    json_decref(list);
    av_keywords_set_free(set);
    return rc;
}
#endif

int cmd_keywords(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"words", required_argument, NULL, 'w'}, {"threshold", required_argument, NULL, 't'},
        {"model", required_argument, NULL, 'm'}, {"dict", required_argument, NULL, 'd'},
        {"json", no_argument, NULL, 'j'},        {"help", no_argument, NULL, 'h'},
        {NULL, 0, NULL, 0}};
    char *words = NULL;
    int as_json = 0, c;
    double threshold = 1e-15;
    const char *model = NULL, *dict = NULL;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 'w': words = optarg; break;
        case 't':
            if (cli_parse_double("keywords", "--threshold", optarg, &threshold) != 0)
                return CLI_USAGE;
            break;
        case 'm': model = optarg; break;
        case 'd': dict = optarg; break;
        case 'j': as_json = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: usage(stderr); return CLI_USAGE;
        }
    }
    if (!words)
        return cli_usage_error("keywords", "--words is required");
    if (optind != argc - 1)
        return cli_usage_error("keywords", "expected one audio FILE");
#ifdef AV_HAVE_KEYWORDS
    av_keywords_options opt = AV_KEYWORDS_OPTIONS_DEFAULT;
    opt.threshold = threshold;
    opt.model_dir = model;
    opt.dict = dict;
    return run(words, &opt, as_json, argv[optind]);
#else
    (void)as_json;
    (void)model;
    (void)dict;
    fprintf(stderr, "avatar keywords: unavailable: this avatar was built without keyword "
                    "spotting (pocketsphinx was absent at build time; install "
                    "libpocketsphinx-dev and pocketsphinx-en-us and rebuild)\n");
    return CLI_FAIL;
#endif
}
