/* avatar prosody: the syllables of a recording, as the inference layer sees them.
 *
 *   avatar prosody [--json] [--pitch opus|pcm|none] [options] FILE
 *
 * Runs the streaming prosody front-end (lib/av_prosody.h) on an audio file.
 * With --pitch opus the file is first encoded with libopus as a voice client
 * would (16 kHz, 24 kb/s, 20 ms frames, VOIP) and F0 comes from the decoder,
 * exactly the daemon's live path; with --pitch pcm (the default) from our own
 * tracker on the PCM.
 */
#include "cli.h"
#include "av_audio_file.h"
#include "av_opus.h"
#include "av_prosody.h"

#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define RATE 16000
#define CHUNK 4096

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar prosody [--json] [--pitch opus|pcm|none] [options] FILE\n"
        "\n"
        "Prints the syllables of a recording (WAV, FLAC, Ogg Vorbis/Opus; any rate,\n"
        "channels mixed down) as the prosody front-end finds them (METHOD.md section 3):\n"
        "start, end and peak time (s), F0 (Hz, exp of the mean log F0 of the voiced\n"
        "hops; null when unvoiced), mean intensity (dB re full scale) and length (s).\n"
        "The summary: count, seconds of audio, voiced_fraction (share of syllables\n"
        "with an F0), syllables_per_second, f0_median_hz (over voiced syllables).\n"
        "\n"
        "Options:\n"
        "  --json                  one JSON object on stdout\n"
        "  --pitch opus|pcm|none   F0 from the Opus decoder after encoding the file\n"
        "                          at 16 kHz, 24 kb/s, 20 ms frames (the daemon's path),\n"
        "                          from our YIN tracker (default), or none\n"
        "  --prominence DB         a peak's rise above both troughs (default 2)\n"
        "  --floor-below DB        silence floor below the running level (default 25)\n"
        "  --floor-min DB          absolute silence floor, dBFS (default -60)\n"
        "  --smooth S              intensity smoothing sigma, s (default 0.01)\n"
        "  --band-lo HZ, --band-hi HZ\n"
        "                          the band whose intensity is measured (default\n"
        "                          500..2000; --band-hi 0: the full band)\n"
        "  --voicing T             YIN threshold, 0..1 (default 0.2)\n"
        "  -h, --help              this text\n");
}

/* ==== Running the front-end ==== */

static int feed_pcm(const float *pcm, size_t n, av_prosody *p, av_error *err)
{
    for (size_t at = 0; at < n; at += CHUNK) {
        size_t k = n - at < CHUNK ? n - at : CHUNK;
        if (av_prosody_feed_pcm(p, pcm + at, k, err) != 0)
            return -1;
    }
    return 0;
}

static int feed_opus(const av_opus_stream *s, av_prosody *p, av_error *err)
{
    for (int i = 0; i < s->npackets; i++)
        if (av_prosody_feed_opus(p, s->data + s->offset[i], s->len[i], err) != 0)
            return -1;
    return 0;
}

static int analyse(const char *path, av_prosody_options *o, av_syllable_list *out, double *seconds,
                   av_error *err)
{
    float *pcm;
    size_t n;
    if (av_audio_read_all(path, RATE, &pcm, &n, NULL, err) != 0)
        return -1;
    *seconds = (double)n / RATE;
    av_opus_stream s = {0};
    int rc = 0;
    if (o->f0 == AV_F0_OPUS) {
        av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
        oo.rate = RATE;
        rc = av_opus_encode(pcm, n, &oo, &s, err);
        o->time_offset_s = (double)s.lookahead / RATE;  /* times as in the file */
    }
    av_prosody *p = rc == 0 ? av_prosody_new(o, av_syllable_list_add, out, err) : NULL;
    if (!p)
        rc = -1;
    if (rc == 0)
        rc = o->f0 == AV_F0_OPUS ? feed_opus(&s, p, err) : feed_pcm(pcm, n, p, err);
    if (rc == 0)
        av_prosody_flush(p);
    if (rc == 0 && out->failed)
        rc = av_error_set(err, "out of memory");
    av_prosody_free(p);
    av_opus_stream_free(&s);
    free(pcm);
    return rc;
}

