/* Bucketing node acceptance (paper, section 3.3, criterion (b)).
 *
 * Candidates are visited in the order given.  A candidate is accepted when no accepted
 * node (fixed nodes count as accepted) lies closer than  ratio * min(h_c, h_n)  where h_c
 * is the candidate's spacing and h_n the accepted node's.  Accepted nodes are kept in a
 * uniform bucket grid of cell size  cell  (at least the largest spacing times ratio), so
 * each test looks at the candidate's bucket and its neighbours only, and the cost stays
 * proportional to the number of candidates.
 */
#include "fm_common.h"
#include <math.h>
#include <string.h>

typedef struct {
    double lo[3], cell;
    int64_t n[3];
    int64_t *head;   /* per bucket: first node, -1 none */
    int64_t *next;   /* per node: next node in the same bucket */
} Grid;

static int64_t cell_of(const Grid *g, const double *p, int64_t *ijk) {
    for (int d = 0; d < 3; d++) {
        int64_t i = (int64_t)floor((p[d] - g->lo[d]) / g->cell);
        if (i < 0) i = 0;
        if (i >= g->n[d]) i = g->n[d] - 1;
        ijk[d] = i;
    }
    return (ijk[0] * g->n[1] + ijk[1]) * g->n[2] + ijk[2];
}

/* fixed: nf x 3 with spacing hf; cand: nc x 3 with spacing hc; out accept[nc] (0/1).
 * Returns FM_OK or an error code. */
int fm_accept(const double *fixed, const double *hf, int64_t nf,
              const double *cand, const double *hc, int64_t nc,
              double ratio, int8_t *accept, int64_t cap_bytes) {
    if ((nf && (!fixed || !hf)) || (nc && (!cand || !hc || !accept)) || nf < 0 || nc < 0 ||
        !(ratio > 0) || !isfinite(ratio))
        return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    if (nc == 0) return FM_OK;
    Grid g;
    double hi[3], hmax = 0;
    for (int d = 0; d < 3; d++) { g.lo[d] = INFINITY; hi[d] = -INFINITY; }
    for (int pass = 0; pass < 2; pass++) {
        const double *P = pass ? cand : fixed, *H = pass ? hc : hf;
        int64_t n = pass ? nc : nf;
        for (int64_t i = 0; i < n; i++) {
            if (!(H[i] > 0) || !isfinite(H[i])) return FM_ERR_ARG;
            if (H[i] > hmax) hmax = H[i];
            for (int d = 0; d < 3; d++) {
                double x = P[3 * i + d];
                if (!isfinite(x)) return FM_ERR_ARG;
                if (x < g.lo[d]) g.lo[d] = x;
                if (x > hi[d]) hi[d] = x;
            }
        }
    }
    g.cell = hmax * ratio;
    int64_t total = 1;
    for (int d = 0; d < 3; d++) {
        double ext = hi[d] - g.lo[d];
        int64_t k = (int64_t)(ext / g.cell) + 1;
        if (k < 1) k = 1;
        g.n[d] = k;
    }
    /* keep the bucket count near the node count: enlarge cells if the box is sparse */
    for (;;) {
        total = g.n[0] * g.n[1] * g.n[2];
        if (total <= 4 * (nf + nc) + 64) break;
        g.cell *= 1.26;
        for (int d = 0; d < 3; d++) g.n[d] = (int64_t)((hi[d] - g.lo[d]) / g.cell) + 1;
    }
    g.head = fm_alloc((size_t)total, sizeof(int64_t), cap);
    g.next = fm_alloc((size_t)(nf + nc), sizeof(int64_t), cap);
    double *pts = fm_alloc((size_t)(nf + nc) * 4, sizeof(double), cap);
    if (!g.head || !g.next || !pts) { free(g.head); free(g.next); free(pts); return FM_ERR_NOMEM; }
    memset(g.head, 0xff, (size_t)total * sizeof(int64_t));
    int64_t count = 0;
    int64_t ijk[3];
    for (int64_t i = 0; i < nf; i++) {
        double *q = pts + 4 * count;
        q[0] = fixed[3 * i]; q[1] = fixed[3 * i + 1]; q[2] = fixed[3 * i + 2]; q[3] = hf[i];
        int64_t c = cell_of(&g, q, ijk);
        g.next[count] = g.head[c]; g.head[c] = count; count++;
    }
    /* reach: how many cells around must be searched (distance < ratio*hmax <= cell) */
    int64_t reach = (int64_t)ceil(ratio * hmax / g.cell);
    if (reach < 1) reach = 1;
    for (int64_t i = 0; i < nc; i++) {
        const double *p = cand + 3 * i;
        double h = hc[i];
        int64_t c = cell_of(&g, p, ijk);
        (void)c;
        int ok = 1;
        for (int64_t a = ijk[0] - reach; ok && a <= ijk[0] + reach; a++) {
            if (a < 0 || a >= g.n[0]) continue;
            for (int64_t b = ijk[1] - reach; ok && b <= ijk[1] + reach; b++) {
                if (b < 0 || b >= g.n[1]) continue;
                for (int64_t e = ijk[2] - reach; ok && e <= ijk[2] + reach; e++) {
                    if (e < 0 || e >= g.n[2]) continue;
                    for (int64_t k = g.head[(a * g.n[1] + b) * g.n[2] + e]; k >= 0; k = g.next[k]) {
                        const double *q = pts + 4 * k;
                        double hm = h < q[3] ? h : q[3];
                        double r = ratio * hm;
                        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
                        if (dx * dx + dy * dy + dz * dz < r * r) { ok = 0; break; }
                    }
                }
            }
        }
        accept[i] = (int8_t)ok;
        if (ok) {
            double *q = pts + 4 * count;
            q[0] = p[0]; q[1] = p[1]; q[2] = p[2]; q[3] = h;
            int64_t cc = cell_of(&g, q, ijk);
            g.next[count] = g.head[cc]; g.head[cc] = count; count++;
        }
    }
    free(g.head); free(g.next); free(pts);
    return FM_OK;
}
