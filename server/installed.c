/* installed: where an installed avatard finds its config (see installed.h). */
#include "installed.h"
#include "av_config.h"
#include "av_fileio.h"

#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

char *avd_installed_config(void)
{
    char *exe = realpath("/proc/self/exe", NULL);
    char *built = realpath(AV_BUILD_ROOT "/server/avatard", NULL);
    int from_build = exe && built && strcmp(exe, built) == 0;
    free(built);
    if (!exe || from_build) {
        free(exe);
        return NULL;
    }
    char *slash = strrchr(exe, '/');
    *slash = '\0';
    char *path = av_path_join(exe, AV_INSTALLED_CONFIG_FROM_BIN);
    free(exe);
    if (path && access(path, R_OK) == 0)
        return path;
    free(path);
    return access(AV_INSTALLED_CONFIG, R_OK) == 0 ? strdup(AV_INSTALLED_CONFIG) : NULL;
}
