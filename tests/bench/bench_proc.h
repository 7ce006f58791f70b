/* bench_proc: what the daemon benchmarks share: the AMI recordings encoded
 * as the load generators send them, a process's CPU and RSS from /proc, and
 * the baseline they compare against, Opus decode alone on the same packets
 * (16 kHz mono, as the daemon decodes).
 */
#ifndef BENCH_PROC_H
#define BENCH_PROC_H

#include "av_test.h"
#include "av_audio_file.h"
#include "av_opus.h"

#include <dirent.h>
#include <opus.h>
#include <time.h>
#include <unistd.h>

/* Every AMI .wav (but empty.wav), Opus-encoded with the default options
 * (24 kb/s, 20 ms, as `avatar loadtest` sends). Returns how many. */
static inline int bench_load_ami(av_opus_stream *rec, int max)
{
    const char *dir = av_test_data("speech/ami");
    DIR *d = opendir(dir);
    struct dirent *e;
    int n = 0;
    while (d && (e = readdir(d)) && n < max) {
        size_t len = strlen(e->d_name);
        if (len < 5 || strcmp(e->d_name + len - 4, ".wav") || strcmp(e->d_name, "empty.wav") == 0)
            continue;
        char path[4200];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        float *pcm = NULL;
        size_t ns;
        int rate;
        av_error err;
        av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
        if (av_audio_read_all(path, 16000, &pcm, &ns, &rate, &err) == 0 &&
            av_opus_encode(pcm, ns, &o, &rec[n], &err) == 0)
            n++;
        free(pcm);
    }
    if (d)
        closedir(d);
    return n;
}

static inline double bench_proc_cpu_s(pid_t pid)
{
    char path[64], buf[1024];
    snprintf(path, sizeof path, "/proc/%d/stat", (int)pid);
    FILE *f = fopen(path, "r");
    if (!f || !fgets(buf, sizeof buf, f)) {
        if (f)
            fclose(f);
        return 0;
    }
    fclose(f);
    char *p = strrchr(buf, ')');
    unsigned long ut = 0, st = 0;
    /* fields after the command: state(3) ... utime(14) stime(15) */
    sscanf(p + 2, "%*c %*d %*d %*d %*d %*d %*u %*u %*u %*u %*u %lu %lu", &ut, &st);
    return (double)(ut + st) / (double)sysconf(_SC_CLK_TCK);
}

static inline long bench_proc_rss_kb(pid_t pid)
{
    char path[64], line[256];
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *f = fopen(path, "r");
    long kb = 0;
    while (f && fgets(line, sizeof line, f))
        if (strncmp(line, "VmRSS:", 6) == 0)
            kb = atol(line + 6);
    if (f)
        fclose(f);
    return kb;
}

/* CPU seconds of decoding `packets` packets per stream for n streams, each
 * stream its own decoder at its own offset into a recording. */
static inline double bench_decode_alone_at(int rate, const av_opus_stream *rec, int nrec, int n,
                                           int packets)
{
    int err;
    struct timespec c0, c1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c0);
    opus_int16 pcm[5760];
    long decoded = 0;
    for (int s = 0; s < n; s++) {
        OpusDecoder *d = opus_decoder_create(rate, 1, &err);
        const av_opus_stream *r = &rec[s % nrec];
        int off = (s * 97) % r->npackets;
        for (int p = 0; p < packets; p++) {
            int k = (off + p) % r->npackets;
            decoded += opus_decode(d, r->data + r->offset[k], r->len[k], pcm, 5760, 0);
        }
        opus_decoder_destroy(d);
    }
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &c1);
    if (decoded <= 0)
        fprintf(stderr, "decode produced nothing\n");
    return (double)(c1.tv_sec - c0.tv_sec) + (double)(c1.tv_nsec - c0.tv_nsec) * 1e-9;
}

/* Decoding as the daemon does: at 16 kHz, all prosody needs. */
static inline double bench_decode_alone(const av_opus_stream *rec, int nrec, int n, int packets)
{
    return bench_decode_alone_at(16000, rec, nrec, n, packets);
}

#endif
