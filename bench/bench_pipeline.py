# SPDX-License-Identifier: LGPL-2.1-or-later
"""Total solid meshing time against node count on the plate with a hole (conforming pipeline).

    /usr/bin/python3 bench/bench_pipeline.py [spacing ...]     (default: 1.6 0.75 0.35)

Prints nodes, tetrahedra, wall and CPU time, the stage times and the quality figures for each
spacing, then time(largest)/time(next) against the node ratio.
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from freecad_fuzzymesh import freecad_env  # noqa: E402
from _provenance import table  # noqa: E402

FreeCAD = freecad_env.ensure()
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.pipeline import stage_times  # noqa: E402


def main(spacings):
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))
    rows = []
    print(table("Whole solid pipeline, plate with a hole, Uniform(h), tetra4"))
    for h in spacings:
        t, c = time.perf_counter(), time.process_time()
        m = fm.mesh_shape(plate, [fm.Uniform(spacing=h)], order=1)
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        q = m.quality()
        rows.append((len(m.nodes), wall, cpu))
        print("h=%-5g nodes=%-8d tets=%-8d wall=%7.1f s cpu=%7.1f s conforming=%s "
              "min dihedral %.1f  p1 %.1f  min SICN %.3f" % (
                  h, len(m.nodes), len(m.elements), wall, cpu, m.stats["conforming"],
                  q["min_dihedral_deg"], q["p1_dihedral_deg"], q["min_sicn"]), flush=True)
        print("        stages: " + ", ".join("%s %.2f" % kv
                                            for kv in stage_times(m.stats).items()), flush=True)
    for (n0, w0, c0), (n1, w1, c1) in zip(rows, rows[1:]):
        print("nodes x%.1f -> wall x%.1f, cpu x%.1f" % (n1 / n0, w1 / w0, c1 / c0))


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [1.6, 0.75, 0.35])
