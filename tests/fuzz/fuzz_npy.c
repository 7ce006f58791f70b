/* fuzz_npy: the .npy reader, and the ZEGGS conversion of what it reads. */
#include "fuzz_input.h"
#include "av_npy.h"
#include "av_zeggs.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    av_npy a;
    av_error err;
    if (av_npy_parse(&a, data, len, "fuzz.npy", &err) == 0) {
        av_bvh b;
        if (av_zeggs_to_bvh(&a, "fuzz.npy", &b, &err) == 0) {
            size_t n;
            free(av_bvh_format(&b, &n));
            av_bvh_free(&b);
        }
        av_npy_free(&a);
    }
    return 0;
}
