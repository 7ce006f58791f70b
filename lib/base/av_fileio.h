/* av_fileio: reading whole files, and writing them atomically.
 *
 * Every file the project writes goes through av_file_write_atomic(): the bytes
 * go to a temporary file beside the target, are flushed to disk, and the temp
 * file is renamed over the target. A crash or kill -9 at any moment leaves
 * either the old file or the new one, never a half-written one.
 */
#ifndef AV_FILEIO_H
#define AV_FILEIO_H

#include <stddef.h>
#include "av_error.h"

/* Reads a whole file into a NUL-terminated malloc'd buffer. */
int av_file_read_all(const char *path, char **data, size_t *len, av_error *err);

/* Writes len bytes to path atomically (temp file + fsync + rename). */
int av_file_write_atomic(const char *path, const void *data, size_t len, av_error *err);

/* Creates a directory and its parents (like mkdir -p). */
int av_mkdir_p(const char *path, av_error *err);

/* Returns the last path component without its extension, malloc'd. */
char *av_path_stem(const char *path);

/* Joins two path parts with a '/', malloc'd. */
char *av_path_join(const char *a, const char *b);

/* path relative to the directory base_dir ("../src/a.bvh"), both resolved
 * through realpath(); malloc'd, NULL when either does not exist. */
char *av_path_relative(const char *path, const char *base_dir);

#endif
