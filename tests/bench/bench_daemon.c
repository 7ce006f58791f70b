/* bench_daemon: the daemon's cost per speaker, against Opus decode alone.
 *
 * Starts the real avatard (embedded default controller, 2 workers) on a
 * loopback port and connects 50, 200 and 500 speakers that each send real
 * speech (AMI excerpts, Opus at 24 kb/s, 20 ms packets, pre-encoded, each
 * speaker at its own offset) at real-time pace for 10 s. Reports the daemon's
 * CPU per speaker (from /proc), its RSS growth per speaker, and p50/p99 of
 * packet arrival → event ready (from its /metrics histogram), and, measured
 * in the same run, the CPU of decoding the same packets with libopus alone
 * (16 kHz, as the daemon does). The load generator runs on the same 2 cores.
 * Prints figures; never fails on speed.
 */
#include "bench_proc.h"
#include "../integration/daemon_harness.h"
#include "../integration/ws_client.h"

#include "av_proto.h"

#include <math.h>

#define SECONDS 10.0
#define MAXREC 16

static av_opus_stream rec[MAXREC];
static int nrec;

/* The packet → event histogram: cumulative counts per bucket bound. */
typedef struct hist { int n; double le[32]; double cum[32]; } hist;

static void read_hist(int port, hist *h)
{
    static char buf[1 << 17];
    memset(h, 0, sizeof *h);
    if (http_get(port, "/metrics", buf, sizeof buf) != 200)
        return;
    const char *key = "avatar_packet_to_event_seconds_bucket{le=\"";
    for (const char *p = strstr(buf, key); p && h->n < 32; p = strstr(p + 1, key)) {
        const char *v = p + strlen(key);
        h->le[h->n] = strncmp(v, "+Inf", 4) == 0 ? INFINITY : atof(v);
        const char *c = strchr(v, '}');
        h->cum[h->n++] = c ? atof(c + 1) : 0;
    }
}

static double quantile(const hist *a, const hist *b, double q)
{
    double total = b->cum[b->n - 1] - a->cum[a->n - 1];
    for (int i = 0; i < b->n; i++)
        if (b->cum[i] - a->cum[i] >= q * total)
            return b->le[i];
    return INFINITY;
}

static void send_packet(wsc_client *c, const av_opus_stream *s, int k, uint32_t seq)
{
    wsc_send_audio(c, s->data + s->offset[k], (size_t)s->len[k], seq, 0, 960);
}

static int all_welcomed(void *ud)
{
    wsc_client *c = ((wsc_client **)ud)[0];
    int n = (int)(intptr_t)((wsc_client **)ud)[1];
    for (int i = 0; i < n; i++)
        if (wsc_find(&c[i], 0, "\"welcome\"") < 0 && !c[i].closed)
            return 0;
    return 1;
}

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    nrec = bench_load_ami(rec, MAXREC);
    if (!nrec) {
        fprintf(stderr, "no recordings\n");
        return 1;
    }
    const char *dir = av_test_tmpdir();
    char cfg[4200];
    snprintf(cfg, sizeof cfg, "%s/bench.json", dir);
    char text[8192];
    snprintf(text, sizeof text, "{\"port\": 0, \"log_level\": \"warn\", \"limits\": "
             "{\"max_connections\": 2000, \"max_speakers_per_room\": 2000}, \"rooms\": {\"lobby\": "
             "{\"controller\": \"%s\", \"model\": \"%s\"}}}",
             getenv("AVATAR_FIXTURE_CONTROLLER"), getenv("AVATAR_FIXTURE_MODEL"));
    av_test_write(cfg, text);
    daemon_proc d;
    const char *args[] = {"--config", cfg, NULL};
    if (daemon_start(&d, args) != 0) {
        fprintf(stderr, "the daemon did not start\n");
        return 1;
    }
    if (!getenv("AVATAR_FIXTURE_CONTROLLER") || !getenv("AVATAR_FIXTURE_MODEL")) {
        fprintf(stderr, "run through meson: the fixture paths are unset\n");
        return 1;
    }
    printf("%-9s %12s %12s %8s %9s %9s %11s %8s\n", "speakers", "daemon CPU%", "us/packet",
           "decode", "ratio", "p50 ms", "p99 ms", "RSS/spk");
    int steps[3] = {50, 200, 500};
    for (int si = 0; si < 3; si++) {
        int n = steps[si];
        wsc_world w;
        wsc_world_init(&w, d.port);
        wsc_client *c = calloc((size_t)n, sizeof *c);
        long rss0 = bench_proc_rss_kb(d.pid);
        for (int i = 0; i < n; i++) {
            wsc_connect(&w, &c[i], NULL);
            char hello[256];
            snprintf(hello, sizeof hello, "{\"type\":\"hello\",\"room\":\"lobby\",\"role\":"
                     "\"speaker\",\"avatar\":\"s%d_%d\"}", n, i);
            wsc_send_text(&c[i], hello);
        }
        void *ud[2] = {c, (void *)(intptr_t)n};
        wsc_wait(&w, 30, all_welcomed, ud);
        hist h0, h1;
        read_hist(d.port, &h0);
        double cpu0 = bench_proc_cpu_s(d.pid), t0 = wsc_now();
        int packets = (int)(SECONDS / 0.02);
        for (int p = 0; p < packets; p++) {
            for (int i = 0; i < n; i++) {
                const av_opus_stream *r = &rec[i % nrec];
                send_packet(&c[i], r, ((i * 97) + p) % r->npackets, (uint32_t)p);
            }
            double due = t0 + (p + 1) * 0.02;
            if (wsc_now() < due)
                wsc_wait(&w, due - wsc_now(), NULL, NULL);
        }
        double wall = wsc_now() - t0, cpu = bench_proc_cpu_s(d.pid) - cpu0;
        long rss1 = bench_proc_rss_kb(d.pid);
        wsc_wait(&w, 0.5, NULL, NULL);
        read_hist(d.port, &h1);
        double dec = bench_decode_alone(rec, nrec, n, packets);
        double per_packet = cpu / ((double)n * packets) * 1e6;
        double dec_packet = dec / ((double)n * packets) * 1e6;
        printf("%-9d %11.1f%% %12.1f %8.1f %8.2fx %9.1f %11.1f %6.1f KiB\n", n, 100 * cpu / wall,
               per_packet, dec_packet, per_packet / dec_packet, 1000 * quantile(&h0, &h1, 0.5),
               1000 * quantile(&h0, &h1, 0.99), (double)(rss1 - rss0) / n);
        for (int i = 0; i < n; i++)
            wsc_close(&c[i]);
        wsc_wait(&w, 1.0, NULL, NULL);
        for (int i = 0; i < n; i++)
            wsc_client_free(&c[i]);
        free(c);
        wsc_world_free(&w);
        usleep(500000);
    }
    printf("(us/packet: daemon CPU per 20 ms packet received, all of it: network, decode, "
           "prosody, inference, decisions; decode: libopus alone on the same packets; "
           "p50/p99: upper bounds of the histogram buckets)\n");
    double secs;
    daemon_stop(&d, &secs);
    for (int i = 0; i < nrec; i++)
        av_opus_stream_free(&rec[i]);
    return 0;
}
