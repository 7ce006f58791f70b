/* av_npy: reading NumPy .npy arrays of float64.
 *
 * Motion corpora are published as NumPy arrays (ZEGGS: one (T, 9, 7) float64
 * array per take). This reader takes the .npy format as NumPy writes it
 * (format versions 1.0, 2.0 and 3.0): the magic "\x93NUMPY", a version, a
 * header length, and a Python-literal dict with 'descr', 'fortran_order' and
 * 'shape', then the raw data. Only what motion files use is accepted —
 * little-endian float64 ('<f8'), C order, up to AV_NPY_MAX_DIMS dimensions —
 * and everything else is an error naming the file and the problem (wrong
 * magic, another dtype, Fortran order, a malformed header, data shorter or
 * longer than the shape says). The reader never trusts the shape before it
 * has checked that the file holds that many bytes.
 */
#ifndef AV_NPY_H
#define AV_NPY_H

#include <stddef.h>
#include "av_error.h"

#define AV_NPY_MAX_DIMS 8

typedef struct av_npy {
    int ndim;
    long shape[AV_NPY_MAX_DIMS];
    size_t count;   /* product of the shape */
    double *data;   /* count values, C order (last index fastest) */
} av_npy;

/* Parses a whole .npy file held in memory; `name` is used in error messages. */
int av_npy_parse(av_npy *a, const unsigned char *bytes, size_t len, const char *name,
                 av_error *err);
int av_npy_load(av_npy *a, const char *path, av_error *err);
void av_npy_free(av_npy *a);

#endif
