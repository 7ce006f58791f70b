/* av_npy: reading NumPy .npy arrays of float64 (see av_npy.h).
 *
 * The header is a Python dict literal; rather than a general Python parser we
 * look for the three keys NumPy always writes and parse each value's own
 * small grammar (a quoted string, True/False, a tuple of integers). Every
 * step checks the bytes it needs are there, so a truncated or lying file is
 * refused before anything is allocated from its numbers.
 */
#include "av_npy.h"
#include "av_fileio.h"

#include <ctype.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ==== The header dict ==== */

/* The value after 'key': in the header, or NULL. */
static const char *find_value(const char *h, const char *key)
{
    char pat[32];
    snprintf(pat, sizeof pat, "'%s'", key);
    const char *p = strstr(h, pat);
    if (!p)
        return NULL;
    p += strlen(pat);
    while (*p == ' ')
        p++;
    if (*p != ':')
        return NULL;
    p++;
    while (*p == ' ')
        p++;
    return p;
}

static int parse_descr(const char *h, const char *name, av_error *err)
{
    const char *v = find_value(h, "descr");
    if (!v)
        return av_error_set(err, "%s: .npy header has no 'descr'", name);
    if (strncmp(v, "'<f8'", 5) != 0) {
        int n = 0;
        while (v[n] && v[n] != ',' && n < 16)
            n++;
        return av_error_set(err, "%s: dtype %.*s is not supported (need little-endian float64, '<f8')",
                            name, n, v);
    }
    return 0;
}

static int parse_order(const char *h, const char *name, av_error *err)
{
    const char *v = find_value(h, "fortran_order");
    if (!v)
        return av_error_set(err, "%s: .npy header has no 'fortran_order'", name);
    if (strncmp(v, "False", 5) == 0)
        return 0;
    if (strncmp(v, "True", 4) == 0)
        return av_error_set(err, "%s: Fortran-ordered arrays are not supported", name);
    return av_error_set(err, "%s: .npy header: 'fortran_order' is neither True nor False", name);
}

static int parse_shape(const char *h, av_npy *a, const char *name, av_error *err)
{
    const char *v = find_value(h, "shape");
    if (!v || *v != '(')
        return av_error_set(err, "%s: .npy header has no 'shape' tuple", name);
    v++;
    a->ndim = 0;
    a->count = 1;
    for (;;) {
        while (*v == ' ')
            v++;
        if (*v == ')')
            break;
        if (!isdigit((unsigned char)*v))
            return av_error_set(err, "%s: .npy header: malformed 'shape'", name);
        if (a->ndim == AV_NPY_MAX_DIMS)
            return av_error_set(err, "%s: more than %d dimensions", name, AV_NPY_MAX_DIMS);
        errno = 0;
        char *end;
        long d = strtol(v, &end, 10);
        if (errno || d < 0 || d > (1L << 40))
            return av_error_set(err, "%s: .npy header: dimension out of range", name);
        if (d > 0 && a->count > SIZE_MAX / 8 / (size_t)d)
            return av_error_set(err, "%s: .npy shape is too large", name);
        a->shape[a->ndim++] = d;
        a->count *= (size_t)d;
        v = end;
        while (*v == ' ')
            v++;
        if (*v == ',')
            v++;
        else if (*v != ')')
            return av_error_set(err, "%s: .npy header: malformed 'shape'", name);
    }
    return 0;
}

/* ==== The file ==== */

int av_npy_parse(av_npy *a, const unsigned char *b, size_t len, const char *name, av_error *err)
{
    memset(a, 0, sizeof *a);
    if (len < 10 || memcmp(b, "\x93NUMPY", 6) != 0)
        return av_error_set(err, "%s: not a NumPy .npy file (wrong magic)", name);
    int major = b[6];
    size_t hlen, hstart;
    if (major == 1) {
        hlen = (size_t)b[8] | (size_t)b[9] << 8;
        hstart = 10;
    } else if (major == 2 || major == 3) {
        if (len < 12)
            return av_error_set(err, "%s: truncated .npy header", name);
        hlen = (size_t)b[8] | (size_t)b[9] << 8 | (size_t)b[10] << 16 | (size_t)b[11] << 24;
        hstart = 12;
    } else {
        return av_error_set(err, "%s: .npy format version %d is not supported", name, major);
    }
    if (hlen > len - hstart)
        return av_error_set(err, "%s: truncated .npy header", name);
    char *h = malloc(hlen + 1);
    if (!h)
        return av_error_set(err, "%s: out of memory", name);
    memcpy(h, b + hstart, hlen);
    h[hlen] = '\0';
    int rc = parse_descr(h, name, err);
    if (rc == 0)
        rc = parse_order(h, name, err);
    if (rc == 0)
        rc = parse_shape(h, a, name, err);
    free(h);
    if (rc != 0)
        return -1;
    size_t have = len - hstart - hlen, need = a->count * 8;
    if (have < need)
        return av_error_set(err, "%s: truncated: the shape needs %zu data bytes, the file has %zu",
                            name, need, have);
    if (have > need)
        return av_error_set(err, "%s: %zu bytes after the data the shape describes", name,
                            have - need);
    a->data = malloc(need ? need : 1);
    if (!a->data)
        return av_error_set(err, "%s: out of memory", name);
    const unsigned char *d = b + hstart + hlen;
    for (size_t i = 0; i < a->count; i++) {
        uint64_t u = 0;
        for (int k = 7; k >= 0; k--)
            u = u << 8 | d[8 * i + (size_t)k];
        memcpy(&a->data[i], &u, 8);
    }
    return 0;
}

int av_npy_load(av_npy *a, const char *path, av_error *err)
{
    char *data;
    size_t len;
    memset(a, 0, sizeof *a);
    if (av_file_read_all(path, &data, &len, err) != 0)
        return -1;
    int rc = av_npy_parse(a, (const unsigned char *)data, len, path, err);
    free(data);
    return rc;
}

void av_npy_free(av_npy *a)
{
    if (a)
        free(a->data);
    if (a)
        memset(a, 0, sizeof *a);
}
