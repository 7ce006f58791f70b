/* avatar library: build a motion library from BVH clips, and describe one.
 *
 *   avatar library build -o DIR [options] FILE.bvh|DIR ...
 *   avatar library info [--json] LIB
 *   avatar library generate --preset humanoid|tentacles [--seed N] [--minutes M] -o DIR
 *   avatar library compare [--json] CANDIDATE REFERENCE
 *
 * The library format and what is in it are described in lib/av_library.h.
 */
#include "cli.h"
#include "av_gen.h"
#include "av_libcompare.h"
#include "av_library.h"
#include "av_model.h"

#include <errno.h>
#include <getopt.h>
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== library build ==== */

static void build_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar library build -o DIR [options] FILE.bvh|DIR ...\n"
        "\n"
        "Cuts BVH clips into gesture phases on the hands' mean speed, computes each\n"
        "phase's six kinematic parameters (temporal extent, spatial extent, velocity,\n"
        "acceleration, curvature, height; METHOD.md section 2) and writes a library\n"
        "directory: DIR/library.avl, DIR/manifest.json and DIR/clips/*.bvh.\n"
        "Directories are searched recursively for *.bvh.\n"
        "\n"
        "Options:\n"
        "  -o, --output DIR            library directory to write (required)\n"
        "  --name NAME                 library name (default: DIR's last component)\n"
        "  --hands LEFT,RIGHT          hand joints (default: found by name, e.g. Hand_L,\n"
        "                              LeftHand, L_Wrist); any number of effectors for a\n"
        "                              non-humanoid, e.g. --hands T1,T2,...,T8\n"
        "  --root JOINT                joint whose translation and yaw are removed\n"
        "                              (default: the topmost joint that translates)\n"
        "  --units auto|m|cm|in|SCALE  file units, or metres per unit (default: auto,\n"
        "                              from the skeleton's size)\n"
        "  --threshold M/S             phase boundary speed (default: a fraction of\n"
        "                              each clip's median hand speed)\n"
        "  --threshold-fraction F      that fraction (default 0.8)\n"
        "  --min-phase S               shortest phase in seconds (default 0.1)\n"
        "  --max-hold S                longest hold before it is split (default 2.0)\n"
        "  --normalise-from MODEL|LIB  normalise with the W, B (and rest height) of a\n"
        "                              model's training corpus, or of another library,\n"
        "                              instead of this library's own (METHOD.md\n"
        "                              section 2); not needed for a controller, which\n"
        "                              normalises with its model's W, B itself\n"
        "  -h, --help                  this text\n");
}

static int parse_units(const char *s, double *scale)
{
    if (strcmp(s, "auto") == 0)
        *scale = 0;
    else if (strcmp(s, "m") == 0)
        *scale = 1;
    else if (strcmp(s, "cm") == 0)
        *scale = 0.01;
    else if (strcmp(s, "in") == 0)
        *scale = 0.0254;
    else {
        char *end;
        *scale = strtod(s, &end);
        if (end == s || *end || !(*scale > 0))
            return -1;
    }
    return 0;
}

static char *last_component(const char *path)
{
    char *copy = strdup(path);
    if (!copy)
        return NULL;
    size_t n = strlen(copy);
    while (n > 1 && copy[n - 1] == '/')
        copy[--n] = '\0';
    const char *slash = strrchr(copy, '/');
    char *name = strdup(slash ? slash + 1 : copy);
    free(copy);
    return name;
}

/* W, B from a model file, or else from a library. */
static int load_norm(const char *path, av_norm *norm)
{
    av_model m;
    av_error e1, e2;
    if (av_model_load(&m, path, &e1) == 0) {
        *norm = m.norm;
        av_model_free(&m);
        return 0;
    }
    av_library lib;
    if (av_library_load(&lib, path, &e2) == 0) {
        *norm = lib.norm;
        av_library_free(&lib);
        return 0;
    }
    fprintf(stderr, "avatar library build: --normalise-from: %s is neither a model (%s) nor a "
            "library (%s)\n", path, e1.msg, e2.msg);
    return -1;
}

