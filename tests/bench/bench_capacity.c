/* bench_capacity: how many talking avatars the daemon carries on this machine.
 *
 * For each step it starts the real avatard (the default controller, 'lobby')
 * and runs `avatar loadtest` against it beside the daemon on the same cores:
 * the AMI recordings as --voices (every avatar talking the whole time) at
 * rising speaker counts with one listener that measures event latency, voice
 * relay off; then the two fan-out steps of issue 9: 100 speakers heard by
 * 1,000 listeners (relay off), and one AMI conversation with its RTTM turns
 * heard by 500 listeners (relay on). Per step it prints the daemon's CPU %
 * and its CPU per received packet (from /proc and the daemon's audio frame
 * counter, over the middle 80% of the audio: joins and closes left out)
 * against Opus decode alone on the same packets measured in this run, RSS
 * growth per speaker, and the load tool's p50/p99 event latency, late events
 * and errors. Before the steps it measures the transport's floor beside
 * decode alone: receiving the same packets over loopback TCP with nothing
 * else done (recv_floor.h). BENCH_CAPACITY_STEPS="100 300" and BENCH_CAPACITY_SECONDS
 * override the speaker steps and their length; BENCH_CAPACITY_FANOUT=0 skips
 * the fan-out steps. Last, 100 talking speakers with keyword spotting off and on
 * (BENCH_CAPACITY_KEYWORDS=0 skips them): the p99 event latency with spotting
 * beside the same run's without. Then the RTP steps (issue 20): the same voices
 * sent as RTP by `avatar loadtest --rtp` (one gateway session declaring every
 * speaker, sendmmsg from one socket) to the daemon's rtp.listen, at 900,
 * 1,500, 2,000 and 2,500 talking speakers (BENCH_CAPACITY_RTP_STEPS; "" or
 * BENCH_CAPACITY_RTP=0 skips them), against the same decode-alone baseline.
 * Prints figures; never fails on speed.
 */
#include "bench_proc.h"
#include "recv_floor.h"
#include "../integration/daemon_harness.h"

#include <jansson.h>
#include <math.h>

#define MAXREC 16
#define MAXSAMPLES 4096

typedef struct step {
    int speakers, listeners, relay;
    int conversation; /* dev00 with its RTTM turns instead of --voices */
    const char *label;
    int keywords;     /* the lobby spots the reference config's keywords */
    int rtp;          /* the speakers send RTP (loadtest --rtp), not WebSocket audio */
} step;

typedef struct outcome {
    double pct, us_per_packet, tool_pct;
    long rss_kb;
    json_t *summary;
} outcome;

static const char *bin_dir(void)
{
    const char *b = getenv("AVATAR_BIN");
    return b ? b : "build/server";
}

/* The reference config's lobby words (configs/avatard.json). */
#define LOBBY_KEYWORDS ", \"keywords\": {\"hello\": [\"wave\"], \"bye\": [\"wave\"], " \
    "\"this\": [\"point\"], \"that\": [\"point\"], \"no\": [\"shake\"], \"big\": [\"spread\"], " \
    "\"huge\": [\"spread\"]}, \"keyword_thresholds\": {\"bye\": 1e-10, \"this\": 1e-10, " \
    "\"that\": 1e-10, \"no\": 1e-10, \"big\": 1e-10, \"huge\": 1e-10}"

/* The RTP steps' UDP port (free when picked; the daemon binds it). */
static int rtp_port;

static int pick_udp_port(void)
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    socklen_t n = sizeof a;
    int port = fd >= 0 && bind(fd, (struct sockaddr *)&a, sizeof a) == 0 &&
               getsockname(fd, (struct sockaddr *)&a, &n) == 0 ? ntohs(a.sin_port) : 0;
    if (fd >= 0)
        close(fd);
    return port;
}

