/* metrics: Prometheus text rendering of the daemon's figures (see metrics.h). */
#include "metrics.h"
#include "refusal.h"
#include "socket_events.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

avd_metrics avd_stats;

static const double BOUNDS[AVD_HIST_BUCKETS] = {
    0.00001, 0.00002, 0.00005, 0.0001, 0.0002, 0.0005, 0.001,
    0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.5};

static void hist_init(avd_hist *h, const char *name, const char *help)
{
    h->name = name;
    h->help = help;
}

void avd_metrics_init(void)
{
    memset(&avd_stats, 0, sizeof avd_stats);
    hist_init(&avd_stats.audio, "avatar_stage_audio_seconds",
              "worker time per audio packet: Opus decode and prosody");
    hist_init(&avd_stats.decision, "avatar_stage_decision_seconds",
              "worker time per decision: pending CRF steps and the policy");
    hist_init(&avd_stats.packet_to_event, "avatar_packet_to_event_seconds",
              "audio packet arrival to gesture event ready");
    hist_init(&avd_stats.batch_wait, "avatar_event_batch_wait_seconds",
              "an event's wait in its room's batch (event_batch_ms) before the room sends it");
    hist_init(&avd_stats.send_queue, "avatar_event_send_queue_seconds",
              "an events frame's wait in a listener's send queue until the socket takes it");
    hist_init(&avd_stats.cluster_latency, "avatar_cluster_message_seconds",
              "a cluster message's publish on its node to its arrival here (Redis hop)");
}

void avd_hist_record(avd_hist *h, double s)
{
    int b = 0;
    while (b < AVD_HIST_BUCKETS && s > BOUNDS[b])
        b++;
    atomic_fetch_add_explicit(&h->bucket[b], 1, memory_order_relaxed);
    atomic_fetch_add_explicit(&h->count, 1, memory_order_relaxed);
    atomic_fetch_add_explicit(&h->sum_ns, (unsigned long long)(s * 1e9), memory_order_relaxed);
}

typedef struct out { char *s; size_t len, cap; } out;

