/* cli: what every `avatar` subcommand shares.
 *
 * The `avatar` tool is one binary with subcommands (git-style). Each
 * subcommand lives in its own cmd_*.c file and has the signature of
 * cli_command_fn; this header gives them the progress line and the small
 * parsing helpers, so each file holds only its own command's logic.
 */
#ifndef AV_CLI_H
#define AV_CLI_H

typedef int (*cli_command_fn)(int argc, char **argv);

/* Exit codes: 0 ok, 1 the work failed (bad input file...), 2 bad usage. */
enum { CLI_OK = 0, CLI_FAIL = 1, CLI_USAGE = 2 };

/* Progress on stderr, only when stderr is a terminal: "\r<label> done/total what". */
void cli_progress(void *label, int done, int total, const char *what);

/* Parses a double/int option value or prints "avatar CMD: --opt: bad value" and
 * returns -1. */
int cli_parse_double(const char *cmd, const char *opt, const char *s, double *out);
int cli_parse_int(const char *cmd, const char *opt, const char *s, int *out);

/* Prints "avatar CMD: msg" and "Try 'avatar CMD --help'." on stderr; returns CLI_USAGE. */
int cli_usage_error(const char *cmd, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* A command group's sub-commands (library, model, controller): one table
 * gives both the dispatch and the group's --help, so neither can miss one. */
typedef struct cli_subcommand {
    const char *name;
    cli_command_fn run;
    const char *summary;
} cli_subcommand;

/* Runs argv[1] of the group from the table; "-h"/"--help" lists the table
 * (stdout, CLI_OK), no or an unknown sub-command lists it on stderr (CLI_USAGE). */
int cli_dispatch(const char *group, const cli_subcommand *subs, int nsubs, int argc, char **argv);

int cmd_library(int argc, char **argv);
int cmd_controller(int argc, char **argv);
int cmd_synth(int argc, char **argv);
int cmd_token(int argc, char **argv);
int cmd_prosody(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_model(int argc, char **argv);
int cmd_loadtest(int argc, char **argv);
int cmd_keywords(int argc, char **argv);
int cmd_eval(int argc, char **argv);

#endif
