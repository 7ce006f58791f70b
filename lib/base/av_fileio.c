/* av_fileio: whole-file reads and atomic writes (see av_fileio.h). */
#include "av_fileio.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

int av_file_read_all(const char *path, char **data, size_t *len, av_error *err)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return av_error_set(err, "%s: cannot open: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fileno(f), &st) != 0 || !S_ISREG(st.st_mode)) {
        fclose(f);
        return av_error_set(err, "%s: not a regular file", path);
    }
    size_t size = (size_t)st.st_size;
    char *buf = malloc(size + 1);
    if (!buf) {
        fclose(f);
        return av_error_set(err, "%s: out of memory reading %zu bytes", path, size);
    }
    size_t got = fread(buf, 1, size, f);
    int failed = ferror(f);
    fclose(f);
    if (failed || got != size) {
        free(buf);
        return av_error_set(err, "%s: read error", path);
    }
    buf[size] = '\0';
    *data = buf;
    *len = size;
    return 0;
}

static int write_fully(int fd, const char *p, size_t len)
{
    while (len > 0) {
        ssize_t n = write(fd, p, len);
        if (n < 0) {
            if (errno == EINTR)
                continue;
            return -1;
        }
        p += n;
        len -= (size_t)n;
    }
    return 0;
}

/* fsync the directory holding path, so the rename itself is durable. */
static void sync_parent_dir(const char *path)
{
    char *dir = strdup(path);
    if (!dir)
        return;
    char *slash = strrchr(dir, '/');
    const char *d = ".";
    if (slash) {
        *slash = '\0';
        d = slash == dir ? "/" : dir;
    }
    int fd = open(d, O_RDONLY | O_DIRECTORY);
    if (fd >= 0) {
        fsync(fd);
        close(fd);
    }
    free(dir);
}

int av_file_write_atomic(const char *path, const void *data, size_t len, av_error *err)
{
    size_t n = strlen(path) + 32;
    char *tmp = malloc(n);
    if (!tmp)
        return av_error_set(err, "%s: out of memory", path);
    snprintf(tmp, n, "%s.tmp.%ld", path, (long)getpid());
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) {
        av_error_set(err, "%s: cannot create: %s", tmp, strerror(errno));
        free(tmp);
        return -1;
    }
    if (write_fully(fd, data, len) != 0 || fsync(fd) != 0) {
        av_error_set(err, "%s: write failed: %s", tmp, strerror(errno));
        close(fd);
        unlink(tmp);
        free(tmp);
        return -1;
    }
    close(fd);
    if (rename(tmp, path) != 0) {
        av_error_set(err, "%s: cannot rename into place: %s", path, strerror(errno));
        unlink(tmp);
        free(tmp);
        return -1;
    }
    free(tmp);
    sync_parent_dir(path);
    return 0;
}

int av_mkdir_p(const char *path, av_error *err)
{
    char *p = strdup(path);
    if (!p)
        return av_error_set(err, "%s: out of memory", path);
    for (char *s = p + 1; ; s++) {
        if (*s == '/' || *s == '\0') {
            char c = *s;
            *s = '\0';
            if (mkdir(p, 0755) != 0 && errno != EEXIST) {
                av_error_set(err, "%s: cannot create directory: %s", p, strerror(errno));
                free(p);
                return -1;
            }
            *s = c;
            if (c == '\0')
                break;
        }
    }
    free(p);
    struct stat st;
    if (stat(path, &st) != 0 || !S_ISDIR(st.st_mode))
        return av_error_set(err, "%s: exists and is not a directory", path);
    return 0;
}

char *av_path_stem(const char *path)
{
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    char *s = strdup(base);
    if (!s)
        return NULL;
    char *dot = strrchr(s, '.');
    if (dot && dot != s)
        *dot = '\0';
    return s;
}

char *av_path_join(const char *a, const char *b)
{
    size_t n = strlen(a) + strlen(b) + 2;
    char *s = malloc(n);
    if (s)
        snprintf(s, n, "%s%s%s", a, (a[0] && a[strlen(a) - 1] == '/') ? "" : "/", b);
    return s;
}

/* ==== Relative paths ==== */

/* Length of the longest common prefix of a and b that ends at a whole
 * path component (both absolute and canonical). */
static size_t common_dirs(const char *a, const char *b)
{
    size_t i = 0, last_sep = 0;
    for (; a[i] && a[i] == b[i]; i++)
        if (a[i] == '/')
            last_sep = i;
    return ((a[i] == '\0' || a[i] == '/') && (b[i] == '\0' || b[i] == '/')) ? i : last_sep;
}

char *av_path_relative(const char *path, const char *base_dir)
{
    char *p = realpath(path, NULL), *b = realpath(base_dir, NULL);
    char *out = NULL;
    if (p && b) {
        size_t common = common_dirs(p, b);
        int ups = 0;
        for (const char *q = b + common; *q; q++)
            ups += *q == '/';
        const char *rest = p + common + (p[common] == '/');
        size_t n = (size_t)ups * 3 + strlen(rest) + 2;
        out = malloc(n);
        if (out) {
            char *o = out;
            for (int k = 0; k < ups; k++)
                o += sprintf(o, "..%s", k + 1 < ups || rest[0] ? "/" : "");
            strcpy(o, ups || rest[0] ? rest : ".");
        }
    }
    free(p);
    free(b);
    return out;
}
