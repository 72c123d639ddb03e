"""Main demo (for now the environment smoke run): a gmsh cartilage layer, its picture, and a small solve.

    scripts/cc-env demo [--out DIR]          (default DIR: results/main_demo)
"""

import argparse
import json
import os
import sys
import time

from mpi4py import MPI

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests"))

from cartilage_contact import geometry, post  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/main_demo", help="output folder")
    args = ap.parse_args()
    comm = MPI.COMM_WORLD
    os.makedirs(args.out, exist_ok=True)
    t0 = time.perf_counter()
    tm = geometry.layer(comm, width=5.0, thickness=1.0, nx=50, ny=10)
    from smoke_solve import confined_top_displacement

    d, HA = confined_top_displacement(comm)
    if comm.rank == 0:
        png = post.screenshot(post.to_pyvista(tm.mesh), os.path.join(args.out, "layer_mesh.png"),
                              title="cartilage layer, 5 mm x 1 mm")
        summary = {"cells": tm.mesh.topology.index_map(2).size_global, "top_displacement_mm": d,
                   "expected_mm": -0.1 / HA, "wall_time_s": time.perf_counter() - t0}
        with open(os.path.join(args.out, "summary.json"), "w") as f:
            json.dump(summary, f, indent=2)
        print(f"wrote {png} and {os.path.join(args.out, 'summary.json')}: {summary}")


if __name__ == "__main__":
    main()
