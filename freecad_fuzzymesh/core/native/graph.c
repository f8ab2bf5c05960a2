/* Connected components of a mesh's elements joined across their faces.
 *
 * fm_components(nb, blocked, m, k, cap, label, ncomp): elements 0..m-1 with k faces each;
 * nb[k*e + f] is the element across face f of e (-1 on the boundary), blocked[k*e + f]
 * nonzero where the face may not be crossed (a face of the surface that separates two
 * regions).  label[e] receives the component of e, numbered 0, 1, ... in the order of each
 * component's smallest element; *ncomp their count.  A depth-first fill with an explicit
 * stack (one int32 an element, counted against cap bytes): linear in m, no recursion.
 * An out-of-range neighbour index is an argument error, not a crash.
 */
#include "fm_common.h"

int fm_components(const int64_t *nb, const uint8_t *blocked, int64_t m, int k, int64_t cap,
                  int32_t *label, int64_t *ncomp) {
    if (!nb || !blocked || !label || !ncomp || m < 0 || k < 1 || k > 8 || m > INT32_MAX)
        return FM_ERR_ARG;
    *ncomp = 0;
    if (m == 0) return FM_OK;
    int32_t *stack = fm_alloc((size_t)m, sizeof(int32_t), cap > 0 ? (size_t)cap : 0);
    if (!stack) return FM_ERR_LIMIT;
    for (int64_t e = 0; e < m; e++) label[e] = -1;
    int32_t comp = 0;
    int st = FM_OK;
    for (int64_t seed = 0; seed < m && st == FM_OK; seed++) {
        if (label[seed] >= 0) continue;
        int64_t top = 0;
        stack[top++] = (int32_t)seed;
        label[seed] = comp;
        while (top > 0) {
            int64_t e = stack[--top];
            for (int f = 0; f < k; f++) {
                int64_t j = nb[(int64_t)k * e + f];
                if (j < 0 || blocked[(int64_t)k * e + f]) continue;
                if (j >= m) { st = FM_ERR_ARG; top = 0; break; }
                if (label[j] >= 0) continue;
                label[j] = comp;
                stack[top++] = (int32_t)j;   /* each element is pushed once: top <= m */
            }
        }
        comp++;
    }
    free(stack);
    if (st == FM_OK) *ncomp = comp;
    return st;
}
