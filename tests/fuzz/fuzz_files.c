/* fuzz_files: the loaders of the binary files — library, model, controller —
 * on arbitrary bytes (the first byte picks which). */
#include "fuzz_input.h"
#include "av_controller.h"
#include "av_library.h"
#include "av_model.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    if (len < 1)
        return 0;
    const char *path = fuzz_file(data + 1, len - 1, ".bin");
    av_error err;
    switch (data[0] % 3) {
    case 0: {
        av_library lib;
        if (av_library_load(&lib, path, &err) == 0)
            av_library_free(&lib);
        break;
    }
    case 1: {
        av_model m;
        if (av_model_load(&m, path, &err) == 0)
            av_model_free(&m);
        break;
    }
    default: {
        av_controller c;
        if (av_controller_load(&c, path, &err) == 0)
            av_controller_free(&c);
        break;
    }
    }
    unlink(path);
    return 0;
}
