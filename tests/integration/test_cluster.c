/* test_cluster: two real daemons (nodes a and b) sharing a room over a real
 * redis-server this test starts on a loopback port. A speaker on node a
 * talks real speech (LibriVox) at real-time pace; a listener on node b receives the same
 * gesture events (same avatar id, segments, frames and start times) as a
 * listener on node a, and the extra time the b path takes is measured and
 * printed (p50/p99); a late joiner on b gets a's avatar in `welcome`; Redis
 * killed for 2 s and restarted: a's room goes on meanwhile and the flow to b
 * resumes; node a killed: its avatar leaves on b within the presence timeout.
 * Node b's listener also hears a's speakers: every relay frame, in order;
 * max_speakers_per_room counts the remote avatars. Remote events wait in node
 * b's flush lanes like local ones: node a's event messages, published again
 * a millisecond apart, wait for their lane turns in a room of 160 listeners.
 * Skips (77) without redis-server, and fails so under CI=true. */
#include "av_test.h"
#include "speech_fixture.h"
#include "daemon_fixture.h"
#include "ws_client.h"
#include "gesture_events.h"

#include "av_audio_file.h"
#include "av_opus.h"
#include "av_proto.h"

#include <jansson.h>
#include <fcntl.h>

#define PRESENCE_TTL_S 2
#define MAX_SPEAKERS 21 /* limits.max_speakers_per_room: counts the room's avatars on every node */
#define NVOICES 20      /* speakers whose voices b's listener must hear, none lost */

static wsc_world world;
static daemon_proc node_a, node_b;
static pid_t redis_pid;
static int redis_port;
static const char *dir;

/* ==== Redis ==== */

static int free_port(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    socklen_t n = sizeof a;
    int port = -1;
    if (bind(fd, (struct sockaddr *)&a, sizeof a) == 0 &&
        getsockname(fd, (struct sockaddr *)&a, &n) == 0)
        port = ntohs(a.sin_port);
    close(fd);
    return port;
}

/* A connection to the test's redis-server, or -1. */
static int redis_connect(void)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons((uint16_t)redis_port)};
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

/* 1 when redis answers PING on its port. */
static int redis_ping(void)
{
    int fd = redis_connect();
    char buf[64] = "";
    int ok = fd >= 0 && write(fd, "PING\r\n", 6) == 6;
    struct pollfd p = {fd, POLLIN, 0};
    ok = ok && poll(&p, 1, 1000) == 1 && read(fd, buf, sizeof buf - 1) > 0 && !strncmp(buf, "+PONG", 5);
    close(fd);
    return ok;
}

static int start_redis(void)
{
    char port[16];
    snprintf(port, sizeof port, "%d", redis_port);
    pid_t parent = getpid();
    redis_pid = fork();
    if (redis_pid == 0) {
        harness_die_with_parent(parent);
        int null = open("/dev/null", O_WRONLY);
        dup2(null, 1);
        dup2(null, 2);
        execlp("redis-server", "redis-server", "--port", port, "--bind", "127.0.0.1", "--save", "",
               "--appendonly", "no", "--dir", dir, (char *)NULL);
        _exit(127);
    }
    for (int i = 0; i < 100; i++) {
        if (redis_ping())
            return 0;
        usleep(50000);
    }
    return -1;
}

static void kill_redis(void)
{
    if (redis_pid > 0) {
        kill(redis_pid, SIGKILL);
        waitpid(redis_pid, NULL, 0);
    }
    redis_pid = 0;
}

/* Whatever way the test ends (a fixture missing exits at once), no
 * redis-server or node outlives it. */
static void cleanup_at_exit(void)
{
    kill_redis();
    daemon_proc *nodes[] = {&node_a, &node_b};
    for (int i = 0; i < 2; i++)
        if (nodes[i]->pid > 0 && waitpid(nodes[i]->pid, NULL, WNOHANG) == 0) {
            kill(nodes[i]->pid, SIGKILL);
            waitpid(nodes[i]->pid, NULL, 0);
        }
}

static void need_redis_server(void)
{
    if (system("command -v redis-server >/dev/null 2>&1") == 0)
        return;
    const char *ci = getenv("CI");
    if (ci && strcmp(ci, "true") == 0) {
        fprintf(stderr, "FAIL: redis-server is missing, and CI=true requires it (setup.sh "
                "installs it)\n");
        exit(1);
    }
    printf("SKIP: redis-server is missing (Debian: apt-get install redis-server)\n");
    exit(77);
}

/* ==== Nodes ==== */

