/* The binary formats, read and written back: the same bytes.
 *
 * Each format's reader and writer are driven by one field table per record
 * (lib/base/av_binfile.h). A field missing from a table, or one written and
 * read with different types, makes a file's bytes differ once loaded and
 * saved again, even where an in-memory round trip (save, load, compare the
 * fields a test thinks of) would not notice. So the files that matter are
 * loaded and re-written here and compared byte for byte: the shipped default
 * model (configs/default/model.avm), the build's default controller and its
 * library.
 */
#include "av_test.h"
#include "av_controller.h"
#include "av_fileio.h"
#include "av_library.h"
#include "av_model.h"

/* 1 if the two files hold the same bytes (and say where they first differ). */
static int same_bytes(const char *a, const char *b)
{
    char *da, *db;
    size_t la, lb;
    av_error err;
    if (av_file_read_all(a, &da, &la, &err) != 0 || av_file_read_all(b, &db, &lb, &err) != 0) {
        fprintf(stderr, "%s\n", err.msg);
        return 0;
    }
    size_t i = 0;
    while (i < la && i < lb && da[i] == db[i])
        i++;
    if (la != lb || i < la)
        fprintf(stderr, "%s (%zu bytes) and %s (%zu bytes) differ from byte %zu\n", a, la, b,
                lb, i);
    int same = la == lb && i == la;
    free(da);
    free(db);
    return same;
}

static void model_rewrites_identically(const char *tmp)
{
    char src[4096], out[4200];
    snprintf(src, sizeof src, "%s/configs/default/model.avm", getenv("AVATAR_SOURCE_ROOT"));
    snprintf(out, sizeof out, "%s/model.avm", tmp);
    av_model m;
    av_error err;
    CHECK(av_model_load(&m, src, &err) == 0, "load %s: %s", src, err.msg);
    CHECK(av_model_save(&m, out, &err) == 0, "save: %s", err.msg);
    CHECK(same_bytes(src, out), "the shipped model re-written is the same bytes");
    av_model_free(&m);
}

static void controller_rewrites_identically(const char *tmp, const char *ctl_path)
{
    char out[4200];
    snprintf(out, sizeof out, "%s/controller.avc", tmp);
    av_controller c;
    av_error err;
    CHECK(av_controller_load(&c, ctl_path, &err) == 0, "load %s: %s", ctl_path, err.msg);
    CHECK(c.ntones > 0 && c.sem.ngestures > 0, "the default has tones and gestures to check");
    CHECK(av_controller_save(&c, out, &err) == 0, "save: %s", err.msg);
    CHECK(same_bytes(ctl_path, out), "the default controller re-written is the same bytes");
    av_controller_free(&c);
}

/* A library records its sources relative to its directory: it is copied
 * whole, loaded from the copy and saved into the copy again. */
static void library_rewrites_identically(const char *tmp, const char *ctl_path)
{
    av_controller c;
    av_error err;
    if (av_controller_load(&c, ctl_path, &err) != 0)
        return;
    char *dir = av_controller_library_dir(&c, ctl_path);
    av_controller_free(&c);
    char cmd[9000], copy[4200], orig[4200], again[4300];
    snprintf(copy, sizeof copy, "%s/library", tmp);
    snprintf(cmd, sizeof cmd, "cp -r '%s' '%s'", dir, copy);
    CHECK(system(cmd) == 0, "%s", cmd);
    snprintf(orig, sizeof orig, "%s/%s", dir, AV_LIBRARY_FILE);
    av_library lib;
    CHECK(av_library_load(&lib, copy, &err) == 0, "load %s: %s", copy, err.msg);
    CHECK(lib.nclips > 0 && lib.nsegments > 0, "the default library has clips and segments");
    CHECK(av_library_save(&lib, copy, &err) == 0, "save: %s", err.msg);
    snprintf(again, sizeof again, "%s/%s", copy, AV_LIBRARY_FILE);
    CHECK(same_bytes(orig, again), "the default library re-written is the same bytes");
    av_library_free(&lib);
    free(dir);
}

int main(void)
{
    const char *tmp = av_test_tmpdir();
    const char *ctl_path = getenv("AVATAR_FIXTURE_CONTROLLER");
    CHECK(getenv("AVATAR_SOURCE_ROOT") && ctl_path, "run by meson (AVATAR_SOURCE_ROOT, "
          "AVATAR_FIXTURE_CONTROLLER)");
    if (!getenv("AVATAR_SOURCE_ROOT") || !ctl_path)
        return av_test_end();
    model_rewrites_identically(tmp);
    controller_rewrites_identically(tmp, ctl_path);
    library_rewrites_identically(tmp, ctl_path);
    return av_test_end();
}
