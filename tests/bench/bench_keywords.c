/* bench_keywords: the keyword spotter on the BEAT2 take, against its TextGrid.
 *
 * The take (63.5 s, one man talking) is Opus-encoded like a voice client
 * (16 kHz, 24 kb/s, 20 ms) and decoded at 16 kHz, the daemon's path; the
 * spotter (lib/audio/av_keywords.h) hears it in 20 ms packets for a few words that
 * occur in it, at a few thresholds. Each detection is matched to an
 * occurrence of its word in the TextGrid's `words` tier (overlapping, each
 * once). Prints per threshold: hits, misses, false alarms; the detected end
 * minus the TextGrid end (median, mean absolute); and the streaming delay,
 * from the word's end to when the detection is final (median, max).
 * Then the cost per speaker: CPU of the spotter per second of speech against
 * Opus decoding alone (same run), private memory and start time per decoder.
 * Skipped without the data or without pocketsphinx.
 */
#include "kws_fixture.h"

#ifdef AV_HAVE_KEYWORDS
#include "av_audio_file.h"
#include "av_keywords.h"
#include "av_opus.h"
#include "av_textgrid.h"

#include <math.h>
#include <opus.h>
#include <strings.h>
#include <time.h>

static const char *WORDS[] = {"like", "very", "think", "weekend", "watching", "tired",
                              "sometimes", "sleep", "japanese", "important"};
#define NWORDS (int)(sizeof WORDS / sizeof *WORDS)
#define MAXHITS 512

static double cpu_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + t.tv_nsec * 1e-9;
}

static long private_kb(void)
{
    FILE *f = fopen("/proc/self/smaps_rollup", "r");
    char line[256];
    long v = 0, x;
    while (f && fgets(line, sizeof line, f))
        if (sscanf(line, "Private_Dirty: %ld", &x) == 1 || sscanf(line, "Private_Clean: %ld", &x) == 1)
            v += x;
    if (f)
        fclose(f);
    return v;
}

