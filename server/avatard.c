/* avatard: the avatar gesture daemon.
 *
 * The daemon proper (libuv loop, libwebsockets, per-speaker gesture
 * controllers) lands with issue 6. Until then this binary only reports its
 * version and the versions of the libraries it is linked against, so that the
 * quick-start command and the build already have their final shape.
 */
#include "av_config.h"

#include <jansson.h>
#include <libwebsockets.h>
#include <opus.h>
#include <sndfile.h>
#include <stdio.h>
#include <string.h>
#include <uv.h>

static void print_versions(void)
{
    char sf[128];
    sf_command(NULL, SFC_GET_LIB_VERSION, sf, sizeof sf);
    printf("avatard %s\n", AV_VERSION);
    printf("  libuv %s, libwebsockets %s, %s, jansson %s, %s\n", uv_version_string(),
           lws_get_library_version(), opus_get_version_string(), JANSSON_VERSION, sf);
}

int main(int argc, char **argv)
{
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            printf("usage: avatard [--version] [--help]\n\n"
                   "The avatar gesture daemon. Not yet implemented: this build only\n"
                   "prints its version (the daemon lands with issue 6).\n");
            return 0;
        }
    }
    print_versions();
    printf("avatard: the daemon is not implemented yet (issue 6); nothing to serve.\n");
    return 0;
}
