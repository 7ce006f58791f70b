/* test_daemon_control_frames: WebSocket control frames against the real
 * daemon, from a client that speaks RFC 6455 by hand (many client
 * libraries ping on their own). A PING gets its PONG with the same
 * payload, and the answer to an app-level `ping` sent in the same write
 * comes at once: libwebsockets leaves POLLOUT on after sending a pong and
 * expects to hear the socket writable again (server/write_first.c must
 * not lose that turn; it once made every such reply wait ~1 s for the
 * daemon's writable renewal). A close frame gets its close answer. */
#include "av_test.h"
#include "daemon_fixture.h"

#include <poll.h>

static int connect_ws(int port)
{
    int fd = harness_connect(port);
    if (fd < 0)
        return -1;
    const char *req = "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
                      "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
                      "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: avatar.v1\r\n\r\n";
    char buf[1024];
    if (write(fd, req, strlen(req)) != (ssize_t)strlen(req) ||
        read_until(fd, buf, sizeof buf, "\r\n\r\n", 3) != 0 || !strstr(buf, " 101 ")) {
        close(fd);
        return -1;
    }
    return fd;
}

/* A masked client frame (FIN set) of opcode op appended at *out. */
static size_t put_frame(unsigned char *out, int op, const void *payload, size_t n)
{
    static const unsigned char key[4] = {0x12, 0x34, 0x56, 0x78};
    size_t k = 0;
    out[k++] = (unsigned char)(0x80 | op);
    out[k++] = (unsigned char)(0x80 | n); /* n < 126 here */
    memcpy(out + k, key, 4);
    k += 4;
    for (size_t i = 0; i < n; i++)
        out[k++] = ((const unsigned char *)payload)[i] ^ key[i % 4];
    return k;
}

typedef struct frame {
    int op;
    char payload[512];
    size_t len;
} frame;

/* Reads one unmasked server frame (payload < 512 bytes here) within timeout s. */
static int read_frame(int fd, frame *f, double timeout)
{
    unsigned char hdr[4];
    size_t got = 0, need = 2;
    double until = harness_now() + timeout;
    unsigned char buf[600];
    while (got < need) {
        struct pollfd p = {fd, POLLIN, 0};
        int ms = (int)((until - harness_now()) * 1000);
        if (ms <= 0 || poll(&p, 1, ms) <= 0)
            return -1;
        ssize_t r = read(fd, buf + got, need - got);
        if (r <= 0)
            return -1;
        got += (size_t)r;
        if (got == 2) {
            memcpy(hdr, buf, 2);
            size_t len = hdr[1] & 0x7f;
            if (len >= 126 || (hdr[1] & 0x80))
                return -1; /* not expected of the server here */
            need = 2 + len;
        }
    }
    f->op = buf[0] & 0x0f;
    f->len = need - 2;
    memcpy(f->payload, buf + 2, f->len);
    f->payload[f->len] = '\0';
    return 0;
}

static void control_frames(void)
{
    daemon_proc d;
    if (daemon_start_lobby(&d, "control", "") != 0) {
        CHECK(0, "the daemon starts");
        return;
    }
    int fd = connect_ws(d.port);
    CHECK(fd >= 0, "WebSocket upgrade with avatar.v1");
    double worst = 0;
    int pongs = 0, replies = 0;
    for (int i = 0; fd >= 0 && i < 5; i++) {
        unsigned char out[256];
        char ping[16], msg[64];
        snprintf(ping, sizeof ping, "probe-%d", i);
        snprintf(msg, sizeof msg, "{\"type\":\"ping\",\"client_time\":%d}", i);
        size_t n = put_frame(out, 0x9, ping, strlen(ping));
        n += put_frame(out + n, 0x1, msg, strlen(msg));
        double t0 = harness_now();
        CHECK(write(fd, out, n) == (ssize_t)n, "write");
        int got_pong = 0, got_reply = 0;
        frame f;
        while ((!got_pong || !got_reply) && read_frame(fd, &f, 3) == 0) {
            if (f.op == 0xA && strcmp(f.payload, ping) == 0)
                got_pong = 1;
            if (f.op == 0x1 && strstr(f.payload, "\"pong\"") &&
                strstr(f.payload, "\"client_time\""))
                got_reply = 1;
        }
        double dt = harness_now() - t0;
        worst = dt > worst ? dt : worst;
        pongs += got_pong;
        replies += got_reply;
    }
    CHECK(pongs == 5 && replies == 5, "5 PINGs got their PONG (%d), 5 pings their pong (%d)",
          pongs, replies);
    CHECK(worst < 0.3, "each pair answered at once: the slowest took %.0f ms", worst * 1000);
    CHECK(daemon_metric(d.port, "avatar_writable_renewed_total") == 0,
          "no writable callback had to be asked for again");
    if (fd >= 0) {
        unsigned char out[16], code[2] = {0x03, 0xe8}; /* 1000 */
        size_t n = put_frame(out, 0x8, code, 2);
        CHECK(write(fd, out, n) == (ssize_t)n, "write close");
        frame f;
        CHECK(read_frame(fd, &f, 3) == 0 && f.op == 0x8, "the close is answered with a close");
        close(fd);
    }
    CHECK(daemon_stop(&d, NULL) == 0, "the daemon stops cleanly");
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(control_frames)};
    return AV_TEST_RUN(argc, argv, cases);
}
