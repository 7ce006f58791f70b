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

typedef struct avd_metrics {
    atomic_llong connections, speakers, listeners, rooms;  /* gauges */
    atomic_ullong connections_total, connections_refused;
    atomic_ullong audio_frames_in, bad_frames, events_out, decisions;
    atomic_ullong queue_drops, coalesced, slow_disconnects, relayed_frames;
    atomic_ullong keywords;          /* keyword messages sent (issue 10) */
    atomic_ullong errors_sent, rate_limited;
    avd_hist audio, decision, packet_to_event;
} avd_metrics;

extern avd_metrics avd_stats;

void avd_metrics_init(void);
void avd_hist_record(avd_hist *h, double seconds);
/* Renders everything into a malloc'd string. */
char *avd_metrics_render(size_t *len);

#endif
