/* bench_prosody: what prosody costs on the live path, against Opus decode alone.
 *
 * The real speech in ../shared/data (the BEAT2 take, the AMI excerpts) is
 * Opus-encoded once (16 kHz, 24 kb/s, 20 ms, VOIP). Then N = 200 streams,
 * each starting at its own place in that speech, are decoded round-robin one
 * 20 ms packet at a time, as the daemon would: (a) bare Opus decoders,
 * (b) av_prosody streams (decode + OPUS_GET_PITCH + intensity + syllables).
 * The two alternate three times in the same run; the best of each is kept.
 * Prints µs per 20 ms frame for both, their ratio (target <= 1.10), the
 * bytes of state per stream (target <= 32 KiB with the decoder), and, for
 * reference, the cost of the PCM path with our YIN tracker.
 */
#include "av_test.h"
#include "av_audio_file.h"
#include "av_opus.h"
#include "av_prosody.h"

#include <dirent.h>
#include <math.h>
#include <opus.h>
#include <time.h>

#define NSTREAMS 200
#define FRAMES 250       /* per stream per run: 5 s of speech */
#define REPEATS 5
#define RATE 16000

typedef struct corpus {
    av_opus_stream s[32];
    int nfiles;
    long total;          /* packets */
} corpus;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

static void add_file(corpus *c, const char *path)
{
    float *pcm;
    size_t n;
    av_error err;
    if (c->nfiles == 32 || av_audio_read_all(path, RATE, &pcm, &n, NULL, &err) != 0)
        return;
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    if (n > (size_t)RATE && av_opus_encode(pcm, n, &oo, &c->s[c->nfiles], &err) == 0)
        c->total += c->s[c->nfiles++].npackets;
    free(pcm);
}

static void add_dir(corpus *c, const char *dir)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char path[8192];
    while (d && (e = readdir(d))) {
        size_t n = strlen(e->d_name);
        if (n > 4 && strcmp(e->d_name + n - 4, ".wav") == 0) {
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            add_file(c, path);
        }
    }
    if (d)
        closedir(d);
}

/* Stream i's k-th packet: its own file and starting point. */
static void packet(const corpus *c, int i, int k, const unsigned char **data, int *len)
{
    const av_opus_stream *s = &c->s[i % c->nfiles];
    int at = (i * 97 + k) % s->npackets;
    *data = s->data + s->offset[at];
    *len = s->len[at];
}

static void count_syllable(void *user, const av_syllable *s)
{
    (void)s;
    ++*(long *)user;
}

/* One run: NSTREAMS streams decoded round-robin, one 20 ms frame of each in
 * turn, FRAMES times; bare decoders, or av_prosody streams. Returns seconds. */
static double run(const corpus *c, int rate, int prosody, long *syllables, size_t *bytes)
{
    static OpusDecoder *dec[NSTREAMS];
    static av_prosody *p[NSTREAMS];
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    o.f0 = AV_F0_OPUS;
    o.rate = rate;
    av_error err;
    for (int i = 0; i < NSTREAMS; i++) {
        if (!prosody) {
            dec[i] = opus_decoder_create(rate, 1, NULL);
        } else if (!(p[i] = av_prosody_new(&o, count_syllable, syllables, &err))) {
            printf("av_prosody_new: %s\n", err.msg);
            exit(1);
        }
    }
    if (prosody)
        *bytes = av_prosody_state_bytes(p[0]);
    float pcm[5760];
    double sink = 0, t0 = now();
    for (int k = 0; k < FRAMES; k++)
        for (int i = 0; i < NSTREAMS; i++) {
            const unsigned char *d;
            int len;
            packet(c, i, k, &d, &len);
            if (prosody) {
                av_prosody_feed_opus(p[i], d, len, &err);
            } else {
                int n = opus_decode_float(dec[i], d, len, pcm, 5760, 0);
                sink += n > 0 ? pcm[n - 1] : 0;
            }
        }
    double t = now() - t0;
    for (int i = 0; i < NSTREAMS; i++) {
        if (prosody)
            av_prosody_free(p[i]);
        else
            opus_decoder_destroy(dec[i]);
    }
    if (sink == 12345.678)
        printf("(sink)\n");
    return t;
}

/* For reference: the offline path, PCM with our tracker, on one stream. */
static double run_pcm_path(const char *path, double *seconds)
{
    float *pcm;
    size_t n;
    av_error err;
    if (av_audio_read_all(path, RATE, &pcm, &n, NULL, &err) != 0)
        return 0;
    long count = 0;
    av_prosody_options o = AV_PROSODY_OPTIONS_DEFAULT;
    av_prosody *p = av_prosody_new(&o, count_syllable, &count, &err);
    double t0 = now();
    for (size_t at = 0; at < n; at += 320)
        av_prosody_feed_pcm(p, pcm + at, n - at < 320 ? n - at : 320, &err);
    av_prosody_flush(p);
    double t = now() - t0;
    av_prosody_free(p);
    free(pcm);
    *seconds = (double)n / RATE;
    return t;
}

int main(void)
{
    static corpus c;
    char beat[4096];
    snprintf(beat, sizeof beat, "%s", av_test_data("cospeech/beat2_scott_0_1_1.wav"));
    add_file(&c, beat);
    add_dir(&c, av_test_data("speech/ami"));
    if (c.nfiles == 0) {
        printf("no speech could be read\n");
        return 1;
    }
    printf("%d recordings, %ld Opus packets (%.0f s), %d streams x %d frames per run\n",
           c.nfiles, c.total, c.total * 0.02, NSTREAMS, FRAMES);
    /* Alternating runs, the best of each: load from elsewhere on the machine
     * only ever slows a run down. */
    double best[2] = {1e9, 1e9};
    long syllables = 0;
    size_t bytes = 0;
    for (int r = 0; r < REPEATS; r++)
        for (int prosody = 0; prosody < 2; prosody++)
            best[prosody] = fmin(best[prosody], run(&c, RATE, prosody, &syllables, &bytes));
    double frames = (double)NSTREAMS * FRAMES;
    double us_dec = 1e6 * best[0] / frames, us_pro = 1e6 * best[1] / frames;
    printf("opus decode alone:      %7.2f us per 20 ms frame\n", us_dec);
    printf("opus decode + prosody:  %7.2f us per 20 ms frame\n", us_pro);
    printf("ratio: %.3f (target <= 1.10); prosody adds %.2f us per frame\n", us_pro / us_dec,
           us_pro - us_dec);
    printf("state per stream: %zu bytes (%.1f KiB, target <= 32 KiB), of which the Opus "
           "decoder %d bytes\n", bytes, bytes / 1024.0, opus_decoder_get_size(1));
    printf("syllables emitted: %.2f per stream-second\n", syllables / (REPEATS * frames * 0.02));
    double seconds = 0, t = run_pcm_path(beat, &seconds);
    if (seconds > 0)
        printf("PCM path (YIN tracker), one stream: %.2f us per 20 ms of audio (%.0fx real "
               "time)\n", 1e6 * t / (seconds * 50), seconds / t);
    return 0;
}
