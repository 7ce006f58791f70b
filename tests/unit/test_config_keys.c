/* test_config_keys: server/config.c's one table of keys, against
 * configs/README.md and against the daemon's own parsing.
 *
 * The README's two key tables (the file's keys, then a room object's) must
 * list exactly the table's keys; an integer's or a boolean's row must give the
 * table's default, and an integer row that states its range must state the
 * table's. Then each row is put to the parser: an integer one past its bounds
 * is refused with the message naming key and range, its bounds are accepted,
 * a boolean given a number is refused, an unknown key in each section named.
 */
#include "av_test.h"
#include "config.h"

#define MAX_ROWS 128

typedef struct readme_row {
    char keys[8][64];
    int nkeys;
    char type[512]; /* the "type, default" cell */
} readme_row;

static readme_row top_rows[MAX_ROWS], room_rows[MAX_ROWS];
static int ntop, nroom;

/* The README's tables whose header starts "| key |": the first is the
 * file's keys, the second a room object's. */
static void read_readme(void)
{
    char path[4096];
    const char *src = getenv("AVATAR_SOURCE_ROOT");
    snprintf(path, sizeof path, "%s/configs/README.md", src ? src : ".");
    FILE *f = fopen(path, "r");
    REQUIRE(f != NULL, "%s does not open", path);
    char line[8192];
    int table = -1, in_table = 0;
    while (fgets(line, sizeof line, f)) {
        if (strncmp(line, "| key |", 7) == 0) {
            table++;
            in_table = 1;
            continue;
        }
        if (in_table && strncmp(line, "|---", 4) == 0)
            continue;
        if (strncmp(line, "| `", 3) != 0) {
            in_table = 0;
            continue;
        }
        if (!in_table || table > 1)
            continue;
        readme_row *r = table == 0 ? &top_rows[ntop++] : &room_rows[nroom++];
        memset(r, 0, sizeof *r);
        char *cell_end = strchr(line + 1, '|');
        *cell_end = '\0';
        for (char *p = strchr(line, '`'); p && r->nkeys < 8; p = strchr(p + 1, '`')) {
            char *q = strchr(p + 1, '`');
            if (!q)
                break;
            snprintf(r->keys[r->nkeys++], sizeof r->keys[0], "%.*s", (int)(q - p - 1), p + 1);
            p = q;
        }
        char *type_end = strchr(cell_end + 1, '|');
        if (type_end)
            snprintf(r->type, sizeof r->type, "%.*s", (int)(type_end - cell_end - 1), cell_end + 1);
    }
    fclose(f);
    REQUIRE(ntop > 0 && nroom > 0, "%s: %d file keys and %d room keys found", path, ntop, nroom);
}

static const readme_row *readme_find(avd_key_scope scope, const char *name)
{
    const readme_row *rows = scope == AVD_SCOPE_TOP ? top_rows : room_rows;
    int n = scope == AVD_SCOPE_TOP ? ntop : nroom;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < rows[i].nkeys; j++)
            if (strcmp(rows[i].keys[j], name) == 0)
                return &rows[i];
    return NULL;
}

static void test_readme_lists_every_key(void)
{
    int n;
    const avd_config_key *keys = avd_config_keys(&n);
    for (int i = 0; i < n; i++)
        CHECK(readme_find(keys[i].scope, keys[i].name) != NULL,
              "configs/README.md does not document %s key '%s'",
              keys[i].scope == AVD_SCOPE_TOP ? "the" : "the room", keys[i].name);
    for (int s = 0; s < 2; s++) {
        const readme_row *rows = s == 0 ? top_rows : room_rows;
        int nrows = s == 0 ? ntop : nroom;
        for (int i = 0; i < nrows; i++)
            for (int j = 0; j < rows[i].nkeys; j++) {
                int known = 0;
                for (int k = 0; k < n; k++)
                    known |= (int)keys[k].scope == s && strcmp(keys[k].name, rows[i].keys[j]) == 0;
                CHECK(known, "configs/README.md documents %s key '%s', which config.c does not have",
                      s == 0 ? "a" : "a room", rows[i].keys[j]);
            }
    }
}

static void test_readme_defaults_and_ranges(void)
{
    int n;
    const avd_config_key *keys = avd_config_keys(&n);
    for (int i = 0; i < n; i++) {
        const avd_config_key *k = &keys[i];
        const readme_row *r = readme_find(k->scope, k->name);
        if (!r || (k->type != AVD_KEY_INT && k->type != AVD_KEY_BOOL))
            continue;
        char def[64];
        if (k->type == AVD_KEY_INT)
            snprintf(def, sizeof def, "`%ld`", (long)k->def);
        else
            snprintf(def, sizeof def, "`%s`", k->def ? "true" : "false");
        CHECK(strstr(r->type, def) != NULL, "'%s': README says '%s', the table's default is %s",
              k->name, r->type, def);
        long lo, hi;
        char after[8];
        const char *range = strstr(r->type, "integer ");
        /* "integer 0–65535," (an en dash); ranges in other words are not compared */
        if (k->type == AVD_KEY_INT && range &&
            sscanf(range, "integer %ld\xe2\x80\x93%ld%1[,]", &lo, &hi, after) == 3)
            CHECK(lo == k->min && hi == k->max, "'%s': README says %ld-%ld, the table %ld-%ld",
                  k->name, lo, hi, k->min, k->max);
    }
}

/* ==== The table drives the parser ==== */

static char dir[4096];

