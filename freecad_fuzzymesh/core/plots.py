# SPDX-License-Identifier: LGPL-2.1-or-later
"""Plots of a spacing field: along a line and on a plane slice (matplotlib, imported lazily);
the convergence plot of the adaptive loop.

    plot_line(field, p0, p1)                 spacing (top) and each pattern's membership
                                             (bottom) along the segment p0 -> p1
    plot_slice(field, origin, u, v, size)    spacing map on the plane origin + a u + b v,
                                             with the explicit layout nodes near the plane
    plot_convergence(history)                estimated error and quantity against DOFs,
                                             log-log (no pyplot: safe inside FreeCAD's GUI)

Both return the matplotlib Figure; with ``path`` they save it (Agg backend, no display
needed) and close it.  They are the docs' figures and the GUI's density preview.
"""
import numpy as np


def _pyplot(path):
    import matplotlib
    if path is not None:
        matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    return plt


def _save(plt, fig, path, dpi):
    if path is not None:
        fig.savefig(path, dpi=dpi, bbox_inches="tight")
        plt.close(fig)
    return fig


def _label(p, k):
    return "%d: %s" % (k, getattr(p, "kind", type(p).__name__))


def line_samples(field, p0, p1, n=800):
    """(t, points, spacing, memberships (n_patterns, n), membership envelope) along p0 -> p1,
    t being the distance from p0."""
    p0 = np.asarray(p0, dtype=np.float64)
    p1 = np.asarray(p1, dtype=np.float64)
    s = np.linspace(0.0, 1.0, n)
    P = p0 + s[:, None] * (p1 - p0)
    t = s * np.linalg.norm(p1 - p0)
    mus = np.array([p.membership(P) for p in field.patterns])
    return t, P, field.spacing(P), mus, field.membership(P)


def plot_line(field, p0, p1, n=800, path=None, title=None, dpi=110, nodes=None):
    """Spacing and memberships along the segment p0 -> p1 (paper, Fig. 4(c)-(d)).  ``nodes``:
    optional (K, 3) explicit nodes to mark on the spacing axis by their distance along the
    line (those within one local spacing of it)."""
    plt = _pyplot(path)
    t, P, h, mus, env = line_samples(field, p0, p1, n)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7.5, 5.2), sharex=True)
    a1.plot(t, h, "k-", lw=2, label="field spacing h(x)")
    for k, p in enumerate(field.patterns):
        if getattr(p, "is_global", False):
            continue
        hk = np.where(mus[k] > 0, p.spacing(P) * field.scale, np.nan)
        a1.plot(t, hk, "--", lw=1, label="pattern " + _label(p, k))
    if nodes is not None and len(nodes):
        p0a, d = np.asarray(p0, float), np.asarray(p1, float) - np.asarray(p0, float)
        L = np.linalg.norm(d)
        s = np.clip((np.asarray(nodes) - p0a) @ d / L ** 2, 0, 1)
        off = np.linalg.norm(nodes - (p0a + s[:, None] * d), axis=1)
        near = off < field.spacing(nodes)
        a1.plot(s[near] * L, field.spacing(nodes[near]), "r|", ms=8, label="kept layout nodes")
    a1.set_ylabel("node spacing [mm]")
    a1.legend(fontsize=7, loc="best")
    a1.grid(alpha=0.3)
    for k, p in enumerate(field.patterns):
        if getattr(p, "is_global", False):
            continue
        a2.plot(t, mus[k], lw=1, label="mu " + _label(p, k))
    a2.fill_between(t, 0, env, color="0.85", label="max membership (density)")
    a2.set_ylim(-0.02, 1.05)
    a2.set_xlabel("distance along the line [mm]")
    a2.set_ylabel("membership")
    a2.legend(fontsize=7, loc="best")
    a2.grid(alpha=0.3)
    if title:
        a1.set_title(title)
    return _save(plt, fig, path, dpi)


