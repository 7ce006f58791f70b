/* avatar token: mint an access token for avatard (auth.enabled in its config).
 *
 *   avatar token --secret S --room R [--avatar A] --role speaker|listener|both|gateway [--ttl 3600]
 *
 * The token format (HMAC-SHA256 over room, avatar, role and expiry) is in
 * proto/PROTOCOL.md, "Tokens"; the codec in proto/av_token.h.
 */
#include "cli.h"
#include "av_token.h"

#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static void usage(FILE *out)
{
    fprintf(out,
        "usage: avatar token --secret S --room R --role ROLE [--avatar A] [--ttl SECONDS]\n"
        "\n"
        "Prints a token that lets a client join room R with ROLE (speaker, listener or\n"
        "both) and, for speaker and both, speak only for avatar A, until it expires.\n"
        "S is the daemon's auth.secret (or '-' to read it from the first line of\n"
        "standard input, which keeps it out of the process list).\n"
        "\n"
        "Options:\n"
        "  --secret S      the shared secret (at least 16 characters)\n"
        "  --room R        room name\n"
        "  --role ROLE     speaker, listener, both, or gateway (a backend declaring RTP streams)\n"
        "  --avatar A      the avatar it may speak for (required unless listener)\n"
        "  --ttl SECONDS   lifetime (default 3600)\n"
        "  -h, --help      this text\n");
}

int cmd_token(int argc, char **argv)
{
    static const struct option longopts[] = {
        {"secret", required_argument, 0, 's'}, {"room", required_argument, 0, 'r'},
        {"role", required_argument, 0, 'R'}, {"avatar", required_argument, 0, 'a'},
        {"ttl", required_argument, 0, 't'}, {"help", no_argument, 0, 'h'}, {0, 0, 0, 0}};
    const char *cmd = "token", *secret = NULL, *room = NULL, *role = NULL, *avatar = "";
    int ttl = 3600, c;
    optind = 1;
    while ((c = getopt_long(argc, argv, "h", longopts, NULL)) != -1) {
        switch (c) {
        case 's': secret = optarg; break;
        case 'r': room = optarg; break;
        case 'R': role = optarg; break;
        case 'a': avatar = optarg; break;
        case 't':
            if (cli_parse_int(cmd, "--ttl", optarg, &ttl) != 0)
                return CLI_USAGE;
            break;
        case 'h': usage(stdout); return CLI_OK;
        default: return cli_usage_error(cmd, "unknown option");
        }
    }
    if (!secret || !room || !role)
        return cli_usage_error(cmd, "--secret, --room and --role are required");
    char line[1024];
    if (strcmp(secret, "-") == 0) {
        if (!fgets(line, sizeof line, stdin))
            return cli_usage_error(cmd, "--secret -: nothing on standard input");
        line[strcspn(line, "\r\n")] = '\0';
        secret = line;
    }
    if (strlen(secret) < 16)
        return cli_usage_error(cmd, "--secret must be at least 16 characters");
    if (ttl <= 0)
        return cli_usage_error(cmd, "--ttl must be positive");
    avp_token t = {0};
    if (avp_role_parse(role, &t.role) != 0)
        return cli_usage_error(cmd, "--role: '%s' is not speaker, listener, both or gateway", role);
    if ((t.role & AVP_ROLE_SPEAKER) && !avatar[0])
        return cli_usage_error(cmd, "--avatar is required for role %s", role);
    snprintf(t.room, sizeof t.room, "%s", room);
    snprintf(t.avatar, sizeof t.avatar, "%s", avatar);
    t.expires = (int64_t)time(NULL) + ttl;
    char out[AVP_TOKEN_MAX + 1];
    avp_error err;
    if (avp_token_mint(&t, secret, strlen(secret), out, sizeof out, &err) != 0) {
        fprintf(stderr, "avatar %s: %s\n", cmd, err.msg);
        return CLI_FAIL;
    }
    puts(out);
    return CLI_OK;
}
