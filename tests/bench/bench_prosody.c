/* bench_prosody: what prosody costs on the live path, against Opus decode alone.
 *
 * The real speech in ../shared/data (the BEAT2 take, the AMI excerpts) is
 * Opus-encoded once (16 kHz, 24 kb/s, 20 ms, VOIP). Then N = 200 streams,
 * each starting at its own place in that speech, are decoded round-robin one
 * 20 ms packet at a time, as the daemon would: (a) bare Opus decoders,
 * (b) av_prosody streams (decode + OPUS_GET_PITCH + intensity + syllables).
 * Runs of (a) and (b) alternate; the best of each is kept (load from
 * elsewhere on the machine only ever slows a run down). Decoding at 16 kHz,
 * the daemon's rate, and at 48 kHz for comparison.
 *
 * Prints µs per 20 ms frame for both, their ratio (target <= 1.10), the bytes
 * of state per stream (target <= 32 KiB with the decoder); and, on the same
 * recordings, the agreement of the decoder's pitch with our tracker (target
 * >= 90 % of the hops voiced in both within 10 %) and the cost of the PCM
 * path with our tracker.
 */
#include "av_test.h"
#include "prosody_eval.h"

#include <dirent.h>
#include <opus.h>
#include <time.h>

#define NSTREAMS 200
#define FRAMES 250       /* per stream per run: 5 s of speech */
#define MAXFILES 32

typedef struct corpus {
    av_opus_stream s[MAXFILES];
    int nfiles;
    long total;                 /* packets */
    long both[2], agree[2];     /* pitch agreement: BEAT2, AMI */
    double pcm_seconds, pcm_audio;
} corpus;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/* Encodes one recording, and compares the two pitch sources on it. */
static void add_file(corpus *c, const char *path, int which)
{
    float *pcm;
    size_t n;
    av_error err;
    if (c->nfiles == MAXFILES || av_audio_read_all(path, PE_RATE, &pcm, &n, NULL, &err) != 0)
        return;
    av_opus_options oo = AV_OPUS_OPTIONS_DEFAULT;
    if (n > PE_RATE && av_opus_encode(pcm, n, &oo, &c->s[c->nfiles], &err) == 0) {
        pe_run a, b;
        double t0 = now();
        int ok = pe_run_pcm(pcm, n, 320, &a, &err) == 0;
        c->pcm_seconds += now() - t0;
        c->pcm_audio += (double)n / PE_RATE;
        if (ok && pe_run_opus(&c->s[c->nfiles], &b, &err) == 0)
            pe_pitch_agreement(&a, &b, &c->both[which], &c->agree[which]);
        pe_run_free(&a);
        pe_run_free(&b);
        c->total += c->s[c->nfiles++].npackets;
    }
    free(pcm);
}

static void add_dir(corpus *c, const char *dir, int which)
{
    DIR *d = opendir(dir);
    struct dirent *e;
    char path[8192];
    while (d && (e = readdir(d))) {
        size_t n = strlen(e->d_name);
        if (n > 4 && strcmp(e->d_name + n - 4, ".wav") == 0 && strcmp(e->d_name, "empty.wav")) {
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            add_file(c, path, which);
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

/* One run: NSTREAMS streams, one 20 ms frame of each in turn, FRAMES times;
 * bare decoders, or av_prosody streams. Returns seconds. */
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

static void compare(const corpus *c, int rate, int repeats)
{
    double best[2] = {1e9, 1e9};
    long syllables = 0;
    size_t bytes = 0;
    for (int r = 0; r < repeats; r++)
        for (int prosody = 0; prosody < 2; prosody++)
            best[prosody] = fmin(best[prosody], run(c, rate, prosody, &syllables, &bytes));
    double frames = (double)NSTREAMS * FRAMES;
    double us_dec = 1e6 * best[0] / frames, us_pro = 1e6 * best[1] / frames;
    printf("decoding at %d Hz, %d streams x %d frames, best of %d runs each:\n", rate,
           NSTREAMS, FRAMES, repeats);
    printf("  opus decode alone:      %7.2f us per 20 ms frame\n", us_dec);
    printf("  opus decode + prosody:  %7.2f us per 20 ms frame\n", us_pro);
    printf("  ratio %.3f (target <= 1.10): prosody adds %.2f us per frame\n", us_pro / us_dec,
           us_pro - us_dec);
    printf("  state per stream: %zu bytes (%.1f KiB, target <= 32 KiB), of which the Opus "
           "decoder %d\n", bytes, bytes / 1024.0, opus_decoder_get_size(1));
    printf("  syllables: %.2f per stream-second\n", syllables / (repeats * frames * 0.02));
}

int main(void)
{
    static corpus c;
    add_file(&c, av_test_data("cospeech/beat2_scott_0_1_1.wav"), 0);
    add_dir(&c, av_test_data("speech/ami"), 1);
    if (c.nfiles == 0) {
        printf("no speech could be read\n");
        return 1;
    }
    printf("%d recordings, %ld Opus packets (%.0f s of speech)\n", c.nfiles, c.total,
           c.total * 0.02);
    const char *names[2] = {"BEAT2 take", "AMI excerpts"};
    for (int k = 0; k < 2; k++)
        printf("Opus pitch vs our tracker, %s: %ld hops voiced in both, %.1f %% within 10 %% "
               "(target >= 90 %%)\n", names[k], c.both[k],
               c.both[k] ? 100.0 * c.agree[k] / c.both[k] : 0);
    long both = c.both[0] + c.both[1], agree = c.agree[0] + c.agree[1];
    printf("Opus pitch vs our tracker, all: %ld hops, %.1f %% within 10 %%\n", both,
           both ? 100.0 * agree / both : 0);
    printf("PCM path with our tracker: %.2f us per 20 ms of audio (%.0fx real time)\n",
           1e6 * c.pcm_seconds / (c.pcm_audio * 50), c.pcm_audio / c.pcm_seconds);
    compare(&c, 16000, 5);
    compare(&c, 48000, 3);
    for (int i = 0; i < c.nfiles; i++)
        av_opus_stream_free(&c.s[i]);
    return 0;
}
