/* avatar controller: build a gesture controller for a library under a model,
 * and describe one.
 *
 *   avatar controller build -o CTRL --model MODEL --library LIB [options]
 *   avatar controller tones -o TONES.json --model MODEL --styles DIR...
 *   avatar controller info [--json] CTRL
 *
 * The controller file and what it holds are described in lib/av_controller.h,
 * the value iteration in lib/av_mdp.h.
 */
#include "cli.h"
#include "av_controller.h"
#include "av_fileio.h"
#include "av_model.h"

#include <getopt.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ==== controller build ==== */

static void build_usage(FILE *out)
{
    fprintf(out,
        "usage: avatar controller build -o CTRL --model MODEL --library LIB [options]\n"
        "\n"
        "Computes the expected parameter distance of every segment of LIB to every\n"
        "hidden state of MODEL (the delta vectors), runs value iteration of the MDP\n"
        "over (segment, end point, state) and culls dominated choices (METHOD.md\n"
        "section 6). Any library works: its raw parameters are normalised with\n"
        "MODEL's W, B here.\n"
        "\n"
        "Options:\n"
        "  -o, --output CTRL            controller file to write (required)\n"
        "  --model MODEL                model file (required)\n"
        "  --library LIB                library directory (required)\n"
        "  --eta X                      discount per inference step (default 0.9)\n"
        "  --tolerance X                stop when values change less (default 1e-4)\n"
        "  --threads N                  threads (default: all cores)\n"
        "  --interrupt-penalty X        added to every interruption (default 4.0)\n"
        "  --w-pose X, --w-length X, --w-signature X   transition cost weights\n"
        "                               (defaults 60 per m, 0.5, 0.5)\n"
        "  --gestures LIST              semantic gestures keywords and requests can call\n"
        "                               for: comma-separated clip-name prefixes (wave,\n"
        "                               point, shake, ...), 'all' (default: every name\n"
        "                               but idle and beat) or 'none' (METHOD.md section 7)\n"
        "  --window-fraction X          f'_start at most X of a gesture's length before\n"
        "                               its stroke (default 0.25)\n"
        "  --styles DIR                 fit tones from styled BVH takes under DIR\n"
        "                               (DATASET_CONTENT_STYLE_NNN.bvh, e.g. the\n"
        "                               Bandai-Namco sets; repeatable) and add one value\n"
        "                               table per tone\n"
        "  --tones FILE                 the same from a tone file (`controller tones`)\n"
        "  --tone-list LIST             tones to fit with --styles (default\n"
        "                               " AV_STYLE_DEFAULT_TONES ")\n"
        "  --json                       print seconds, sweeps, segments, pruned_fraction\n"
        "  -h, --help                   this text\n");
}

typedef struct progress_ctx { int tty; } progress_ctx;

static void on_sweep(void *ud, int sweep, double residual)
{
    progress_ctx *p = ud;
    if (p->tty) {
        fprintf(stderr, "\r\033[Kvalue iteration: sweep %d, max change %.3g", sweep, residual);
        fflush(stderr);
    }
}

/* The library path as the controller should record it: relative to the
 * controller file's directory when both are relative (so the pair moves). */
static char *recorded_library_path(const char *library, const char *out)
{
    if (library[0] == '/' || out[0] == '/')
        return realpath(library, NULL);
    char *cdir = strdup(out), *slash = strrchr(cdir, '/');
    char *rc = NULL;
    if (!slash) {
        rc = strdup(library);
    } else {
        *slash = '\0';
        char *a = realpath(cdir, NULL), *b = realpath(library, NULL);
        if (a && b) {
            size_t n = strlen(a);
            if (strncmp(a, b, n) == 0 && b[n] == '/')
                rc = strdup(b + n + 1);
            else
                rc = strdup(b);
        }
        free(a);
        free(b);
    }
    free(cdir);
    return rc;
}

static void on_style(void *ud, const char *what)
{
    progress_ctx *p = ud;
    if (p->tty)
        fprintf(stderr, "\r\033[Kstyles: %s", what);
}

