"""Time stepping of a scene: backward Euler on the scene's schedule, with cut-back of failed steps.

A step whose Newton fails is retried with half the step (up to solver.max_cutbacks halvings in a row); after
a successful short step the step doubles again until it is back on the schedule. After the allowed cut-backs
the run stops with a message; every step already converged stays written.
"""

import os
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from cartilage_contact import io, scene as scenes
from cartilage_contact.model import boundary_values, build_model
from cartilage_contact.solver import Timers, convergence_rate


class StepFailure(RuntimeError):
    pass


@dataclass
class RunResult:
    model: object
    history: list
    summary: dict
    newton: list = field(default_factory=list)   # per step: list of residual norms


def _row(step, t, dt, its, norms, cutbacks, model):
    row = {"step": step, "time": float(t), "dt": float(dt), "newton_iterations": its,
           "residual": float(norms[-1]) if norms else 0.0, "cutbacks": cutbacks}
    names = "xyz"
    if model.contact is not None:
        rep = model.contact.report(model.system.z_full())
        for i, f in enumerate(rep["force"]):
            row[f"contact_F{names[i]}"] = float(f)
        row["contact_width"] = rep["contact_width"]
        row["fluid_load_support"] = rep["fluid_load_support"]
        row["contact_nodes"] = rep["n_active"]
        row["active_set_changes"] = rep["active_set_changes"]   # Newton iterations whose active set moved
        for i, d in enumerate(rep["obstacle_d"]):
            row[f"obstacle_u{names[i]}"] = float(d)
    for name, v in boundary_values(model).items():
        for i, ui in enumerate(v["u"]):
            row[f"{name}_u{names[i]}"] = ui
        for i, ri in enumerate(v["reaction"]):
            row[f"{name}_R{names[i]}"] = ri
    return row


def run(sc, out=None, comm=MPI.COMM_WORLD, on_step=None, log=None):
    """Run a validated scene; writes into `out` (a folder) if given. Returns a RunResult.

    on_step(model, t, row) is called after every converged step (e.g. by tests to sample fields).
    """
    t_wall = time.perf_counter()
    log = log if log is not None else (print if comm.rank == 0 else (lambda *a, **k: None))
    if out is not None and comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    comm.barrier()
    timers = Timers()
    model = build_model(sc, comm, timers)
    dofs = model.num_dofs()
    log(f"{sc.get('title', 'scene')}: {sum(dofs.values())} dofs {dofs}, elements {sc['formulation']['elements']}, "
        f"kinematics {sc['formulation']['kinematics']}")
    history = io.History(os.path.join(out, "history.csv") if out else None, comm)
    fields = None
    if out is not None and sc["output"]["fields"]:
        fields = io.Fields(out, model.state, sc["formulation"]["kinematics"] == "small_strain")
    summary = {"scene": {k: v for k, v in sc.items() if not k.startswith("_")}, "dofs": dofs,
               "status": "running", "mpi_ranks": comm.size}
    if out:
        io.write_json(os.path.join(out, "summary.json"), summary, comm)

    times = scenes.time_points(sc["time"])
    max_cut = sc["solver"]["max_cutbacks"]
    t, step, newton, total_cut = 0.0, 0, [], 0
    model.set_time(0.0, times[0])
    history.append(_row(0, 0.0, 0.0, 0, [], 0, model))
    if fields:
        fields.write(0.0, 0)
    t_prev_target = 0.0
    status, message = "completed", ""
    try:
        for t_target in times:
            dt_sched = t_target - t_prev_target
            dt_try, cut_in_row = dt_sched, 0
            while t < t_target - 1e-12 * max(1.0, abs(t_target)):
                dt = min(dt_try, t_target - t)
                saved = model.system.save()
                model.state.u_n.x.array[:] = saved[0]
                model.set_time(t + dt, dt)
                ok, its, norms, reason = model.system.solve()
                if not ok:
                    model.system.restore(saved)
                    cut_in_row += 1
                    total_cut += 1
                    if cut_in_row > max_cut:
                        raise StepFailure(
                            f"Newton failed at t = {t + dt:.6g} s after {max_cut} cut-backs (last dt = {dt:.3g} s, "
                            f"SNES reason {reason}, residuals {['%.2e' % r for r in norms]}); likely causes: a "
                            "load step too large for the material (e.g. beyond the St Venant-Kirchhoff limit "
                            "point), inverted elements, or a mesh too coarse for the deformation")
                    log(f"  step to t = {t + dt:.6g} s failed (SNES reason {reason}); cutting dt to {dt / 2:.3g} s")
                    dt_try = dt / 2
                    continue
                t += dt
                step += 1
                newton.append(norms)
                row = _row(step, t, dt, its, norms, cut_in_row, model)
                history.append(row)
                if fields and step % sc["output"]["field_every"] == 0:
                    t0 = time.perf_counter()
                    fields.write(t, step)
                    if model.contact is not None:
                        io.write_contact_profile(out, step, t, model.contact.report(model.system.z_full()), comm)
                    timers.add("output", time.perf_counter() - t0)
                log(_progress(row))
                if on_step:
                    on_step(model, t, row)
                if cut_in_row:
                    dt_try = min(2 * dt, dt_sched)   # regrow towards the schedule
                cut_in_row = 0
            t_prev_target = t_target
    except StepFailure as e:
        status, message = "failed", str(e)
        log(f"stopped: {e}")
    finally:
        history.close()
        if fields:
            fields.close()
    its = [len(n) - 1 for n in newton]
    rates = [convergence_rate(n) for n in newton]
    rates = [r for r in rates if np.isfinite(r)]
    summary.update({
        "status": status, "message": message, "steps": step, "final_time": t, "cutbacks": total_cut,
        "newton_iterations": {"total": int(sum(its)), "mean": float(np.mean(its)) if its else 0.0,
                              "max": int(max(its)) if its else 0},
        "newton_rate_median": float(np.median(rates)) if rates else None,
        "final": history.rows[-1] if history.rows else {},
        "wall_time_s": {"total": time.perf_counter() - t_wall} | timers.as_dict(),
    })
    if out:
        io.write_json(os.path.join(out, "summary.json"), summary, comm)
    log(f"{status}: {step} steps to t = {t:.6g} s, {sum(its)} Newton iterations, "
        f"{summary['wall_time_s']['total']:.2f} s wall")
    return RunResult(model, history.rows, summary, newton)


def _progress(row):
    extra = "  ".join(f"{k} {v:+.5g}" for k, v in row.items() if k.endswith(("_uy", "_uz", "_Ry", "_Rz")))
    return (f"step {row['step']:4d}  t {row['time']:.5g} s  dt {row['dt']:.3g}  newton {row['newton_iterations']}"
            f"  |R| {row['residual']:.2e}  {extra}")


def run_file(path, out, comm=MPI.COMM_WORLD):
    """Load, validate and run a scene file; errors in the scene are one line on stderr and exit code 2."""
    try:
        sc = scenes.load(path)
    except scenes.SceneError as e:
        if comm.rank == 0:
            print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        result = run(sc, out, comm)
    except scenes.SceneError as e:   # problems found once the mesh exists (group names, dimensions)
        if comm.rank == 0:
            print(f"error: {e}", file=sys.stderr)
        return 2
    return 0 if result.summary["status"] == "completed" else 1
