/* avatar eval: measures of how well motion goes with speech.
 *
 *   avatar eval coupling [--json] MOTION SPEECH
 *
 * The coupling measure of lib/av_coupling.h on any motion (BVH or ZEGGS
 * .npy: real mocap, or `avatar synth` output) and the speech it goes with:
 * hand speed against loudness, both smoothed over 0.5 s, Pearson r, and the
 * circular-shift null (mean, sd, z). The real ZEGGS takes give r = 0.62 and
 * 0.49; a controller that follows the speech should come near.
 */
#include "cli.h"
#include "av_audio_file.h"
#include "av_coupling.h"
#include "av_motion_file.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar eval coupling [--json] MOTION SPEECH\n"
        "\n"
        "Does the motion follow the speech? Hand speed (mean of both hands, m/s, the\n"
        "root's horizontal travel removed) against loudness (dB RMS per motion frame,\n"
        "floored at -60), both smoothed over 0.5 s: Pearson r at lag 0, and the null\n"
        "of circular shifts of the motion by 5 s ... (length - 5 s) in 2 s steps\n"
        "(mean, sd; z = (r - mean) / sd). MOTION is a BVH or a ZEGGS .npy, SPEECH any\n"
        "audio file avatar reads (WAV, FLAC, Ogg; mixed down, resampled to 16 kHz).\n"
        "\n"
        "Options:\n"
        "  --json       one JSON object on stdout\n"
        "  -h, --help   this text\n");
}

/* ==== coupling ==== */

int cmd_eval_coupling(int argc, char **argv)
{
    const char *cmd = "eval coupling";
    static const struct option opts[] = {
        {"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", opts, NULL)) != -1) {
        switch (c) {
        case 'j': json = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (optind + 2 != argc)
        return cli_usage_error(cmd, "give MOTION and SPEECH");
    av_error err;
    av_bvh b;
    float *pcm = NULL;
    size_t n = 0;
    int rate = 0;
    av_coupling res;
    int rc = av_motion_load(&b, argv[optind], &err);
    if (rc == 0) {
        rc = av_audio_read_all(argv[optind + 1], 16000, &pcm, &n, &rate, &err);
        if (rc == 0)
            rc = av_coupling_of(&b, argv[optind], pcm, n, rate, &res, &err);
        av_bvh_free(&b);
        free(pcm);
    }
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    if (json) {
        json_t *o = json_pack("{s:i, s:f, s:f, s:f, s:i, s:f}", "frames", res.frames, "r", res.r,
                              "null_mean", res.null_mean, "null_sd", res.null_sd, "null_shifts",
                              res.null_shifts, "z", res.z);
        json_dumpf(o, stdout, JSON_INDENT(2));
        putchar('\n');
        json_decref(o);
    } else {
        printf("coupling r %.3f over %d frames; null %.3f +- %.3f (%d shifts); z %.2f\n", res.r,
               res.frames, res.null_mean, res.null_sd, res.null_shifts, res.z);
    }
    return CLI_OK;
}
