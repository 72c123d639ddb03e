"""The paper's second example: two cartilage layers in contact, loaded, then sliding (demos/two_layer_sliding.toml).

    scripts/cc-env python3 demos/two_layer_sliding.py [--out DIR]     (default DIR: results/sliding)

1. Both methods on the loading ramp to 1 N/mm (0.01 s): contact traction and fluid pressure at 0.19 N/mm
   (where the paper's NTS diverged) and a roughness measure (total variation of the profile minus a smooth
   fit, relative to the peak); whether NTS reaches 1 N/mm. -> sliding_019N.png
2. The proposed method through 1 s of sliding at 10 mm/s: traction, fluid pressure and the vertical
   displacement of the lower surface at 0.1, 0.5 and 0.9 s of sliding (the paper: the bulge at the trailing
   edge grows past the leading-edge one), and the fluid flux field. -> sliding_profiles.png,
   sliding_lower_surface.png, sliding_flux.png
"""

import argparse
import copy
import os

import numpy as np
from mpi4py import MPI

from cartilage_contact import io, post, scene as scenes
from cartilage_contact.run import run
from cartilage_contact.sweep import set_key

HERE = os.path.dirname(os.path.abspath(__file__))
SLIDE_START = 0.01      # s: end of the loading ramp
SAMPLE = (0.1, 0.5, 0.9)   # s of sliding


def load_scene(**changes):
    """The demo scene with dotted-key changes (cartilage-contact sweep's --set syntax)."""
    sc = scenes.load(os.path.join(HERE, "two_layer_sliding.toml"))
    sc = copy.deepcopy({k: v for k, v in sc.items() if not k.startswith("_")})
    for key, value in changes.items():
        set_key(sc, key, value)
    return scenes.validate(sc)


def roughness(X, values, active, degree=6):
    """Total variation of (values - smooth polynomial fit) over the contact nodes, relative to the peak."""
    idx = np.flatnonzero(active)
    if len(idx) < degree + 2:
        return float("nan")
    coef = np.polynomial.polynomial.polyfit(X[idx], values[idx], degree)
    rest = values[idx] - np.polynomial.polynomial.polyval(X[idx], coef)
    return float(np.abs(np.diff(rest)).sum() / np.abs(values).max())


def ramp_comparison(comm, segments=None, **changes):
    """Both methods on the loading ramp; profiles at 0.19 of the load. Returns {method: facts}."""
    segments = segments or [{"end": 0.0019, "steps": 4}, {"end": 0.01, "steps": 16}]
    facts = {}
    for method in ("proposed", "nts"):
        sc = load_scene(**{"time.segments": segments, "output.fields": False}, **changes)
        sc["contact"][0]["method"] = method
        found = {}

        def on_step(model, t, row):
            if abs(t - 0.0019) < 1e-9:
                found["profile"] = model.contact.report(model.system.z_full())["profile"]

        res = run(sc, comm=comm, on_step=on_step, log=lambda *a: None)
        prof = found.get("profile")
        its = [r["newton_iterations"] for r in res.history[1:]]
        facts[method] = {"status": res.summary["status"], "final_time": res.summary["final_time"],
                         "profile": prof, "newton": its, "message": res.summary["message"],
                         "roughness_lambda": roughness(prof[:, 2], prof[:, 4], prof[:, 8] > 0) if prof is not None else None,
                         "roughness_pi": roughness(prof[:, 2], prof[:, 5], prof[:, 8] > 0) if prof is not None else None}
    return facts


def lower_surface(snap, y_top=1.0):
    """Reference x and vertical displacement of the lower layer's top nodes in a snapshot."""
    x, u, cells = np.asarray(snap["x"]), np.asarray(snap["u"]), np.asarray(snap["cells"])
    lower_nodes = np.unique(cells[x[cells][:, :, 1].mean(axis=1) < y_top])
    top = lower_nodes[np.abs(x[lower_nodes, 1] - y_top) < 1e-9]
    order = np.argsort(x[top, 0])
    return x[top[order], 0], u[top[order], 1]


def bulges(X, uy, x_lead, x_trail):
    """Heights (mm) of the lower surface's bulges just ahead of the leading edge and behind the trailing one."""
    ahead = (X > x_lead) & (X < x_lead + 4.0)
    behind = (X < x_trail) & (X > x_trail - 4.0)
    return float(uy[ahead].max()), float(uy[behind].max())


def slide(out, comm):
    sc = load_scene()
    folder = os.path.join(out, "sliding")
    res = run(sc, folder, comm)
    return res, folder