/* ==== Output ==== */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static json_t *summary(const av_syllable_list *l, double seconds)
{
    double *f0 = malloc(((size_t)l->n + 1) * sizeof *f0);
    int nv = 0;
    for (int i = 0; f0 && i < l->n; i++)
        if (!isnan(l->v[i].f0_hz))
            f0[nv++] = l->v[i].f0_hz;
    json_t *syl = json_array();
    for (int i = 0; i < l->n; i++) {
        const av_syllable *s = &l->v[i];
        json_array_append_new(syl, json_pack("{s:f,s:f,s:f,s:o,s:f,s:f}", "start", s->start,
                                             "end", s->end, "peak", s->peak, "f0_hz",
                                             isnan(s->f0_hz) ? json_null()
                                                             : json_real(s->f0_hz),
                                             "intensity_db", s->intensity_db, "length",
                                             s->length));
    }
    json_t *o = json_object();
    json_object_set_new(o, "syllables", syl);
    json_object_set_new(o, "count", json_integer(l->n));
    json_object_set_new(o, "seconds", json_real(seconds));
    json_object_set_new(o, "voiced_fraction", json_real(l->n ? (double)nv / l->n : 0));
    json_object_set_new(o, "syllables_per_second",
                        json_real(seconds > 0 ? l->n / seconds : 0));
    if (nv > 0) {
        qsort(f0, (size_t)nv, sizeof *f0, cmp_double);
        double med = nv % 2 ? f0[nv / 2] : 0.5 * (f0[nv / 2 - 1] + f0[nv / 2]);
        json_object_set_new(o, "f0_median_hz", json_real(med));
    } else {
        json_object_set_new(o, "f0_median_hz", json_null());
    }
    free(f0);
    return o;
}

static void print_text(const av_syllable_list *l, json_t *o)
{
    printf("%8s %8s %8s %8s %8s %7s\n", "start", "end", "peak", "f0_hz", "dB", "length");
    for (int i = 0; i < l->n; i++) {
        const av_syllable *s = &l->v[i];
        char f0[16] = "-";
        if (!isnan(s->f0_hz))
            snprintf(f0, sizeof f0, "%.1f", s->f0_hz);
        printf("%8.3f %8.3f %8.3f %8s %8.1f %7.3f\n", s->start, s->end, s->peak, f0,
               s->intensity_db, s->length);
    }
    json_t *med = json_object_get(o, "f0_median_hz");
    printf("%d syllables in %.2f s (%.2f/s), %.0f%% voiced, median F0 ", l->n,
           json_real_value(json_object_get(o, "seconds")),
           json_real_value(json_object_get(o, "syllables_per_second")),
           100 * json_real_value(json_object_get(o, "voiced_fraction")));
    if (json_is_null(med))
        printf("-\n");
    else
        printf("%.1f Hz\n", json_real_value(med));
}

/* ==== The command ==== */

int cmd_prosody(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'},
        {"pitch", required_argument, 0, 'p'},
        {"prominence", required_argument, 0, 'P'},
        {"floor-below", required_argument, 0, 'b'},
        {"floor-min", required_argument, 0, 'm'},
        {"smooth", required_argument, 0, 's'},
        {"voicing", required_argument, 0, 'v'},
        {"band-lo", required_argument, 0, 'L'},
        {"band-hi", required_argument, 0, 'H'},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "prosody";
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        double *target = NULL;
        const char *name = NULL;
        switch (c) {
        case 'j': json = 1; break;
        case 'p':
            if (strcmp(optarg, "opus") == 0)
                o.f0 = AV_F0_OPUS;
            else if (strcmp(optarg, "pcm") == 0)
                o.f0 = AV_F0_PCM;
            else if (strcmp(optarg, "none") == 0)
                o.f0 = AV_F0_NONE;
            else
                return cli_usage_error(cmd, "--pitch: '%s' is not opus, pcm or none", optarg);
            break;
        case 'P': target = &o.prominence_db, name = "--prominence"; break;
        case 'b': target = &o.floor_below_level_db, name = "--floor-below"; break;
        case 'm': target = &o.floor_min_db, name = "--floor-min"; break;
        case 's': target = &o.smooth_s, name = "--smooth"; break;
        case 'v': target = &o.pitch.threshold, name = "--voicing"; break;
        case 'L': target = &o.band_lo_hz, name = "--band-lo"; break;
        case 'H': target = &o.band_hi_hz, name = "--band-hi"; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
        if (target && cli_parse_double(cmd, name, optarg, target) != 0)
            return CLI_USAGE;
    }
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one audio file");
    av_syllable_list l = {0};
    double seconds = 0;
    av_error err;
    if (analyse(argv[optind], &o, &l, &seconds, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        free(l.v);
        return CLI_FAIL;
    }
    json_t *out = summary(&l, seconds);
    if (json) {
        json_dumpf(out, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
        putchar('\n');
    } else {
        print_text(&l, out);
    }
    json_decref(out);
    free(l.v);
    return CLI_OK;
}
