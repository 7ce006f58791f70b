/* cli_run: running the built `avatar` tool from an integration test.
 *
 * The integration tests drive the tools as a user does, through a shell:
 * this is the one place that finds the binary ($AVATAR_BIN, set by meson)
 * (av_test_run in av_test.h runs it), and it holds the small
 * two-armed skeleton the tests write their BVH clips with.
 */
#ifndef AV_CLI_RUN_H
#define AV_CLI_RUN_H

#include <stdio.h>
#include <stdlib.h>
#include <sys/wait.h>

/* The avatar binary: $AVATAR_BIN/avatar, or build/server/avatar. */
static inline const char *cli_bin(void)
{
    static char bin[4096];
    const char *b = getenv("AVATAR_BIN");
    snprintf(bin, sizeof bin, "%s/avatar", b ? b : "build/server");
    return bin;
}


/* Writes the HIERARCHY of a two-armed skeleton (hands L_Wrist, R_Wrist, in
 * cm) and the MOTION header; the caller then writes `frames` lines of 12
 * channels: root position (3) and rotation (3 ZXY), then each shoulder's
 * Z, X, Y rotation in degrees. */
static inline void cli_bvh_header(FILE *f, int frames, double frame_time)
{
    fprintf(f, "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition "
               "Zposition Zrotation Xrotation Yrotation\n"
               " JOINT L_Shoulder\n {\n  OFFSET 20 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
               "  JOINT L_Wrist\n  {\n   OFFSET 50 0 0\n   CHANNELS 0\n"
               "   End Site\n   {\n    OFFSET 5 0 0\n   }\n  }\n }\n"
               " JOINT R_Shoulder\n {\n  OFFSET -20 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n"
               "  JOINT R_Wrist\n  {\n   OFFSET -50 0 0\n   CHANNELS 0\n"
               "   End Site\n   {\n    OFFSET -5 0 0\n   }\n  }\n }\n"
               " JOINT Leg\n {\n  OFFSET 0 -90 0\n  CHANNELS 0\n  End Site\n  {\n   OFFSET 0 -10 0\n  }\n }\n"
               "}\nMOTION\nFrames: %d\nFrame Time: %.7f\n", frames, frame_time);
}

#endif