static int add_semantics(av_controller *ctl, const av_library *lib, const char *lib_path,
                         const char *gestures, double window, av_error *err)
{
    if (strcmp(gestures, "none") == 0)
        return 0;
    int *strokes = malloc((size_t)lib->nclips * sizeof *strokes);
    struct stat st;
    int is_dir = stat(lib_path, &st) == 0 && S_ISDIR(st.st_mode);
    int rc = strokes ? 0 : av_error_set(err, "out of memory");
    if (rc == 0 && is_dir)
        rc = av_sem_read_strokes(lib_path, lib, strokes, err);
    if (rc == 0)
        rc = av_controller_add_gestures(ctl, lib, gestures, is_dir ? strokes : NULL, window, err);
    free(strokes);
    return rc != 0 ? av_error_prefix(err, "--gestures") : 0;
}

static int add_tones(av_controller *ctl, const av_library *lib, const av_model *model,
                     const char *const *styles, int nstyles, const char *tones_file,
                     const char *tone_list, progress_ctx *pc, av_error *err)
{
    av_toneset ts;
    int rc = tones_file ? av_toneset_load(&ts, tones_file, err)
                        : av_style_fit(styles, nstyles, tone_list, &model->norm, on_style, pc,
                                       &ts, err);
    if (rc != 0)
        return av_error_prefix(err, tones_file ? "--tones" : "--styles");
    av_states ms = av_model_state_space(model);
    rc = av_controller_add_tones(ctl, lib, &ms, &model->norm, &ts, on_sweep, pc, err);
    if (pc->tty)
        fputc('\n', stderr);
    av_toneset_free(&ts);
    return rc;
}