static int write_config(const char *path, int relay, int keywords, int rtp)
{
    char text[8192], rtp_key[80] = "";
    if (rtp)
        snprintf(rtp_key, sizeof rtp_key, "\"rtp\": {\"listen\": [\"127.0.0.1:%d\"]}, ", rtp_port);
    snprintf(text, sizeof text, "{%s\"port\": 0, \"log_level\": \"warn\", \"limits\": "
             "{\"max_connections\": 4096, \"max_speakers_per_room\": 4096, "
             "\"connections_per_ip\": 100000}, \"rooms\": {\"lobby\": "
             "{\"controller\": \"%s\", \"model\": \"%s\", \"voice_relay\": %s%s}}}", rtp_key,
             daemon_fixture("AVATAR_FIXTURE_CONTROLLER"), daemon_fixture("AVATAR_FIXTURE_MODEL"),
             relay ? "true" : "false", keywords ? LOBBY_KEYWORDS : "");
    av_test_write(path, text);
    return 0;
}

/* avatar_audio_frames_in_total from the daemon's /metrics. */
static double frames_in(int port)
{
    static char buf[1 << 17];
    if (http_get(port, "/metrics", buf, sizeof buf) != 200)
        return 0;
    const char *p = strstr(buf, "\navatar_audio_frames_in_total ");
    return p ? atof(p + strlen("\navatar_audio_frames_in_total ")) : 0;
}

/* Runs the load tool to its end, sampling the daemon's CPU and RSS meanwhile. */
static int run_loadtest(const step *st, const daemon_proc *d, double seconds, outcome *o)
{
    const char *ami = av_test_data("speech/ami");
    char tool[4200], url[64], spk[16], lis[16], dur[32], wav[4200], rttm[4200], rtp[64];
    snprintf(tool, sizeof tool, "%s/avatar", bin_dir());
    snprintf(url, sizeof url, "ws://127.0.0.1:%d/", d->port);
    snprintf(spk, sizeof spk, "%d", st->speakers);
    snprintf(lis, sizeof lis, "%d", st->listeners);
    snprintf(dur, sizeof dur, "%g", seconds);
    snprintf(wav, sizeof wav, "%s/dev00.wav", ami);
    snprintf(rttm, sizeof rttm, "%s/debug.development.rttm", ami);
    snprintf(rtp, sizeof rtp, "127.0.0.1:%d", rtp_port);
    const char *argv[] = {tool, "loadtest", "--url", url, "--speakers", spk, "--listeners", lis,
                          "--duration", dur, "--ramp", "2", "--json",
                          st->rtp ? "--rtp" : "--room", st->rtp ? rtp : "lobby",
                          st->conversation ? "--conversation" : "--voices",
                          st->conversation ? wav : ami, st->conversation ? "--rttm" : NULL,
                          rttm, NULL};
    int out[2];
    if (pipe(out))
        return -1;
    pid_t pid = fork();
    if (pid == 0) {
        dup2(out[1], 1);
        close(out[0]);
        execv(tool, (char *const *)argv);
        _exit(127);
    }
    close(out[1]);
    static double t[MAXSAMPLES], cpu[MAXSAMPLES], frames[MAXSAMPLES], tcpu[MAXSAMPLES];
    int ns = 0, status = 0;
    char *json = NULL;
    size_t len = 0, cap = 0;
    long rss0 = bench_proc_rss_kb(d->pid), rss_max = rss0;
    for (;;) {
        struct pollfd p = {out[0], POLLIN, 0};
        if (poll(&p, 1, 250) > 0) {
            if (len + 4096 > cap)
                json = realloc(json, cap = 2 * cap + 8192);
            ssize_t r = read(out[0], json + len, cap - len - 1);
            if (r > 0)
                len += (size_t)r;
            else if (r == 0 && waitpid(pid, &status, 0) == pid)
                break;
        }
        if (ns < MAXSAMPLES) {
            t[ns] = harness_now();
            cpu[ns] = bench_proc_cpu_s(d->pid);
            tcpu[ns] = bench_proc_cpu_s(pid);
            frames[ns++] = frames_in(d->port);
        }
        long rss = bench_proc_rss_kb(d->pid);
        rss_max = rss > rss_max ? rss : rss_max;
    }
    close(out[0]);
    json = json ? json : calloc(1, 1);
    json[len] = '\0';
    o->rss_kb = rss_max - rss0;
    int a = 0, b = 0; /* the samples at 10% and 90% of the frames */
    while (a < ns - 1 && frames[a] < 0.1 * frames[ns - 1])
        a++;
    for (b = a; b < ns - 1 && frames[b] < 0.9 * frames[ns - 1];)
        b++;
    o->pct = b > a ? 100 * (cpu[b] - cpu[a]) / (t[b] - t[a]) : NAN;
    o->tool_pct = b > a ? 100 * (tcpu[b] - tcpu[a]) / (t[b] - t[a]) : NAN;
    o->us_per_packet = b > a ? (cpu[b] - cpu[a]) / (frames[b] - frames[a]) * 1e6 : NAN;
    json_error_t je;
    o->summary = json_loads(json, 0, &je);
    free(json);
    if (!o->summary)
        fprintf(stderr, "loadtest (exit %d) printed no summary\n", WEXITSTATUS(status));
    return o->summary ? 0 : -1;
}