int cmd_library_build(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'},
        {"name", required_argument, 0, 'n'},
        {"hands", required_argument, 0, 'H'},
        {"root", required_argument, 0, 'r'},
        {"units", required_argument, 0, 'u'},
        {"threshold", required_argument, 0, 't'},
        {"threshold-fraction", required_argument, 0, 'f'},
        {"min-phase", required_argument, 0, 'm'},
        {"max-hold", required_argument, 0, 'x'},
        {"normalise-from", required_argument, 0, 'N'},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "library build", *out = NULL, *norm_from = NULL;
    av_library_options opt = {0};
    opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
    opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'n': opt.name = optarg; break;
        case 'H': opt.traj.effectors = optarg; break;
        case 'r': opt.traj.root = optarg; break;
        case 'u':
            if (parse_units(optarg, &opt.traj.unit_scale) != 0)
                return cli_usage_error(cmd, "--units: '%s' is not auto, m, cm, in or a "
                                       "positive number", optarg);
            break;
        case 't':
            if (cli_parse_double(cmd, "--threshold", optarg, &opt.seg.threshold) != 0)
                return CLI_USAGE;
            break;
        case 'f':
            if (cli_parse_double(cmd, "--threshold-fraction", optarg,
                                 &opt.seg.threshold_fraction) != 0)
                return CLI_USAGE;
            break;
        case 'm':
            if (cli_parse_double(cmd, "--min-phase", optarg, &opt.seg.min_s) != 0)
                return CLI_USAGE;
            break;
        case 'x':
            if (cli_parse_double(cmd, "--max-hold", optarg, &opt.seg.max_hold_s) != 0)
                return CLI_USAGE;
            break;
        case 'N': norm_from = optarg; break;
        case 'h': build_usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    av_norm norm;
    if (norm_from) {
        if (load_norm(norm_from, &norm) != 0)
            return CLI_FAIL;
        opt.norm = &norm;
    }
    if (!out)
        return cli_usage_error(cmd, "-o DIR is required");
    if (optind >= argc)
        return cli_usage_error(cmd, "give at least one BVH file or directory");
    if (!(opt.seg.min_s > 0) || !(opt.seg.max_hold_s > 0) ||
        !(opt.seg.threshold_fraction > 0))
        return cli_usage_error(cmd, "--min-phase, --max-hold and --threshold-fraction must "
                               "be positive");
    char *name = last_component(out);
    if (!opt.name)
        opt.name = name;
    av_library lib;
    av_error err;
    int rc = av_library_build((const char *const *)argv + optind, argc - optind, &opt,
                              cli_progress, "reading clips", &lib, &err);
    if (rc == 0) {
        rc = av_library_save(&lib, out, &err);
        if (rc == 0)
            fprintf(stderr, "%s: %d clips, %d segments, %.1f s of motion\n", out,
                    lib.nclips, lib.nsegments, av_library_seconds(&lib));
        av_library_free(&lib);
    }
    free(name);
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* ==== library info ==== */

static void info_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar library info [--json] LIB\n"
        "\n"
        "Describes a library (its directory or its library.avl): clips, segments,\n"
        "frames, seconds, mean segment length, and the mean and standard deviation\n"
        "of each normalised kinematic parameter (params_mean, params_std) and of the\n"
        "raw log-scale ones (raw_mean, raw_std).\n"
        "\n"
        "Options:\n"
        "  --json      print one JSON object on stdout\n"
        "  -h, --help  this text\n");
}

static json_t *named_params(const double v[AV_NPARAMS])
{
    json_t *o = json_object();
    for (int p = 0; p < AV_NPARAMS; p++)
        json_object_set_new(o, av_param_names[p], json_real(v[p]));
    return o;
}

