/* fuzz_config: avatard's config loader on arbitrary JSON. */
#include "fuzz_input.h"
#include "config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    const char *path = fuzz_file(data, len, ".json");
    avd_config cfg;
    av_error err;
    avd_config_default(&cfg);
    avd_config_load_file(&cfg, path, &err);
    avd_config_free(&cfg);
    unlink(path);
    return 0;
}
