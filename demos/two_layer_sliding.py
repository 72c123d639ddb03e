"""The paper's second example: two cartilage layers in contact, loaded, then sliding (demos/two_layer_sliding.toml).

    scripts/cc-env python3 demos/two_layer_sliding.py [--out DIR]     (default DIR: results/sliding)

1. Both methods on the loading ramp to 1 N/mm (0.01 s): contact traction and fluid pressure at 0.19 N/mm
   (where the paper's NTS diverged), two roughness measures, Newton iterations and failures; NTS also with
   the upper body centred on a lower-mesh node (x_centre = 8.0), where its lowest slave node comes to rest on
   a master vertex of the indented surface and NTS does not converge; NTS into the sliding (how far it gets).
   -> sliding_019N.png, sliding_019N.json
2. The proposed method through 1 s of sliding at 10 mm/s: traction, fluid pressure and normal elastic stress
   (lambda - pi) when the body is near the middle of the lower layer; traction and fluid pressure at 0.1, 0.5
   and 0.9 s of sliding; the vertical displacement of the lower surface then (the paper: the bulge at the
   trailing edge grows past the leading-edge one); the relative fluid flux field with arrows and its size
   behind the trailing and ahead of the leading edge. -> sliding_centre.png, sliding_profiles.png,
   sliding_lower_surface.png, sliding_flux.png, sliding.json
"""

import argparse
import copy
import json
import os

import numpy as np
from mpi4py import MPI

from cartilage_contact import io, post, scene as scenes
from cartilage_contact.run import run
from cartilage_contact.sweep import set_key

HERE = os.path.dirname(os.path.abspath(__file__))
SLIDE_START = 0.01      # s: end of the loading ramp
SAMPLE = (0.1, 0.5, 0.9)   # s of sliding
T_019 = 0.0019          # s: 0.19 N/mm on the ramp


def load_scene(**changes):
    """The demo scene with dotted-key changes (cartilage-contact sweep's --set syntax)."""
    sc = scenes.load(os.path.join(HERE, "two_layer_sliding.toml"))
    sc = copy.deepcopy({k: v for k, v in sc.items() if not k.startswith("_")})
    for key, value in changes.items():
        set_key(sc, key, value)
    return scenes.validate(sc)


def roughness(X, values, active, degree=6):
    """Total variation of (values - smooth polynomial fit of `degree`) over the contact nodes, relative to the
    peak. Also counts the fit's own misfit (e.g. at the steep edges of a Hertz-like profile)."""
    idx = np.flatnonzero(active)
    if len(idx) < degree + 2:
        return float("nan")
    coef = np.polynomial.polynomial.polyfit(X[idx], values[idx], degree)
    rest = values[idx] - np.polynomial.polynomial.polyval(X[idx], coef)
    return float(np.abs(np.diff(rest)).sum() / np.abs(values).max())


def excess_variation(X, values):
    """Total variation of a profile along the surface (nodes sorted by X, zero outside the contact) over that
    of the smoothest profile with the same peak (rise and fall once: twice the peak), minus 1. Zero for any
    single-humped profile, whatever its shape; each extra wiggle adds twice its height over the peak."""
    v = np.asarray(values)[np.argsort(X)]
    peak = np.abs(v).max()
    if peak == 0:
        return float("nan")
    tv = np.abs(np.diff(np.concatenate([[0.0], v, [0.0]]))).sum()
    return float(tv / (2 * peak) - 1)


def profile_facts(prof):
    """Roughness numbers of a report profile (columns X, Y, x, y, lambda, pi, gap, WN, active)."""
    X, lam, pi, act = prof[:, 0], prof[:, 4], prof[:, 5], prof[:, 8] > 0
    return {"roughness_lambda": roughness(X, lam, act), "roughness_pi": roughness(X, pi, act),
            "excess_variation_lambda": excess_variation(X, lam), "excess_variation_pi": excess_variation(X, pi),
            "peak_lambda_MPa": float(lam.max()), "peak_pi_MPa": float(pi.max()), "n_active": int(act.sum()),
            "contact_width_mm": float(np.ptp(X[act])) if act.any() else 0.0}


def ramp_run(comm, method, segments=None, **changes):
    """One method on the loading ramp; the profile at 0.19 N/mm and the Newton record."""
    segments = segments or [{"end": T_019, "steps": 4}, {"end": SLIDE_START, "steps": 16}]
    sc = load_scene(**{"time.segments": segments, "output.fields": False}, **changes)
    sc["contact"][0]["method"] = method
    found = {}

    def on_step(model, t, row):
        if abs(t - T_019) < 1e-9:
            found["profile"] = model.contact.report(model.system.z_full())["profile"]

    res = run(sc, comm=comm, on_step=on_step, log=lambda *a: None)
    prof = found.get("profile")
    its = [r["newton_iterations"] for r in res.history[1:]]
    facts = {"status": res.summary["status"], "final_time": res.summary["final_time"],
             "load_reached_N_per_mm": res.summary["final_time"] / SLIDE_START, "newton": its,
             "cutbacks": res.summary["cutbacks"], "message": res.summary["message"], "profile": prof}
    if prof is not None:
        facts.update(profile_facts(prof))
    return facts


