/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Shared definitions of the FuzzyMesh C kernels: status codes, size checks.
 * Every entry point returns one of these codes; none calls exit() or abort(). */
#ifndef FM_COMMON_H
#define FM_COMMON_H
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#define FM_OK 0
#define FM_ERR_ARG 1
#define FM_ERR_NOMEM 2
#define FM_ERR_LIMIT 3
#define FM_ERR_INTERNAL 4
#define FM_ERR_CANCEL 5

/* calloc with an overflow check and a caller-given cap on the total bytes */
static inline void *fm_alloc(size_t n, size_t size, size_t cap) {
    if (size != 0 && n > (SIZE_MAX / size)) return NULL;
    if (cap && n * size > cap) return NULL;
    return calloc(n ? n : 1, size);
}
#endif
