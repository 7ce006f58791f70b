/* fuzz_textgrid: the Praat TextGrid reader. */
#include "fuzz_input.h"
#include "av_textgrid.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t len)
{
    av_textgrid tg;
    av_error err;
    if (av_textgrid_parse(&tg, (const char *)data, len, "fuzz.TextGrid", &err) == 0)
        av_textgrid_free(&tg);
    return 0;
}