static void put(out *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void put(out *o, const char *fmt, ...)
{
    for (;;) {
        va_list ap;
        va_start(ap, fmt);
        int n = vsnprintf(o->s ? o->s + o->len : NULL, o->s ? o->cap - o->len : 0, fmt, ap);
        va_end(ap);
        if (n < 0)
            return;
        if (o->s && o->len + (size_t)n < o->cap) {
            o->len += (size_t)n;
            return;
        }
        size_t cap = o->cap ? o->cap * 2 : 8192;
        while (cap <= o->len + (size_t)n)
            cap *= 2;
        char *s = realloc(o->s, cap);
        if (!s)
            return;
        o->s = s;
        o->cap = cap;
    }
}

static void metric(out *o, const char *name, const char *type, const char *help,
                   long long value)
{
    put(o, "# HELP %s %s\n# TYPE %s %s\n%s %lld\n", name, help, name, type, name, value);
}

static void hist(out *o, avd_hist *h)
{
    put(o, "# HELP %s %s\n# TYPE %s histogram\n", h->name, h->help, h->name);
    unsigned long long cum = 0;
    for (int b = 0; b <= AVD_HIST_BUCKETS; b++) {
        cum += atomic_load(&h->bucket[b]);
        if (b < AVD_HIST_BUCKETS)
            put(o, "%s_bucket{le=\"%g\"} %llu\n", h->name, BOUNDS[b], cum);
        else
            put(o, "%s_bucket{le=\"+Inf\"} %llu\n", h->name, cum);
    }
    put(o, "%s_sum %.9f\n%s_count %llu\n", h->name, atomic_load(&h->sum_ns) * 1e-9, h->name,
        (unsigned long long)atomic_load(&h->count));
}

static void render_cluster(out *o, avd_metrics *m)
{
    metric(o, "avatar_cluster_connected", "gauge", "1 while both Redis connections are up", atomic_load(&m->cluster_connected));
    metric(o, "avatar_cluster_reconnects_total", "counter", "recoveries from a lost Redis connection", (long long)atomic_load(&m->cluster_reconnects));
    metric(o, "avatar_cluster_published_total", "counter", "messages published to room channels", (long long)atomic_load(&m->cluster_published));
    metric(o, "avatar_cluster_received_total", "counter", "messages received from other nodes", (long long)atomic_load(&m->cluster_received));
    metric(o, "avatar_cluster_remote_avatars", "gauge", "avatars here served by other nodes", atomic_load(&m->cluster_remote_avatars));
    metric(o, "avatar_cluster_nodes", "gauge", "live nodes, this one included", atomic_load(&m->cluster_nodes));
    metric(o, "avatar_cluster_speakers", "gauge", "speakers on all live nodes", atomic_load(&m->cluster_speakers));
    metric(o, "avatar_cluster_listeners", "gauge", "listeners on all live nodes", atomic_load(&m->cluster_listeners));
    hist(o, &m->cluster_latency);
}

static void render_rtp(out *o, avd_metrics *m)
{
    metric(o, "avatar_rtp_streams", "gauge", "RTP streams declared by gateways", atomic_load(&m->rtp_streams));
    metric(o, "avatar_rtp_packets_total", "counter", "UDP datagrams received on rtp.listen", (long long)atomic_load(&m->rtp_packets));
    metric(o, "avatar_rtp_batches_total", "counter", "recvmmsg calls that brought datagrams", (long long)atomic_load(&m->rtp_batches));
    metric(o, "avatar_rtp_malformed_total", "counter", "datagrams dropped: not RTP carrying one Opus packet", (long long)atomic_load(&m->rtp_malformed));
    metric(o, "avatar_rtp_undeclared_total", "counter", "RTP packets dropped: no stream declared for their (source address, SSRC)", (long long)atomic_load(&m->rtp_undeclared));
    metric(o, "avatar_rtp_wrong_payload_type_total", "counter", "RTP packets dropped: a payload type other than the stream's", (long long)atomic_load(&m->rtp_wrong_payload_type));
    metric(o, "avatar_rtp_duplicates_total", "counter", "RTP packets dropped as duplicates", (long long)atomic_load(&m->rtp_duplicates));
    metric(o, "avatar_rtp_late_total", "counter", "RTP packets dropped for coming after their place in the stream", (long long)atomic_load(&m->rtp_late));
    metric(o, "avatar_rtp_lost_total", "counter", "RTP packets given up as lost (concealed, or a gap)", (long long)atomic_load(&m->rtp_lost));
    metric(o, "avatar_rtp_fec_total", "counter", "lost RTP packets concealed with the next packet's in-band FEC", (long long)atomic_load(&m->rtp_fec));
    metric(o, "avatar_rtp_rate_limited_total", "counter", "RTP packets dropped for coming faster than real time", (long long)atomic_load(&m->rtp_rate_limited));
}

char *avd_metrics_render(size_t *len)
{
    out o = {0};
    avd_metrics *m = &avd_stats;
    metric(&o, "avatar_connections", "gauge", "open WebSocket sessions", atomic_load(&m->connections));
    metric(&o, "avatar_speakers", "gauge", "sessions speaking", atomic_load(&m->speakers));
    metric(&o, "avatar_listeners", "gauge", "sessions listening", atomic_load(&m->listeners));
    metric(&o, "avatar_rooms", "gauge", "rooms open", atomic_load(&m->rooms));
    metric(&o, "avatar_connections_total", "counter", "sessions accepted", (long long)atomic_load(&m->connections_total));
    metric(&o, "avatar_connections_refused_total", "counter", "connections refused", (long long)atomic_load(&m->connections_refused));
    metric(&o, "avatar_sockets", "gauge", "accepted sockets open, HTTP or WebSocket, from accept on (max_connections bounds them)", atomic_load(&m->sockets));
    put(&o, "# HELP avatar_refusals_total connections refused, by reason (PROTOCOL.md, Refused connections)\n"
        "# TYPE avatar_refusals_total counter\n");
    for (int r = 1; r < AVD_REFUSE_KINDS; r++)
        put(&o, "avatar_refusals_total{reason=\"%s\"} %llu\n", avd_refusal_name((avd_refusal)r),
            (unsigned long long)atomic_load(&m->refused_by[r]));
    metric(&o, "avatar_audio_frames_in_total", "counter", "audio frames received", (long long)atomic_load(&m->audio_frames_in));
    metric(&o, "avatar_bad_frames_total", "counter", "malformed frames dropped", (long long)atomic_load(&m->bad_frames));
    metric(&o, "avatar_events_out_total", "counter", "gesture events sent", (long long)atomic_load(&m->events_out));
    metric(&o, "avatar_decisions_total", "counter", "controller decisions", (long long)atomic_load(&m->decisions));
    metric(&o, "avatar_queue_drops_total", "counter", "messages dropped from full queues", (long long)atomic_load(&m->queue_drops));
    metric(&o, "avatar_coalesced_total", "counter", "events replaced by a newer one for a slow client", (long long)atomic_load(&m->coalesced));
    metric(&o, "avatar_merged_frames_total", "counter", "events frames merged into one still queued for a client", (long long)atomic_load(&m->merged_frames));
    metric(&o, "avatar_batched_texts_total", "counter", "text messages joined to one still queued for a client (hello.batch)", (long long)atomic_load(&m->batched_texts));
    metric(&o, "avatar_slow_disconnects_total", "counter", "clients cut for staying over their send queue", (long long)atomic_load(&m->slow_disconnects));
    metric(&o, "avatar_relayed_frames_total", "counter", "voice frames relayed to listeners", (long long)atomic_load(&m->relayed_frames));
    metric(&o, "avatar_keywords_total", "counter", "spoken keywords spotted", (long long)atomic_load(&m->keywords));
    metric(&o, "avatar_keyword_audio_dropped_total", "counter", "audio packets the keyword spotters skipped for lagging over 2 s behind (spotting runs below the controllers)", (long long)atomic_load(&m->keyword_audio_dropped));
    metric(&o, "avatar_errors_sent_total", "counter", "error messages sent", (long long)atomic_load(&m->errors_sent));
    metric(&o, "avatar_writable_renewed_total", "counter", "asks for a WRITEABLE callback renewed after a second without one", (long long)atomic_load(&m->writable_renewed));
    avd_sockev_state seam = avd_sockev_get_state();
    put(&o, "# HELP avatar_socket_seam which parts of the socket-event seam (server/net/socket_events.h) are on (1) or off (0, with the reason)\n"
        "# TYPE avatar_socket_seam gauge\n"
        "avatar_socket_seam{part=\"poll_modify\",off_reason=\"%s\"} %d\n"
        "avatar_socket_seam{part=\"write_first\",off_reason=\"%s\"} %d\n",
        seam.poll_modify_off ? seam.poll_modify_off : "", seam.poll_modify,
        seam.write_first_off ? seam.write_first_off : "", seam.write_first);
    avd_sockev_stats pm = avd_sockev_get_stats(); /* loop thread */
    metric(&o, "avatar_poll_changes_in_place_total", "counter", "socket event-mask changes made with one epoll_ctl (server/net/poll_modify.c)", (long long)pm.modified);
    metric(&o, "avatar_poll_changes_unneeded_total", "counter", "socket event-mask changes asked for that changed nothing (no syscall)", (long long)pm.unchanged);
    metric(&o, "avatar_poll_changes_libuv_total", "counter", "socket event-mask changes left to libuv's uv_poll_start", (long long)pm.passed);
    metric(&o, "avatar_poll_changes_foreign_total", "counter", "socket event-mask changes for sockets the seam does not own (hiredis's): libuv's", (long long)pm.foreign);
    metric(&o, "avatar_write_first_presumed_total", "counter", "requests for POLLOUT answered by one poll() per loop turn instead of epoll_ctl (server/net/write_first.c)", (long long)pm.presumed);
    metric(&o, "avatar_write_first_writable_total", "counter", "... of them writable at once: the writable callback in the same turn", (long long)pm.writable);
    metric(&o, "avatar_write_first_not_writable_total", "counter", "... of them with a full socket: given to epoll", (long long)pm.not_writable);
    metric(&o, "avatar_write_first_forgotten_total", "counter", "... of them withdrawn, stopped or closed before their turn", (long long)pm.forgotten);
    metric(&o, "avatar_rate_limited_total", "counter", "audio packets dropped for coming faster than real time", (long long)atomic_load(&m->rate_limited));
    put(&o, "# HELP avatar_reloads_total config reloads (SIGHUP), by outcome\n# TYPE avatar_reloads_total counter\n"
        "avatar_reloads_total{result=\"ok\"} %llu\navatar_reloads_total{result=\"failed\"} %llu\n",
        (unsigned long long)atomic_load(&m->reloads_ok), (unsigned long long)atomic_load(&m->reloads_failed));
    metric(&o, "avatar_controller_switches_total", "counter", "speakers moved to a reloaded controller", (long long)atomic_load(&m->switches));
    metric(&o, "avatar_controller_switch_failures_total", "counter", "speakers that could not switch and kept their controller", (long long)atomic_load(&m->switch_failures));
    metric(&o, "avatar_stale_events_total", "counter", "events of a replaced library not sent after a reload", (long long)atomic_load(&m->stale_events));
    hist(&o, &m->audio);
    hist(&o, &m->decision);
    hist(&o, &m->packet_to_event);
    hist(&o, &m->batch_wait);
    hist(&o, &m->send_queue);
    if (atomic_load(&m->cluster_enabled))
        render_cluster(&o, m);
    render_rtp(&o, m); /* RTP ingest (issue 20) */
    if (len)
        *len = o.len;
    return o.s;
}
