/* av_motion_file: any motion file the project reads, as a BVH (see the header). */
#include "av_motion_file.h"
#include "av_zeggs.h"

#include <string.h>
#include <strings.h>

static int has_ext(const char *name, const char *ext)
{
    size_t n = strlen(name), e = strlen(ext);
    return n > e && strcasecmp(name + n - e, ext) == 0;
}

int av_motion_file_is(const char *name)
{
    return has_ext(name, ".bvh") || has_ext(name, ".npy");
}

int av_motion_file_is_bvh(const char *name)
{
    return !has_ext(name, ".npy");
}

int av_motion_load(av_bvh *bvh, const char *path, av_error *err)
{
    if (has_ext(path, ".npy"))
        return av_zeggs_load(bvh, path, err);
    return av_bvh_load(bvh, path, err);
}
