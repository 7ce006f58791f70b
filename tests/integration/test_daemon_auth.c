/* test_daemon_auth: a daemon with auth enabled: a join needs a token minted
 * with the configured secret for that room, avatar and role, before it
 * expires; every other case gets its error and the session is closed, while a
 * session with a good token carries on. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

#include "av_token.h"

#include <fcntl.h>

#define SECRET "a-test-secret-of-32-characters!!"

static wsc_world world;

static int has_text(void *ud)
{
    wsc_client *c = ud;
    return c->nmsgs > 0 || c->closed;
}

static int is_closed(void *ud) { return ((wsc_client *)ud)->closed; }

static void mint(const char *secret, const char *room, const char *avatar, avp_role role,
                 long ttl, char *out)
{
    avp_token t = {0};
    snprintf(t.room, sizeof t.room, "%s", room);
    snprintf(t.avatar, sizeof t.avatar, "%s", avatar);
    t.role = role;
    t.expires = (int64_t)time(NULL) + ttl;
    avp_error e;
    if (avp_token_mint(&t, secret, strlen(secret), out, AVP_TOKEN_MAX + 1, &e) != 0)
        snprintf(out, AVP_TOKEN_MAX + 1, "unmintable");
}

/* Joins lobby as `role`/`avatar` with `token` (NULL: none); returns the
 * client after its first reply. */
static void join(wsc_client *c, const char *role, const char *avatar, const char *token)
{
    char extra[1024];
    snprintf(extra, sizeof extra, "\"token\":\"%s\"", token ? token : "");
    wsc_connect(&world, c, NULL);
    fx_hello(c, "lobby", role, avatar, token ? extra : NULL);
    wsc_wait(&world, 5, has_text, c);
}

static void expect_refused(const char *label, const char *role, const char *avatar,
                           const char *token, const char *code)
{
    wsc_client c;
    join(&c, role, avatar, token);
    char needle[64];
    snprintf(needle, sizeof needle, "\"%s\"", code);
    CHECK(wsc_find(&c, 0, needle) >= 0, "%s: error %s (got %s)", label, code,
          c.nmsgs ? (const char *)c.msgs[0].data : "nothing");
    wsc_wait(&world, 3, is_closed, &c);
    CHECK(c.closed && c.close_code >= 4000, "%s: session closed (%d)", label, c.close_code);
    wsc_client_free(&c);
}

/* Appends what the daemon has written to stderr so far (non-blocking). */
static size_t read_log(const daemon_proc *d, char *buf, size_t len, size_t cap)
{
    fcntl(d->err_fd, F_SETFL, fcntl(d->err_fd, F_GETFL) | O_NONBLOCK);
    ssize_t r;
    while (len + 1 < cap && (r = read(d->err_fd, buf + len, cap - 1 - len)) > 0)
        len += (size_t)r;
    buf[len] = '\0';
    return len;
}

