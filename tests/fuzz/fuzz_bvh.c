/* fuzz_bvh: the BVH reader, and the writer on what it reads. */
#include "fuzz_input.h"
#include "av_bvh.h"
#include "av_fk.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    av_bvh b;
    av_error err;
    if (av_bvh_parse(&b, (const char *)data, len, "fuzz.bvh", &err) == 0) {
        size_t n;
        free(av_bvh_format(&b, &n));
        if (b.njoints < 1000 && b.nframes > 0) {
            double (*pos)[3] = malloc((size_t)b.njoints * sizeof *pos);
            double (*rot)[9] = malloc((size_t)b.njoints * sizeof *rot);
            av_fk_frame(&b, 0, pos, rot);
            free(pos);
            free(rot);
        }
        av_bvh_free(&b);
    }
    return 0;
}