static double num(json_t *o, const char *path1, const char *path2)
{
    json_t *v = json_object_get(o, path1);
    if (path2)
        v = json_object_get(v, path2);
    return json_is_number(v) ? json_number_value(v) : NAN;
}

static void run_step(const step *st, const char *cfg_dir, double seconds, double dec_us)
{
    char cfg[4200];
    snprintf(cfg, sizeof cfg, "%s/capacity-%s%s%s.json", cfg_dir, st->relay ? "relay" : "norelay",
             st->keywords ? "-keywords" : "", st->rtp ? "-rtp" : "");
    write_config(cfg, st->relay, st->keywords, st->rtp);
    daemon_proc d;
    const char *args[] = {"--config", cfg, NULL};
    if (daemon_start(&d, args) != 0) {
        printf("%-22s the daemon did not start\n", st->label);
        return;
    }
    outcome o = {0};
    if (run_loadtest(st, &d, seconds, &o) == 0) {
        double us = o.us_per_packet;
        int n = st->speakers > 0 ? st->speakers : 1;
        printf("%-22s %9.0f%% %9.1f %6.2fx %7.1f KiB %8.1f %8.1f %8.1f %6.0f %6.0f %8.0f %8.1f "
               "%6.0f %8.0f%%\n",
               st->label, o.pct, us, us / dec_us, (double)o.rss_kb / n,
               num(o.summary, "event_latency_ms", "p50"), num(o.summary, "event_latency_ms", "p99"),
               num(o.summary, "steady_event_latency_ms", "p99"),
               num(o.summary, "late_events", NULL),
               num(o.summary, "errors", NULL) + num(o.summary, "disconnects", NULL),
               num(o.summary, "relay_frames_received", NULL),
               num(o.summary, "relay_latency_ms", "p99"), num(o.summary, "relay_lost", NULL),
               o.tool_pct);
        json_decref(o.summary);
    }
    daemon_stop(&d, NULL);
}

