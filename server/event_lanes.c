/* event_lanes: a room's gesture events on their way to its lanes (see event_lanes.h). */
#include "event_lanes.h"

#include <stdlib.h>
#include <string.h>

int avd_lanes_push(avd_lanes *q, const avp_event *ev, uint64_t now_us)
{
    if (q->n == q->cap) {
        int cap = q->cap ? q->cap * 2 : 64;
        avp_event *e = realloc(q->ev, (size_t)cap * sizeof *e);
        if (e)
            q->ev = e;
        uint64_t *t = e ? realloc(q->at_us, (size_t)cap * sizeof *t) : NULL;
        if (!t)
            return -1;
        q->at_us = t;
        q->cap = cap;
    }
    q->ev[q->n] = *ev;
    q->at_us[q->n++] = now_us;
    return 0;
}

int avd_lanes_unsent(const avd_lanes *q, int lane, int *first)
{
    *first = (int)(q->sent[lane] - q->base);
    return q->n - *first;
}

int avd_lanes_waiting(const avd_lanes *q, unsigned done)
{
    for (int l = 0; l < AVD_LANES; l++)
        if (!(done >> l & 1) && q->sent[l] < q->base + (uint64_t)q->n)
            return 1;
    return 0;
}

/* Drops the events every lane has been sent. */
static void drop_sent(avd_lanes *q)
{
    uint64_t low = q->sent[0];
    for (int l = 1; l < AVD_LANES; l++)
        low = q->sent[l] < low ? q->sent[l] : low;
    int k = (int)(low - q->base);
    if (k <= 0)
        return;
    memmove(q->ev, q->ev + k, (size_t)(q->n - k) * sizeof *q->ev);
    memmove(q->at_us, q->at_us + k, (size_t)(q->n - k) * sizeof *q->at_us);
    q->n -= k;
    q->base = low;
}

void avd_lanes_mark_sent(avd_lanes *q, int lane)
{
    q->sent[lane] = q->base + (uint64_t)q->n;
    drop_sent(q);
}

/* A lane that was sent a dropped event has one fewer behind its cursor:
 * the events after it move down one place. */
void avd_lanes_remove_avatar(avd_lanes *q, uint32_t avatar)
{
    int k = 0;
    for (int i = 0; i < q->n; i++) {
        if (q->ev[i].avatar != avatar) {
            q->ev[k] = q->ev[i];
            q->at_us[k++] = q->at_us[i];
            continue;
        }
        for (int l = 0; l < AVD_LANES; l++)
            if (q->sent[l] > q->base + (uint64_t)k)
                q->sent[l]--;
    }
    q->n = k;
}

void avd_lanes_drop_all(avd_lanes *q)
{
    q->base += (uint64_t)q->n;
    q->n = 0;
    for (int l = 0; l < AVD_LANES; l++)
        q->sent[l] = q->base;
}

void avd_lanes_free(avd_lanes *q)
{
    free(q->ev);
    free(q->at_us);
    memset(q, 0, sizeof *q);
}