static json_t *library_summary(const av_library *lib)
{
    double mean[AV_NPARAMS] = {0}, sd[AV_NPARAMS] = {0};
    double rmean[AV_NPARAMS] = {0}, rsd[AV_NPARAMS] = {0};
    double seg_seconds = 0;
    int n = lib->nsegments, active = 0;
    for (int i = 0; i < n; i++) {
        const av_lib_segment *g = &lib->segments[i];
        seg_seconds += (g->last - g->first + 1) * lib->clips[g->clip].frame_time;
        active += g->active;
        for (int p = 0; p < AV_NPARAMS; p++) {
            mean[p] += g->param[p] / n;
            rmean[p] += g->raw[p] / n;
        }
    }
    for (int i = 0; i < n; i++)
        for (int p = 0; p < AV_NPARAMS; p++) {
            double d = lib->segments[i].param[p] - mean[p];
            double r = lib->segments[i].raw[p] - rmean[p];
            sd[p] += d * d / n;
            rsd[p] += r * r / n;
        }
    for (int p = 0; p < AV_NPARAMS; p++) {
        sd[p] = sqrt(sd[p]);
        rsd[p] = sqrt(rsd[p]);
    }
    double seconds = av_library_seconds(lib);
    json_t *o = json_object();
    json_object_set_new(o, "name", json_string(lib->name));
    json_object_set_new(o, "clips", json_integer(lib->nclips));
    json_object_set_new(o, "segments", json_integer(n));
    json_object_set_new(o, "frames", json_integer(av_library_frames(lib)));
    json_object_set_new(o, "seconds", json_real(seconds));
    json_object_set_new(o, "mean_segment_seconds", json_real(n ? seg_seconds / n : 0));
    json_object_set_new(o, "segments_per_second", json_real(seconds > 0 ? n / seconds : 0));
    json_object_set_new(o, "active_fraction", json_real(n ? (double)active / n : 0));
    json_object_set_new(o, "h_rest_m", json_real(lib->norm.h_rest));
    json_object_set_new(o, "params_mean", named_params(mean));
    json_object_set_new(o, "params_std", named_params(sd));
    json_object_set_new(o, "raw_mean", named_params(rmean));
    json_object_set_new(o, "raw_std", named_params(rsd));
    json_object_set_new(o, "normalisation", json_string(lib->norm_fitted ? "own corpus"
                                                                         : "given"));
    return o;
}

static void print_text_summary(json_t *o)
{
    printf("library %s: %lld clips, %lld segments, %lld frames, %.1f s\n",
           json_string_value(json_object_get(o, "name")),
           json_integer_value(json_object_get(o, "clips")),
           json_integer_value(json_object_get(o, "segments")),
           json_integer_value(json_object_get(o, "frames")),
           json_real_value(json_object_get(o, "seconds")));
    printf("mean segment %.3f s, %.2f segments/s, %.0f%% active phases\n",
           json_real_value(json_object_get(o, "mean_segment_seconds")),
           json_real_value(json_object_get(o, "segments_per_second")),
           100 * json_real_value(json_object_get(o, "active_fraction")));
    printf("%-16s %10s %10s %10s %10s\n", "parameter", "mean", "std", "raw mean", "raw std");
    for (int p = 0; p < AV_NPARAMS; p++) {
        const char *k = av_param_names[p];
        printf("%-16s %10.3f %10.3f %10.3f %10.3f\n", k,
               json_real_value(json_object_get(json_object_get(o, "params_mean"), k)),
               json_real_value(json_object_get(json_object_get(o, "params_std"), k)),
               json_real_value(json_object_get(json_object_get(o, "raw_mean"), k)),
               json_real_value(json_object_get(json_object_get(o, "raw_std"), k)));
    }
}

/* The options of info and compare, [--json] [-h]: returns -1 to go on, or
 * the exit code. */
