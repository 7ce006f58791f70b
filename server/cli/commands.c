/* commands: the `avatar` tool's command tree, and the dispatch and help it
 * drives (see cli.h).
 *
 * One table holds every command and, for a group, every sub-command with
 * its summary. The dispatch walks it and the help prints it, so a
 * sub-command added to a group is listed by that group's --help by
 * construction (a hand-written dispatch per group once ran `library
 * generate` and `compare` while `library --help` listed only build and
 * info). tests/unit/test_cli_commands.c runs the built tool against it.
 */
#include "cli.h"
#include "av_config.h"

#include <stdio.h>
#include <string.h>

#define COUNT(a) (int)(sizeof(a) / sizeof *(a))

static const cli_subcommand LIBRARY[] = {
    {"build", cmd_library_build, "build a library from BVH clips"},
    {"info", cmd_library_info, "describe a library"},
    {"generate", cmd_library_generate, "author a library in code (humanoid, tentacles; no mocap)"},
    {"compare", cmd_library_compare, "parameter coverage of one library by another"},
};

static const cli_subcommand MODEL[] = {
    {"train", cmd_model_train, "train the inference layer on (motion, speech) pairs"},
    {"eval", cmd_model_eval, "held-out log-likelihood: CRF vs remapped HMM, W = 1..5 (Fig. 4)"},
    {"info", cmd_model_info, "describe a model file"},
};

static const cli_subcommand CONTROLLER[] = {
    {"build", cmd_controller_build, "build a controller for a library under a model"},
    {"tones", cmd_controller_tones, "fit tones from styled motion into a tone file"},
    {"info", cmd_controller_info, "describe a controller"},
};

static const cli_subcommand EVAL[] = {
    {"coupling", cmd_eval_coupling, "hand speed against loudness: r, its circular-shift null, z"},
};

#define GROUP(name, subs, summary) {name, NULL, subs, COUNT(subs), summary}
#define COMMAND(name, fn, summary) {name, fn, NULL, 0, summary}

const cli_command cli_commands[] = {
    GROUP("library", LIBRARY, "build, generate and inspect motion libraries (BVH clips -> segments)"),
    COMMAND("render", cmd_render, "draw BVH frames as stick figures into a PNG"),
    COMMAND("prosody", cmd_prosody, "syllables, pitch and intensity of a recording"),
    COMMAND("keywords", cmd_keywords, "spoken keywords in a recording (the daemon's spotter)"),
    GROUP("model", MODEL, "train, evaluate and inspect inference models (motion x speech)"),
    GROUP("controller", CONTROLLER, "build and inspect gesture controllers (library x model)"),
    GROUP("eval", EVAL, "measure how motion goes with speech (hand speed vs loudness)"),
    COMMAND("synth", cmd_synth, "animate a recording with a controller (offline or online) as BVH"),
    COMMAND("token", cmd_token, "mint an access token for avatard (auth enabled)"),
    COMMAND("loadtest", cmd_loadtest,
            "replay recorded voices against a running avatard, check and time it"),
};

const int cli_ncommands = COUNT(cli_commands);

static int is_help(const char *arg)
{
    return strcmp(arg, "-h") == 0 || strcmp(arg, "--help") == 0;
}

static void tool_usage(FILE *out)
{
    fprintf(out, "usage: avatar COMMAND [ARGS...]\n"
                 "\n"
                 "The offline tools of the avatar gesture server (avatard is the daemon).\n"
                 "\n"
                 "Commands:\n");
    for (int i = 0; i < cli_ncommands; i++)
        fprintf(out, "  %-12s %s\n", cli_commands[i].name, cli_commands[i].summary);
    fprintf(out, "\n"
                 "Options:\n"
                 "  -h, --help     this text\n"
                 "  --version      print the version\n"
                 "\n"
                 "'avatar COMMAND --help' documents each command.\n");
}

static void group_usage(FILE *out, const cli_command *g)
{
    fprintf(out, "usage: avatar %s SUBCOMMAND ...\n\nSubcommands:\n", g->name);
    for (int i = 0; i < g->nsubs; i++)
        fprintf(out, "  %-9s %s\n", g->subs[i].name, g->subs[i].summary);
    fprintf(out, "\n'avatar %s SUBCOMMAND --help' documents each.\n", g->name);
}

/* Runs argv[1] of the group; "-h"/"--help" lists the group (stdout,
 * CLI_OK), no or an unknown sub-command lists it on stderr (CLI_USAGE). */
static int run_group(const cli_command *g, int argc, char **argv)
{
    if (argc < 2) {
        group_usage(stderr, g);
        return CLI_USAGE;
    }
    if (is_help(argv[1])) {
        group_usage(stdout, g);
        return CLI_OK;
    }
    for (int i = 0; i < g->nsubs; i++)
        if (strcmp(argv[1], g->subs[i].name) == 0)
            return g->subs[i].run(argc - 1, argv + 1);
    fprintf(stderr, "avatar %s: unknown subcommand '%s'\n\n", g->name, argv[1]);
    group_usage(stderr, g);
    return CLI_USAGE;
}

static int run_command(const cli_command *c, int argc, char **argv)
{
    return c->run ? c->run(argc, argv) : run_group(c, argc, argv);
}

static const cli_command *find_command(const char *name)
{
    for (int i = 0; i < cli_ncommands; i++)
        if (strcmp(cli_commands[i].name, name) == 0)
            return &cli_commands[i];
    return NULL;
}

int cli_main(int argc, char **argv)
{
    if (argc < 2) {
        tool_usage(stderr);
        return CLI_USAGE;
    }
    const char *name = argv[1];
    if (is_help(name) || strcmp(name, "help") == 0) {
        const cli_command *c = strcmp(name, "help") == 0 && argc > 2 ? find_command(argv[2]) : NULL;
        if (c) {
            char *args[] = {argv[2], "--help", NULL};
            return run_command(c, 2, args);
        }
        tool_usage(stdout);
        return CLI_OK;
    }
    if (strcmp(name, "--version") == 0) {
        printf("avatar %s\n", AV_VERSION);
        return CLI_OK;
    }
    const cli_command *c = find_command(name);
    if (c)
        return run_command(c, argc - 1, argv + 1);
    fprintf(stderr, "avatar: unknown command '%s'\n\n", name);
    tool_usage(stderr);
    return CLI_USAGE;
}
