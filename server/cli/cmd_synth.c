/* avatar synth: animate a recording with a controller, offline or online,
 * and write the animation as BVH on the library's skeleton.
 *
 *   avatar synth -o OUT.bvh --controller CTRL --model MODEL [--offline|--online] AUDIO
 */
#include "cli.h"
#include "av_coupling.h"
#include "av_audio_file.h"
#include "av_fileio.h"
#include "av_synth.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar synth -o OUT.bvh --controller CTRL --model MODEL [options] AUDIO\n"
        "\n"
        "Animates a recording. --offline (default) knows the whole recording: CRF\n"
        "forward-backward and dynamic programming (paper section 7.1). --online runs\n"
        "the daemon's per-speaker controller on the recording fed at real-time\n"
        "positions (paper section 7.2). Writes the animation as BVH on the library's\n"
        "skeleton (view it in any BVH viewer).\n"
        "\n"
        "Options:\n"
        "  -o, --output OUT.bvh    animation to write\n"
        "  --controller CTRL       controller file (its library is found from it)\n"
        "  --model MODEL           the model the controller was built for\n"
        "  --library DIR           the library directory, if not where the controller says\n"
        "  --offline | --online    synthesis mode (default offline)\n"
        "  --look-ahead S          online: decision look-ahead (default 0.15 s)\n"
        "  --json                  print the chosen segments with their times, the\n"
        "                          coupling of hand speed to the speech's loudness\n"
        "                          (as `avatar eval coupling`) and the variety: share\n"
        "                          of distinct segments overall and in the worst\n"
        "                          minute, and the longest loop (a cycle of 1..6\n"
        "                          segments repeated loop_repeats times in a row)\n"
        "  -h, --help              this text\n");
}

static void print_json(const av_library *lib, const av_play *plays, int n, double step,
                       const char *mode, const av_coupling *cp)
{
    json_t *arr = json_array();
    for (int i = 0; i < n; i++) {
        const av_lib_segment *s = &lib->segments[plays[i].segment];
        json_array_append_new(arr, json_pack("{s:i, s:s, s:i, s:i, s:f, s:f}", "segment",
                              plays[i].segment, "clip", lib->clips[s->clip].name,
                              "first_frame", plays[i].first_frame, "last_frame",
                              plays[i].last_frame, "start", plays[i].start_step * step, "end",
                              (plays[i].end_step + 1) * step));
    }
    av_variety v;
    av_synth_variety(plays, n, step, 60, &v);
    json_t *o = json_pack("{s:s, s:i, s:o, s:{s:f, s:f, s:f, s:f, s:i}, s:{s:f, s:f, s:i, s:i}}",
                          "mode", mode, "plays", n, "segments", arr, "coupling", "r", cp->r,
                          "null_mean", cp->null_mean, "null_sd", cp->null_sd, "z", cp->z,
                          "frames", cp->frames, "variety", "distinct_share",
                          v.distinct_share, "worst_minute_share", v.worst_window_share,
                          "loop_repeats", v.loop_repeats, "loop_period", v.loop_period);
    json_dumpf(o, stdout, JSON_INDENT(2));
    putchar('\n');
    json_decref(o);
}

int cmd_synth(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'}, {"controller", required_argument, 0, 'c'},
        {"model", required_argument, 0, 'm'}, {"library", required_argument, 0, 'l'},
        {"offline", no_argument, 0, 'F'}, {"online", no_argument, 0, 'N'},
        {"look-ahead", required_argument, 0, 'a'}, {"json", no_argument, 0, 'j'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "synth", *out = NULL, *ctl_path = NULL, *model_path = NULL, *lib_arg = NULL;
    int online = 0, json = 0, c;
    double look = 0.15;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'c': ctl_path = optarg; break;
        case 'm': model_path = optarg; break;
        case 'l': lib_arg = optarg; break;
        case 'F': online = 0; break;
        case 'N': online = 1; break;
        case 'a':
            if (cli_parse_double(cmd, "--look-ahead", optarg, &look) != 0)
                return CLI_USAGE;
            break;
        case 'j': json = 1; break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (!ctl_path || !model_path || (!out && !json))
        return cli_usage_error(cmd, "--controller, --model and -o OUT.bvh (or --json) are required");
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one audio file");
    av_error err;
    av_controller ctl;
    av_model model;
    av_library lib;
    float *pcm = NULL;
    size_t n = 0;
    int rate = 0;
    av_play *plays = NULL;
    int np = 0, rc;
    if (av_controller_load(&ctl, ctl_path, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    char *dir = lib_arg ? strdup(lib_arg) : av_controller_library_dir(&ctl, ctl_path);
    int have_model = 0, have_lib = 0;
    rc = av_controller_check_model(&ctl, model_path, &err);
    if (rc == 0 && (rc = av_model_load(&model, model_path, &err)) == 0)
        have_model = 1;
    if (rc == 0)
        rc = av_controller_check_library(&ctl, dir, &err);
    if (rc == 0 && (rc = av_library_load(&lib, dir, &err)) == 0)
        have_lib = 1;
    cli_progress("synth", 1, 4, "reading the recording"); /* on a terminal only */
    if (rc == 0)
        rc = av_audio_read_all(argv[optind], 16000, &pcm, &n, &rate, &err);
    cli_progress("synth", 2, 4, online ? "online synthesis" : "offline synthesis");
    if (rc == 0)
        rc = online ? av_synth_online(&model, &ctl, &lib, pcm, n, rate, look, &plays, &np, &err)
                    : av_synth_offline(&model, &ctl, &lib, pcm, n, rate, &plays, &np, &err);
    cli_progress("synth", 3, 4, "rendering");
    av_coupling cp = {0};
    av_bvh anim;
    if (rc == 0 && (rc = av_synth_render(&lib, dir, plays, np, &anim, &err)) == 0) {
        if (json)
            rc = av_coupling_of(&anim, "the animation", pcm, n, rate, &cp, &err);
        if (rc == 0 && out)
            rc = av_bvh_save(&anim, out, &err);
        if (rc == 0 && out && !json)
            fprintf(stderr, "%s: %d segments, %d frames (%.1f s) for %.1f s of audio\n", out, np,
                    anim.nframes, anim.nframes * anim.frame_time, (double)n / rate);
        av_bvh_free(&anim);
    }
    cli_progress("synth", 4, 4, "done");
    if (rc == 0 && json)
        print_json(&lib, plays, np, model.grid.dt, online ? "online" : "offline", &cp);
    free(plays);
    free(pcm);
    free(dir);
    if (have_lib)
        av_library_free(&lib);
    if (have_model)
        av_model_free(&model);
    av_controller_free(&ctl);
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}
