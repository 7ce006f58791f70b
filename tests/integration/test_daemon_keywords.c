/* test_daemon_keywords: spoken keywords through the real daemon (issue 10).
 * A speaker streams Opus of real speech with a keyword in it (PocketSphinx's
 * "go forward ten meters", encoded like a voice client) at real-time pace;
 * a listener in the room gets a `keyword` message for "forward", naming the
 * speaker's avatar, soon after the talk; a word not said never comes; a room
 * without keywords sends none and lists none; a bad keyword config stops
 * the start with a message naming the room and the word (or the gesture the
 * controller lacks). The word asks for its gestures: an event flagged
 * KEYWORD, of a segment of the mapped gesture ("forward" → point), follows
 * within a bounded delay. Spotting runs on threads of its own ("avd-spot",
 * nice 5, below the controllers' "avd-worker" threads: issue 23, item 14). */
#include "kws_fixture.h"
#include "daemon_fixture.h"
#include "gesture_events.h"
#include "ws_client.h"

#include "av_opus.h"
#include "av_proto.h"

#include <jansson.h>

#include <dirent.h>

static wsc_world world;
static daemon_proc daemon_;
static av_opus_stream speech;
static ge_library glib;

/* lobby (with lobby_extra: its keywords) and quiet (none), written as NAME.json. */
static const char *write_config(fx_config *c, const char *name, const char *lobby_extra)
{
    fx_config_begin(c);
    fx_config_add(c, "\"workers\": 2, \"limits\": {\"audio_burst_ms\": 60000}");
    fx_config_room(c, "lobby", lobby_extra);
    fx_config_room(c, "quiet", NULL);
    return fx_config_write(c, name);
}

/* ==== Helpers ==== */

typedef struct want { wsc_client *c; const char *needle; } want;

static int has_text(void *ud)
{
    want *w = ud;
    return wsc_find(w->c, 0, w->needle) >= 0 || w->c->closed;
}

static int wait_text(wsc_client *c, const char *needle, double secs)
{
    want w = {c, needle};
    wsc_wait(&world, secs, has_text, &w);
    return wsc_find(c, 0, needle);
}

static json_t *message(wsc_client *c, int i)
{
    return i >= 0 ? json_loadb((const char *)c->msgs[i].data, c->msgs[i].len, 0, NULL) : NULL;
}

static void join(wsc_client *c, const char *room, const char *role, const char *avatar)
{
    if (wsc_connect(&world, c, AVP_SUBPROTOCOL) != 0) {
        CHECK(0, "connects");
        return;
    }
    fx_hello(c, room, role, avatar, NULL);
}

