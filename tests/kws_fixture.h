/* kws_fixture: real speech with known words, for the keyword-spotting tests.
 *
 * Two sources, both from Debian packages, never from ../shared/data:
 * PocketSphinx's own test recording (pocketsphinx-testdata: "go forward ten
 * meters", 16 kHz raw), and speech synthesised by espeak-ng into a WAV during
 * the test. Without pocketsphinx at build time, or without these packages,
 * a test skips with the reason (and fails under CI=true).
 */
#ifndef KWS_FIXTURE_H
#define KWS_FIXTURE_H

#include "av_config.h"
#include "av_test.h"

#define KWS_GOFORWARD "/usr/share/pocketsphinx/test/data/goforward.raw"

static inline void kws_require_spotter(void)
{
#ifndef AV_HAVE_KEYWORDS
    av_test_skip("built without keyword spotting (pocketsphinx was absent at build time)");
#endif
}

/* "go forward ten meters" as floats at 16 kHz; exits (skip) without the package. */
static inline float *kws_goforward(size_t *n)
{
    FILE *f = fopen(KWS_GOFORWARD, "rb");
    if (!f)
        av_test_skip(KWS_GOFORWARD " is missing (apt-get install pocketsphinx-testdata)");
    short buf[1 << 16];
    size_t m = fread(buf, sizeof *buf, sizeof buf / sizeof *buf, f);
    fclose(f);
    float *x = malloc(m * sizeof *x);
    for (size_t i = 0; x && i < m; i++)
        x[i] = buf[i] / 32768.0f;
    *n = m;
    return x;
}

/* Speaks `text` into path (a WAV at espeak-ng's own rate) with the Klatt voice
 * at 110 words/min, the one PocketSphinx's model hears best; exits (skip)
 * without espeak-ng. */
static inline void kws_espeak(const char *text, const char *path)
{
    char cmd[8192], out[256];
    snprintf(cmd, sizeof cmd, "espeak-ng -v en-us+klatt -s 110 -w '%s' '%s' 2>&1", path, text);
    if (av_test_run("command -v espeak-ng >/dev/null", out, sizeof out) != 0)
        av_test_skip("espeak-ng is missing (apt-get install espeak-ng)");
    if (av_test_run(cmd, out, sizeof out) != 0) {
        fprintf(stderr, "espeak-ng failed: %s\n", out);
        exit(1);
    }
}

#endif
