/* test_audio_file: the resampler (pass band, stop band, streaming gives the
 * same samples as one block) and the file reader on files the test writes
 * with libsndfile — WAV int16 stereo at 44.1 kHz (mixdown), WAV float32
 * (bit-exact), FLAC, Ogg Vorbis, Ogg Opus — and on bad files: not audio,
 * empty, truncated WAV, FLAC and Ogg Opus, a WAV header saying 0 Hz,
 * missing, a directory. Every error names the file and the problem. */
#include "av_test.h"
#include "av_rng.h"
#include "av_audio_file.h"
#include "av_fileio.h"
#include "av_resample.h"

#include <math.h>
#include <sndfile.h>

static av_rng rng; /* seeded at the start of main */

/* ==== Resampling ==== */

/* in -> out Hz, a sine at f Hz: returns the RMS error against the exact sine
 * at the output times (edges skipped), relative to its amplitude, in dB; or,
 * with `expect_zero`, the output RMS relative to the input amplitude. */
static double resample_sine(int in, int out, double f, int expect_zero)
{
    int n = in / 2;
    float *x = malloc(sizeof *x * (size_t)n);
    for (int i = 0; i < n; i++)
        x[i] = (float)(0.5 * sin(2 * M_PI * f * i / in));
    av_error err;
    av_resampler *r = av_resampler_new(in, out, &err);
    float *y = malloc(sizeof *y * (av_resampler_max_out(r, (size_t)n) + 64));
    long m = av_resampler_push(r, x, (size_t)n, y, &err);
    m += av_resampler_flush(r, y + m, &err);
    long expected = ((long)n * out + in - 1) / in;
    CHECK(m == expected, "%d -> %d: %ld samples, expected %ld", in, out, m, expected);
    double se = 0;
    int count = 0;
    for (long i = out / 50; i < m - out / 50; i++, count++) {
        double want = expect_zero ? 0 : 0.5 * sin(2 * M_PI * f * i / out);
        se += (y[i] - want) * (y[i] - want);
    }
    av_resampler_free(r);
    free(x);
    free(y);
    return 10 * log10(se / count / (0.5 * 0.5 / 2) + 1e-30);
}

static void test_resampler_accuracy(void)
{
    double e = resample_sine(44100, 16000, 1000, 0);
    CHECK(e < -60, "44.1 -> 16 kHz, 1 kHz sine: error %.1f dB", e);
    e = resample_sine(48000, 16000, 3000, 0);
    CHECK(e < -60, "48 -> 16 kHz, 3 kHz sine: error %.1f dB", e);
    e = resample_sine(8000, 16000, 440, 0);
    CHECK(e < -60, "8 -> 16 kHz, 440 Hz sine: error %.1f dB", e);
    e = resample_sine(22050, 16000, 150, 0);
    CHECK(e < -60, "22.05 -> 16 kHz, 150 Hz sine: error %.1f dB", e);
    /* 12 kHz at 48 kHz would alias to 4 kHz at 16 kHz: it must be gone. */
    /* near the band edge: 0.85 x the 8 kHz Nyquist frequency */
    e = resample_sine(44100, 16000, 6800, 0);
    CHECK(e < -60, "44.1 -> 16 kHz, 6.8 kHz sine: error %.1f dB", e);
    e = resample_sine(48000, 16000, 12000, 1);
    CHECK(e < -120, "48 -> 16 kHz, 12 kHz sine leaks at %.1f dB", e);
    e = resample_sine(44100, 16000, 9000, 1);
    CHECK(e < -120, "44.1 -> 16 kHz, 9 kHz sine leaks at %.1f dB", e);
    printf("resampler: 44.1->16 kHz 1 kHz error %.1f dB, 12 kHz alias %.1f dB\n",
           resample_sine(44100, 16000, 1000, 0), resample_sine(48000, 16000, 12000, 1));
}

