/* speaker: a headless speaking client for the browser suite, so the page
 * has an avatar that talks: joins ROOM as a speaker named NAME on the daemon
 * at 127.0.0.1:PORT and sends WAV as Opus packets (24 kb/s, 20 ms) at
 * real-time pace for SECONDS (looping the recording), with END_OF_TALK on
 * the last one, then leaves.
 *
 *   speaker PORT ROOM NAME WAV SECONDS
 *
 * Prints "speaker: joined" once welcomed; exits 0 when done, 1 on failure. */
#include "ws_client.h"

#include "av_audio_file.h"
#include "av_opus.h"
#include "av_proto.h"

static int welcomed(void *ud)
{
    wsc_client *c = ud;
    return wsc_find(c, 0, "\"welcome\"") >= 0 || c->closed || c->failed;
}

int main(int argc, char **argv)
{
    if (argc != 6) {
        fprintf(stderr, "usage: speaker PORT ROOM NAME WAV SECONDS\n");
        return 1;
    }
    float *pcm;
    size_t n;
    int rate;
    av_error err;
    av_opus_stream speech;
    av_opus_options o = AV_OPUS_OPTIONS_DEFAULT;
    if (av_audio_read_all(argv[4], 16000, &pcm, &n, &rate, &err) != 0 ||
        av_opus_encode(pcm, n, &o, &speech, &err) != 0) {
        fprintf(stderr, "speaker: %s\n", err.msg);
        return 1;
    }
    free(pcm);

    wsc_world world;
    wsc_client c;
    if (wsc_world_init(&world, atoi(argv[1])) != 0 || wsc_connect(&world, &c, NULL) != 0) {
        fprintf(stderr, "speaker: cannot connect to port %s\n", argv[1]);
        return 1;
    }
    char hello[512];
    snprintf(hello, sizeof hello,
             "{\"type\":\"hello\",\"room\":\"%s\",\"role\":\"speaker\",\"avatar\":\"%s\"}",
             argv[2], argv[3]);
    wsc_send_text(&c, hello);
    if (!wsc_wait(&world, 10, welcomed, &c) || wsc_find(&c, 0, "\"welcome\"") < 0) {
        fprintf(stderr, "speaker: not welcomed (closed %d %s)\n", c.close_code, c.close_reason);
        return 1;
    }
    printf("speaker: joined\n");
    fflush(stdout);

    int count = (int)(atof(argv[5]) / 0.02);
    double t0 = wsc_now();
    for (int p = 0; p < count && !c.closed; p++) {
        int k = p % speech.npackets;
        wsc_send_audio(&c, speech.data + speech.offset[k], (size_t)speech.len[k], (uint32_t)p,
                    p == count - 1, 960);
        double due = t0 + (p + 1) * 0.02;
        if (wsc_now() < due)
            wsc_wait(&world, due - wsc_now(), NULL, NULL);
    }
    wsc_wait(&world, 0.2, NULL, NULL);
    int ok = !c.closed;
    wsc_close(&c);
    wsc_wait(&world, 0.2, NULL, NULL);
    wsc_client_free(&c);
    wsc_world_free(&world);
    av_opus_stream_free(&speech);
    printf("speaker: done\n");
    return ok ? 0 : 1;
}
