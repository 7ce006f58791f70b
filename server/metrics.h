/* metrics: the daemon's counters and latency histograms, served at /metrics
 * in the Prometheus text format.
 *
 * Counters and histogram buckets are C11 atomics, so worker threads record
 * without locks; the loop thread renders them on request. One global
 * instance: a daemon has one set of figures.
 */
#ifndef AVD_METRICS_H
#define AVD_METRICS_H

#include <stdatomic.h>
#include <stddef.h>

/* Latency buckets, in seconds (upper bounds; +Inf implied). */
#define AVD_HIST_BUCKETS 14

typedef struct avd_hist {
    const char *name, *help;
    atomic_ullong bucket[AVD_HIST_BUCKETS + 1];
    atomic_ullong count;
    atomic_ullong sum_ns;
} avd_hist;

#define AVD_REFUSAL_KINDS_MAX 8 /* admission.h's reasons */

typedef struct avd_metrics {
    atomic_llong connections, speakers, listeners, rooms;  /* gauges */
    atomic_llong sockets;            /* gauge: accepted sockets, HTTP or WebSocket (admission.h) */
    atomic_ullong refused_by[AVD_REFUSAL_KINDS_MAX]; /* by avd_refusal */
    atomic_ullong connections_total, connections_refused;
    atomic_ullong audio_frames_in, bad_frames, events_out, decisions;
    atomic_ullong queue_drops, coalesced, merged_frames, batched_texts, slow_disconnects, relayed_frames;
    atomic_ullong keywords;          /* keyword messages sent (issue 10) */
    atomic_ullong keyword_audio_dropped; /* packets a lagging spotter skipped (spotter.h) */
    atomic_ullong errors_sent, rate_limited;
    atomic_ullong writable_renewed;  /* WRITEABLE asks that got no callback for a second */
    atomic_ullong reloads_ok, reloads_failed;          /* SIGHUP (reload.c) */
    atomic_ullong switches, switch_failures, stale_events;
    /* RTP ingest (rtp_ingest.h, issue 20) */
    atomic_llong rtp_streams;        /* gauge: declared streams */
    atomic_ullong rtp_packets, rtp_batches, rtp_malformed, rtp_undeclared, rtp_wrong_payload_type;
    atomic_ullong rtp_duplicates, rtp_late, rtp_lost, rtp_fec, rtp_rate_limited;
    avd_hist audio, decision, packet_to_event;
    avd_hist batch_wait, send_queue;  /* an event's way out: room batch, then session queue */
    /* cluster mode (cluster.h); rendered only when it is on */
    atomic_int cluster_enabled;
    atomic_llong cluster_connected, cluster_remote_avatars;        /* gauges */
    atomic_llong cluster_nodes, cluster_speakers, cluster_listeners; /* the whole cluster */
    atomic_ullong cluster_reconnects, cluster_published, cluster_received;
    avd_hist cluster_latency;
} avd_metrics;

extern avd_metrics avd_stats;

void avd_metrics_init(void);
void avd_hist_record(avd_hist *h, double seconds);
/* Renders everything into a malloc'd string. */
char *avd_metrics_render(size_t *len);

#endif