static int start_node(daemon_proc *d, const char *name)
{
    fx_config c;
    fx_config_begin(&c);
    fx_config_add(&c, "\"workers\": 1, \"look_ahead_ms\": 150");
    fx_config_add(&c, "\"limits\": {\"max_speakers_per_room\": %d, \"connections_per_ip\": 1000}",
                  MAX_SPEAKERS);
    fx_config_add(&c, "\"cluster\": {\"enabled\": true, \"redis\": \"redis://127.0.0.1:%d\","
                  " \"node\": \"%s\", \"presence_ttl_s\": %d}", redis_port, name, PRESENCE_TTL_S);
    fx_config_room(&c, "lobby", NULL);
    fx_config_room(&c, "hall", "\"voice_relay\": false");
    return fx_daemon_start(d, &c, name);
}

/* Waits until the node's /metrics says both Redis connections are up (or down). */
static int wait_connected(const daemon_proc *d, long want, double secs)
{
    double end = wsc_now() + secs;
    while (wsc_now() < end) {
        if (daemon_metric(d->port, "avatar_cluster_connected") == want)
            return 1;
        wsc_wait(&world, 0.1, NULL, NULL);
    }
    return 0;
}

/* ==== Clients ==== */

static void connect_in(wsc_client *c, const daemon_proc *d, const char *room, const char *role,
                       const char *avatar)
{
    world.port = d->port;
    wsc_connect(&world, c, NULL);
    fx_hello(c, room, role, avatar, NULL);
}

static void connect_to(wsc_client *c, const daemon_proc *d, const char *role, const char *avatar)
{
    connect_in(c, d, "lobby", role, avatar);
}

typedef struct want { wsc_client *c; const char *needle; int from; } want;

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, w->from, w->needle) >= 0 || w->c->closed;
}

static int wait_text(wsc_client *c, const char *needle, int from, double secs)
{
    want w = {c, needle, from};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, from, needle);
}

static json_t *welcome_of(wsc_client *c)
{
    int i = wait_text(c, "\"welcome\"", 0, 5);
    return i >= 0 ? json_loads((const char *)c->msgs[i].data, 0, NULL) : NULL;
}

/* The welcome's avatar object with this id, or NULL. */
static json_t *welcome_avatar(json_t *w, uint32_t id)
{
    json_t *list = json_object_get(json_object_get(w, "room"), "avatars"), *a;
    size_t i;
    json_array_foreach(list, i, a)
        if (json_integer_value(json_object_get(a, "id")) == id)
            return a;
    return NULL;
}

/* Real speech, Opus-encoded like a voice client (24 kb/s, 20 ms). */
static av_opus_stream speech;

/* Each speaker sends `count` packets from packet `first` (its own part of
 * the speech) at real-time pace. */