int cmd_controller_build(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'}, {"model", required_argument, 0, 'm'},
        {"library", required_argument, 0, 'l'}, {"eta", required_argument, 0, 'e'},
        {"tolerance", required_argument, 0, 't'}, {"threads", required_argument, 0, 'T'},
        {"interrupt-penalty", required_argument, 0, 'i'},
        {"w-pose", required_argument, 0, 'p'}, {"w-length", required_argument, 0, 'L'},
        {"w-signature", required_argument, 0, 's'}, {"json", no_argument, 0, 'j'},
        {"gestures", required_argument, 0, 'g'}, {"window-fraction", required_argument, 0, 'w'},
        {"styles", required_argument, 0, 'S'}, {"tones", required_argument, 0, 'O'},
        {"tone-list", required_argument, 0, 'n'},
        {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "controller build", *out = NULL, *model_path = NULL, *lib_path = NULL;
    const char *gestures = "all", *tones_file = NULL, *tone_list = NULL, *styles[16];
    int nstyles = 0;
    double window = 0;
    av_mdp_params mdp = AV_MDP_DEFAULTS;
    av_succ_params succ = AV_SUCC_DEFAULTS;
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        double *d = NULL;
        const char *name = NULL;
        switch (c) {
        case 'o': out = optarg; break;
        case 'm': model_path = optarg; break;
        case 'l': lib_path = optarg; break;
        case 'e': d = &mdp.eta; name = "--eta"; break;
        case 't': d = &mdp.tolerance; name = "--tolerance"; break;
        case 'T':
            if (cli_parse_int(cmd, "--threads", optarg, &mdp.threads) != 0)
                return CLI_USAGE;
            break;
        case 'i': d = &succ.interrupt_penalty; name = "--interrupt-penalty"; break;
        case 'p': d = &succ.w_pose; name = "--w-pose"; break;
        case 'L': d = &succ.w_length; name = "--w-length"; break;
        case 's': d = &succ.w_signature; name = "--w-signature"; break;
        case 'j': json = 1; break;
        case 'g': gestures = optarg; break;
        case 'w': d = &window; name = "--window-fraction"; break;
        case 'S':
            if (nstyles == 16)
                return cli_usage_error(cmd, "--styles: at most 16 directories");
            styles[nstyles++] = optarg;
            break;
        case 'O': tones_file = optarg; break;
        case 'n': tone_list = optarg; break;
        case 'h': build_usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
        if (d && cli_parse_double(cmd, name, optarg, d) != 0)
            return CLI_USAGE;
    }
    if (!out || !model_path || !lib_path)
        return cli_usage_error(cmd, "-o CTRL, --model MODEL and --library LIB are required");
    if (nstyles && tones_file)
        return cli_usage_error(cmd, "--styles and --tones exclude each other");
    if (optind != argc)
        return cli_usage_error(cmd, "unexpected argument '%s'", argv[optind]);
    av_error err;
    av_model model;
    av_library lib;
    char model_hash[AV_HASH_HEX], lib_hash[AV_HASH_HEX];
    char *avl = NULL;
    struct stat st;
    avl = (stat(lib_path, &st) == 0 && S_ISDIR(st.st_mode)) ? av_path_join(lib_path, AV_LIBRARY_FILE)
                                                            : strdup(lib_path);
    if (av_model_load(&model, model_path, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        free(avl);
        return CLI_FAIL;
    }
    int rc = av_library_load(&lib, lib_path, &err);
    if (rc == 0)
        rc = av_sha256_file(model_path, model_hash, &err);
    if (rc == 0)
        rc = av_sha256_file(avl, lib_hash, &err);
    free(avl);
    char *recorded = recorded_library_path(lib_path, out);
    av_controller ctl;
    progress_ctx pc = {isatty(STDERR_FILENO)};
    if (rc == 0) {
        av_states ms = av_model_state_space(&model);
        rc = av_controller_build(&ctl, &lib, recorded ? recorded : lib_path, lib_hash,
                                 &model.norm, &ms, model_hash, &succ, &mdp, on_sweep, &pc, &err);
        if (pc.tty)
            fputc('\n', stderr);
        if (rc == 0)
            rc = add_semantics(&ctl, &lib, lib_path, gestures, window, &err);
        if (rc == 0 && (nstyles || tones_file))
            rc = add_tones(&ctl, &lib, &model, styles, nstyles, tones_file, tone_list, &pc, &err);
        if (rc != 0 && ctl.N)
            av_controller_free(&ctl);
    }
    if (rc == 0) {
        rc = av_controller_save(&ctl, out, &err);
        const av_policy *p = &ctl.policy;
        double pruned = 1.0 - (double)p->entries_after / (double)p->entries_before;
        if (rc == 0 && json) {
            json_t *o = json_pack("{s:f, s:i, s:i, s:i, s:f, s:i, s:i}", "seconds", p->seconds,
                                  "sweeps", p->sweeps, "segments", ctl.N, "states", ctl.K,
                                  "pruned_fraction", pruned, "entries_before",
                                  (json_int_t)p->entries_before, "entries_after",
                                  (json_int_t)p->entries_after);
            json_dumpf(o, stdout, JSON_INDENT(2));
            putchar('\n');
            json_decref(o);
        } else if (rc == 0) {
            fprintf(stderr, "%s: %d segments x %d states, %d sweeps in %.2f s, %.2f%% of the "
                    "choices culled; %d gestures, %d tones\n", out, ctl.N, ctl.K, p->sweeps,
                    p->seconds, 100 * pruned, av_controller_gesture_count(&ctl),
                    av_controller_tone_count(&ctl));
        }
        av_controller_free(&ctl);
    }
    free(recorded);
    av_library_free(&lib);
    av_model_free(&model);
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* ==== controller tones ==== */

int cmd_controller_tones(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"output", required_argument, 0, 'o'}, {"model", required_argument, 0, 'm'},
        {"styles", required_argument, 0, 'S'}, {"tone-list", required_argument, 0, 'n'},
        {"provenance", required_argument, 0, 'p'}, {"help", no_argument, 0, 'h'},
        {0, 0, 0, 0}};
    const char *cmd = "controller tones", *out = NULL, *model_path = NULL, *list = NULL;
    const char *styles[16], *prov = NULL;
    int nstyles = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "o:h", longopts, NULL)) != -1) {
        switch (c) {
        case 'o': out = optarg; break;
        case 'm': model_path = optarg; break;
        case 'n': list = optarg; break;
        case 'p': prov = optarg; break;
        case 'S':
            if (nstyles == 16)
                return cli_usage_error(cmd, "--styles: at most 16 directories");
            styles[nstyles++] = optarg;
            break;
        case 'h':
            printf("usage: avatar controller tones -o TONES.json --model MODEL --styles DIR...\n"
                   "       [--tone-list LIST] [--provenance TEXT]\n\n"
                   "Fits the tones (METHOD.md section 7) from styled takes named\n"
                   "DATASET_CONTENT_STYLE_NNN.bvh: per tone a Gaussian over the segment\n"
                   "parameters of its takes and one over the 'normal' takes of the same\n"
                   "datasets, measured like MODEL's corpus. Default tones: %s.\n"
                   "`controller build --tones TONES.json` uses the file.\n",
                   AV_STYLE_DEFAULT_TONES);
            return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (!out || !model_path || !nstyles)
        return cli_usage_error(cmd, "-o TONES.json, --model MODEL and --styles DIR are required");
    av_model model;
    av_error err;
    if (av_model_load(&model, model_path, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    progress_ctx pc = {isatty(STDERR_FILENO)};
    av_toneset ts;
    int rc = av_style_fit(styles, nstyles, list, &model.norm, on_style, &pc, &ts, &err);
    if (pc.tty)
        fputc('\n', stderr);
    if (rc == 0) {
        ts.provenance = strdup(prov ? prov : "avatar controller tones");
        rc = av_toneset_save(&ts, out, &err);
        for (int m = 0; rc == 0 && m < ts.n; m++)
            fprintf(stderr, "%s: %s from %d files (%d segments) against %d normal (%d)\n", out,
                    ts.tones[m].name, ts.tones[m].files, ts.tones[m].segments,
                    ts.tones[m].neutral_files, ts.tones[m].neutral_segments);
        av_toneset_free(&ts);
    }
    av_model_free(&model);
    if (rc != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    return CLI_OK;
}

/* ==== controller info ==== */

static json_t *name_list(const av_controller *ctl, int tones)
{
    json_t *a = json_array();
    int n = tones ? av_controller_tone_count(ctl) : av_controller_gesture_count(ctl);
    for (int i = 0; i < n; i++)
        json_array_append_new(a, json_string(tones ? av_controller_tone_name(ctl, i)
                                                   : av_controller_gesture_name(ctl, i)));
    return a;
}

int cmd_controller_info(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"json", no_argument, 0, 'j'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "controller info";
    int json = 0, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        if (c == 'j')
            json = 1;
        else if (c == 'h') {
            printf("usage: avatar controller info [--json] CTRL\n\nDescribes a controller: "
                   "its library and model (by hash), size, sweeps and culling.\n");
            return CLI_OK;
        } else
            return cli_usage_error(cmd, "unknown option");
    }
    if (optind + 1 != argc)
        return cli_usage_error(cmd, "give exactly one controller file");
    av_controller ctl;
    av_error err;
    if (av_controller_load(&ctl, argv[optind], &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    const av_policy *p = &ctl.policy;
    json_t *o = json_pack("{s:s, s:s, s:s, s:s, s:i, s:i, s:i, s:f, s:f, s:f, s:f}",
                          "library", ctl.library_path, "library_name", ctl.library_name,
                          "library_sha256", ctl.library_hash, "model_sha256", ctl.model_hash,
                          "segments", ctl.N, "states", ctl.K, "sweeps", p->sweeps,
                          "build_seconds", p->seconds,
                          "pruned_fraction", 1.0 - (double)p->entries_after / (double)p->entries_before,
                          "eta", ctl.mdp.eta, "step_s", ctl.mdp.step_s);
    json_object_set_new(o, "gestures", name_list(&ctl, 0));
    json_object_set_new(o, "tones", name_list(&ctl, 1));
    if (json) {
        json_dumpf(o, stdout, JSON_INDENT(2));
        putchar('\n');
    } else {
        printf("controller for library '%s' (%s), %d segments x %d states, %d sweeps in "
               "%.2f s, %.2f%% culled\n", ctl.library_name, ctl.library_path, ctl.N, ctl.K,
               p->sweeps, p->seconds,
               100 * json_real_value(json_object_get(o, "pruned_fraction")));
        for (int t = 0; t < 2; t++) {
            json_t *a = json_object_get(o, t ? "tones" : "gestures");
            printf("%s:", t ? "tones" : "gestures");
            for (size_t i = 0; i < json_array_size(a); i++)
                printf(" %s", json_string_value(json_array_get(a, i)));
            printf("%s\n", json_array_size(a) ? "" : " none");
        }
    }
    json_decref(o);
    av_controller_free(&ctl);
    return CLI_OK;
}