static int cmp_d(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    if (n == 0)
        return NAN;
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Decodes the stream at 16 kHz, as the daemon's spotter does. */
static float *decode(const av_opus_stream *s, size_t *n)
{
    float *x = malloc((size_t)s->npackets * 960 * sizeof *x);
    OpusDecoder *d = opus_decoder_create(16000, 1, NULL);
    size_t m = 0;
    for (int i = 0; x && d && i < s->npackets; i++) {
        int r = opus_decode_float(d, s->data + s->offset[i], s->len[i], x + m, 960, 0);
        m += r > 0 ? (size_t)r : 0;
    }
    opus_decoder_destroy(d);
    *n = m;
    return x;
}

/* The spotter over x in 20 ms packets; returns hits, *cpu its CPU seconds. */
static int spot(const av_keywords_set *set, const float *x, size_t n, av_keyword_hit *h,
                double *cpu)
{
    av_error err;
    av_keywords *k = av_keywords_new(set, &err);
    if (!k) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    int nh = 0;
    double c0 = cpu_s();
    for (size_t i = 0; i < n; i += 320) {
        int r = av_keywords_feed(k, x + i, n - i < 320 ? n - i : 320,
                                 (double)i / AV_KEYWORDS_RATE, h + nh, MAXHITS - nh, &err);
        nh += r > 0 ? r : 0;
    }
    int r = av_keywords_end_of_talk(k, h + nh, MAXHITS - nh, &err);
    nh += r > 0 ? r : 0;
    *cpu = cpu_s() - c0;
    av_keywords_free(k);
    return nh;
}

/* Matches hits to the tier's occurrences and prints one line of figures. */
static void score(double thr, const av_tg_tier *words, const av_keyword_hit *h, int nh,
                  double opus_lookahead_s)
{
    int *used = calloc((size_t)words->n, sizeof *used);
    double dend[MAXHITS], delay[MAXHITS], absd = 0;
    int hits = 0, fa = 0, total = 0;
    for (int i = 0; i < words->n; i++)
        for (int w = 0; w < NWORDS; w++)
            total += strcasecmp(words->items[i].text, WORDS[w]) == 0;
    for (int j = 0; j < nh; j++) {
        /* Opus delays the decoded audio by its lookahead: back to the file's clock */
        double s = h[j].start_s - opus_lookahead_s, e = h[j].end_s - opus_lookahead_s;
        int best = -1;
        for (int i = 0; i < words->n && best < 0; i++) {
            const av_tg_item *it = &words->items[i];
            if (!used[i] && strcasecmp(it->text, WORDS[h[j].word]) == 0 && s < it->xmax + 0.2 &&
                e > it->xmin - 0.2)
                best = i;
        }
        if (best < 0) {
            fa++;
            continue;
        }
        used[best] = 1;
        dend[hits] = e - words->items[best].xmax;
        delay[hits] = h[j].heard_s - opus_lookahead_s - words->items[best].xmax;
        absd += fabs(dend[hits]);
        hits++;
    }
    double med_end = median(dend, hits), med_delay = median(delay, hits);
    double max_delay = hits ? delay[hits - 1] : NAN;
    printf("%-8.0e %5d %5d %6d %12.3f %12.3f %12.3f %10.3f\n", thr, hits, total - hits, fa,
           med_end, hits ? absd / hits : NAN, med_delay, max_delay);
    free(used);
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    kws_require_spotter();
    char wav[4096];
    snprintf(wav, sizeof wav, "%s", av_test_data("cospeech/beat2_scott_0_1_1.wav"));
    const char *tgp = av_test_data("cospeech/beat2_scott_0_1_1.TextGrid");
    av_error err;
    float *pcm;
    size_t n;
    av_textgrid tg;
    if (av_audio_read_all(wav, 16000, &pcm, &n, NULL, &err) != 0 ||
        av_textgrid_load(&tg, tgp, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    const av_tg_tier *words = av_textgrid_tier(&tg, "words");
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    av_opus_stream os;
    if (!words || av_opus_encode(pcm, n, &oo, &os, &err) != 0) {
        fprintf(stderr, "no words tier / %s\n", err.msg);
        return 1;
    }
    double c0 = cpu_s();
    size_t nd;
    float *dec = decode(&os, &nd);
    double opus_cpu = cpu_s() - c0;
    double secs = (double)nd / 16000, la = (double)os.lookahead / 16000;

    printf("BEAT2 take, %.1f s, Opus 24 kb/s decoded at 16 kHz, 20 ms packets; words:", secs);
    for (int w = 0; w < NWORDS; w++)
        printf(" %s", WORDS[w]);
    printf("\n%-8s %5s %5s %6s %12s %12s %12s %10s\n", "thresh", "hits", "miss", "false",
           "end-tg med s", "|end-tg| s", "delay med s", "delay max");
    av_keyword_spec spec[NWORDS];
    static av_keyword_hit h[MAXHITS];
    double spot_cpu = 0;
    const double thresholds[] = {1e-10, 1e-15, 1e-20, 1e-25};
    for (int t = 0; t < 4; t++) {
        for (int w = 0; w < NWORDS; w++)
            spec[w] = (av_keyword_spec){WORDS[w], thresholds[t]};
        av_keywords_set *set = av_keywords_set_new(spec, NWORDS, NULL, &err);
        if (!set) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        double cpu;
        int nh = spot(set, dec, nd, h, &cpu);
        if (t == 1)
            spot_cpu = cpu;
        score(thresholds[t], words, h, nh, la);
        av_keywords_set_free(set);
    }

    /* Cost per speaker: CPU against Opus decoding alone, memory and start time. */
    for (int w = 0; w < NWORDS; w++)
        spec[w] = (av_keyword_spec){WORDS[w], 0};
    av_keywords_set *set = av_keywords_set_new(spec, NWORDS, NULL, &err);
    enum { NDEC = 8 };
    av_keywords *k[NDEC];
    long m0 = private_kb();
    struct timespec a, b;
    clock_gettime(CLOCK_MONOTONIC, &a);
    for (int i = 0; i < NDEC; i++)
        k[i] = av_keywords_new(set, &err);
    clock_gettime(CLOCK_MONOTONIC, &b);
    long m1 = private_kb();
    double init_ms = ((double)(b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) * 1e-6) / NDEC;
    for (int i = 0; i < NDEC; i++)
        av_keywords_free(k[i]);
    av_keywords_set_free(set);
    printf("cost per speaker: spotter %.2f %% of a core (%.1f ms CPU per s of speech), "
           "%.1fx Opus decoding alone (%.3f ms per s); %ld KiB private memory and %.1f ms "
           "to start per decoder (%d decoders)\n",
           100 * spot_cpu / secs, 1e3 * spot_cpu / secs, spot_cpu / opus_cpu,
           1e3 * opus_cpu / secs, (m1 - m0) / NDEC, init_ms, NDEC);
    free(dec);
    free(pcm);
    av_opus_stream_free(&os);
    av_textgrid_free(&tg);
    return 0;
}
#else
int main(void)
{
    kws_require_spotter();
    return 0;
}
#endif