static int json_options(int argc, char **argv, const char *cmd, void (*usage)(FILE *),
                        int *json)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    int c;
    *json = 0;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        if (c == 'j')
            *json = 1;
        else if (c == 'h') {
            usage(stdout);
            return CLI_OK;
        } else
            return cli_usage_error(cmd, "unknown option");
    }
    return -1;
}

int cmd_library_info(int argc, char **argv)
{
    const char *cmd = "library info";
    int json, rc = json_options(argc, argv, cmd, info_usage, &json);
    if (rc >= 0)
        return rc;
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one library");
    av_library lib;
    av_error err;
    if (av_library_load(&lib, argv[optind], &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    json_t *o = library_summary(&lib);
    av_library_free(&lib);
    if (json) {
        json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
        putchar('\n');
    } else {
        print_text_summary(o);
    }
    json_decref(o);
    return CLI_OK;
}

/* ==== library generate ==== */

static void generate_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar library generate --preset humanoid|tentacles [--seed N]\n"
        "                               [--minutes M] -o DIR\n"
        "\n"
        "Authors a motion library in code (no mocap needed; lib/av_gen.h): writes the\n"
        "clips to DIR/src/*.bvh and their labels (kind, hand, stroke frames) to\n"
        "DIR/gestures.json, then builds them into the library directory DIR\n"
        "(library.avl, manifest.json, clips/), as 'avatar library build' would, with\n"
        "the preset's effectors (the two hands; the eight tentacle tips).\n"
        "The same seed gives byte-identical files.\n"
        "\n"
        "Presets:\n"
        "  humanoid    a speaker: idle, beats (3 amplitudes x 2 speeds x 3 heights x\n"
        "              left/right/both), palm-up presentations, spreads, pointing,\n"
        "              wave, shrug, nod\n"
        "  tentacles   a body with eight tentacles: tip beats, raises, spreads,\n"
        "              pointing, waves, idle\n"
        "\n"
        "Options:\n"
        "  --preset NAME     humanoid or tentacles (required)\n"
        "  -o, --output DIR  library directory to write (required)\n"
        "  --seed N          random seed (default %d)\n"
        "  --minutes M       at least this much motion (default %g)\n"
        "  --normalise-from MODEL|LIB  normalise with that model's (or library's)\n"
        "                    W, B instead of the library's own (optional: a\n"
        "                    controller normalises with its model's W, B)\n"
        "  -h, --help        this text\n",
        AV_GEN_DEFAULT_SEED, AV_GEN_DEFAULT_MINUTES);
}