/* Loads {"a": {"b": VALUE}} for key "a.b" (a room key under default_room). */
static int load_one(const avd_config_key *k, const char *value, av_error *err)
{
    char path[4200], text[1024], section[64];
    snprintf(path, sizeof path, "%s/one.json", dir);
    const char *dot = strchr(k->name, '.');
    if (k->scope == AVD_SCOPE_ROOM)
        snprintf(text, sizeof text, "{\"default_room\": {\"%s\": %s}}", k->name, value);
    else if (dot) {
        snprintf(section, sizeof section, "%.*s", (int)(dot - k->name), k->name);
        snprintf(text, sizeof text, "{\"%s\": {\"%s\": %s}}", section, dot + 1, value);
    } else
        snprintf(text, sizeof text, "{\"%s\": %s}", k->name, value);
    av_test_write(path, text);
    avd_config cfg;
    avd_config_default(&cfg);
    int rc = avd_config_load_file(&cfg, path, err);
    avd_config_free(&cfg);
    return rc;
}

static void test_bounds_and_types_refused(void)
{
    snprintf(dir, sizeof dir, "%s", av_test_tmpdir());
    int n;
    const avd_config_key *keys = avd_config_keys(&n);
    av_error err;
    char value[64], want[512], full[128];
    for (int i = 0; i < n; i++) {
        const avd_config_key *k = &keys[i];
        snprintf(full, sizeof full, "%s%s", k->scope == AVD_SCOPE_ROOM ? "default_room." : "",
                 k->name);
        if (k->type == AVD_KEY_INT) {
            snprintf(want, sizeof want, "key '%s' must be an integer from %ld to %ld", full,
                     k->min, k->max);
            snprintf(value, sizeof value, "%ld", k->max + 1);
            CHECK(load_one(k, value, &err) != 0 && strstr(err.msg, want), "%s = %s: %s", full,
                  value, err.msg);
            snprintf(value, sizeof value, "%ld", k->min - 1);
            CHECK(load_one(k, value, &err) != 0 && strstr(err.msg, want), "%s = %s: %s", full,
                  value, err.msg);
            snprintf(value, sizeof value, "%ld", k->min);
            CHECK(load_one(k, value, &err) == 0, "%s = %s refused: %s", full, value, err.msg);
            snprintf(value, sizeof value, "%ld", k->max);
            CHECK(load_one(k, value, &err) == 0, "%s = %s refused: %s", full, value, err.msg);
        } else if (k->type == AVD_KEY_BOOL) {
            snprintf(want, sizeof want, "key '%s' must be true or false", full);
            CHECK(load_one(k, "1", &err) != 0 && strstr(err.msg, want), "%s = 1: %s", full,
                  err.msg);
        }
    }
    static const avd_config_key unknown[] = {
        {"limits.nope", AVD_SCOPE_TOP, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
        {"cluster.nope", AVD_SCOPE_TOP, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
        {"auth.nope", AVD_SCOPE_TOP, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
        {"tls.nope", AVD_SCOPE_TOP, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
        {"nope", AVD_SCOPE_ROOM, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
        {"nope", AVD_SCOPE_TOP, AVD_KEY_INT, 0, 0, 0, 0, NULL, NULL},
    };
    for (size_t i = 0; i < sizeof unknown / sizeof *unknown; i++) {
        snprintf(want, sizeof want, "unknown key '%s%s'",
                 unknown[i].scope == AVD_SCOPE_ROOM ? "default_room." : "", unknown[i].name);
        CHECK(load_one(&unknown[i], "1", &err) != 0 && strstr(err.msg, want), "%s: %s", want,
              err.msg);
    }
    /* a section's key is no key of the file's top level */
    char path[4200];
    snprintf(path, sizeof path, "%s/dotted.json", dir);
    av_test_write(path, "{\"tls.cert\": \"a.pem\"}");
    avd_config cfg;
    avd_config_default(&cfg);
    CHECK(avd_config_load_file(&cfg, path, &err) != 0 && strstr(err.msg, "unknown key 'tls.cert'"),
          "a dotted name at the top: %s", err.msg);
    avd_config_free(&cfg);
}

/* The embedded default is the table's defaults. */
static void test_defaults_from_the_table(void)
{
    avd_config cfg;
    avd_config_default(&cfg);
    int n;
    const avd_config_key *keys = avd_config_keys(&n);
    for (int i = 0; i < n; i++) {
        const avd_config_key *k = &keys[i];
        const char *base = k->scope == AVD_SCOPE_TOP ? (const char *)&cfg
                                                     : (const char *)&cfg.rooms[0];
        if (k->type == AVD_KEY_INT || k->type == AVD_KEY_BOOL)
            CHECK(*(const int *)(base + k->offset) == (int)k->def, "default of '%s': %d, not %ld",
                  k->name, *(const int *)(base + k->offset), (long)k->def);
    }
    CHECK_EQ_INT(cfg.port, 8080);
    CHECK_EQ_INT(cfg.max_message_bytes, 65536);
    CHECK_EQ_INT(cfg.log_level, AVD_LOG_INFO);
    CHECK_STR(cfg.listen, "127.0.0.1");
    CHECK_EQ_INT(cfg.rooms[0].voice_relay, 1);
    CHECK_NEAR(cfg.default_room.keyword_threshold, 1e-15, 1e-30);
    avd_config_free(&cfg);
}

int main(int argc, char **argv)
{
    static const av_test_case cases[] = {AV_CASE(test_readme_lists_every_key),
                                         AV_CASE(test_readme_defaults_and_ranges),
                                         AV_CASE(test_bounds_and_types_refused),
                                         AV_CASE(test_defaults_from_the_table)};
    return AV_TEST_RUN_FIXTURE(argc, argv, cases, read_readme, NULL);
}
