"""Benchmarks (not part of the test suite): error against wall time, measured in one run.

    cartilage-contact bench [NAME ...] [--out DIR] [--quick]

creep     confined compression creep vs the Terzaghi series: mesh refinement and time-step refinement for the
          stable and the paper element families; error = max over time of |settlement - series| / u_eq
hertz     rigid cylinder on an elastic block vs Hertz: mesh refinement; error = |peak pressure / Hertz - 1|
cylinder  the paper's example 1 (demos/cylinder_indentation.toml): wall time split per phase

Each writes DIR/NAME.json and DIR/NAME.png. Wall times are of this machine, in this run; JIT is warmed by a
first untimed run of each configuration so that the numbers are the solver's, not the compiler's.
"""

import json
import os
import time

import numpy as np
from mpi4py import MPI

from cartilage_contact import analytic, scene as scenes
from cartilage_contact.run import run
from cartilage_contact.sweep import set_key

HERE = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def demo(name, **changes):
    data = scenes.load(os.path.join(HERE, "demos", f"{name}.toml"))
    data = {k: v for k, v in data.items() if not k.startswith("_")}
    data["output"] = dict(data.get("output", {}), fields=False)
    for key, value in changes.items():
        set_key(data, key, value)
    return scenes.validate(data)


def timed_run(sc):
    """(result, wall seconds) of a run after an untimed warm-up run of the same scene (JIT excluded)."""
    run(sc, log=lambda *a: None)
    t0 = time.perf_counter()
    res = run(sc, log=lambda *a: None)
    return res, time.perf_counter() - t0


def creep_error(res, sc):
    mat = sc["bodies"]["cartilage"]
    HA = analytic.aggregate_modulus(mat["solid"]["E"], mat["solid"]["nu"])
    k, H = mat["permeability"]["k"], sc["mesh"]["thickness"]
    p0 = [b for b in sc["boundary"] if b["name"] == "top"][0]["value"]
    t = np.array([r["time"] for r in res.history])
    u = -np.array([r["top_uy"] for r in res.history])
    return float(np.max(np.abs(u - analytic.confined_creep_displacement(t, H, HA, k, p0))) / (p0 * H / HA))


def bench_creep(quick):
    meshes = (10, 20) if quick else (10, 20, 40, 80)
    growths = (1.5, 1.25) if quick else (2.0, 1.5, 1.25, 1.1)
    curves = {}
    for family in ("stable", "paper"):
        rows = []
        for ny in meshes:      # mesh refinement at a fine schedule
            sc = demo("confined_creep", **{"formulation.elements": family, "mesh.ny": ny})
            res, wall = timed_run(sc)
            rows.append({"ny": ny, "steps": res.summary["steps"], "error": creep_error(res, sc), "wall_s": wall})
        curves[f"{family}, mesh"] = rows
        rows = []
        for g in growths:      # time-step refinement on 40 cells
            segs = [{"end": 18.8, "dt0": 1e-3, "growth": g, "dt_max": 2.0},
                    {"end": 376.0, "dt0": 2.0, "growth": g, "dt_max": 20.0}]
            sc = demo("confined_creep", **{"formulation.elements": family, "time.segments": segs})
            res, wall = timed_run(sc)
            rows.append({"growth": g, "steps": res.summary["steps"], "error": creep_error(res, sc), "wall_s": wall})
        curves[f"{family}, time step"] = rows
    return curves


def bench_hertz(quick):
    curves = {}
    rows = []
    for nx, ny, grading in ((25, 12, 1.25), (50, 25, 1.12)) + (() if quick else ((100, 50, 1.06), (200, 100, 1.03))):
        sc = demo("hertz", **{"mesh.nx": nx, "mesh.ny": ny, "mesh.grading": grading})
        reports = []
        run(sc, log=lambda *a: None)
        t0 = time.perf_counter()
        res = run(sc, on_step=lambda m, t, row: reports.append(m.contact.report(m.system.z_full())),
                  log=lambda *a: None)
        wall = time.perf_counter() - t0
        F = -2 * sc["contact"][0]["value"][1]
        hz = analytic.hertz_line_contact(20.0, 1.0, 0.3, F)
        peak = reports[-1]["profile"][:, 4].max()
        rows.append({"nx": nx, "h_mm": sc["mesh"]["width"] / nx, "error": abs(peak / hz.p_max - 1),
                     "wall_s": wall, "newton": res.summary["newton_iterations"]["total"]})
    curves["paper elements, mesh"] = rows
    return curves


def bench_cylinder(quick):
    sc = demo("cylinder_indentation", **({"mesh.nx": 30, "mesh.ny": 10} if quick else {}))
    res, wall = timed_run(sc)
    return {"wall_s": wall, "steps": res.summary["steps"], "newton": res.summary["newton_iterations"],
            "phases_s": {k: v for k, v in res.summary["wall_time_s"].items() if k != "counts"}}


def plot(name, data, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    if name == "cylinder":
        phases = {k: v for k, v in data["phases_s"].items() if k not in ("total", "newton")}
        ax.bar(list(phases), list(phases.values()))
        ax.set(ylabel="wall time (s)", title=f"cylinder indentation: {data['wall_s']:.2f} s, "
                                             f"{data['newton']['total']} Newton iterations")
        plt.setp(ax.get_xticklabels(), rotation=30, ha="right")
    else:
        for label, rows in data.items():
            ax.loglog([r["wall_s"] for r in rows], [max(r["error"], 1e-16) for r in rows], "o-", label=label)
        ax.set(xlabel="wall time (s), JIT excluded", ylabel="error", title=f"{name}: error against run time")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


BENCHMARKS = {"creep": bench_creep, "hertz": bench_hertz, "cylinder": bench_cylinder}


def main(names, out, quick=False, comm=MPI.COMM_WORLD):
    unknown = [n for n in names if n not in BENCHMARKS]
    if unknown:
        raise SystemExit(f"bench: unknown benchmark {unknown}; choose from {sorted(BENCHMARKS)}")
    os.makedirs(out, exist_ok=True)
    for name in names or list(BENCHMARKS):
        t0 = time.perf_counter()
        data = BENCHMARKS[name](quick)
        if comm.rank == 0:
            with open(os.path.join(out, f"{name}.json"), "w") as f:
                json.dump({"benchmark": name, "quick": quick, "machine_cores": os.cpu_count(), "results": data},
                          f, indent=2, default=float)
            plot(name, data, os.path.join(out, f"{name}.png"))
            print(f"bench {name}: {time.perf_counter() - t0:.1f} s; wrote {out}/{name}.json, {out}/{name}.png")
    return 0
