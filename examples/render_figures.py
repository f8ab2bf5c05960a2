# SPDX-License-Identifier: LGPL-2.1-or-later
"""Render the paper's examples at full size into docs/img (the README's pictures).

    /usr/bin/python3 examples/render_figures.py             # docs/img, a few minutes
    /usr/bin/python3 examples/render_figures.py --reduced   # coarse, into out/figures

Figs. 11-13 run their example's main() with --png; Fig. 14 meshes examples/bellows.py's
shape with its defaults and renders it the same way.
"""
import argparse
import os

from _report import ROOT, render

IMG = os.path.join(ROOT, "docs", "img")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reduced", action="store_true", help="the coarse test meshes instead")
    ap.add_argument("--outdir", help="default docs/img, or out/figures with --reduced")
    args = ap.parse_args(argv)
    if args.outdir is None:
        args.outdir = os.path.join(ROOT, "out", "figures") if args.reduced else IMG
    os.makedirs(args.outdir, exist_ok=True)
    extra = ["--reduced"] if args.reduced else []
    import piston_head
    import turbine_blade
    import cracked_plate
    import bellows
    for fig, mod in (("fig11", piston_head), ("fig12", turbine_blade), ("fig13", cracked_plate)):
        name = mod.__name__
        mod.main(extra + ["--png", os.path.join(args.outdir, "%s_%s.png" % (fig, name))])
    mesh = bellows.main(8.0 if args.reduced else 2.9, 1)
    render(mesh, os.path.join(args.outdir, "fig14_bellows.png"),
           "Fig. 14: %d nodes, %d elements" % (len(mesh.nodes), len(mesh.elements)),
           elev=15, azim=-60)


if __name__ == "__main__":
    main()