def ramp_comparison(comm, segments=None, vertex=True, **changes):
    """Both methods on the loading ramp; with vertex, NTS also with the body centred on a lower-mesh node."""
    facts = {m: ramp_run(comm, m, segments, **changes) for m in ("proposed", "nts")}
    if vertex:
        facts["nts_on_vertex"] = ramp_run(comm, "nts", segments, **{**changes, "mesh.x_centre": 8.0})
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


def edge_flux(snap, x_lead, x_trail, width=1.0, y_top=1.0):
    """Mean relative fluid flux |w| (mm/s) in the lower layer's cells within `width` behind the trailing edge
    and ahead of the leading edge (reference cell centres)."""
    x, cells, w = np.asarray(snap["x"]), np.asarray(snap["cells"]), np.asarray(snap["w"])
    c = x[cells].mean(axis=1)
    lower = c[:, 1] < y_top
    size = np.linalg.norm(w[:, :2], axis=1)
    behind = lower & (c[:, 0] < x_trail) & (c[:, 0] > x_trail - width)
    ahead = lower & (c[:, 0] > x_lead) & (c[:, 0] < x_lead + width)
    return float(size[behind].mean()), float(size[ahead].mean())


def nts_sliding(comm, slide_end=0.11, steps=40, max_cutbacks=4, **changes):
    """NTS from the loading ramp into the sliding (0.025 mm a step): how far it gets (mm of sliding)."""
    sc = load_scene(**{"time.segments": [{"end": SLIDE_START, "steps": 20}, {"end": slide_end, "steps": steps}],
                       "output.fields": False, "solver.max_cutbacks": max_cutbacks}, **changes)
    sc["contact"][0]["method"] = "nts"
    res = run(sc, comm=comm, log=lambda *a: None)
    t = res.summary["final_time"]
    return {"status": res.summary["status"], "final_time": t, "slid_mm": max(t - SLIDE_START, 0.0) * 10.0,
            "cutbacks": res.summary["cutbacks"], "message": res.summary["message"][:300]}


def slide(out, comm, **changes):
    sc = load_scene(**changes)
    folder = os.path.join(out, "sliding")
    res = run(sc, folder, comm)
    return res, folder


def _jsonable(facts):
    return {m: {k: v for k, v in f.items() if k != "profile"} for m, f in facts.items()}