static void talk(wsc_client **sp, int nsp, int first, int count)
{
    double t0 = wsc_now();
    for (int p = 0; p < count; p++) {
        for (int s = 0; s < nsp; s++) {
            int k = (first + p + s * 997) % speech.npackets;
            wsc_send_audio(sp[s], speech.data + speech.offset[k], (size_t)speech.len[k],
                           (uint32_t)(first + p), p == count - 1, 960);
        }
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
}

/* ==== Event streams ==== */

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

#define MAXEV 4096
static ge_event ev_a[MAXEV], ev_b[MAXEV];

/* b's listener got exactly a's events (same avatar ids, segments, frames,
 * start times) of the given avatars, from start time `since` on; prints the
 * added latency of the b path. */
static void compare_streams(const wsc_client *la, const wsc_client *lb, const uint32_t *ids,
                            int nids, uint64_t since, const char *label)
{
    static double lat[MAXEV];
    int matched = 0, mismatched = 0, considered = 0;
    for (int s = 0; s < nids; s++) {
        int na = ge_events(la, 0, ids[s], ev_a, MAXEV), nb = ge_events(lb, 0, ids[s], ev_b, MAXEV);
        for (int i = 0; i < na; i++) {
            if (ev_a[i].ev.start_time < since)
                continue;
            considered++;
            int found = -1;
            for (int k = 0; k < nb && found < 0; k++)
                if (ev_b[k].ev.start_time == ev_a[i].ev.start_time)
                    found = k;
            if (found < 0 || matched == MAXEV)
                continue;
            const avp_event *x = &ev_a[i].ev, *y = &ev_b[found].ev;
            mismatched += x->segment != y->segment || x->frame != y->frame ||
                          x->flags != y->flags || x->audio_seq != y->audio_seq;
            lat[matched++] = (ev_b[found].at - ev_a[i].at) * 1000.0;
        }
    }
    CHECK(considered >= 5, "%s: node a's listener got %d events of the speakers", label, considered);
    CHECK(matched == considered, "%s: node b's listener got %d of node a's %d events", label,
          matched, considered);
    CHECK(mismatched == 0, "%s: %d events differ between the nodes", label, mismatched);
    if (matched) {
        qsort(lat, (size_t)matched, sizeof *lat, cmp_double);
        int p99 = (int)(0.99 * (matched - 1) + 0.5);
        printf("%s: cross-node added latency over %d events: p50 %.2f ms, p99 %.2f ms, "
               "max %.2f ms\n", label, matched, lat[matched / 2], lat[p99], lat[matched - 1]);
    }
}

/* ==== The scenario ==== */

typedef struct left_want { wsc_client *c; char needle[64]; int found; } left_want;

/* The sequence numbers of `avatar`'s relay frames c received, in order. */
static int relay_seqs(const wsc_client *c, uint32_t avatar, uint32_t *out, int max)
{
    int n = 0;
    for (int i = 0; i < c->nmsgs && n < max; i++) {
        const wsc_msg *m = &c->msgs[i];
        avp_relay r;
        avp_error e;
        if (m->binary && m->len && m->data[0] == AVP_FRAME_RELAY &&
            avp_relay_decode(m->data, m->len, &r, &e) == 0 && r.avatar == avatar)
            out[n++] = r.seq;
    }
    return n;
}

/* Node b's listener hears node a's speakers as node a's does: every relay
 * frame, in the same order (issue 23, item 17). */
static void compare_voices(const wsc_client *la, const wsc_client *lb, const uint32_t *ids, int nsp)
{
    static uint32_t sa[8192], sb[8192];
    int same = 0, total = 0, heard = 0;
    for (int s = 0; s < nsp; s++) {
        int na = relay_seqs(la, ids[s], sa, 8192), nb = relay_seqs(lb, ids[s], sb, 8192);
        total += na;
        heard += nb;
        same += na > 0 && na == nb && memcmp(sa, sb, (size_t)na * sizeof *sa) == 0;
    }
    CHECK(same == nsp && total > 100 * nsp,
          "node b's listener hears node a's %d speakers: %d relay frames of %d, all in order for "
          "%d speakers", nsp, heard, total, same);
    printf("cluster voices: %d speakers on node a, %d relay frames heard on a, %d on b, in the "
           "same order for %d\n", nsp, total, heard, same);
}


/* The index of b's `left` for the avatar, or -1. */
static int has_left(void *ud)
{
    left_want *w = ud;
    w->found = -1;
    for (int i = 0; i < w->c->nmsgs && w->found < 0; i++)
        if (!w->c->msgs[i].binary && strstr((const char *)w->c->msgs[i].data, "\"left\"") &&
            strstr((const char *)w->c->msgs[i].data, w->needle))
            w->found = i;
    return w->found >= 0;
}

/* ==== Remote events in the flush lanes ==== */

/* Room "hall" (no voice relay): node a's speakers, node b's listeners. With
 * 160 listeners node b's batch is 4.8 ms (30 us a listener, server.c) and its
 * 8 lanes take turns 0.6 ms apart. Node a publishes a few event messages a
 * second, too far apart to share a batch (its room is idle in between, and an
 * idle room's lanes all flush at once), so the test records them off Redis and
 * publishes them again a millisecond apart, as a busy node would. Through the
 * lanes, a lane's events then wait for its turn, up to the batch: node b's
 * avatar_event_batch_wait_seconds counts waits over a millisecond. Sent on
 * arrival instead (every lane at once), an event waits only while its message
 * is read, microseconds. (Counting frames would not tell the two apart: a
 * listener's send queue merges events frames that wait in it, session.c.) */
#define HALL_LISTENERS 160
#define HALL_SPEAKERS 12
#define HALL_CHANNEL "avatar:room:hall"
#define LANE_WAIT_S "0.001" /* a histogram bound (metrics.c): over a lane step */
#define LANE_WAITS 8        /* at least so many of them: a lane cycle's turns */
#define PUBLISHES 300
#define PUBLISH_GAP_US 1000 /* under a lane step: every lane has events at each turn */
#define MAXMSGS 512

/* Reads what fd has until it stays quiet for `quiet` seconds (at most 5 s);
 * returns the bytes, NUL-terminated (malloc'd), *len their count. */
static char *read_quiet(int fd, double quiet, size_t *len)
{
    size_t cap = 1 << 16, n = 0;
    char *buf = malloc(cap);
    double end = wsc_now() + 5;
    struct pollfd p = {fd, POLLIN, 0};
    while (wsc_now() < end && poll(&p, 1, (int)(quiet * 1000)) == 1) {
        if (cap - n < 4096)
            buf = realloc(buf, cap *= 2);
        ssize_t k = read(fd, buf + n, cap - n - 1);
        if (k <= 0)
            break;
        n += (size_t)k;
    }
    buf[n] = '\0';
    *len = n;
    return buf;
}

/* The payloads of node a's "ev" messages among a subscriber's RESP replies
 * (["message", channel, payload] arrays), with "s" (sent) set to `now_us`;
 * returns how many (malloc'd strings in out). */
static int node_a_events(const char *resp, size_t len, uint64_t now_us, char **out, int max)
{
    int n = 0;
    for (const char *p = resp; p < resp + len && n < max; ) {
        const char *m = strstr(p, "$7\r\nmessage\r\n");
        if (!m)
            break;
        const char *b = strchr(m + 13, '\r');          /* past the channel's $len */
        const char *c = b ? strchr(b + 2, '\r') : NULL; /* past the channel */
        if (!c || c[2] != '$')
            break;
        size_t plen = strtoul(c + 3, NULL, 10);
        const char *payload = strchr(c + 3, '\n') + 1;
        if (payload + plen > resp + len)
            break;
        json_t *j = json_loadb(payload, plen, 0, NULL);
        const char *type = json_string_value(json_object_get(j, "t"));
        const char *node = json_string_value(json_object_get(j, "n"));
        if (type && node && !strcmp(type, "ev") && !strcmp(node, "a")) {
            json_object_set_new(j, "s", json_integer((json_int_t)now_us));
            out[n++] = json_dumps(j, JSON_COMPACT);
        }
        json_decref(j);
        p = payload + plen;
    }
    return n;
}

/* PUBLISHes n messages on one connection, one every PUBLISH_GAP_US, as a
 * busy node would: the nmsgs in turn, again from the first when they run
 * out. Returns how many Redis took. */
static int publish_paced(char **msgs, int nmsgs, int n)
{
    int fd = redis_connect(), took = 0;
    char head[128];
    for (int i = 0; fd >= 0 && nmsgs > 0 && i < n; i++) {
        const char *msg = msgs[i % nmsgs];
        size_t len = strlen(msg);
        int h = snprintf(head, sizeof head, "*3\r\n$7\r\nPUBLISH\r\n$%zu\r\n%s\r\n$%zu\r\n",
                         strlen(HALL_CHANNEL), HALL_CHANNEL, len);
        if (write(fd, head, (size_t)h) != h || write(fd, msg, len) != (ssize_t)len ||
            write(fd, "\r\n", 2) != 2)
            break;
        usleep(PUBLISH_GAP_US);
    }
    if (fd >= 0) {
        size_t got;
        char *replies = read_quiet(fd, 0.3, &got);
        for (char *p = replies; (p = strchr(p, ':')); p++)
            took++;
        free(replies);
        close(fd);
    }
    return took;
}

/* A figure from a /metrics text, or -1. */
static long metric_in(const char *text, const char *name)
{
    char key[160];
    snprintf(key, sizeof key, "\n%s ", name);
    const char *p = strstr(text, key);
    return p ? atol(p + strlen(key)) : -1;
}

typedef struct lane_waits { long n, longer; } lane_waits;

/* Node d's batch waits so far: how many, and how many over LANE_WAIT_S. */
static lane_waits batch_waits(const daemon_proc *d)
{
    static char buf[1 << 17];
    if (http_get(d->port, "/metrics", buf, sizeof buf) != 200)
        return (lane_waits){-1, -1};
    long n = metric_in(buf, "avatar_event_batch_wait_seconds_count");
    long under = metric_in(buf, "avatar_event_batch_wait_seconds_bucket{le=\"" LANE_WAIT_S "\"}");
    return (lane_waits){n, n - under};
}

/* The events node a published again: (avatar, start time) pairs. */
typedef struct burst { int n; uint32_t avatar[MAXEV]; uint64_t start[MAXEV]; } burst;

static int in_burst(const burst *b, const avp_event *ev)
{
    for (int i = 0; i < b->n; i++)
        if (b->avatar[i] == ev->avatar && b->start[i] == ev->start_time)
            return 1;
    return 0;
}

/* Adds a message's events; returns how many it has. */
static int burst_add(burst *b, const char *msg)
{
    json_t *j = json_loads(msg, 0, NULL), *e;
    size_t i;
    json_array_foreach(json_object_get(j, "e"), i, e)
        if (b->n < MAXEV) {
            b->avatar[b->n] = (uint32_t)json_integer_value(json_array_get(e, 0));
            b->start[b->n++] = (uint64_t)json_integer_value(json_array_get(e, 4));
        }
    int n = (int)json_array_size(json_object_get(j, "e"));
    json_decref(j);
    return n;
}

/* The events frames c got from message `from` on with events of the burst,
 * and how many of the burst's events they held. */
static int burst_frames(const wsc_client *c, int from, const burst *b, int *events)
{
    static avp_event ev[AVP_EVENTS_MAX];
    int n = 0;
    *events = 0;
    for (int i = from; i < c->nmsgs; i++) {
        size_t k;
        avp_error e;
        if (!c->msgs[i].binary || c->msgs[i].data[0] != AVP_FRAME_EVENTS ||
            avp_events_decode(c->msgs[i].data, c->msgs[i].len, ev, AVP_EVENTS_MAX, &k, &e) != 0)
            continue;
        int mine = 0;
        for (size_t j = 0; j < k; j++)
            mine += in_burst(b, &ev[j]);
        n += mine > 0;
        *events += mine;
    }
    return n;
}

/* How many of the listeners got every event of the PUBLISHES (*sent of
 * them), and in how few and how many frames (*fmin, *fmax); frees msgs. */
static int burst_delivered(const wsc_client *ls, const int *from, char **msgs, int nmsgs,
                           int *sent, int *fmin, int *fmax)
{
    static burst b;
    int per_msg[MAXMSGS], all = 0;
    b.n = 0;
    *sent = 0;
    *fmin = 1 << 30;
    *fmax = 0;
    for (int i = 0; i < nmsgs; i++) {
        per_msg[i] = burst_add(&b, msgs[i]);
        free(msgs[i]);
    }
    for (int i = 0; nmsgs && i < PUBLISHES; i++)
        *sent += per_msg[i % nmsgs];
    for (int i = 0; i < HALL_LISTENERS; i++) {
        int k, f = burst_frames(&ls[i], from[i], &b, &k);
        all += k == *sent;
        *fmin = f < *fmin ? f : *fmin;
        *fmax = f > *fmax ? f : *fmax;
    }
    return all;
}

/* Remote events go through node b's flush lanes like local ones (issue 23,
 * item 17): node a's messages, published again 1 ms apart, wait for their
 * lane turns on node b (its batch-wait histogram), and every listener gets
 * every event once. */
static void test_remote_lanes(void)
{
    static wsc_client ls[HALL_LISTENERS], sp[HALL_SPEAKERS];
    wsc_client *spp[HALL_SPEAKERS];
    int welcomed = 0;
    for (int i = 0; i < HALL_LISTENERS; i++) {
        connect_in(&ls[i], &node_b, "hall", "listener", NULL);
        if (i % 20 == 19)
            wsc_wait(&world, 0.05, NULL, NULL);
    }
    for (int i = 0; i < HALL_LISTENERS; i++)
        welcomed += wait_text(&ls[i], "\"welcome\"", 0, 5) >= 0;
    CHECK(welcomed == HALL_LISTENERS, "node b welcomes %d listeners to hall (%d)", HALL_LISTENERS,
          welcomed);
    int sub = redis_connect();
    const char cmd[] = "*2\r\n$9\r\nSUBSCRIBE\r\n$16\r\n" HALL_CHANNEL "\r\n";
    CHECK(sub >= 0 && write(sub, cmd, sizeof cmd - 1) == (ssize_t)sizeof cmd - 1,
          "the test subscribes to %s", HALL_CHANNEL);
    for (int s = 0; s < HALL_SPEAKERS; s++) {
        char name[16];
        snprintf(name, sizeof name, "h%02d", s);
        connect_in(&sp[s], &node_a, "hall", "speaker", name);
        json_decref(welcome_of(&sp[s]));
        spp[s] = &sp[s];
    }
    wsc_wait(&world, 1.0, NULL, NULL); /* b learns of them */
    talk(spp, HALL_SPEAKERS, 2000, 200);
    wsc_wait(&world, 1.0, NULL, NULL); /* node b's room is idle again */

    size_t len;
    char *resp = read_quiet(sub, 0.2, &len);
    static char *msgs[MAXMSGS];
    int nmsgs = node_a_events(resp, len, (uint64_t)time(NULL) * 1000000u, msgs, MAXMSGS);
    free(resp);
    wsc_wait(&world, 0.5, NULL, NULL); /* the listeners take what the first time sent them */
    int from[HALL_LISTENERS];
    for (int i = 0; i < HALL_LISTENERS; i++)
        from[i] = ls[i].nmsgs;
    lane_waits w0 = batch_waits(&node_b);
    int took = publish_paced(msgs, nmsgs, PUBLISHES);
    wsc_wait(&world, 1.0, NULL, NULL);
    lane_waits w1 = batch_waits(&node_b);
    long n = w1.n - w0.n, longer = w1.longer - w0.longer;

    int fmin, fmax, sent, all = burst_delivered(ls, from, msgs, nmsgs, &sent, &fmin, &fmax);
    printf("cluster lanes: node a's %d event messages published again, %d of them 1 ms apart "
           "(%d events); each of node b's %d listeners got them in %d-%d frames; node b's batch "
           "waits meanwhile: %ld, %ld over %s s\n", nmsgs, PUBLISHES, sent, HALL_LISTENERS,
           fmin, fmax, n, longer, LANE_WAIT_S);
    CHECK(nmsgs >= 5 && took == PUBLISHES, "node a's %d event messages are published again (%d "
          "of %d)", nmsgs, took, PUBLISHES);
    CHECK(sent > 0 && all == HALL_LISTENERS, "all %d listeners of node b got the %d events (%d did)",
          HALL_LISTENERS, sent, all);
    CHECK(longer >= LANE_WAITS, "remote events waited for their lane turns on node b: %ld of %ld "
          "batch waits over %s s", longer, n, LANE_WAIT_S);

    close(sub);
    for (int s = 0; s < HALL_SPEAKERS; s++)
        wsc_close(&sp[s]);
    for (int i = 0; i < HALL_LISTENERS; i++)
        wsc_close(&ls[i]);
    wsc_wait(&world, 0.5, NULL, NULL);
    for (int s = 0; s < HALL_SPEAKERS; s++)
        wsc_client_free(&sp[s]);
    for (int i = 0; i < HALL_LISTENERS; i++)
        wsc_client_free(&ls[i]);
}

#define NSP 4

static void test_cluster(void)
{
    static const char *names[NSP] = {"alice", "bob", "carol", "dave"};
    wsc_client la, lb, sp[NSP], late, late2;
    wsc_client *spp[NSP];
    uint32_t ids[NSP];
    json_t *ws[NSP];
    connect_to(&la, &node_a, "listener", NULL);
    connect_to(&lb, &node_b, "listener", NULL);
    json_t *wa = welcome_of(&la), *wb = welcome_of(&lb);
    CHECK(wa && wb, "both listeners are welcomed");
    for (int s = 0; s < NSP; s++) {
        spp[s] = &sp[s];
        connect_to(&sp[s], &node_a, "speaker", names[s]);
        ws[s] = welcome_of(&sp[s]);
        ids[s] = (uint32_t)json_integer_value(json_object_get(ws[s], "avatar_id"));
        CHECK(ids[s] >> 22 != 0, "the avatar id %u carries node a's bits", ids[s]);
    }
    /* b's listener is told, with the same ids */
    int joined = 0;
    for (int s = 0; s < NSP; s++) {
        char needle[128];
        snprintf(needle, sizeof needle, "\"id\":%u,\"name\":\"%s\"", ids[s], names[s]);
        joined += wait_text(&lb, needle, 0, 5) >= 0 &&
                  strstr((const char *)lb.msgs[wait_text(&lb, needle, 0, 0)].data, "\"joined\"");
    }
    CHECK(joined == NSP, "node b's listener is told node a's %d speakers joined (%d)", NSP, joined);


    /* 8 s of speech: the same events on both nodes. */
    talk(spp, NSP, 0, 400);
    wsc_wait(&world, 1.0, NULL, NULL);
    compare_streams(&la, &lb, ids, NSP, 0, "cluster");
    compare_voices(&la, &lb, ids, NSP);

    /* 20 speakers on a: node b's listener hears every one of their frames. */
    static wsc_client more[NVOICES - NSP];
    wsc_client *v20[NVOICES];
    uint32_t id20[NVOICES];
    for (int s = 0; s < NVOICES; s++) {
        if (s < NSP) {
            v20[s] = &sp[s];
            id20[s] = ids[s];
            continue;
        }
        char name[16];
        snprintf(name, sizeof name, "v%02d", s);
        connect_to(&more[s - NSP], &node_a, "speaker", name);
        json_t *w = welcome_of(&more[s - NSP]);
        id20[s] = (uint32_t)json_integer_value(json_object_get(w, "avatar_id"));
        json_decref(w);
        v20[s] = &more[s - NSP];
    }
    wsc_wait(&world, 1.0, NULL, NULL); /* b learns of them (their joins come first anyway) */
    talk(v20, NVOICES, 1000, 250);
    wsc_wait(&world, 1.0, NULL, NULL);
    compare_voices(&la, &lb, id20, NVOICES);
    test_remote_lanes();
    /* max_speakers_per_room counts the remote avatars: with a's 20, node b
     * takes one more speaker (21) and refuses the next (configs/README.md). */
    wsc_client eve, fay;
    connect_to(&eve, &node_b, "speaker", "eve");
    json_t *we = welcome_of(&eve);
    connect_to(&fay, &node_b, "speaker", "fay");
    wsc_wait(&world, 3, is_closed, &fay);
    CHECK(we && fay.closed && fay.close_code == 4000 + AVP_ERR_ROOM_FULL,
          "node b: a 21st speaker of the room joins, a 22nd is room_full (close %d)", fay.close_code);
    json_decref(we);
    wsc_close(&eve);
    wsc_wait(&world, 0.5, NULL, NULL);
    wsc_client_free(&eve);
    wsc_client_free(&fay);
    for (int s = 0; s < NVOICES - NSP; s++)
        wsc_close(&more[s]);
    wsc_wait(&world, 2.2, NULL, NULL); /* their leaving reaches b, and a's presence (each second) */
    for (int s = 0; s < NVOICES - NSP; s++)
        wsc_client_free(&more[s]);

    CHECK(daemon_metric(node_b.port, "avatar_cluster_remote_avatars") == NSP,
          "node b's /metrics counts %d remote avatars", NSP);
    CHECK(daemon_metric(node_b.port, "avatar_cluster_received_total") > 0,
          "node b's /metrics counts received messages");
    CHECK(daemon_metric(node_a.port, "avatar_cluster_speakers") == NSP,
          "node a's /metrics counts the cluster's speakers");

    /* A late joiner on b: a's avatars, with their latest events, in welcome. */
    connect_to(&late, &node_b, "listener", NULL);
    json_t *wl = welcome_of(&late);
    int latest = 0;
    for (int s = 0; s < NSP; s++) {
        json_t *av = welcome_avatar(wl, ids[s]);
        int na = ge_events(&la, 0, ids[s], ev_a, MAXEV);
        latest += av && json_object_get(av, "start_time") && na > 0 &&
                  (uint64_t)json_integer_value(json_object_get(av, "start_time")) == ev_a[na - 1].ev.start_time &&
                  (uint32_t)json_integer_value(json_object_get(av, "segment")) == ev_a[na - 1].ev.segment;
    }
    CHECK(latest == NSP, "a late joiner on node b gets every avatar's latest event in welcome "
          "(%d of %d)", latest, NSP);
    CHECK(daemon_metric(node_a.port, "avatar_cluster_nodes") == 2, "node a sees 2 live nodes");

    /* Redis down for 2 s: node a's room goes on; then the flow to b resumes. */
    kill_redis();
    int before = ge_events(&la, 0, ids[0], ev_a, MAXEV);
    talk(spp, NSP, 400, 100);
    int during = ge_events(&la, 0, ids[0], ev_a, MAXEV);
    CHECK(during > before, "with Redis down, node a's listener still gets events (%d -> %d)",
          before, during);
    CHECK(daemon_metric(node_b.port, "avatar_cluster_connected") == 0, "node b knows Redis is down");
    CHECK(start_redis() == 0, "redis-server restarts");
    CHECK(wait_connected(&node_a, 1, 10) && wait_connected(&node_b, 1, 10),
          "both nodes reconnect to the restarted Redis");
    CHECK(daemon_metric(node_b.port, "avatar_cluster_reconnects_total") >= 1,
          "node b counts its reconnect");
    uint64_t resumed = (uint64_t)time(NULL) * 1000000u + 1000000u;
    talk(spp, NSP, 500, 150);
    wsc_wait(&world, 1.0, NULL, NULL);
    compare_streams(&la, &lb, ids, NSP, resumed, "cluster after the Redis restart");
    connect_to(&late2, &node_b, "listener", NULL);
    json_t *wl2 = welcome_of(&late2);
    CHECK(welcome_avatar(wl2, ids[0]) && welcome_avatar(wl2, ids[NSP - 1]),
          "after the restart a late joiner on b still gets node a's avatars");

    /* Node a dies: its avatars leave on b within the presence timeout. */
    left_want lw = {.c = &lb};
    snprintf(lw.needle, sizeof lw.needle, "\"avatar\":%u", ids[0]);
    CHECK(!has_left(&lw), "alice has not left b yet");
    double t0 = wsc_now();
    kill(node_a.pid, SIGKILL);
    int left = wsc_wait(&world, PRESENCE_TTL_S + 4, has_left, &lw);
    double took = wsc_now() - t0;
    CHECK(left, "node b announces alice left after node a died");
    printf("cluster: node a killed; its avatars left on b after %.2f s (presence_ttl_s %d)\n",
           took, PRESENCE_TTL_S);
    CHECK(took < PRESENCE_TTL_S + 2.5, "within the presence timeout (%.2f s)", took);
    wsc_wait(&world, 0.2, NULL, NULL);
    CHECK(daemon_metric(node_b.port, "avatar_cluster_remote_avatars") == 0,
          "node b has no remote avatars left");
    waitpid(node_a.pid, NULL, 0);
    close(node_a.out_fd);
    close(node_a.err_fd);

    json_decref(wa);
    json_decref(wb);
    json_decref(wl);
    json_decref(wl2);
    wsc_client *all[NSP + 4] = {&la, &lb, &late, &late2};
    for (int s = 0; s < NSP; s++) {
        json_decref(ws[s]);
        all[4 + s] = &sp[s];
    }
    for (int i = 0; i < NSP + 4; i++)
        wsc_close(all[i]);
    wsc_wait(&world, 0.3, NULL, NULL);
    for (int i = 0; i < NSP + 4; i++)
        wsc_client_free(all[i]);
}

/* Bad cluster keys stop the start with the key named; without a cluster
 * block /metrics has no cluster figures (nothing changes). */
static void test_cluster_config(void)
{
    static const struct { const char *block, *says; } bad[] = {
        {"{\"enabled\": true, \"redis\": \"http://127.0.0.1:1\", \"node\": \"a\"}", "'cluster.redis'"},
        {"{\"enabled\": true, \"redis\": \"redis://127.0.0.1:0\", \"node\": \"a\"}", "bad port"},
        {"{\"enabled\": true, \"redis\": \"redis://127.0.0.1\"}", "needs 'redis' and 'node'"},
        {"{\"enabled\": true, \"redis\": \"redis://h:1\", \"node\": \"a b\"}", "'cluster.node'"},
        {"{\"presence_ttl_s\": 1}", "'cluster.presence_ttl_s'"},
        {"{\"nodes\": 1}", "unknown key 'cluster.nodes'"},
    };
    const char *bin = getenv("AVATAR_BIN");
    char path[4300], text[1024], cmd[8800], out[4096];
    snprintf(path, sizeof path, "%s/bad.json", dir);
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(text, sizeof text, "{\"port\": 0, \"rooms\": {}, \"cluster\": %s}", bad[i].block);
        av_test_write(path, text);
        snprintf(cmd, sizeof cmd, "%s/avatard --config %s 2>&1", bin ? bin : "build/server", path);
        CHECK(av_test_run(cmd, out, sizeof out) == 1 && strstr(out, bad[i].says),
              "cluster config %s is refused naming %s: %s", bad[i].block, bad[i].says, out);
    }
    snprintf(path, sizeof path, "%s/plain.json", dir);
    av_test_write(path, "{\"port\": 0, \"rooms\": {}}");
    const char *args[] = {"--config", path, NULL};
    daemon_proc d;
    static char buf[1 << 16];
    CHECK(daemon_start(&d, args) == 0 && http_get(d.port, "/metrics", buf, sizeof buf) == 200 &&
          strstr(buf, "avatar_connections") && !strstr(buf, "avatar_cluster"),
          "without a cluster block /metrics has no cluster figures");
    CHECK(daemon_stop(&d, NULL) == 0, "and the daemon stops cleanly");
}

static void setup(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    need_redis_server();
    fx_load_speech(&speech, 0);
    dir = av_test_tmpdir();
}

static void teardown(void) { av_opus_stream_free(&speech); }

/* Redis and two nodes a, b on it, for the cluster's own checks. */
static void two_nodes(void)
{
    redis_port = free_port();
    atexit(cleanup_at_exit);
    REQUIRE(start_redis() == 0, "redis-server starts on port %d", redis_port);
    if (start_node(&node_a, "a") != 0 || start_node(&node_b, "b") != 0) {
        kill_redis();
        REQUIRE(0, "both nodes start");
    }
    wsc_world_init(&world, node_a.port);
    CHECK(wait_connected(&node_a, 1, 5) && wait_connected(&node_b, 1, 5),
          "both nodes connect to Redis");
    test_cluster();
    CHECK(daemon_stop(&node_b, NULL) == 0, "node b stops cleanly");
    wsc_world_free(&world);
    kill_redis();
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_cluster_config), AV_CASE(two_nodes)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
