/* cli_run: running the built `avatar` tool from an integration test.
 *
 * The integration tests drive the tools as a user does, through a shell:
 * this is the one place that finds the binary ($AVATAR_BIN, set by meson)
 * and captures a command's output and exit status.
 */
#ifndef AV_CLI_RUN_H
#define AV_CLI_RUN_H

#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>

/* The avatar binary: $AVATAR_BIN/avatar, or build/server/avatar. */
static inline const char *cli_bin(void)
{
    static char bin[4096];
    const char *b = getenv("AVATAR_BIN");
    snprintf(bin, sizeof bin, "%s/avatar", b ? b : "build/server");
    return bin;
}

/* Runs a shell command, captures its stdout (add 2>&1 for stderr); returns
 * the exit status, -1 if it did not exit normally. */
static inline int cli_run(const char *cmd, char *out, size_t cap)
{
    FILE *p = popen(cmd, "r");
    if (!p)
        return -1;
    size_t n = fread(out, 1, cap - 1, p);
    out[n] = '\0';
    int st = pclose(p);
    return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

#endif