/* The whole recording at real-time pace, the last packet ending the talk. */
static void talk(wsc_client *c)
{
    double t0 = wsc_now();
    for (int p = 0; p < speech.npackets; p++) {
        wsc_send_audio(c, speech.data + speech.offset[p], (size_t)speech.len[p], (uint32_t)p,
                       p == speech.npackets - 1, 960);
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
}

static int welcome_lists(wsc_client *c, const char *word)
{
    json_t *w = message(c, wait_text(c, "\"welcome\"", 5));
    json_t *k = json_object_get(w, "keywords");
    int found = 0;
    size_t i;
    json_t *v;
    json_array_foreach(k, i, v)
        found |= json_is_string(v) && strcmp(json_string_value(v), word) == 0;
    json_decref(w);
    return found;
}

/* ==== Tests ==== */

typedef struct flagged { wsc_client *c; uint32_t avatar; } flagged;

static int has_keyword_event(void *ud)
{
    flagged *f = ud;
    ge_event e;
    return ge_find_flagged(f->c, 0, f->avatar, AVP_EVENT_KEYWORD, &e) >= 0;
}

/* The gesture the word asked for: a KEYWORD event of a "point" segment, soon
 * after the word (its end_time, server clock) and after the message. */
static void check_keyword_gesture(wsc_client *lis, uint32_t ada, json_int_t word_end, int kmsg,
                                  double server_offset)
{
    flagged f = {lis, ada};
    wsc_wait(&world, 3.0, has_keyword_event, &f);
    ge_event e;
    int before = ge_find_flagged(lis, 0, ada, AVP_EVENT_KEYWORD, &e);
    CHECK(before >= 0, "an event flagged KEYWORD follows within 3 s of the keyword message");
    if (before < 0)
        return;
    CHECK(ge_segment_is(&glib, e.ev.segment, "point"),
          "its segment is of the mapped gesture 'point' (%s)", ge_clip_of(&glib, e.ev.segment));
    double start = ((double)e.ev.start_time - (double)word_end) * 1e-6;
    double arrival = e.at + server_offset - word_end * 1e-6;
    CHECK(start > -0.5 && start < 3.0, "it starts close to the word's end (%+.3f s)", start);
    CHECK(ge_find_flagged(lis, 0, ada, AVP_EVENT_REQUESTED, &e) < 0,
          "no event claims a request");
    printf("keyword -> gesture: segment %u (%s) starts %+.3f s after the word's end, arrives "
           "%.3f s after it (%.3f s after the keyword message)\n", e.ev.segment,
           ge_clip_of(&glib, e.ev.segment), start, arrival,
           e.at - lis->msgs[kmsg].at);
}

static void test_keyword_event(void)
{
    wsc_client lis = {0}, spk = {0};
    join(&lis, "lobby", "listener", NULL);
    int wi = wait_text(&lis, "\"welcome\"", 5);
    json_t *wj = message(&lis, wi);
    double server_offset = wi >= 0 ? json_integer_value(json_object_get(wj, "server_time")) * 1e-6
                                         - lis.msgs[wi].at : 0;
    json_decref(wj);
    CHECK(welcome_lists(&lis, "forward") && welcome_lists(&lis, "hello"),
          "the lobby's welcome lists its keywords");
    join(&spk, "lobby", "speaker", "ada");
    json_t *jw = message(&lis, wait_text(&lis, "\"joined\"", 5));
    json_int_t ada = json_integer_value(json_object_get(json_object_get(jw, "avatar"), "id"));
    json_decref(jw);
    CHECK(wait_text(&spk, "\"welcome\"", 5) >= 0, "the speaker is welcomed");
    talk(&spk);
    double t_end = wsc_now();
    int i = wait_text(&lis, "\"keyword\"", 3);
    double waited = wsc_now() - t_end;
    CHECK(i >= 0, "the listener gets a keyword message within 3 s of the talk's end");
    json_t *k = message(&lis, i);
    if (k) {
        const char *word = json_string_value(json_object_get(k, "word"));
        json_int_t t0 = json_integer_value(json_object_get(k, "time"));
        json_int_t t1 = json_integer_value(json_object_get(k, "end_time"));
        CHECK(word && strcmp(word, "forward") == 0, "the word is 'forward': %s", word);
        CHECK(json_integer_value(json_object_get(k, "avatar")) == ada, "it names ada's avatar");
        CHECK(t1 > t0 && t1 - t0 > 200000 && t1 - t0 < 1500000,
              "it lasts like a spoken word: %.3f s", (t1 - t0) * 1e-6);
        printf("keyword '%s' (%.2f s long) arrived %.2f s after the talk's end\n", word,
               (t1 - t0) * 1e-6, waited);
        check_keyword_gesture(&lis, (uint32_t)ada, t1, i, server_offset);
    }
    json_decref(k);
    wsc_wait(&world, 0.5, NULL, NULL);
    CHECK(wsc_find(&lis, 0, "\"word\":\"hello\"") < 0, "'hello' was not said, and not sent");
    wsc_close(&spk);
    wsc_close(&lis);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&spk);
    wsc_client_free(&lis);
}

static void test_room_without_keywords(void)
{
    wsc_client lis = {0}, spk = {0};
    join(&lis, "quiet", "listener", NULL);
    CHECK(!welcome_lists(&lis, "forward"), "a room without keywords lists none");
    join(&spk, "quiet", "speaker", "bo");
    CHECK(wait_text(&spk, "\"welcome\"", 5) >= 0, "the speaker is welcomed");
    talk(&spk);
    CHECK(wait_text(&lis, "\"speaking\":false", 3) >= 0, "the talk ends as before");
    wsc_wait(&world, 0.5, NULL, NULL);
    CHECK(wsc_find(&lis, 0, "\"keyword\"") < 0, "and no keyword message comes");
    wsc_close(&spk);
    wsc_close(&lis);
    wsc_wait(&world, 0.3, NULL, NULL);
    wsc_client_free(&spk);
    wsc_client_free(&lis);
}