def slice_samples(field, origin, u, v, size, n=200):
    """(A, B, points, spacing) on the plane origin + a u + b v, |a| <= size[0]/2,
    |b| <= size[1]/2, an n x n grid (u, v normalised)."""
    o = np.asarray(origin, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    u = u / np.linalg.norm(u)
    v = v / np.linalg.norm(v)
    a = np.linspace(-0.5 * size[0], 0.5 * size[0], n)
    b = np.linspace(-0.5 * size[1], 0.5 * size[1], max(2, int(n * size[1] / size[0])))
    A, B = np.meshgrid(a, b)
    P = o + A.reshape(-1, 1) * u + B.reshape(-1, 1) * v
    return A, B, P, field.spacing(P).reshape(A.shape)


def plot_slice(field, origin, u, v, size, n=200, path=None, title=None, dpi=110,
               show_nodes=True):
    """Spacing on a plane slice, log colour scale, with the explicit layout nodes that lie
    within half a local spacing of the plane."""
    plt = _pyplot(path)
    from matplotlib.colors import LogNorm
    A, B, P, H = slice_samples(field, origin, u, v, size, n)
    fig, ax = plt.subplots(figsize=(7.5, 7.5 * size[1] / size[0] + 1.0))
    im = ax.pcolormesh(A, B, H, shading="auto", cmap="viridis",
                       norm=LogNorm(vmin=max(H.min(), 1e-12), vmax=H.max() * 1.0001))
    fig.colorbar(im, ax=ax, label="node spacing [mm]", shrink=0.8)
    if show_nodes and hasattr(field, "explicit_nodes"):
        X = field.explicit_nodes()
        if len(X):
            o = np.asarray(origin, float)
            uu = np.asarray(u, float) / np.linalg.norm(u)
            vv = np.asarray(v, float) / np.linalg.norm(v)
            nn = np.cross(uu, vv)
            off = np.abs((X - o) @ nn)
            near = off < 0.5 * field.spacing(X)
            ax.plot((X[near] - o) @ uu, (X[near] - o) @ vv, "w.", ms=2.5)
    ax.set_aspect("equal")
    ax.set_xlabel("u [mm]")
    ax.set_ylabel("v [mm]")
    if title:
        ax.set_title(title)
    return _save(plt, fig, path, dpi)


def plot_convergence(history, path=None, series=(), quantity_label="quantity",
                     reference=None, title=None, dpi=110, size=(6.4, 5.6)):
    """Estimated relative error (top, log-log) and the quantity of interest (bottom, log DOFs)
    against DOFs for the rows of an adaptive history (dicts with dofs, error, quantity).

    ``series``: more curves (label, dofs, errors[, quantities]) drawn beside the loop's, e.g.
    uniform refinement; ``reference``: a line at a known value of the quantity.  Made with
    matplotlib's Figure and Agg canvas directly, so it changes no global backend; returns
    the Figure, saved to *path* (PNG) when given."""
    from matplotlib.figure import Figure
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    rows = list(history)
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    has_q = any(r.get("quantity") is not None for r in rows) or any(len(s) > 3 for s in series)
    axs = fig.subplots(2, 1, sharex=True) if has_q else [fig.subplots(1, 1)]
    ax = axs[0]
    if rows:
        d = np.array([r["dofs"] for r in rows], float)
        e = np.array([r["error"] for r in rows], float)
        ax.loglog(d, 100 * e, "o-", color="C0", label="adaptive (estimated)")
        for r, x, y in zip(rows, d, e):
            ax.annotate(str(r["step"]), (x, 100 * y), textcoords="offset points",
                        xytext=(4, 4), fontsize=7)
    for k, srs in enumerate(series):
        ax.loglog(srs[1], 100 * np.asarray(srs[2], float), "s--", color="C%d" % (k + 1),
                  label=srs[0])
    ax.set_ylabel("estimated relative error [%]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    if has_q:
        aq = axs[1]
        qs = [(r["dofs"], r["quantity"]) for r in rows if r.get("quantity") is not None]
        if qs:
            x, y = np.array(qs, float).T
            aq.semilogx(x, y, "o-", color="C0", label="adaptive")
        for k, srs in enumerate(series):
            if len(srs) > 3:
                aq.semilogx(srs[1], srs[3], "s--", color="C%d" % (k + 1), label=srs[0])
        if reference is not None:
            aq.axhline(reference[1], color="k", lw=1, ls=":", label=reference[0])
        aq.set_ylabel(quantity_label)
        aq.grid(True, which="both", alpha=0.3)
        aq.legend(fontsize=8)
    axs[-1].set_xlabel("degrees of freedom")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=dpi)
    return fig


def doc_figures(outdir):
    """The figures of docs/patterns.md (``python3 -m freecad_fuzzymesh.core.plots docs/img``)."""
    import os
    from . import patterns as cp
    from .density import SpacingField
    plt = _pyplot("agg")
    os.makedirs(outdir, exist_ok=True)
    hole = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 3.0), 0.5, 9.0)
    tip = cp.CrackTipCore(cp.Point((15, 0, 0)), 0.3, 9.0, normal=(0, 0, 1))
    f = SpacingField([cp.UniformCore(3.0), hole, tip])
    X = f.explicit_nodes()
    plot_line(f, (-14, 0, 0), (30, 0, 0), path=os.path.join(outdir, "fig4_line.png"),
              title="Hole (0.5 at the rim, extent 9) and crack tip (0.3, extent 9) on Uniform(3)",
              nodes=X)
    plot_slice(f, (8, 0, 0), (1, 0, 0), (0, 1, 0), (48, 28), n=240,
               path=os.path.join(outdir, "fig4_slice.png"),
               title="spacing and the kept layout nodes (rings and rosette)")
    # the plain superposition (Fig. 4(b)) next to the fuzzy one (Fig. 4(e))
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.6))
    raw = np.vstack([f.patterns[1].layout(), f.patterns[2].layout()])
    for ax, pts, ttl in ((axs[0], raw, "all layout nodes (simple superposition)"),
                         (axs[1], X, "kept by the max-membership rule")):
        sel = (np.abs(pts[:, 1]) < 9) & (pts[:, 0] > -8) & (pts[:, 0] < 26)
        ax.plot(pts[sel, 0], pts[sel, 1], "k.", ms=2)
        ax.set_aspect("equal")
        ax.set_title(ttl, fontsize=9)
    _save(plt, fig, os.path.join(outdir, "fig4_nodes.png"), 110)
    # gradation
    g = f.graded(1.3)
    t, P, h, _, _ = line_samples(f, (-14, 0, 0), (30, 0, 0), 1500)
    fig, ax = plt.subplots(figsize=(7.5, 3.4))
    ax.plot(t, h, "k-", lw=1.5, label="max-membership field")
    ax.plot(t, g.spacing(P), "r-", lw=1.5, label="with gradation limit 1.3")
    ax.set_xlabel("distance along the line [mm]")
    ax.set_ylabel("node spacing [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    _save(plt, fig, os.path.join(outdir, "gradation_line.png"), 110)
    # the README's plate with a hole: Hole(0.5, extent 15) on Uniform(4), mid plane
    plate = SpacingField([cp.UniformCore(4.0),
                          cp.HoleCore(cp.Circle((50, 20, 5), (0, 0, 1), 5.0, 5.0), 0.5, 15.0)])
    plot_slice(plate, (50, 20, 5), (1, 0, 0), (0, 1, 0), (100, 40), n=300,
               path=os.path.join(outdir, "plate_slice.png"), show_nodes=False,
               title="plate with a hole: Hole(spacing 0.5, extent 15) on Uniform(4), z = 5")


if __name__ == "__main__":
    import sys
    doc_figures(sys.argv[1] if len(sys.argv) > 1 else "docs/img")
