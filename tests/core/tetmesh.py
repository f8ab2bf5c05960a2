# SPDX-License-Identifier: LGPL-2.1-or-later
"""Structured tetrahedral meshes of a box for the tests of core/: n^3 cubes, each cut into
the six tetrahedra round its main diagonal (Kuhn's subdivision, conforming across cubes),
interior nodes optionally jittered, tetra10 mid-side nodes at the edge mid-points in the
SMESH order of ``core.mesh``."""
import numpy as np

KUHN = ((0, 1, 3, 7), (0, 1, 5, 7), (0, 2, 3, 7), (0, 2, 6, 7), (0, 4, 5, 7), (0, 4, 6, 7))
EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def box(n, size=(1.0, 1.0, 1.0), order=1, jitter=0.0, seed=0, origin=(0.0, 0.0, 0.0)):
    """(nodes (N, 3), elements (M, 4 or 10)) of the box [origin, origin + size]."""
    size = np.asarray(size, dtype=np.float64)
    axes = [np.linspace(0.0, size[k], n + 1) for k in range(3)]
    X = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    if jitter:
        inner = np.all((X > 1e-12) & (X < size - 1e-12), axis=1)
        rng = np.random.default_rng(seed)
        X[inner] += rng.uniform(-jitter, jitter, (int(inner.sum()), 3)) * (size / n)
    X += np.asarray(origin, dtype=np.float64)
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij")
    i, j, k = i.ravel(), j.ravel(), k.ravel()
    corner = np.stack([((i + a) * (n + 1) + j + b) * (n + 1) + k + c
                       for a in (0, 1) for b in (0, 1) for c in (0, 1)], axis=1)
    T = np.concatenate([corner[:, list(t)] for t in KUHN])
    if order == 2:
        e = np.sort(T[:, EDGES].reshape(-1, 2), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        T = np.hstack([T, len(X) + inv.reshape(-1, 6)])
        X = np.vstack([X, 0.5 * (X[uniq[:, 0]] + X[uniq[:, 1]])])
    return X, T.astype(np.int32)