def comparison_plot(facts, path):
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    for method, style in (("proposed", "-"), ("nts", "--")):
        f = facts[method]
        prof = f["profile"]
        if prof is None:
            continue
        for a, col, key in ((ax[0], 4, "lambda"), (ax[1], 5, "pi")):
            a.plot(prof[:, 2], prof[:, col], style, marker=".",
                   label=f"{method}: excess variation {f['excess_variation_' + key]:.3f}, "
                         f"fit roughness {f['roughness_' + key]:.3f}")
    for a, what in zip(ax, ("contact traction λ (MPa)", "contact fluid pressure π (MPa)")):
        a.set(xlabel="current x (mm)", ylabel=what, title=f"at 0.19 N/mm: {what.split(' (')[0]}")
        a.legend(fontsize=7)
        a.grid(True, alpha=0.3)
    prof = facts["proposed"]["profile"]
    if prof is not None:
        xa = prof[prof[:, 8] > 0, 2]
        for a in ax:
            a.set_xlim(xa.min() - 1.0, xa.max() + 1.0)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def sliding_plots(out, folder, middle=15.0):
    """Pictures and numbers of the sliding run (middle: mm, the middle of the lower layer); returns its facts."""
    import matplotlib.pyplot as plt

    files = sorted(os.listdir(os.path.join(folder, "contact")))
    profiles = [io.read_contact_profile(os.path.join(folder, "contact", f)) for f in files]
    facts = {}
    # traction-weighted centre of the contact per profile: the one nearest the middle of the lower layer
    centres = [float(np.sum(p["x"] * p["lambda"]) / np.sum(p["lambda"])) for _, p in profiles]
    k = int(np.argmin(np.abs(np.array(centres) - middle)))
    t, p = profiles[k]
    act = p["active"] > 0
    elastic = p["lambda"] - p["pi"]
    facts["centre"] = {"t_sliding_s": t - SLIDE_START, "contact_centre_mm": centres[k],
                       "peak_lambda_MPa": float(p["lambda"].max()), "peak_pi_MPa": float(p["pi"].max()),
                       "peak_elastic_MPa": float(elastic[act].max()),
                       "elastic_share_at_peak_lambda": float(elastic[np.argmax(p["lambda"])] / p["lambda"].max()),
                       "x_peak_lambda_mm": float(p["x"][np.argmax(p["lambda"])]),
                       "x_peak_elastic_mm": float(p["x"][act][np.argmax(elastic[act])]),
                       "contact_mm": [float(p["x"][act].min()), float(p["x"][act].max())]}
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(p["x"], p["lambda"], "-", label="contact traction λ")
    ax.plot(p["x"], p["pi"], "--", label="contact fluid pressure π")
    ax.plot(p["x"], elastic, ":", lw=2, label="normal elastic stress λ − π")
    ax.set(xlabel="current x (mm)", ylabel="MPa", xlim=(p["x"][act].min() - 1, p["x"][act].max() + 1),
           title=f"{t - SLIDE_START:.2f} s of sliding (contact centred at {centres[k]:.1f} mm), sliding right")
    ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sliding_centre.png"), dpi=120)
    # traction and fluid pressure at the sample times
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
    # lower surface displacement and the flux at the edges
    snaps = sorted(os.listdir(os.path.join(folder, "fields")))
    loaded = [np.load(os.path.join(folder, "fields", f)) for f in snaps]
    fig, ax = plt.subplots(figsize=(8, 4))
    facts["samples"] = {}
    for s in SAMPLE:
        snap = min(loaded, key=lambda d: abs(float(d["t"]) - SLIDE_START - s))
        t = float(snap["t"])
        X, uy = lower_surface(snap)
        _, p = min(profiles, key=lambda tp: abs(tp[0] - t))
        contact = p["x"][p["active"] > 0]
        lead, trail = bulges(X, uy, contact.max(), contact.min())
        w_trail, w_lead = edge_flux(snap, contact.max(), contact.min())
        facts["samples"][f"{s:g}"] = {"t_sliding_s": t - SLIDE_START, "bulge_leading_um": 1e3 * lead,
                                      "bulge_trailing_um": 1e3 * trail, "flux_trailing_mm_s": w_trail,
                                      "flux_leading_mm_s": w_lead}
        ax.plot(X, 1e3 * uy, label=f"{t - SLIDE_START:.2f} s: bulge ahead {1e3 * lead:.1f} µm, behind {1e3 * trail:.1f} µm")
    ax.set(xlabel="x (mm)", ylabel="vertical displacement of the lower surface (µm)", title="lower surface while sliding")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "sliding_lower_surface.png"), dpi=120)
    plt.close("all")
    snap = min(loaded, key=lambda d: abs(float(d["t"]) - SLIDE_START - 0.5))
    post.picture_fields(snap, os.path.join(out, "sliding_flux.png"), window=(1800, 500),
                        title=f"{float(snap['t']) - SLIDE_START:.2f} s of sliding: pore pressure and relative fluid flux")
    return facts


def main(out="results/sliding", comm=MPI.COMM_WORLD):
    if comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    facts = ramp_comparison(comm)
    if comm.rank == 0:
        comparison_plot(facts, os.path.join(out, "sliding_019N.png"))
        io.write_json(os.path.join(out, "sliding_019N.json"), _jsonable(facts), comm)
        for m, f in facts.items():
            rough = ("no state at 0.19 N/mm" if f["profile"] is None else
                     f"at 0.19 N/mm: excess variation lambda {f['excess_variation_lambda']:.4f}, pi "
                     f"{f['excess_variation_pi']:.4f}; fit roughness lambda {f['roughness_lambda']:.4f}, pi "
                     f"{f['roughness_pi']:.4f}")
            print(f"ramp, {m}: {f['status']} at {f['load_reached_N_per_mm']:.3g} N/mm, Newton {f['newton']}, "
                  f"{f['cutbacks']} cut-backs; {rough}")
    nts_slide = nts_sliding(comm)
    if comm.rank == 0:
        print(f"NTS sliding: {nts_slide['status']}, {nts_slide['slid_mm']:.3f} mm of sliding, "
              f"{nts_slide['cutbacks']} cut-backs")
    res, folder = slide(out, comm)
    if comm.rank == 0:
        slide_facts = sliding_plots(out, folder, 0.5 * load_scene()["mesh"]["lower_width"])
        its = [r["newton_iterations"] for r in res.history[21:]]
        slide_facts["nts_sliding"] = nts_slide
        slide_facts["run"] = {"status": res.summary["status"], "steps": len(its), "newton_mean": float(np.mean(its)),
                              "newton_max": int(max(its)), "cutbacks": res.summary["cutbacks"],
                              "wall_s": res.summary["wall_time_s"]["total"]}
        io.write_json(os.path.join(out, "sliding.json"), slide_facts, comm)
        print(f"sliding: {res.summary['status']}, {len(its)} steps, Newton iterations per step mean "
              f"{np.mean(its):.2f} max {max(its)}, {res.summary['cutbacks']} cut-backs, "
              f"{res.summary['wall_time_s']['total']:.1f} s wall")
        print(json.dumps({k: v for k, v in slide_facts.items() if k != "run"}, indent=1))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="results/sliding", help="output folder")
    main(ap.parse_args().out)
