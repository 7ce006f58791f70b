/* test_daemon_reload: SIGHUP on the real daemon, with a speaker talking real
 * speech and a listener watching.
 *
 * The room's controller file is replaced by one built for another library
 * (the humanoid with another seed), SIGHUP: both sessions stay, the listener
 * gets a second welcome announcing the new library, events keep coming and
 * after that welcome name only segments of the new library, the library URL
 * serves the new manifest, a new joiner is welcomed with it. Then a corrupt
 * controller and a config with a JSON syntax error: each reload fails with
 * an error naming the file, /metrics counts it, events continue from the
 * running controller. Last, a room added to the config opens. */
#include "av_test.h"
#include "speech_fixture.h"
#include "cli_run.h"
#include "daemon_harness.h"
#include "ws_client.h"

#include "av_audio_file.h"
#include "av_opus.h"
#include "av_proto.h"

#include <fcntl.h>
#include <jansson.h>

static wsc_world world;
static daemon_proc daemon_;
static char dir[4096], cfg_path[4200], ctl_path[4200], log_buf[1 << 16];
static size_t log_len;

/* ==== Fixture ==== */

static void write_config(const char *extra_rooms)
{
    char text[16384];
    snprintf(text, sizeof text,
             "{\"port\": 0, \"workers\": 2, \"rooms\": {\"lobby\": {\"controller\": \"%s\","
             " \"model\": \"%s\"}%s}}", ctl_path, daemon_fixture("AVATAR_FIXTURE_MODEL"),
             extra_rooms);
    av_test_write(cfg_path, text);
}

/* Copies a file over `to` atomically, as a deploy would. */
static int install(const char *from, const char *to)
{
    char cmd[20000], out[256];
    snprintf(cmd, sizeof cmd, "cp '%s' '%s.new' && mv '%s.new' '%s'", from, to, to, to);
    return av_test_run(cmd, out, sizeof out);
}

/* A second controller: the humanoid library with another seed, same model. */
static int build_second(char *ctl2, size_t cap)
{
    char cmd[40000], out[4096];
    const char *model = daemon_fixture("AVATAR_FIXTURE_MODEL");
    snprintf(ctl2, cap, "%s/second.avc", dir);
    snprintf(cmd, sizeof cmd,
             "'%s' library generate --preset humanoid --seed 7 --minutes 1 --normalise-from '%s'"
             " -o '%s/lib2' >/dev/null && '%s' controller build -o '%s' --model '%s' --library "
             "'%s/lib2' >/dev/null 2>&1", cli_bin(), model, dir, cli_bin(), ctl2, model, dir);
    return av_test_run(cmd, out, sizeof out);
}

/* The daemon's stderr so far (non-blocking), appended to log_buf. */
static const char *daemon_log(void)
{
    int fl = fcntl(daemon_.err_fd, F_GETFL);
    fcntl(daemon_.err_fd, F_SETFL, fl | O_NONBLOCK);
    ssize_t r;
    while (log_len < sizeof log_buf - 1 &&
           (r = read(daemon_.err_fd, log_buf + log_len, sizeof log_buf - 1 - log_len)) > 0)
        log_len += (size_t)r;
    log_buf[log_len] = '\0';
    return log_buf;
}

/* ==== Clients ==== */

static void hello(wsc_client *c, const char *room, const char *role, const char *avatar)
{
    char msg[512];
    snprintf(msg, sizeof msg, "{\"type\":\"hello\",\"room\":\"%s\",\"role\":\"%s\"%s%s%s}", room,
             role, avatar ? ",\"avatar\":\"" : "", avatar ? avatar : "", avatar ? "\"" : "");
    wsc_send_text(c, msg);
}

typedef struct want { wsc_client *c; const char *needle; int from; } want;

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, w->from, w->needle) >= 0 || w->c->closed;
}

/* Index of the first message from `from` containing needle, waiting up to secs. */
static int wait_text(wsc_client *c, int from, const char *needle, double secs)
{
    want w = {c, needle, from};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, from, needle);
}

static json_t *welcome_at(wsc_client *c, int i)
{
    return i >= 0 ? json_loads((const char *)c->msgs[i].data, 0, NULL) : NULL;
}

static const char *lib_str(json_t *w, const char *key)
{
    const char *s = json_string_value(json_object_get(json_object_get(w, "library"), key));
    return s ? s : "";
}

static int lib_segments(json_t *w)
{
    return (int)json_integer_value(json_object_get(json_object_get(w, "library"), "segments"));
}

/* Real speech (LibriVox, speech_fixture.h), Opus-encoded like a voice client. */
static av_opus_stream speech;
static int next_packet;

static void load_speech(void)
{
    const char *wav = speech_wav();
    float *pcm;
    size_t n;
    int rate;
    av_error err;
    av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
    if (av_audio_read_all(wav, 16000, &pcm, &n, &rate, &err) != 0 ||
        av_opus_encode(pcm, n, &o, &speech, &err) != 0) {
        fprintf(stderr, "FAIL: %s\n", err.msg);
        exit(1);
    }
    free(pcm);
}