int cmd_library_generate(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"preset", required_argument, 0, 'p'},
        {"output", required_argument, 0, 'o'},
        {"seed", required_argument, 0, 's'},
        {"minutes", required_argument, 0, 'm'},
        {"normalise-from", required_argument, 0, 'N'},
        {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "library generate", *out = NULL, *preset = NULL, *norm_from = NULL;
    av_gen_options gopt = {AV_GEN_DEFAULT_SEED, AV_GEN_DEFAULT_MINUTES};
    int c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'p': preset = optarg; break;
        case 'o': out = optarg; break;
        case 's': {
            char *end;
            errno = 0;
            unsigned long long v = strtoull(optarg, &end, 10);
            if (end == optarg || *end || errno || optarg[0] == '-')
                return cli_usage_error(cmd, "--seed: '%s' is not a non-negative integer",
                                       optarg);
            gopt.seed = v;
            break;
        }
        case 'm':
            if (cli_parse_double(cmd, "--minutes", optarg, &gopt.minutes) != 0)
                return CLI_USAGE;
            break;
        case 'N': norm_from = optarg; break;
        case 'h': generate_usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    av_norm norm;
    if (norm_from && load_norm(norm_from, &norm) != 0)
        return CLI_FAIL;
    if (!preset)
        return cli_usage_error(cmd, "--preset humanoid|tentacles is required");
    if (!out)
        return cli_usage_error(cmd, "-o DIR is required");
    if (optind != argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    if (!(gopt.minutes >= 0 && gopt.minutes <= 600))
        return cli_usage_error(cmd, "--minutes must be in 0..600");
    av_gen_set set;
    av_error err;
    if (av_gen_generate(preset, &gopt, &set, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return strncmp(err.msg, "generate: unknown preset", 24) == 0 ? CLI_USAGE : CLI_FAIL;
    }
    av_library lib;
    char *name = last_component(out);
    int rc = name ? av_gen_build(&set, out, name, norm_from ? &norm : NULL, cli_progress,
                                 "building", &lib, &err)
                  : av_error_set(&err, "out of memory");
    if (rc == 0) {
        fprintf(stderr, "%s: %s preset, seed %llu: %d clips, %d segments, %.1f s of motion\n",
                out, preset, (unsigned long long)gopt.seed, lib.nclips, lib.nsegments,
                av_library_seconds(&lib));
        av_library_free(&lib);
    }
    free(name);
    av_gen_set_free(&set);
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* ==== library compare ==== */

static void compare_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar library compare [--json] CANDIDATE REFERENCE\n"
        "\n"
        "Compares the raw (log-scale) kinematic parameters of two libraries' segments,\n"
        "e.g. a generated library against one built from real motion: per parameter,\n"
        "the fraction of the reference's segments inside the candidate's 5th-95th\n"
        "percentile range (coverage), the overlap coefficient of the two histograms\n"
        "(%d common bins; 1 = the same distribution), both ranges and means.\n"
        "\n"
        "Options:\n"
        "  --json      print one JSON object on stdout\n"
        "  -h, --help  this text\n", AV_COMPARE_BINS);
}

int cmd_library_compare(int argc, char **argv)
{
    const char *cmd = "library compare";
    int json, rc = json_options(argc, argv, cmd, compare_usage, &json);
    if (rc >= 0)
        return rc;
    if (optind + 2 != argc)
        return cli_usage_error(cmd, "give a candidate and a reference library");
    av_library lib[2];
    av_error err;
    for (int i = 0; i < 2; i++)
        if (av_library_load(&lib[i], argv[optind + i], &err) != 0) {
            fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
            if (i)
                av_library_free(&lib[0]);
            return CLI_FAIL;
        }
    av_param_compare pc[AV_NPARAMS];
    av_library_compare(&lib[0], &lib[1], pc);
    json_t *o = json_object();
    for (int p = 0; p < AV_NPARAMS; p++)
        json_object_set_new(o, av_param_names[p],
                            json_pack("{s:f,s:f,s:[f,f],s:[f,f],s:f,s:f}", "coverage",
                                      pc[p].coverage, "overlap", pc[p].overlap,
                                      "candidate_p5_p95", pc[p].cand_p05, pc[p].cand_p95,
                                      "reference_p5_p95", pc[p].ref_p05, pc[p].ref_p95,
                                      "candidate_mean", pc[p].cand_mean, "reference_mean",
                                      pc[p].ref_mean));
    if (json) {
        json_dumpf(o, stdout, JSON_INDENT(2) | JSON_REAL_PRECISION(6));
        putchar('\n');
    } else {
        printf("candidate %s: %d segments; reference %s: %d segments\n", lib[0].name,
               lib[0].nsegments, lib[1].name, lib[1].nsegments);
        printf("%-16s %8s %8s %17s %17s\n", "parameter", "coverage", "overlap",
               "candidate p5..p95", "reference p5..p95");
        for (int p = 0; p < AV_NPARAMS; p++)
            printf("%-16s %8.2f %8.2f %8.2f..%-8.2f %8.2f..%-8.2f\n", av_param_names[p],
                   pc[p].coverage, pc[p].overlap, pc[p].cand_p05, pc[p].cand_p95,
                   pc[p].ref_p05, pc[p].ref_p95);
    }
    json_decref(o);
    av_library_free(&lib[0]);
    av_library_free(&lib[1]);
    return CLI_OK;
}