static int parse_steps(const char *var, const char *dflt, int *out, int max)
{
    const char *s = getenv(var);
    if (!s)
        s = dflt;
    int n = 0;
    char *end;
    for (long v = strtol(s, &end, 10); end != s && n < max; v = strtol(s, &end, 10)) {
        out[n++] = (int)v;
        s = end;
    }
    return n;
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    static av_opus_stream rec[MAXREC];
    int nrec = bench_load_ami(rec, MAXREC);
    if (!nrec) {
        fprintf(stderr, "no recordings\n");
        return 1;
    }
    const char *sec_env = getenv("BENCH_CAPACITY_SECONDS");
    double seconds = sec_env ? atof(sec_env) : 10;
    /* The baseline: 20,000 packets (400 s of audio) over 40 decoders. */
    double dec_us = bench_decode_alone(rec, nrec, 40, 500) / 20000 * 1e6;
    double dec48_us = bench_decode_alone_at(48000, rec, nrec, 40, 500) / 20000 * 1e6;
    printf("capacity: %g s per step (+2 s ramp), Opus decode alone %.1f us per 20 ms packet "
           "at 16 kHz, as the daemon decodes (%.1f us at 48 kHz, a full-band decode; "
           "ratio below: against 16 kHz)\n", seconds, dec_us, dec48_us);
    /* The transport's floor: 500 connections x 200 packets (4 s) received alone. */
    double floor_us = recv_floor_us(rec, nrec, 500, 200);
    printf("transport floor: receiving a packet alone (500 loopback TCP connections, epoll_wait + "
           "recv, no WebSocket library) %.1f us; with decode %.1f us = %.2fx decode alone, the "
           "least a daemon that takes each speaker over its own TCP connection can cost here\n",
           floor_us, floor_us + dec_us, (floor_us + dec_us) / dec_us);
    printf("%-22s %10s %9s %7s %11s %8s %8s %8s %6s %6s %8s %8s %6s %9s\n", "step",
           "daemon CPU", "us/packet", "ratio", "RSS/spk", "p50 ms", "p99 ms", "steady", "late",
           "errors", "relayed", "relay p99", "lost", "tool CPU");
    int steps[16];
    int nsteps = parse_steps("BENCH_CAPACITY_STEPS", "100 300 500 700 900", steps, 16);
    for (int i = 0; i < nsteps; i++) {
        char label[64];
        snprintf(label, sizeof label, "%d speakers", steps[i]);
        step st = {steps[i], 1, 0, 0, label, 0, 0};
        run_step(&st, av_test_tmpdir(), seconds, dec_us);
    }
    const char *fan = getenv("BENCH_CAPACITY_FANOUT");
    if (!fan || atoi(fan)) {
        step a = {100, 1000, 0, 0, "100 spk + 1000 lis", 0, 0};
        run_step(&a, av_test_tmpdir(), seconds, dec_us);
        step b = {2, 500, 1, 1, "dev00 turns + 500 lis", 0, 0};
        run_step(&b, av_test_tmpdir(), seconds, dec_us);
    }
    /* Issue 23, item 14: keyword spotting on its own threads below the
     * controllers; the same-run baseline is the same step without it. */
    const char *kw = getenv("BENCH_CAPACITY_KEYWORDS");
    if (!kw || atoi(kw)) {
        step off = {100, 1, 0, 0, "100 spk, spotting off", 0, 0};
        run_step(&off, av_test_tmpdir(), seconds, dec_us);
        step on = {100, 1, 0, 0, "100 spk, spotting on", 1, 0};
        run_step(&on, av_test_tmpdir(), seconds, dec_us);
    }
    /* Issue 20: voice over RTP from a gateway, the same voices and baseline. */
    const char *rtp_env = getenv("BENCH_CAPACITY_RTP");
    int rtp_steps[16], nrtp = !rtp_env || atoi(rtp_env)
        ? parse_steps("BENCH_CAPACITY_RTP_STEPS", "900 1500 2000 2500", rtp_steps, 16) : 0;
    rtp_port = nrtp ? pick_udp_port() : 0;
    for (int i = 0; i < nrtp; i++) {
        char label[64];
        snprintf(label, sizeof label, "RTP %d speakers", rtp_steps[i]);
        step st = {rtp_steps[i], 1, 0, 0, label, 0, 1};
        run_step(&st, av_test_tmpdir(), seconds, dec_us);
    }
    printf("(daemon CPU and us/packet: between 10%% and 90%% of the step's audio packets "
           "received, all daemon threads; ratio: us/packet over decode alone; RSS/spk: peak RSS growth per speaker; "
           "p50/p99: the load tool's event latency, packet sent -> event received, steady: its p99 "
           "from 1 s after the ramp until every avatar stops at once at the end; errors: "
           "errors + disconnects; relayed: voice frames the listeners received, relay p99 their "
           "latency (ms, packet sent -> relay received), lost: relay frames missing; tool CPU: the "
           "load tool's, same window; spotting on: the lobby spots the reference config's "
           "words, on spotter threads below the controllers, which skip audio they fall 2 s "
           "behind on: avatar_keyword_audio_dropped_total)\n");
    for (int i = 0; i < nrec; i++)
        av_opus_stream_free(&rec[i]);
    return 0;
}