/* `seconds` of speech at real-time pace, servicing every client meanwhile. */
static void talk(wsc_client *c, double seconds)
{
    double t0 = wsc_now();
    int count = (int)(seconds / 0.02);
    for (int p = 0; p < count; p++, next_packet++) {
        int k = next_packet % speech.npackets;
        wsc_send_audio(c, speech.data + speech.offset[k], (size_t)speech.len[k],
                       (uint32_t)next_packet, 0, 960);
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
}

/* Events for `avatar` in messages [from, to): how many, the largest segment,
 * and whether start times only go forward. */
typedef struct evstat { int n, max_seg, backwards; uint64_t first, last; } evstat;

static evstat events_in(const wsc_client *c, int from, int to, uint32_t avatar)
{
    evstat s = {0, -1, 0, 0, 0};
    avp_event ev[AVP_EVENTS_MAX];
    for (int i = from; i < to && i < c->nmsgs; i++) {
        size_t n;
        avp_error e;
        if (!c->msgs[i].binary || c->msgs[i].data[0] != AVP_FRAME_EVENTS ||
            avp_events_decode(c->msgs[i].data, c->msgs[i].len, ev, AVP_EVENTS_MAX, &n, &e) != 0)
            continue;
        for (size_t k = 0; k < n; k++) {
            if (ev[k].avatar != avatar)
                continue;
            s.backwards += s.n && ev[k].start_time <= s.last;
            if (!s.n)
                s.first = ev[k].start_time;
            s.last = ev[k].start_time;
            s.max_seg = (int)ev[k].segment > s.max_seg ? (int)ev[k].segment : s.max_seg;
            s.n++;
        }
    }
    return s;
}

static long metric(const char *name) { return daemon_metric(daemon_.port, name); }

static int reloads(const char *result)
{
    char name[64];
    snprintf(name, sizeof name, "avatar_reloads_total{result=\"%s\"}", result);
    return (int)metric(name);
}

/* Waits (servicing clients) until the count of reloads with `result` reaches n. */
static int wait_reloads(const char *result, int n)
{
    for (int i = 0; i < 100; i++) {
        if (reloads(result) >= n)
            return 1;
        wsc_wait(&world, 0.05, NULL, NULL);
    }
    return 0;
}

/* The body of a GET equals the file's bytes. */
static int serves_file(const char *url, const char *file)
{
    static char resp[1 << 20];
    if (http_get(daemon_.port, url, resp, sizeof resp) != 200)
        return 0;
    const char *body = strstr(resp, "\r\n\r\n");
    FILE *f = fopen(file, "rb");
    if (!body || !f) {
        if (f)
            fclose(f);
        return 0;
    }
    static char want_[1 << 20];
    size_t n = fread(want_, 1, sizeof want_ - 1, f);
    fclose(f);
    return strlen(body + 4) == n && memcmp(body + 4, want_, n) == 0;
}

/* ==== The scenario ==== */

int main(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    load_speech();
    snprintf(dir, sizeof dir, "%s", av_test_tmpdir());
    snprintf(cfg_path, sizeof cfg_path, "%s/avatard.json", dir);
    snprintf(ctl_path, sizeof ctl_path, "%s/room.avc", dir);
    char ctl2[4200], path[4300];
    CHECK(build_second(ctl2, sizeof ctl2) == 0, "a second controller is built (another library)");
    install(daemon_fixture("AVATAR_FIXTURE_CONTROLLER"), ctl_path);
    write_config("");
    const char *args[] = {"--config", cfg_path, NULL};
    if (daemon_start(&daemon_, args) != 0) {
        CHECK(0, "the daemon starts");
        return av_test_end();
    }
    wsc_world_init(&world, daemon_.port);
    wsc_client L, S, L2, H;
    wsc_connect(&world, &L, NULL);
    wsc_connect(&world, &S, NULL);
    hello(&L, "lobby", "listener", NULL);
    hello(&S, "lobby", "speaker", "alice");
    json_t *w1 = welcome_at(&L, wait_text(&L, 0, "\"welcome\"", 5));
    json_t *ws = welcome_at(&S, wait_text(&S, 0, "\"welcome\"", 5));
    CHECK(w1 && ws, "listener and speaker are welcomed");
    if (!w1 || !ws)
        return av_test_end();
    uint32_t alice = (uint32_t)json_integer_value(json_object_get(ws, "avatar_id"));
    int seg1 = lib_segments(w1);
    char hash1[200];
    snprintf(hash1, sizeof hash1, "%s", lib_str(w1, "hash"));

    /* 1. A new controller for another library. */
    talk(&S, 2.0);
    install(ctl2, ctl_path);
    kill(daemon_.pid, SIGHUP);
    talk(&S, 5.0); /* long enough for three decisions of the new library's longer segments */
    CHECK(wait_reloads("ok", 1), "the reload succeeds");
    int i2 = wait_text(&L, 1, "\"welcome\"", 3);
    json_t *w2 = welcome_at(&L, i2);
    CHECK(w2 != NULL, "the listener is welcomed again with the new library");
    if (!w2)
        return av_test_end();
    int seg2 = lib_segments(w2);
    snprintf(path, sizeof path, "%s/lib2/manifest.json", dir);
    CHECK(strcmp(lib_str(w2, "hash"), hash1) != 0 && seg2 != seg1,
          "a new library: %d segments (was %d), another hash", seg2, seg1);
    CHECK(strcmp(json_string_value(json_object_get(w2, "session")),
                 json_string_value(json_object_get(w1, "session"))) == 0,
          "the same session");
    evstat before = events_in(&L, 0, i2, alice), after = events_in(&L, i2, L.nmsgs, alice);
    printf("events: %d before the switch, %d after (segments %d..%d)\n", before.n, after.n,
           seg1, seg2);
    CHECK(before.n >= 3 && before.max_seg < seg1, "events before: the old library's");
    CHECK(after.n >= 3 && after.max_seg < seg2, "events keep coming, of the new library");
    CHECK(!before.backwards && !after.backwards && after.first > before.last &&
          (after.first - before.last) < 3000000u,
          "the stream goes on: the first new event follows the last old one (%.2f s later)",
          (double)(after.first - before.last) * 1e-6);
    CHECK(!L.closed && !S.closed, "no session was dropped");
    CHECK(metric("avatar_controller_switches_total") == 1, "the speaker switched controller");
    CHECK(serves_file("/library/lobby/manifest.json", path), "the room's URL serves the new library");
    wsc_connect(&world, &L2, NULL);
    hello(&L2, "lobby", "listener", NULL);
    json_t *w3 = welcome_at(&L2, wait_text(&L2, 0, "\"welcome\"", 5));
    CHECK(w3 && strcmp(lib_str(w3, "hash"), lib_str(w2, "hash")) == 0,
          "a new joiner is welcomed with the new library");

    /* 2. A corrupt controller: refused, the running one stays. */
    snprintf(path, sizeof path, "%s/broken.avc", dir);
    FILE *f = fopen(path, "wb");
    fputs("AVBF not really a controller", f);
    fclose(f);
    install(path, ctl_path);
    int mark = L.nmsgs;
    kill(daemon_.pid, SIGHUP);
    CHECK(wait_reloads("failed", 1), "/metrics counts the failed reload");
    talk(&S, 5.0); /* two events: a segment can play on for a few seconds */
    CHECK(strstr(daemon_log(), "reload failed") && strstr(log_buf, "room.avc"),
          "the error is logged, naming the file");
    evstat e = events_in(&L, mark, L.nmsgs, alice);
    CHECK(e.n >= 2 && e.max_seg < seg2 && wsc_find(&L, mark, "\"welcome\"") < 0,
          "events continue from the running controller (%d)", e.n);
    CHECK(!L.closed && !S.closed && reloads("ok") == 1, "sessions stay, nothing changed");

    /* 3. A config with a syntax error: refused. */
    install(ctl2, ctl_path);
    av_test_write(cfg_path, "{\"rooms\": {\"lobby\": ");
    kill(daemon_.pid, SIGHUP);
    CHECK(wait_reloads("failed", 2), "a config that is not JSON is refused");
    CHECK(strstr(daemon_log(), "avatard.json"), "its error names the config file");
    mark = L.nmsgs;
    talk(&S, 4.0); /* a segment can play on for a few seconds */
    CHECK(events_in(&L, mark, L.nmsgs, alice).n >= 1 && !L.closed && !S.closed,
          "the old config runs on");

    /* 4. A room added to the config opens, with its library served. */
    char extra[4400];
    snprintf(extra, sizeof extra, ", \"hall\": {\"controller\": \"%s\", \"model\": \"%s\"}",
             daemon_fixture("AVATAR_FIXTURE_CONTROLLER"), daemon_fixture("AVATAR_FIXTURE_MODEL"));
    write_config(extra);
    kill(daemon_.pid, SIGHUP);
    CHECK(wait_reloads("ok", 2), "the config with a new room reloads");
    wsc_connect(&world, &H, NULL);
    hello(&H, "hall", "listener", NULL);
    json_t *wh = welcome_at(&H, wait_text(&H, 0, "\"welcome\"", 5));
    CHECK(wh && lib_segments(wh) == seg1, "the new room takes joins, on its own library");
    char hall_url[64];
    snprintf(hall_url, sizeof hall_url, "/library/hall/manifest.json");
    static char resp[1 << 20];
    CHECK(http_get(daemon_.port, hall_url, resp, sizeof resp) == 200, "its library is served");
    CHECK(wsc_find(&L, mark, "\"welcome\"") < 0, "the unchanged lobby is left alone");

    json_decref(w1);
    json_decref(ws);
    json_decref(w2);
    json_decref(w3);
    json_decref(wh);
    wsc_close(&L);
    wsc_close(&S);
    wsc_close(&L2);
    wsc_close(&H);
    wsc_wait(&world, 0.3, NULL, NULL);
    CHECK(daemon_stop(&daemon_, NULL) == 0, "the daemon stops cleanly");
    wsc_client_free(&L);
    wsc_client_free(&S);
    wsc_client_free(&L2);
    wsc_client_free(&H);
    wsc_world_free(&world);
    av_opus_stream_free(&speech);
    return av_test_end();
}