/* avatard with this lobby config must refuse to start, saying `fragment`. */
static void refuses(const char *lobby_extra, const char *fragment)
{
    char cmd[9000], out[4096];
    fx_config c;
    snprintf(cmd, sizeof cmd, "timeout 20 '%s/avatard' --config '%s' --port 0 2>&1",
             getenv("AVATAR_BIN"), write_config(&c, "bad", lobby_extra));
    int st = av_test_run(cmd, out, sizeof out);
    CHECK(st != 0 && st != 124, "a bad keyword config stops the start (%d): %s", st, lobby_extra);
    CHECK_ERR(out, fragment);
}

/* How many of pid's threads are named `name`, and the nice value of one. */
static int threads_named(pid_t pid, const char *name, int *nice_out)
{
    char path[64];
    snprintf(path, sizeof path, "/proc/%d/task", (int)pid);
    DIR *d = opendir(path);
    int n = 0;
    struct dirent *e;
    while (d && (e = readdir(d))) {
        char file[400], comm[64] = "", stat[1024] = "";
        snprintf(file, sizeof file, "%s/%s/comm", path, e->d_name);
        FILE *f = fopen(file, "r");
        if (!f)
            continue;
        if (fgets(comm, sizeof comm, f))
            comm[strcspn(comm, "\n")] = '\0';
        fclose(f);
        if (strcmp(comm, name) != 0)
            continue;
        n++;
        snprintf(file, sizeof file, "%s/%s/stat", path, e->d_name);
        if ((f = fopen(file, "r"))) {
            if (fgets(stat, sizeof stat, f)) { /* field 19 is nice, after "(comm)" */
                const char *p = strrchr(stat, ')');
                for (int k = 0; p && k < 17; k++)
                    p = strchr(p + 1, ' ');
                if (p)
                    *nice_out = atoi(p + 1);
            }
            fclose(f);
        }
    }
    if (d)
        closedir(d);
    return n;
}

static void setup(void)
{
    setvbuf(stdout, NULL, _IONBF, 0);
    kws_require_spotter();
    size_t n;
    float *pcm = kws_goforward(&n);
    av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
    av_error err;
    if (av_opus_encode(pcm, n, &o, &speech, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        exit(1);
    }
    free(pcm);
    if (ge_library_load(&glib) != 0)
        exit(1);
    fx_config c;
    const char *args[] = {"--config",
                          write_config(&c, "avatard", "\"keywords\": {\"forward\": [\"point\"], "
                                       "\"hello\": [\"wave\"]}, \"keyword_thresholds\": "
                                       "{\"forward\": 1e-15}"),
                          NULL};
    REQUIRE(daemon_start(&daemon_, args) == 0, "the daemon starts with a room with keywords");
    wsc_world_init(&world, daemon_.port);
}

static void teardown(void)
{
    wsc_world_free(&world);
    CHECK(daemon_stop(&daemon_, NULL) == 0, "the daemon stops cleanly");
    av_opus_stream_free(&speech);
    ge_library_free(&glib);
}

/* Bad keywords stop the start, naming word and gesture (daemons of their own). */
static void refusals(void)
{
    refuses("\"keywords\": {\"qzxvword\": [\"wave\"]}", "qzxvword");
    refuses("\"keywords\": {\"hello\": [\"wave\"]}, \"keyword_thresholds\": {\"bye\": 1e-9}",
            "'bye' is not one of the room's keywords");
    refuses("\"keywords\": {\"hello\": [\"wave\", \"juggle\"]}",
            "room 'lobby': keyword 'hello': gesture 'juggle' is not one of the controller's");
}

/* A spoken keyword, on the spotter's own threads (started by it), and counted. */
static void keyword_event(void)
{
    test_keyword_event();
    int spot_nice = -99, worker_nice = -99;
    int spotters = threads_named(daemon_.pid, "avd-spot", &spot_nice);
    int workers = threads_named(daemon_.pid, "avd-worker", &worker_nice);
    CHECK(spotters >= 1 && workers >= 1 && spot_nice > worker_nice,
          "keywords are spotted on threads of their own, below the controllers: %d avd-spot "
          "(nice %d), %d avd-worker (nice %d)", spotters, spot_nice, workers, worker_nice);
    char metrics[65536];
    CHECK(http_get(daemon_.port, "/metrics", metrics, sizeof metrics) > 0 &&
          strstr(metrics, "avatar_keywords_total 1"), "/metrics counts the keyword");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(refusals), AV_CASE(keyword_event),
                                         AV_CASE(test_room_without_keywords)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, setup, teardown);
}