static void test_resampler_streaming(void)
{
    int n = 30011;
    float *x = malloc(sizeof *x * (size_t)n);
    for (int i = 0; i < n; i++)
        x[i] = (float)sin(i * 0.05) * (float)(i % 97) / 97;
    av_error err;
    av_resampler *a = av_resampler_new(44100, 16000, &err);
    av_resampler *b = av_resampler_new(44100, 16000, &err);
    size_t cap = (size_t)n + 64;  /* room for the 16 -> 16 kHz copy below too */
    float *ya = malloc(sizeof *ya * cap), *yb = malloc(sizeof *yb * cap);
    long na = av_resampler_push(a, x, (size_t)n, ya, &err);
    na += av_resampler_flush(a, ya + na, &err);
    long nb = 0;
    for (int at = 0; at < n;) {
        int k = 1 + (int)(av_rng_uniform(&rng) * 999);
        if (k > n - at)
            k = n - at;
        long got = av_resampler_push(b, x + at, (size_t)k, yb + nb, &err);
        CHECK(got >= 0 && (size_t)got <= av_resampler_max_out(b, (size_t)k), "block output %ld",
              got);
        nb += got;
        at += k;
    }
    nb += av_resampler_flush(b, yb + nb, &err);
    CHECK(na == nb && memcmp(ya, yb, sizeof *ya * (size_t)na) == 0,
          "one block (%ld samples) and random blocks (%ld) differ", na, nb);
    av_resampler_free(a);
    av_resampler_free(b);
    /* Equal rates: a copy. */
    av_resampler *c = av_resampler_new(16000, 16000, &err);
    long nc = av_resampler_push(c, x, (size_t)n, ya, &err);
    CHECK(nc == n && memcmp(ya, x, sizeof *x * (size_t)n) == 0, "16 -> 16 kHz is a copy");
    av_resampler_free(c);
    CHECK(av_resampler_new(0, 16000, &err) == NULL, "0 Hz refused");
    CHECK_ERR(err.msg, "0 -> 16000 Hz");
    free(x);
    free(ya);
    free(yb);
}

/* ==== Files ==== */

static void write_sine(const char *path, int format, int rate, int channels, double seconds,
                       int antiphase)
{
    SF_INFO info = {.samplerate = rate, .channels = channels, .format = format};
    SNDFILE *f = sf_open(path, SFM_WRITE, &info);
    if (!f) {
        fprintf(stderr, "%s: %s\n", path, sf_strerror(NULL));
        exit(1);
    }
    int n = (int)(seconds * rate);
    float *x = malloc(sizeof *x * (size_t)n * (size_t)channels);
    for (int i = 0; i < n; i++)
        for (int c = 0; c < channels; c++)
            x[i * channels + c] = (float)((antiphase && c % 2 ? -0.4 : 0.4) *
                                          sin(2 * M_PI * 440 * i / rate));
    sf_writef_float(f, x, n);
    sf_close(f);
    free(x);
}

static double rms(const float *x, size_t n)
{
    double s = 0;
    for (size_t i = 0; i < n; i++)
        s += (double)x[i] * x[i];
    return n ? sqrt(s / n) : 0;
}

static void test_formats(const char *dir)
{
    char path[4300];
    struct {
        const char *name;
        int format, rate, channels;
        double rms_tol;
    } cases[] = {
        {"int16_44k_stereo.wav", SF_FORMAT_WAV | SF_FORMAT_PCM_16, 44100, 2, 0.01},
        {"float_16k.wav", SF_FORMAT_WAV | SF_FORMAT_FLOAT, 16000, 1, 0.001},
        {"flac_48k.flac", SF_FORMAT_FLAC | SF_FORMAT_PCM_16, 48000, 1, 0.01},
        {"vorbis_22k.ogg", SF_FORMAT_OGG | SF_FORMAT_VORBIS, 22050, 1, 0.05},
        {"opus_48k.opus", SF_FORMAT_OGG | SF_FORMAT_OPUS, 48000, 2, 0.1},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        snprintf(path, sizeof path, "%s/%s", dir, cases[k].name);
        write_sine(path, cases[k].format, cases[k].rate, cases[k].channels, 1.0, 0);
        float *pcm;
        size_t n;
        int rate;
        av_error err;
        int rc = av_audio_read_all(path, 16000, &pcm, &n, &rate, &err);
        CHECK(rc == 0, "%s: %s", cases[k].name, err.msg);
        if (rc)
            continue;
        CHECK(rate == 16000, "%s: rate %d", cases[k].name, rate);
        CHECK(labs((long)n - 16000) < 400, "%s: %zu samples for 1 s", cases[k].name, n);
        double r = rms(pcm + 1600, n - 3200), want = 0.4 / sqrt(2);
        CHECK(fabs(r / want - 1) < cases[k].rms_tol, "%s: RMS %.4f, expected %.4f",
              cases[k].name, r, want);
        free(pcm);
        av_audio_file *f = av_audio_open(path, 0, &err);
        CHECK(f && av_audio_file_info(f)->rate == cases[k].rate &&
              av_audio_file_info(f)->channels == cases[k].channels, "%s: info", cases[k].name);
        av_audio_close(f);
    }
    /* Float WAV at the tracker's rate comes back bit for bit. */
    snprintf(path, sizeof path, "%s/float_16k.wav", dir);
    float *a, *b;
    size_t na, nb;
    av_error err;
    av_audio_read_all(path, 16000, &a, &na, NULL, &err);
    av_audio_read_all(path, 0, &b, &nb, NULL, &err);
    CHECK(na == 16000 && nb == na, "float WAV: %zu / %zu samples", na, nb);
    int exact = 1;
    for (size_t i = 0; i < na && i < nb; i++)
        exact &= a[i] == (float)(0.4 * sin(2 * M_PI * 440 * (double)i / 16000)) && a[i] == b[i];
    CHECK(exact, "float WAV samples changed");
    free(a);
    free(b);
    /* Channels are averaged: antiphase stereo mixes down to silence. */
    snprintf(path, sizeof path, "%s/antiphase.wav", dir);
    write_sine(path, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 2, 0.5, 1);
    av_audio_read_all(path, 16000, &a, &na, NULL, &err);
    CHECK(na == 8000 && rms(a, na) < 1e-4, "antiphase stereo: RMS %.5f", rms(a, na));
    free(a);
    /* Streaming reads in small pieces give the same samples. */
    snprintf(path, sizeof path, "%s/int16_44k_stereo.wav", dir);
    av_audio_read_all(path, 16000, &a, &na, NULL, &err);
    av_audio_file *f = av_audio_open(path, 16000, &err);
    float piece[333];
    size_t at = 0;
    long got;
    int same = 1;
    while (f && (got = av_audio_read(f, piece, 333, &err)) > 0) {
        for (long i = 0; i < got; i++)
            same &= at + (size_t)i < na && piece[i] == a[at + (size_t)i];
        at += (size_t)got;
    }
    CHECK(same && at == na, "reading in pieces: %zu samples vs %zu", at, na);
    av_audio_close(f);
    free(a);
}

