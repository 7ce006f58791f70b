/* gesture_events: what the integration tests of issue 10 read from an
 * events stream — which gesture a segment belongs to and how fast its hands
 * move — from the room's own library.
 *
 * The controller file (AVATAR_FIXTURE_CONTROLLER) names its library; a
 * segment's gesture is the first `_`-separated token of its clip's name
 * ("point_left_01" → "point"), which is how the controller's semantic
 * gestures were grouped. Events are collected from a listener's binary
 * frames (avp_events_decode), in arrival order.
 */
#ifndef GESTURE_EVENTS_H
#define GESTURE_EVENTS_H

#include "av_controller.h"
#include "av_kinematics.h"
#include "av_library.h"
#include "av_proto.h"
#include "ws_client.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

typedef struct ge_library {
    av_controller ctl;
    av_library lib;
    int ok;
} ge_library;

static inline int ge_library_load(ge_library *g)
{
    av_error err;
    memset(g, 0, sizeof *g);
    const char *path = getenv("AVATAR_FIXTURE_CONTROLLER");
    if (!path || av_controller_load(&g->ctl, path, &err) != 0 ||
        av_library_load(&g->lib, g->ctl.library_path, &err) != 0) {
        fprintf(stderr, "gesture_events: %s\n", path ? err.msg : "no AVATAR_FIXTURE_CONTROLLER");
        return -1;
    }
    g->ok = 1;
    return 0;
}

static inline void ge_library_free(ge_library *g)
{
    if (g->ok) {
        av_library_free(&g->lib);
        av_controller_free(&g->ctl);
    }
    g->ok = 0;
}

/* 1 if segment belongs to a clip of gesture `name`. */
static inline int ge_segment_is(const ge_library *g, uint32_t segment, const char *name)
{
    if ((int)segment >= g->lib.nsegments)
        return 0;
    const char *clip = g->lib.clips[g->lib.segments[segment].clip].name;
    size_t n = strlen(name);
    return strncmp(clip, name, n) == 0 && (clip[n] == '_' || clip[n] == '\0');
}

static inline const char *ge_clip_of(const ge_library *g, uint32_t segment)
{
    return (int)segment < g->lib.nsegments ? g->lib.clips[g->lib.segments[segment].clip].name
                                           : "?";
}

/* A segment's mean hand speed, m/s (its velocity parameter is log-scale). */
static inline double ge_segment_speed(const ge_library *g, uint32_t segment)
{
    return (int)segment < g->lib.nsegments ? exp(g->lib.segments[segment].raw[AV_P_V]) : 0;
}

/* One decoded event and when its frame arrived (wsc_now). */
typedef struct ge_event {
    avp_event ev;
    double at;
} ge_event;

/* Events of `avatar` in c's frames from message index `from` on; writes up
 * to max, returns how many. */
static inline int ge_events(const wsc_client *c, int from, uint32_t avatar, ge_event *out,
                            int max)
{
    static avp_event ev[AVP_EVENTS_MAX];
    int n = 0;
    for (int i = from < 0 ? 0 : from; i < c->nmsgs && n < max; i++) {
        const wsc_msg *m = &c->msgs[i];
        size_t k;
        avp_error e;
        if (!m->binary || m->data[0] != AVP_FRAME_EVENTS ||
            avp_events_decode(m->data, m->len, ev, AVP_EVENTS_MAX, &k, &e) != 0)
            continue;
        for (size_t j = 0; j < k && n < max; j++)
            if (ev[j].avatar == avatar)
                out[n++] = (ge_event){ev[j], m->at};
    }
    return n;
}

/* The first event of `avatar` from message `from` on with all of `flags`; -1: none. */
static inline int ge_find_flagged(const wsc_client *c, int from, uint32_t avatar, uint16_t flags,
                                  ge_event *out)
{
    static ge_event ev[4096];
    int n = ge_events(c, from, avatar, ev, 4096);
    for (int i = 0; i < n; i++)
        if ((ev[i].ev.flags & flags) == flags) {
            *out = ev[i];
            return i;
        }
    return -1;
}

#endif
