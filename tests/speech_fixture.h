/* speech_fixture: real speech that every clone has, for the tests.
 *
 * The tests that talk to the daemon (and synthesis, the load tool, RTTM
 * reading) need real human speech. It comes from a Debian package, never from
 * ../shared/data: tests/speech/make_speech.py joins the public-domain
 * LibriVox recordings of pocketsphinx-testdata into one ~26 s recording in
 * the build directory ($AVATAR_SPEECH_WAV, 16 kHz mono PCM16) with an RTTM of
 * it as a two-speaker conversation ($AVATAR_SPEECH_RTTM, file id "librivox",
 * speakers A and B, 5 turns). Without the package the files are empty and a
 * test skips with the reason (fails under CI=true).
 */
#ifndef SPEECH_FIXTURE_H
#define SPEECH_FIXTURE_H

#include "av_test.h"

#define SPEECH_TURNS 5 /* the RTTM's turns: A, B, A, B, A */

static inline const char *speech_file(const char *var)
{
    const char *p = getenv(var);
    struct stat st;
    if (!p) {
        fprintf(stderr, "FAIL: %s is unset (run through meson)\n", var);
        exit(1);
    }
    if (stat(p, &st) != 0 || st.st_size == 0)
        av_test_skip("no real speech: pocketsphinx-testdata is missing "
                     "(apt-get install pocketsphinx-testdata; ./setup.sh test installs it)");
    return p;
}

/* The recording (~26 s of one reader, five sentences 0.4 s apart). */
static inline const char *speech_wav(void) { return speech_file("AVATAR_SPEECH_WAV"); }

/* Its turns as a conversation of two speakers (RTTM). */
static inline const char *speech_rttm(void) { return speech_file("AVATAR_SPEECH_RTTM"); }

#endif