static void copy_prefix(const char *from, const char *to, long bytes)
{
    char *data;
    size_t len;
    av_error err;
    if (av_file_read_all(from, &data, &len, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    av_file_write_atomic(to, data, bytes < (long)len ? (size_t)bytes : len, &err);
    free(data);
}

static void expect_failure(const char *path, const char *fragment)
{
    float *pcm = NULL;
    size_t n;
    av_error err = {{0}};
    CHECK(av_audio_read_all(path, 16000, &pcm, &n, NULL, &err) == -1, "%s read", path);
    CHECK_ERR(err.msg, path);
    CHECK_ERR(err.msg, fragment);
    CHECK(pcm == NULL, "no samples on failure");
}

/* A good file of `format`, cut after `bytes`, must fail with `fragment`. */
static void expect_cut(const char *dir, int format, const char *name, long bytes,
                       const char *fragment)
{
    char good[4300], path[4300];
    snprintf(good, sizeof good, "%s/good-%s", dir, name);
    write_sine(good, format, 16000, 1, 1.0, 0);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    copy_prefix(good, path, bytes);
    expect_failure(path, fragment);
}

static void test_bad_files(const char *dir)
{
    char path[4300], good[4300];
    snprintf(path, sizeof path, "%s/notes.wav", dir);
    av_test_write(path, "these are my notes, not a recording\n");
    expect_failure(path, "not an audio file");
    snprintf(path, sizeof path, "%s/empty.wav", dir);
    av_test_write(path, "");
    expect_failure(path, "empty file");
    snprintf(path, sizeof path, "%s/missing.wav", dir);
    expect_failure(path, "no such file");
    expect_failure(dir, "directory");

    expect_cut(dir, SF_FORMAT_WAV | SF_FORMAT_PCM_16, "cut_data.wav", 20000, "truncated");
    expect_cut(dir, SF_FORMAT_WAV | SF_FORMAT_PCM_16, "cut_header.wav", 30, "truncated WAV");
    expect_cut(dir, SF_FORMAT_FLAC | SF_FORMAT_PCM_16, "cut.flac", 3000, "truncated");
    expect_cut(dir, SF_FORMAT_OGG | SF_FORMAT_OPUS, "cut.opus", 2000, "Ogg Opus");
    snprintf(good, sizeof good, "%s/good.wav", dir);
    write_sine(good, SF_FORMAT_WAV | SF_FORMAT_PCM_16, 16000, 1, 1.0, 0);
    /* The sample-rate field of the canonical header, at byte 24, set to 0. */
    char *data;
    size_t len;
    av_error err;
    av_file_read_all(good, &data, &len, &err);
    memset(data + 24, 0, 4);
    snprintf(path, sizeof path, "%s/zero_hz.wav", dir);
    av_file_write_atomic(path, data, len, &err);
    free(data);
    expect_failure(path, "0 Hz");
}

static const char *dir;

static void setup(void)
{
    av_rng_seed(&rng, 3);
    dir = av_test_tmpdir();
}

static void formats(void) { test_formats(dir); }
static void bad_files(void) { test_bad_files(dir); }

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_resampler_accuracy),
                                         AV_CASE(test_resampler_streaming), AV_CASE(formats),
                                         AV_CASE(bad_files)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, NULL);
}
