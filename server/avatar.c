/* avatar: the project's command-line tool, one binary with subcommands.
 *
 * Offline work lives here (building libraries, training models, building
 * controllers, synthesis, load tests); the daemon is avatard. Each subcommand
 * is a cmd_*.c file registered in COMMANDS below, and documents itself with
 * --help.
 */
#include "cli.h"
#include "av_config.h"

#include <stdio.h>
#include <string.h>

static const struct command {
    const char *name;
    cli_command_fn run;
    const char *summary;
} COMMANDS[] = {
    {"library", cmd_library, "build, generate and inspect motion libraries (BVH clips -> segments)"},
    {"render", cmd_render, "draw BVH frames as stick figures into a PNG"},
    {"prosody", cmd_prosody, "syllables, pitch and intensity of a recording"},
    {"keywords", cmd_keywords, "spoken keywords in a recording (the daemon's spotter)"},
    {"model", cmd_model, "train, evaluate and inspect inference models (motion x speech)"},
    {"controller", cmd_controller, "build and inspect gesture controllers (library x model)"},
    {"eval", cmd_eval, "measure how motion goes with speech (hand speed vs loudness)"},
    {"synth", cmd_synth, "animate a recording with a controller (offline or online) as BVH"},
    {"token", cmd_token, "mint an access token for avatard (auth enabled)"},
    {"loadtest", cmd_loadtest, "replay recorded voices against a running avatard, check and time it"},
};

#define NCOMMANDS (int)(sizeof COMMANDS / sizeof COMMANDS[0])

static void usage(FILE *out)
{
    fprintf(out,
            "usage: avatar COMMAND [ARGS...]\n"
            "\n"
            "The offline tools of the avatar gesture server (avatard is the daemon).\n"
            "\n"
            "Commands:\n");
    for (int i = 0; i < NCOMMANDS; i++)
        fprintf(out, "  %-12s %s\n", COMMANDS[i].name, COMMANDS[i].summary);
    fprintf(out,
            "\n"
            "Options:\n"
            "  -h, --help     this text\n"
            "  --version      print the version\n"
            "\n"
            "'avatar COMMAND --help' documents each command.\n");
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        usage(stderr);
        return CLI_USAGE;
    }
    const char *cmd = argv[1];
    if (strcmp(cmd, "-h") == 0 || strcmp(cmd, "--help") == 0 || strcmp(cmd, "help") == 0) {
        if (strcmp(cmd, "help") == 0 && argc > 2) {
            for (int i = 0; i < NCOMMANDS; i++)
                if (strcmp(COMMANDS[i].name, argv[2]) == 0) {
                    char *args[] = {argv[2], "--help", NULL};
                    return COMMANDS[i].run(2, args);
                }
        }
        usage(stdout);
        return CLI_OK;
    }
    if (strcmp(cmd, "--version") == 0) {
        printf("avatar %s\n", AV_VERSION);
        return CLI_OK;
    }
    for (int i = 0; i < NCOMMANDS; i++)
        if (strcmp(COMMANDS[i].name, cmd) == 0)
            return COMMANDS[i].run(argc - 1, argv + 1);
    fprintf(stderr, "avatar: unknown command '%s'\n\n", cmd);
    usage(stderr);
    return CLI_USAGE;
}
