/* av_audio_file: reading recordings through libsndfile (see av_audio_file.h).
 *
 * libsndfile does the decoding; what is ours is the mixdown, the resampling,
 * and turning its terse messages into ones that say what is wrong with which
 * file: it reads a truncated WAV silently (it only logs the mismatch), and it
 * rejects a WAV with a 0 Hz rate as having "no data chunk", so both cases are
 * looked at here.
 */
#include "av_audio_file.h"
#include "av_resample.h"

#include <sndfile.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define BLOCK 4096  /* frames read from libsndfile at a time */

struct av_audio_file {
    SNDFILE *sf;
    char *path;
    av_audio_info info;
    int rate;                /* output rate */
    av_resampler *rs;
    float *frames;           /* BLOCK × channels interleaved */
    float *queue;            /* output ready to be handed out */
    size_t qlen, qpos, qcap;
    long long frames_read;
    int eof;
};

/* ==== Diagnosing files libsndfile refuses ==== */

static uint32_t le32(const unsigned char *p)
{
    return p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* Walks a RIFF/WAVE file's chunks to its "fmt " chunk; *rate gets the rate
 * field. Returns 0 for a file that is not RIFF/WAVE, 1 when the rate was
 * found, 2 when the file is RIFF/WAVE without a readable "fmt " chunk. */
static int wav_header_rate(FILE *f, uint32_t *rate)
{
    unsigned char h[12], c[8], fmt[8];
    if (fread(h, 1, 12, f) != 12 || memcmp(h, "RIFF", 4) || memcmp(h + 8, "WAVE", 4))
        return 0;
    for (int i = 0; i < 64 && fread(c, 1, 8, f) == 8; i++) {
        uint32_t size = le32(c + 4);
        if (memcmp(c, "fmt ", 4) == 0)
            return fread(fmt, 1, 8, f) == 8 ? (*rate = le32(fmt + 4), 1) : 2;
        if (fseek(f, (long)size + (size & 1), SEEK_CUR) != 0)
            return 2;
    }
    return 2;
}

/* An Ogg stream whose first packet is an Opus header. */
static int is_ogg_opus(FILE *f)
{
    unsigned char h[64];
    size_t n = fread(h, 1, sizeof h, f);
    if (n < 36 || memcmp(h, "OggS", 4) != 0)
        return 0;
    for (size_t i = 27; i + 8 <= n; i++)
        if (memcmp(h + i, "OpusHead", 8) == 0)
            return 1;
    return 0;
}

/* Whether this libsndfile was built with Opus. */
static int sndfile_reads_opus(void)
{
    int count = 0;
    sf_command(NULL, SFC_GET_FORMAT_SUBTYPE_COUNT, &count, sizeof count);
    for (int i = 0; i < count; i++) {
        SF_FORMAT_INFO fi = {.format = i};
        if (sf_command(NULL, SFC_GET_FORMAT_SUBTYPE, &fi, sizeof fi) == 0 &&
            fi.format == SF_FORMAT_OPUS)
            return 1;
    }
    return 0;
}

static int open_failure(const char *path, av_error *err)
{
    struct stat st;
    if (stat(path, &st) != 0)
        return av_error_set(err, "%s: cannot open: no such file or not readable", path);
    if (S_ISDIR(st.st_mode))
        return av_error_set(err, "%s: is a directory, not an audio file", path);
    if (st.st_size == 0)
        return av_error_set(err, "%s: empty file (0 bytes), not audio", path);
    const char *why = sf_strerror(NULL);
    FILE *f = fopen(path, "rb");
    if (!f)
        return av_error_set(err, "%s: cannot open for reading", path);
    uint32_t rate = 1;
    int wav = wav_header_rate(f, &rate);
    rewind(f);
    int opus = is_ogg_opus(f);
    fclose(f);
    if (wav == 1 && rate == 0)
        return av_error_set(err, "%s: the WAV header gives a sample rate of 0 Hz", path);
    if (wav)
        return av_error_set(err, "%s: a damaged or truncated WAV file (%s)", path, why);
    if (opus && !sndfile_reads_opus())
        return av_error_set(err, "%s: an Ogg Opus file, which this build of libsndfile (%s) "
                            "cannot read; convert it to WAV or FLAC", path,
                            sf_version_string());
    if (opus)
        return av_error_set(err, "%s: a damaged or truncated Ogg Opus file (%s)", path, why);
    return av_error_set(err, "%s: not an audio file libsndfile can read (%s)", path, why);
}

/* libsndfile logs "data : N (should be M)" for a WAV shorter than its header. */
static int wav_truncated(SNDFILE *sf, long long *declared, long long *present)
{
    char log[4096];
    sf_command(sf, SFC_GET_LOG_INFO, log, sizeof log);
    const char *p = strstr(log, "\ndata : ");
    if (!p)
        return 0;
    return sscanf(p, "\ndata : %lld (should be %lld)", declared, present) == 2 &&
           *declared > *present && *declared != 0xFFFFFFFFLL;
}

static void describe_format(int format, char *out, size_t cap)
{
    SF_FORMAT_INFO major = {.format = format & SF_FORMAT_TYPEMASK};
    SF_FORMAT_INFO sub = {.format = format & SF_FORMAT_SUBMASK};
    const char *a = sf_command(NULL, SFC_GET_FORMAT_INFO, &major, sizeof major) == 0
                        ? major.name : "unknown";
    const char *b = sf_command(NULL, SFC_GET_FORMAT_INFO, &sub, sizeof sub) == 0
                        ? sub.name : "unknown";
    snprintf(out, cap, "%s, %s", a, b);
}

/* ==== Opening ==== */

static int check_info(const char *path, SNDFILE *sf, const SF_INFO *si, av_error *err)
{
    if (si->samplerate < 1000 || si->samplerate > 1000000)
        return av_error_set(err, "%s: the header gives a sample rate of %d Hz "
                            "(expected 1000..1000000)", path, si->samplerate);
    if (si->channels < 1 || si->channels > 64)
        return av_error_set(err, "%s: the header gives %d channels", path, si->channels);
    long long declared, present;
    if ((si->format & SF_FORMAT_TYPEMASK) == SF_FORMAT_WAV &&
        wav_truncated(sf, &declared, &present))
        return av_error_set(err, "%s: truncated: the header declares %lld bytes of samples, "
                            "the file holds %lld", path, declared, present);
    return 0;
}

av_audio_file *av_audio_open(const char *path, int rate, av_error *err)
{
    SF_INFO si = {0};
    SNDFILE *sf = sf_open(path, SFM_READ, &si);
    if (!sf) {
        open_failure(path, err);
        return NULL;
    }
    if (check_info(path, sf, &si, err) != 0) {
        sf_close(sf);
        return NULL;
    }
    av_audio_file *f = calloc(1, sizeof *f);
    if (!f) {
        sf_close(sf);
        av_error_set(err, "%s: out of memory", path);
        return NULL;
    }
    f->sf = sf;
    f->info.rate = si.samplerate;
    f->info.channels = si.channels;
    f->info.frames = si.frames == SF_COUNT_MAX ? -1 : (long long)si.frames;
    describe_format(si.format, f->info.format, sizeof f->info.format);
    f->rate = rate > 0 ? rate : si.samplerate;
    f->path = strdup(path);
    f->frames = malloc(sizeof *f->frames * BLOCK * si.channels);
    f->rs = av_resampler_new(si.samplerate, f->rate, err);
    if (f->rs) {
        f->qcap = av_resampler_max_out(f->rs, BLOCK);
        f->queue = malloc(sizeof *f->queue * f->qcap);
    }
    if (!f->path || !f->frames || !f->rs || !f->queue) {
        if (f->rs)
            av_error_set(err, "%s: out of memory", path);
        else
            av_error_prefix(err, "%s", path);
        av_audio_close(f);
        return NULL;
    }
    return f;
}

const av_audio_info *av_audio_file_info(const av_audio_file *f)
{
    return &f->info;
}

void av_audio_close(av_audio_file *f)
{
    if (!f)
        return;
    if (f->sf)
        sf_close(f->sf);
    av_resampler_free(f->rs);
    free(f->frames);
    free(f->queue);
    free(f->path);
    free(f);
}

/* ==== Reading ==== */

/* Reads one block, mixes it down and resamples it into the queue. */
static int refill(av_audio_file *f, av_error *err)
{
    f->qlen = f->qpos = 0;
    int ch = f->info.channels;
    sf_count_t got = sf_readf_float(f->sf, f->frames, BLOCK);
    if (got < 0 || sf_error(f->sf) != SF_ERR_NO_ERROR)
        return av_error_set(err, "%s: truncated or damaged: decoding failed after %lld "
                            "frames (%s)", f->path, f->frames_read, sf_strerror(f->sf));
    for (sf_count_t i = 0; i < got; i++) {
        float sum = 0;
        for (int c = 0; c < ch; c++)
            sum += f->frames[i * ch + c];
        f->frames[i] = sum / ch;
    }
    f->frames_read += got;
    long n;
    if (got > 0) {
        n = av_resampler_push(f->rs, f->frames, (size_t)got, f->queue, err);
    } else {
        f->eof = 1;
        if (f->info.frames > 0 && f->frames_read < f->info.frames)
            return av_error_set(err, "%s: truncated or damaged: the header declares %lld "
                                "frames, only %lld could be decoded", f->path,
                                f->info.frames, f->frames_read);
        n = av_resampler_flush(f->rs, f->queue, err);
    }
    if (n < 0)
        return av_error_prefix(err, "%s", f->path);
    f->qlen = (size_t)n;
    return 0;
}

long av_audio_read(av_audio_file *f, float *out, size_t cap, av_error *err)
{
    size_t done = 0;
    while (done < cap) {
        if (f->qpos == f->qlen) {
            if (f->eof)
                break;
            if (refill(f, err) != 0)
                return -1;
            continue;
        }
        size_t k = f->qlen - f->qpos;
        if (k > cap - done)
            k = cap - done;
        memcpy(out + done, f->queue + f->qpos, k * sizeof *out);
        f->qpos += k;
        done += k;
    }
    return (long)done;
}

int av_audio_read_all(const char *path, int rate, float **pcm, size_t *n, int *rate_out,
                      av_error *err)
{
    *pcm = NULL;
    *n = 0;
    av_audio_file *f = av_audio_open(path, rate, err);
    if (!f)
        return -1;
    size_t cap = 1 << 16, len = 0;
    float *buf = malloc(cap * sizeof *buf);
    long got = 1;
    while (buf && got > 0) {
        if (len == cap) {
            float *b = realloc(buf, 2 * cap * sizeof *b);
            if (!b)
                break;
            buf = b;
            cap *= 2;
        }
        got = av_audio_read(f, buf + len, cap - len, err);
        if (got > 0)
            len += (size_t)got;
    }
    if (!buf || got > 0) {
        free(buf);
        av_audio_close(f);
        return av_error_set(err, "%s: out of memory", path);
    }
    if (rate_out)
        *rate_out = f->rate;
    av_audio_close(f);
    if (got < 0) {
        free(buf);
        return -1;
    }
    *pcm = buf;
    *n = len;
    return 0;
}