static void tokens(void)
{
    char cfg[4200];
    fx_config fc;
    fx_config_begin(&fc);
    fx_config_add(&fc, "\"log_level\": \"debug\", \"auth\": {\"enabled\": true, \"secret\": \"%s\"}",
                  SECRET);
    fx_config_room(&fc, "lobby", NULL);
    snprintf(cfg, sizeof cfg, "%s", fx_config_write(&fc, "auth"));
    daemon_proc d;
    const char *args[] = {"--config", cfg, NULL};
    if (daemon_start(&d, args) != 0) {
        CHECK(0, "the daemon starts with auth enabled");
        return;
    }
    wsc_world_init(&world, d.port);
    char tok[AVP_TOKEN_MAX + 1];

    wsc_client good;
    mint(SECRET, "lobby", "alice", AVP_ROLE_SPEAKER, 3600, tok);
    join(&good, "speaker", "alice", tok);
    CHECK(wsc_find(&good, 0, "\"welcome\"") >= 0, "a good speaker token is welcomed");

    expect_refused("no token", "listener", NULL, NULL, "bad_token");
    mint("another-secret-of-enough-length!", "lobby", "bob", AVP_ROLE_SPEAKER, 3600, tok);
    expect_refused("wrong secret", "speaker", "bob", tok, "bad_token");
    mint(SECRET, "other", "bob", AVP_ROLE_SPEAKER, 3600, tok);
    expect_refused("token for another room", "speaker", "bob", tok, "wrong_room");
    mint(SECRET, "lobby", "bob", AVP_ROLE_SPEAKER, 3600, tok);
    expect_refused("bob's token used for carol", "speaker", "carol", tok, "wrong_avatar");
    mint(SECRET, "lobby", "", AVP_ROLE_LISTENER, 3600, tok);
    expect_refused("listener token used to speak", "speaker", "dave", tok, "wrong_role");
    /* issue 20: a backend's gateway token; no other token makes a gateway */
    mint(SECRET, "lobby", "", AVP_ROLE_GATEWAY, 3600, tok);
    wsc_client gw;
    join(&gw, "gateway", NULL, tok);
    CHECK(wsc_find(&gw, 0, "\"welcome\"") >= 0 && wsc_find(&gw, 0, "\"role\":\"gateway\"") >= 0,
          "a gateway token is welcomed as gateway");
    wsc_close(&gw);
    wsc_wait(&world, 3, is_closed, &gw);
    wsc_client_free(&gw);
    expect_refused("gateway token used to speak", "speaker", "fay", tok, "wrong_role");
    mint(SECRET, "lobby", "fay", AVP_ROLE_BOTH, 3600, tok);
    expect_refused("both token used as gateway", "gateway", NULL, tok, "wrong_role");
    mint(SECRET, "lobby", "erin", AVP_ROLE_SPEAKER, -10, tok);
    expect_refused("expired token", "speaker", "erin", tok, "token_expired");
    tok[strlen(tok) - 2] ^= 1;
    expect_refused("tampered token", "speaker", "erin", tok, "bad_token");

    /* A token that runs out mid-session ends the session at its expiry. */
    wsc_client brief;
    mint(SECRET, "lobby", "gwen", AVP_ROLE_SPEAKER, 2, tok);
    join(&brief, "speaker", "gwen", tok);
    CHECK(wsc_find(&brief, 0, "\"welcome\"") >= 0, "a 2-second token is welcomed");
    wsc_wait(&world, 4, is_closed, &brief);
    CHECK(brief.closed && brief.close_code == 4000 + AVP_ERR_TOKEN_EXPIRED &&
              wsc_find(&brief, 0, "\"token_expired\"") >= 0,
          "and closed with token_expired when it runs out (close %d)", brief.close_code);
    wsc_client_free(&brief);

    wsc_send_text(&good, "{\"type\":\"ping\",\"client_time\":1}");
    wsc_wait(&world, 2, NULL, NULL);
    CHECK(wsc_find(&good, 0, "\"pong\"") >= 0 && !good.closed, "the good session carries on");
    /* The secret is never logged, not even at debug level with every token
     * check above logged. */
    static char log[1 << 16];
    size_t loglen = read_log(&d, log, 0, sizeof log);
    CHECK(loglen > 0 && strstr(log, "bad_token") && !strstr(log, SECRET),
          "the debug log (%zu bytes) tells of the refusals but never holds the secret", loglen);
    double secs;
    CHECK(daemon_stop(&d, &secs) == 0, "clean exit");
    wsc_client_free(&good);
    wsc_world_free(&world);
}

/* create_rooms: a room not in the config is made on first join, on the
 * default room's controller, and serves its library. */
static void created_rooms(void)
{
    fx_config fc;
    fx_config_begin(&fc);
    fx_config_add(&fc, "\"create_rooms\": true, \"rooms\": {}, \"default_room\": "
                  "{\"controller\": \"%s\", \"model\": \"%s\"}",
                  getenv("AVATAR_FIXTURE_CONTROLLER"), getenv("AVATAR_FIXTURE_MODEL"));
    daemon_proc d;
    double secs;
    if (fx_daemon_start(&d, &fc, "auth") != 0) {
        CHECK(0, "the daemon starts with create_rooms");
        return;
    }
    wsc_world_init(&world, d.port);
    wsc_client c;
    wsc_connect(&world, &c, NULL);
    wsc_send_text(&c, "{\"type\":\"hello\",\"room\":\"garden\",\"role\":\"both\","
                      "\"avatar\":\"frank\"}");
    wsc_wait(&world, 5, has_text, &c);
    int w = wsc_find(&c, 0, "\"welcome\"");
    CHECK(w >= 0 && strstr((const char *)c.msgs[w].data, "\"garden\""),
          "room 'garden' is created on first join");
    static char buf[1 << 16];
    CHECK(http_get(d.port, "/library/_default/manifest.json", buf, sizeof buf) == 200,
          "created rooms' library is served");
    CHECK(daemon_stop(&d, &secs) == 0, "clean exit");
    wsc_client_free(&c);
    wsc_world_free(&world);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(tokens), AV_CASE(created_rooms)};
    return AV_TEST_RUN(argc, argv, cases);
}
