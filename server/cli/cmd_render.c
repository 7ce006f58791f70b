/* avatar render: stick-figure pictures of a BVH clip, to look at motion.
 *
 *   avatar render -o OUT.png [--frame F | --frames A:B:STEP] [options] FILE.bvh
 *
 * What is drawn is described in lib/av_render.h (drawn with cairo, which
 * also writes the PNG).
 */
#include "cli.h"
#include "av_motion_file.h"
#include "av_render.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void render_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar render -o OUT.png [--frame F | --frames A:B[:STEP]] [options]\n"
        "                     FILE.bvh\n"
        "\n"
        "Draws frames of a clip as stick figures (bones as thick lines, joints as\n"
        "dots; the character's left blue, right red), each frame as a front view\n"
        "beside a side view, several frames as a contact sheet, into a PNG.\n"
        "Without --frame or --frames: 12 frames spread over the clip.\n"
        "\n"
        "Options:\n"
        "  -o, --output OUT.png   image to write (required)\n"
        "  --frame F              one frame (0-based)\n"
        "  --frames A:B[:STEP]    frames A to B inclusive, every STEP (default 1);\n"
        "                         B past the end means the last frame\n"
        "  --size PX              pixels per view (default 240)\n"
        "  --columns N            frames per row (default 4)\n"
        "  -h, --help             this text\n");
}

/* "A:B" or "A:B:STEP" -> the frame list, B clamped to the clip. */
static int parse_range(const char *s, int nframes, int **frames, int *n)
{
    int a, b, step = 1, got = sscanf(s, "%d:%d:%d", &a, &b, &step);
    if (got < 2 || a < 0 || b < a || step < 1 || a >= nframes)
        return -1;
    if (b >= nframes)
        b = nframes - 1;
    *n = (b - a) / step + 1;
    *frames = malloc((size_t)*n * sizeof **frames);
    if (!*frames)
        return -1;
    for (int i = 0; i < *n; i++)
        (*frames)[i] = a + i * step;
    return 0;
}

int cmd_render(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},
        {"frame", required_argument, 0, 'f'},
        {"frames", required_argument, 0, 'F'},
        {"size", required_argument, 0, 's'},
        {"columns", required_argument, 0, 'c'},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "render", *out = NULL, *range = NULL;
    int frame = -1, c;
    av_render_options opt = AV_RENDER_OPTIONS_DEFAULT;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'f':
            if (cli_parse_int(cmd, "--frame", optarg, &frame) != 0)
                return CLI_USAGE;
            break;
        case 'F': range = optarg; break;
        case 's':
            if (cli_parse_int(cmd, "--size", optarg, &opt.cell) != 0)
                return CLI_USAGE;
            break;
        case 'c':
            if (cli_parse_int(cmd, "--columns", optarg, &opt.columns) != 0)
                return CLI_USAGE;
            break;
        case 'h': render_usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (!out)
        return cli_usage_error(cmd, "-o OUT.png is required");
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one BVH file");
    if (frame >= 0 && range)
        return cli_usage_error(cmd, "give --frame or --frames, not both");
    if (opt.cell < 32 || opt.cell > 2048 || opt.columns < 1 || opt.columns > 64)
        return cli_usage_error(cmd, "--size must be 32..2048 and --columns 1..64");
    av_bvh bvh;
    av_error err;
    if (av_motion_load(&bvh, argv[optind], &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    int *frames = NULL, n = 0, rc = CLI_OK;
    if (range) {
        if (parse_range(range, bvh.nframes, &frames, &n) != 0)
            rc = cli_usage_error(cmd, "--frames: '%s' is not A:B[:STEP] with 0 <= A <= B and "
                                 "A < %d frames", range, bvh.nframes);
    } else if (frame >= 0) {
        frames = malloc(sizeof *frames);
        n = 1;
        if (frames)
            frames[0] = frame;
    } else {
        n = bvh.nframes < 12 ? bvh.nframes : 12;
        frames = malloc((size_t)(n > 0 ? n : 1) * sizeof *frames);
        for (int i = 0; frames && i < n; i++)
            frames[i] = n > 1 ? (int)((long)i * (bvh.nframes - 1) / (n - 1)) : 0;
    }
    if (rc == CLI_OK) {
        av_image img;
        if (!frames || av_render_sheet(&bvh, frames, n, &opt, &img, &err) != 0 ||
            av_image_write_png(&img, out, &err) != 0) {
            fprintf(stderr, "avatar %s: %s: %s\n", cmd, argv[optind],
                    frames ? err.msg : "out of memory");
            rc = CLI_FAIL;
        } else {
            fprintf(stderr, "%s: %d frames, %d x %d\n", out, n, img.w, img.h);
        }
        if (frames)
            av_image_free(&img);
    }
    free(frames);
    av_bvh_free(&bvh);
    return rc;
}
