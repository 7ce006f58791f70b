/* test_daemon_tls: with a certificate and key in the config, the same
 * listener speaks TLS: a wss:// client joins and is welcomed, https://
 * answers /healthz, and plain ws:// is refused. The certificate is
 * self-signed, made by the test with openssl. */
#include "av_test.h"
#include "daemon_fixture.h"
#include "ws_client.h"

static int got_reply(void *ud)
{
    wsc_client *c = ud;
    return c->nmsgs > 0 || c->closed;
}

static void tls_listener(void)
{
    const char *dir = av_test_tmpdir();
    char cmd[16384], out[65536];
    snprintf(cmd, sizeof cmd, "openssl req -x509 -newkey rsa:2048 -nodes -keyout %s/key.pem "
             "-out %s/cert.pem -days 1 -subj /CN=127.0.0.1 2>&1", dir, dir);
    if (av_test_run(cmd, out, sizeof out) != 0) {
        CHECK(0, "openssl makes a self-signed certificate: %s", out);
        return;
    }
    fx_config fc;
    fx_config_begin(&fc);
    fx_config_add(&fc, "\"tls\": {\"cert\": \"%s/cert.pem\", \"key\": \"%s/key.pem\"}", dir, dir);
    fx_config_room(&fc, "lobby", NULL);
    daemon_proc d;
    if (fx_daemon_start(&d, &fc, "tls") != 0) {
        CHECK(0, "the daemon starts with TLS");
        return;
    }
    wsc_world w;
    wsc_world_init_tls(&w, d.port, 1);
    wsc_client c;
    wsc_connect(&w, &c, NULL);
    fx_hello(&c, "lobby", "listener", NULL, NULL);
    wsc_wait(&w, 5, got_reply, &c);
    CHECK(wsc_find(&c, 0, "\"welcome\"") >= 0, "a wss:// client is welcomed");
    wsc_close(&c);
    wsc_wait(&w, 0.3, NULL, NULL);
    wsc_client_free(&c);
    wsc_world_free(&w);

    snprintf(cmd, sizeof cmd, "printf 'GET /healthz HTTP/1.1\\r\\nHost: 127.0.0.1\\r\\n"
             "Connection: close\\r\\n\\r\\n' | timeout 5 openssl s_client -quiet -connect "
             "127.0.0.1:%d 2>/dev/null", d.port);
    av_test_run(cmd, out, sizeof out);
    CHECK(strstr(out, "200") && strstr(out, "\"ok\""), "https:// answers /healthz: %.100s", out);

    wsc_world_init(&w, d.port);
    wsc_connect(&w, &c, NULL);
    fx_hello(&c, "lobby", "listener", NULL, NULL);
    wsc_wait(&w, 3, got_reply, &c);
    CHECK(wsc_find(&c, 0, "\"welcome\"") < 0, "plain ws:// gets nowhere on the TLS listener");
    wsc_client_free(&c);
    wsc_world_free(&w);
    CHECK(daemon_stop(&d, NULL) == 0, "clean exit");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(tls_listener)};
    return AV_TEST_RUN(argc, argv, cases);
}