def plots(out, folder, facts):
    import matplotlib.pyplot as plt

    # 1. the 0.19 N comparison
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for method, style in (("proposed", "-"), ("nts", "--")):
        prof = facts[method]["profile"]
        if prof is None:
            continue
        ax[0].plot(prof[:, 2], prof[:, 4], style, marker=".", label=f"{method} (roughness {facts[method]['roughness_lambda']:.3f})")
        ax[1].plot(prof[:, 2], prof[:, 5], style, marker=".", label=f"{method} (roughness {facts[method]['roughness_pi']:.3f})")
    for a, what in zip(ax, ("contact traction λ (MPa)", "contact fluid pressure π (MPa)")):
        a.set(xlabel="x (mm)", ylabel=what, xlim=(5.5, 10.5), title=f"at 0.19 N/mm: {what.split(' (')[0]}")
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sliding_019N.png"), dpi=120)
    # 2. profiles during sliding
    files = sorted(os.listdir(os.path.join(folder, "contact")))
    profiles = [io.read_contact_profile(os.path.join(folder, "contact", f)) for f in files]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for s in SAMPLE:
        t, p = min(profiles, key=lambda tp: abs(tp[0] - SLIDE_START - s))
        ax[0].plot(p["x"], p["lambda"], label=f"{t - SLIDE_START:.2f} s of sliding")
        ax[1].plot(p["x"], p["pi"], label=f"{t - SLIDE_START:.2f} s")
    ax[0].set(xlabel="current x (mm)", ylabel="contact traction λ (MPa)", title="traction while sliding right")
    ax[1].set(xlabel="current x (mm)", ylabel="contact fluid pressure π (MPa)", title="fluid pressure")
    for a in ax:
        a.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sliding_profiles.png"), dpi=120)
    # 3. lower surface displacement
    snaps = sorted(os.listdir(os.path.join(folder, "fields")))
    loaded = [np.load(os.path.join(folder, "fields", f)) for f in snaps]
    fig, ax = plt.subplots(figsize=(8, 4))
    bulge = {}
    for s in SAMPLE:
        snap = min(loaded, key=lambda d: abs(float(d["t"]) - SLIDE_START - s))
        t = float(snap["t"])
        X, uy = lower_surface(snap)
        _, p = min(profiles, key=lambda tp: abs(tp[0] - t))
        contact = p["x"][p["active"] > 0]
        lead, trail = bulges(X, uy, contact.max(), contact.min())
        bulge[s] = {"leading_um": 1e3 * lead, "trailing_um": 1e3 * trail}
        ax.plot(X, 1e3 * uy, label=f"{t - SLIDE_START:.2f} s: bulge ahead {1e3 * lead:.1f} µm, behind {1e3 * trail:.1f} µm")
    ax.set(xlabel="x (mm)", ylabel="vertical displacement of the lower surface (µm)", title="lower surface while sliding")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sliding_lower_surface.png"), dpi=120)
    plt.close("all")
    snap = min(loaded, key=lambda d: abs(float(d["t"]) - SLIDE_START - 0.5))
    post.picture_fields(snap, os.path.join(out, "sliding_flux.png"), window=(1800, 500),
                        title=f"{float(snap['t']) - SLIDE_START:.2f} s of sliding: pore pressure and relative fluid flux")
    return bulge


def main(out="results/sliding", comm=MPI.COMM_WORLD):
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    facts = ramp_comparison(comm)
    res, folder = slide(out, comm)
    if comm.rank == 0:
        bulge = plots(out, folder, facts)
        its = [r["newton_iterations"] for r in res.history[21:]]
        for m in ("proposed", "nts"):
            f = facts[m]
            rough = ("no state at 0.19 N/mm" if f["profile"] is None else
                     f"roughness at 0.19 N/mm: lambda {f['roughness_lambda']:.4f}, pi {f['roughness_pi']:.4f}")
            print(f"ramp, {m}: {f['status']} at t = {f['final_time']:.4g} s "
                  f"({f['final_time'] / SLIDE_START:.3g} N/mm); {rough}")
        print(f"sliding: {res.summary['status']}, {len(its)} steps, Newton iterations per step mean "
              f"{np.mean(its):.2f} max {max(its)}, {res.summary['cutbacks']} cut-backs, "
              f"{res.summary['wall_time_s']['total']:.1f} s wall; bulges {bulge}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/sliding", help="output folder")
    main(ap.parse_args().out)
