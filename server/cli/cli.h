/* cli: what every `avatar` subcommand shares.
 *
 * The `avatar` tool is one binary with subcommands (git-style). Each
 * command lives in its own cmd_*.c file and has the signature of
 * cli_command_fn; commands.c lists them all in one table; this header gives
 * them the progress line and the small parsing helpers, so each file holds
 * only its own command's logic. The tool is apart from the daemon: only
 * `avatar loadtest` links the daemon's library (server/), for its socket
 * seam and open-file limit.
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

/* The command tree (commands.c): one table of every command, and for a
 * group (library, model, controller, eval) its sub-commands. It drives the
 * dispatch, `avatar --help` and every group's --help, so no sub-command can
 * run without being listed, nor be listed without running. */
typedef struct cli_subcommand {
    const char *name;
    cli_command_fn run;
    const char *summary;
} cli_subcommand;

typedef struct cli_command {
    const char *name;
    cli_command_fn run;          /* a command on its own; NULL for a group */
    const cli_subcommand *subs;  /* a group's sub-commands (run is NULL) */
    int nsubs;
    const char *summary;
} cli_command;

extern const cli_command cli_commands[];
extern const int cli_ncommands;

/* The whole tool: argv[0] is the program, argv[1] the command. */
int cli_main(int argc, char **argv);

/* Commands on their own. */
int cmd_synth(int argc, char **argv);
int cmd_token(int argc, char **argv);
int cmd_prosody(int argc, char **argv);
int cmd_render(int argc, char **argv);
int cmd_loadtest(int argc, char **argv);
int cmd_keywords(int argc, char **argv);
/* Groups' sub-commands: cmd_GROUP_SUB. */
int cmd_library_build(int argc, char **argv);
int cmd_library_info(int argc, char **argv);
int cmd_library_generate(int argc, char **argv);
int cmd_library_compare(int argc, char **argv);
int cmd_model_train(int argc, char **argv);
int cmd_model_eval(int argc, char **argv);
int cmd_model_info(int argc, char **argv);
int cmd_controller_build(int argc, char **argv);
int cmd_controller_tones(int argc, char **argv);
int cmd_controller_info(int argc, char **argv);
int cmd_eval_coupling(int argc, char **argv);

#endif
