/* The `avatar` tool's command tree (server/cli/commands.c) against the
 * built tool: `avatar --help` lists every command, every group's --help
 * lists every sub-command the group dispatches, and each of those runs its
 * own command (its --help names it), while a name outside the table is
 * refused. The table is read from the linked code, the listings from the
 * binary a user runs, so a sub-command dispatched but missing from its
 * group's help (as `library generate` once was) fails here.
 */
#include "av_test.h"
#include "cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

/* Runs `avatar ARGS` with stderr folded into stdout; its output (malloc'd)
 * and exit status. */
static char *run_tool(const char *args, int *status)
{
    const char *bin = getenv("AVATAR_BIN");
    char cmd[4096];
    snprintf(cmd, sizeof cmd, "'%s/avatar' %s 2>&1", bin ? bin : "build/server", args);
    FILE *p = popen(cmd, "r");
    size_t cap = 1 << 16, n = 0;
    char *out = calloc(1, cap);
    if (!p || !out) {
        *status = -1;
        return out;
    }
    size_t got;
    while (n + 1 < cap && (got = fread(out + n, 1, cap - 1 - n, p)) > 0)
        n += got;
    int st = pclose(p);
    *status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
    return out;
}

/* Whether `listing` has a line "  NAME  summary". */
static int lists(const char *listing, const char *name)
{
    size_t len = strlen(name);
    for (const char *l = listing; l && *l; l = strchr(l, '\n') ? strchr(l, '\n') + 1 : NULL) {
        const char *w = l + strspn(l, " ");
        if (w > l && strncmp(w, name, len) == 0 && w[len] == ' ')
            return 1;
    }
    return 0;
}

static void check_group(const cli_command *g)
{
    char args[256];
    int st;
    snprintf(args, sizeof args, "%s --help", g->name);
    char *help = run_tool(args, &st);
    CHECK(st == CLI_OK, "avatar %s --help exits %d", g->name, st);
    CHECK(g->nsubs > 0, "group %s has no sub-commands", g->name);
    for (int i = 0; i < g->nsubs; i++) {
        const char *sub = g->subs[i].name;
        CHECK(lists(help, sub), "avatar %s --help does not list '%s':\n%s", g->name, sub, help);
        snprintf(args, sizeof args, "%s %s --help", g->name, sub);
        char *own = run_tool(args, &st);
        char want[128];
        snprintf(want, sizeof want, "usage: avatar %s %s", g->name, sub);
        CHECK(strstr(own, want) != NULL, "avatar %s %s --help is not its own:\n%s", g->name, sub,
              own);
        free(own);
    }
    snprintf(args, sizeof args, "%s no-such-subcommand", g->name);
    char *bad = run_tool(args, &st);
    CHECK(st == CLI_USAGE, "avatar %s no-such-subcommand exits %d", g->name, st);
    CHECK_ERR(bad, "unknown subcommand 'no-such-subcommand'");
    free(bad);
    free(help);
}

int main(void)
{
    int st;
    char *top = run_tool("--help", &st);
    CHECK(st == CLI_OK, "avatar --help exits %d", st);
    int groups = 0;
    for (int i = 0; i < cli_ncommands; i++) {
        const cli_command *c = &cli_commands[i];
        CHECK(lists(top, c->name), "avatar --help does not list '%s':\n%s", c->name, top);
        CHECK((c->run != NULL) != (c->subs != NULL), "%s is neither a command nor a group",
              c->name);
        if (c->subs) {
            check_group(c);
            groups++;
        }
    }
    CHECK(groups == 4, "%d groups (library, model, controller, eval)", groups);
    free(top);
    return av_test_end();
}
