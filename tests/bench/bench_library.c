/* bench_library: how fast the motion pipeline turns BVH into a library.
 *
 * Builds a library from every BVH in ../shared/data (the BEAT2 take and all
 * Bandai-Namco takes) and prints frames per second for: reading the files
 * alone (the baseline), BVH parsing, and the whole build (parsing + forward
 * kinematics + segmentation + parameters), each the best of 3 runs, and the
 * ratios between them. A benchmark, not a test: it never fails on speed.
 */
#include "av_test.h"
#include "av_fileio.h"
#include "av_library.h"

#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int main(void)
{
    const char *inputs[2];
    inputs[0] = strdup(av_test_data("cospeech"));
    inputs[1] = strdup(av_test_data("library"));
    char **paths;
    int n;
    av_error err;
    if (av_collect_motion(inputs, 2, &paths, &n, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        return 1;
    }
    double best_read = 1e9, best_parse = 1e9, best_build = 1e9;
    long frames = 0;
    size_t bytes = 0;
    for (int rep = 0; rep < 3; rep++) {
        double t0 = now();
        bytes = 0;
        for (int i = 0; i < n; i++) {
            char *data;
            size_t len;
            if (av_file_read_all(paths[i], &data, &len, &err) == 0) {
                bytes += len;
                free(data);
            }
        }
        double t1 = now();
        frames = 0;
        for (int i = 0; i < n; i++) {
            av_bvh b;
            if (av_bvh_load(&b, paths[i], &err) == 0) {
                frames += b.nframes;
                av_bvh_free(&b);
            }
        }
        double t2 = now();
        av_library_options opt = {0};
        opt.seg = (av_seg_options)AV_SEG_OPTIONS_DEFAULT;
        opt.smooth_sigma_s = AV_KIN_SMOOTH_SIGMA;
        av_library lib;
        if (av_library_build(inputs, 2, &opt, NULL, NULL, &lib, &err) != 0) {
            fprintf(stderr, "%s\n", err.msg);
            return 1;
        }
        double t3 = now();
        if (rep == 0)
            printf("corpus: %d files, %.1f MB, %ld frames, %d segments\n", n, bytes / 1e6,
                   frames, lib.nsegments);
        av_library_free(&lib);
        best_read = t1 - t0 < best_read ? t1 - t0 : best_read;
        best_parse = t2 - t1 < best_parse ? t2 - t1 : best_parse;
        best_build = t3 - t2 < best_build ? t3 - t2 : best_build;
    }
    printf("read files only      : %9.0f frames/s (%.3f s)\n", frames / best_read, best_read);
    printf("BVH parse            : %9.0f frames/s (%.3f s), %.1fx the read time\n",
           frames / best_parse, best_parse, best_parse / best_read);
    printf("parse + segmentation : %9.0f frames/s (%.3f s), %.2fx the parse time\n",
           frames / best_build, best_build, best_build / best_parse);
    printf("that is %.0fx real time at 30 fps\n", frames / best_build / 30);
    av_free_paths(paths, n);
    free((void *)inputs[0]);
    free((void *)inputs[1]);
    return 0;
}
