"""Time stepping of a scene: backward Euler on the scene's schedule, with cut-back of failed steps.

A step whose Newton fails is retried with half the step (up to solver.max_cutbacks halvings in a row, and
never below the scheduled step halved max_cutbacks times); after a successful short step the step doubles
again until it is back on the schedule. A converged step with inverted elements (det F <= 0 somewhere, large
deformation) counts as failed. After the allowed cut-backs
the run stops with a message; every step already converged stays written.

Checkpoint and resume (`cartilage-contact run SCENE --out DIR`, then `cartilage-contact run --resume DIR`):
after every converged step the run keeps that step in DIR/checkpoint.npz (serial) or DIR/checkpoint.rank{r}.npz
(one file per MPI rank, the previous one kept as .prev.npz so that a kill between two ranks' writes still
leaves a step common to all ranks), written atomically (temporary file + os.replace). It holds the step, the
time (s), the position on the schedule (index of the current target in scene.time_points and the step size
being tried, s), the arrays of the unknowns (u, W, p, u_n; each rank its own part, ghosts included), the
contact unknowns z and the contact state (active set, projection history) when there is contact, the Newton
residual history, the cut-back count and the wall time so far. DIR/scene.json holds the validated scene. A
resumed run reloads both, truncates history.csv after the checkpoint's step, removes field snapshots and
contact profiles written after it, keeps the earlier ParaView files as displacement.part{k}.bp /
fluid.part{k}.bp, and continues exactly as the uninterrupted run would have (same steps, same numbers to
round-off). A checkpoint is only valid for the same number of MPI ranks (same mesh partition).
"""

import csv
import glob
import json
import os
import time
from dataclasses import dataclass, field

import numpy as np
from mpi4py import MPI

from cartilage_contact import io, progress, scene as scenes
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


def run(sc, out=None, comm=MPI.COMM_WORLD, on_step=None, log=None, checkpoint=False, resume=False):
    """Run a validated scene; writes into `out` (a folder) if given. Returns a RunResult.

    on_step(model, t, row) is called after every converged step (e.g. by tests to sample fields).
    log: a callable for message lines; by default a progress.Display (a live line on a terminal). With
    checkpoint (needs out) the last converged step is kept in out (see the module docstring); with resume the
    run continues from the checkpoint in out.
    """
    t_wall = time.perf_counter()
    log = log if log is not None else progress.Display(enabled=comm.rank == 0)
    if out is not None and comm.rank == 0:
        os.makedirs(out, exist_ok=True)
    comm.barrier()
    timers = Timers()
    model = build_model(sc, comm, timers)
    dofs = model.num_dofs()
    log(f"{sc.get('title', 'scene')}: {sum(dofs.values())} dofs {dofs}, elements {sc['formulation']['elements']}, "
        f"kinematics {sc['formulation']['kinematics']}")
    ck = _read_checkpoint(out, comm, model) if resume else None
    if ck is not None:
        _prepare_resumed_folder(out, ck["step"], sc, comm)
        history = _reopened_history(out, ck["step"], comm)
    else:
        history = io.History(os.path.join(out, "history.csv") if out else None, comm)
    fields = None
    if out is not None and sc["output"]["fields"]:
        fields = io.Fields(out, model.state, sc["formulation"]["kinematics"] == "small_strain")
    summary = {"scene": {k: v for k, v in sc.items() if not k.startswith("_")}, "dofs": dofs,
               "status": "running", "mpi_ranks": comm.size}
    if ck is not None:
        summary["resumed_from"] = {"step": ck["step"], "time": ck["time"]}
    if out:
        io.write_json(os.path.join(out, "summary.json"), summary, comm)
        if checkpoint and ck is None:
            _start_checkpoints(out, sc, comm)

    times = scenes.time_points(sc["time"])
    max_cut = sc["solver"]["max_cutbacks"]
    t, step, newton, total_cut = 0.0, 0, [], 0
    model.set_time(0.0, times[0])
    start, dt_resumed = 0, None
    if ck is None:
        history.append(_row(0, 0.0, 0.0, 0, [], 0, model))
        if fields:
            fields.write(0.0, 0)
    else:
        t, step, newton, total_cut = ck["time"], ck["step"], ck["newton"], ck["cutbacks"]
        start, dt_resumed = ck["index"], ck["dt_try"]
        _restore_state(model, ck, timers)
        log(f"resumed from step {step} at t = {t:.6g} s")
    status, message = "completed", ""
    try:
        for i in range(start, len(times)):
            t_target = times[i]
            dt_sched = t_target - (times[i - 1] if i else 0.0)
            dt_try, cut_in_row = dt_sched, 0
            if i == start and dt_resumed is not None:
                dt_try = dt_resumed          # a resumed run continues a cut-back step size
            while t < t_target - 1e-12 * max(1.0, abs(t_target)):
                dt = min(dt_try, t_target - t)
                saved = model.system.save()
                model.state.u_n.x.array[:] = saved[0]
                model.set_time(t + dt, dt)
                ok, its, norms, reason = model.system.solve()
                det_min = model.min_det_F() if ok else None
                if det_min is not None and not det_min > 0:
                    # Newton found a state with inverted elements (e.g. the far branch of a material past its
                    # limit point): not a solution of the physical problem
                    ok, reason = False, f"inverted elements, min det F = {det_min:.3g}"
                if not ok:
                    model.system.restore(saved)
                    cut_in_row += 1
                    total_cut += 1
                    # stop after max_cut halvings in a row, and also when the step would fall below the
                    # scheduled one halved max_cut times: steps that converge short of a target that keeps
                    # failing would otherwise creep towards it for ever (each success resets cut_in_row)
                    if cut_in_row > max_cut or dt / 2 < dt_sched / 2 ** max_cut * (1 - 1e-9):
                        raise StepFailure(
                            f"Newton failed at t = {t + dt:.6g} s after {cut_in_row} cut-backs in a row, the step "
                            f"down to {dt:.3g} s (the scheduled {dt_sched:.3g} s halved up to {max_cut} times; "
                            f"{_why(reason)}, residuals {['%.2e' % r for r in norms]}); {_causes(norms)}")
                    log(f"  step to t = {t + dt:.6g} s failed ({_why(reason)}); cutting dt to {dt / 2:.3g} s")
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
                _progress(log, row, times)
                if on_step:
                    on_step(model, t, row)
                if cut_in_row:
                    dt_try = min(2 * dt, dt_sched)   # regrow towards the schedule
                cut_in_row = 0
                if checkpoint and out:
                    on_target = not t < t_target - 1e-12 * max(1.0, abs(t_target))
                    _write_checkpoint(out, model, comm, {
                        "step": step, "time": t, "index": i + 1 if on_target else i,
                        "dt_try": None if on_target else dt_try, "cutbacks": total_cut, "newton": newton,
                        "wall": time.perf_counter() - t_wall + (ck["wall"] if ck else 0.0),
                        "timers": timers.as_dict()})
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
        "wall_time_s": {"total": time.perf_counter() - t_wall + (ck["wall"] if ck else 0.0)} | timers.as_dict(),
    })
    if out:
        io.write_json(os.path.join(out, "summary.json"), summary, comm)
    log(f"{status}: {step} steps to t = {t:.6g} s, {sum(its)} Newton iterations, "
        f"{summary['wall_time_s']['total']:.2f} s wall")
    return RunResult(model, history.rows, summary, newton)


def _why(reason):
    """Why a step failed: an SNES converged reason (a negative int) or a sentence."""
    return reason if isinstance(reason, str) else f"SNES reason {reason}"


def _causes(norms):
    """The likely causes of a failed step, from its Newton residual norms."""
    tail = [r for r in norms[1:] if np.isfinite(r)][-5:]
    if len(tail) == 5 and max(tail) <= min(tail) * (1 + 1e-3):
        return (f"the residual stalls at {tail[-1]:.3g} for the last iterations: a discrete switch flips from one "
                "Newton iteration to the next (e.g. a contact node or master node on and off the other surface, "
                "at a vertex or an end of it)")
    return ("likely causes: a load step too large for the material (e.g. beyond the St Venant-Kirchhoff limit "
            "point), inverted elements, or a mesh too coarse for the deformation")


def _progress(log, row, times):
    """Report a converged step: log.step(row, times) on a progress.Display (a live line on a terminal, plain
    lines otherwise), else one plain line through log."""
    step = getattr(log, "step", None)
    if callable(step):
        step(row, times)
    else:
        log(progress.plain_line(row))


# ------------------------------------------------------------------------------------- checkpoint / resume

CONTACT_STATE = ("active", "previous_facet", "previous_master_facet")   # array attributes of contact plug-ins


def _checkpoint_path(out, comm, prev=False):
    """DIR/checkpoint.npz (serial) or DIR/checkpoint.rank{r}.npz (and its .prev.npz) under MPI."""
    if comm.size == 1:
        return os.path.join(out, "checkpoint.npz")
    return os.path.join(out, f"checkpoint.rank{comm.rank}" + (".prev" if prev else "") + ".npz")


def _start_checkpoints(out, sc, comm):
    """A fresh run: remove checkpoints of an earlier run in the folder, write the scene (scene.json)."""
    if comm.rank == 0:
        for path in glob.glob(os.path.join(out, "checkpoint*.npz*")):
            os.remove(path)
    io.write_json(os.path.join(out, "scene.json"), {k: v for k, v in sc.items() if not k.startswith("_")}, comm)


def _write_checkpoint(out, model, comm, meta):
    """Keep the current (converged) step: this rank's unknowns, contact state and meta (a JSON dict)."""
    t0 = time.perf_counter()
    system = model.system
    arrays = {name: f.x.array for name, f in zip(("u", "W", "p"), system.unknowns)}
    arrays["u_n"] = model.state.u_n.x.array
    if model.contact is not None:
        arrays["z"] = system.z
        for name in CONTACT_STATE:
            if isinstance(getattr(model.contact, name, None), np.ndarray):
                arrays[f"contact_{name}"] = getattr(model.contact, name)
    meta = dict(meta, ranks=comm.size, rank=comm.rank)
    path = _checkpoint_path(out, comm)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        np.savez(f, meta=np.array(json.dumps(meta, default=io._json_default)), **arrays)
    if comm.size > 1:
        comm.barrier()                 # every rank has its new file before any replaces its old one
        if os.path.exists(path):
            os.replace(path, _checkpoint_path(out, comm, prev=True))
    os.replace(tmp, path)
    model.timers.add("output", time.perf_counter() - t0)


def _checkpoint_step(path):
    """The step of a checkpoint file, or None if it is missing or unreadable."""
    try:
        with np.load(path) as f:
            return int(json.loads(str(f["meta"]))["step"])
    except (OSError, ValueError, KeyError):
        return None


def find_checkpoint(out, comm):
    """(path of this rank's checkpoint, its step): the latest step every rank has. Raises SceneError (one line)
    when the folder has none or it was written by another number of MPI ranks."""
    serial = os.path.join(out, "checkpoint.npz")
    ranks = {int(os.path.basename(p).split(".")[1][4:]) for p in glob.glob(os.path.join(out, "checkpoint.rank*.npz"))}
    again = f"start the run again: cartilage-contact run SCENE --out {out}"
    if comm.size == 1 and not os.path.exists(serial) and ranks:
        raise scenes.SceneError(f"{out}: the checkpoint was written by {len(ranks)} MPI ranks (checkpoint.rank*.npz); "
                                f"resume with the same number: mpirun -n {len(ranks)} cartilage-contact run --resume {out}")
    if comm.size > 1 and not ranks and os.path.exists(serial):
        raise scenes.SceneError(f"{out}: the checkpoint was written by a serial run (checkpoint.npz); resume it "
                                f"without mpirun (cartilage-contact run --resume {out}), not with {comm.size} ranks")
    if comm.size > 1 and ranks and ranks != set(range(comm.size)):
        raise scenes.SceneError(f"{out}: the checkpoint was written by {len(ranks)} MPI ranks, this run has "
                                f"{comm.size}; resume with mpirun -n {len(ranks)} cartilage-contact run --resume {out}")
    candidates = [_checkpoint_path(out, comm)] + ([_checkpoint_path(out, comm, prev=True)] if comm.size > 1 else [])
    steps = {_checkpoint_step(p): p for p in candidates}
    steps.pop(None, None)
    common = set.intersection(*[set(s) for s in comm.allgather(set(steps))])
    if not common:
        raise scenes.SceneError(f"{out}: no usable checkpoint ({os.path.basename(candidates[0])}); {again}")
    step = max(common)
    return steps[step], step


def _read_checkpoint(out, comm, model):
    """The checkpoint of this rank: meta fields and arrays, checked against the model's arrays."""
    path, step = find_checkpoint(out, comm)
    with np.load(path) as f:
        ck = json.loads(str(f["meta"]))
        ck.update({k: f[k].copy() for k in f.files if k != "meta"})
    mine = {name: len(fn.x.array) for name, fn in zip(("u", "W", "p"), model.system.unknowns)}
    if model.contact is not None:
        mine["z"] = len(model.system.z)
    theirs = {k: len(ck[k]) if k in ck else None for k in mine}
    if comm.allreduce(int(mine != theirs)):
        raise scenes.SceneError(f"{path}: the checkpoint does not fit the model built from scene.json (array "
                                f"sizes {theirs} here {mine}: another mesh, partition or code version); start the "
                                f"run again: cartilage-contact run SCENE --out {out}")
    return ck


def _restore_state(model, ck, timers):
    """Put the checkpoint's unknowns, contact state and timers into a freshly built model."""
    arrays = [ck["u"], ck["W"], ck["p"]] + ([ck["z"]] if model.contact is not None else [])
    model.system.restore(arrays)
    model.state.u_n.x.array[:] = ck["u_n"]
    for name in CONTACT_STATE:
        if f"contact_{name}" in ck:
            setattr(model.contact, name, ck[f"contact_{name}"].copy())
    for phase, seconds in ck.get("timers", {}).items():
        if phase != "counts":
            setattr(timers, phase, getattr(timers, phase) + seconds)
    for phase, n in ck.get("timers", {}).get("counts", {}).items():
        timers.counts[phase] = timers.counts.get(phase, 0) + n


def _prepare_resumed_folder(out, step, sc, comm):
    """Remove the snapshots and contact profiles written after the checkpoint's step; keep the ParaView files
    so far as displacement.part{k}.bp / fluid.part{k}.bp (VTX files cannot be appended to)."""
    if comm.rank == 0:
        for pattern in ("fields/step_*.npz", "contact/step_*.csv"):
            for path in glob.glob(os.path.join(out, pattern)):
                if int(os.path.basename(path)[5:11]) > step:
                    os.remove(path)
        for path in glob.glob(os.path.join(out, "checkpoint*.tmp")):
            os.remove(path)
        if sc["output"]["fields"]:
            k = 1
            while any(os.path.exists(os.path.join(out, f"{n}.part{k}.bp")) for n in ("displacement", "fluid")):
                k += 1
            for name in ("displacement", "fluid"):
                if os.path.exists(os.path.join(out, f"{name}.bp")):
                    os.replace(os.path.join(out, f"{name}.bp"), os.path.join(out, f"{name}.part{k}.bp"))
    comm.barrier()


def _number(text):
    """A history.csv value: int, float or the text itself."""
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _reopened_history(out, step, comm):
    """history.csv cut after `step` (rewritten atomically; a partial last line is dropped) and open for
    appending; its rows (numbers) on every rank."""
    path = os.path.join(out, "history.csv")
    rows, header = None, None
    if comm.rank == 0:
        with open(path, newline="") as f:
            text = f.read()
        lines = text.splitlines(keepends=True)
        if lines and not lines[-1].endswith("\n"):
            lines = lines[:-1]
        reader = csv.DictReader(lines)
        header = reader.fieldnames
        rows = [r for r in reader if None not in r.values() and int(r["step"]) <= step]
        with open(path + ".tmp", "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=header)
            writer.writeheader()
            writer.writerows(rows)
        os.replace(path + ".tmp", path)
        rows = [{k: _number(v) for k, v in r.items()} for r in rows]
    rows = comm.bcast(rows, root=0)
    history = io.History(path, comm)
    history.rows = rows
    if comm.rank == 0:     # continue the file (io.History opens it afresh on its first row otherwise)
        history._file = open(path, "a", newline="")
        history._writer = csv.DictWriter(history._file, fieldnames=header)
    return history


def _resume_scene(out):
    """The validated scene of the run folder `out` (its scene.json) and whether the run already completed."""
    path = os.path.join(out, "scene.json")
    if not os.path.isfile(path):
        raise scenes.SceneError(f"{out}: no scene.json (the scene, written when a run starts): not a folder of "
                                f"`cartilage-contact run`; start the run with cartilage-contact run SCENE --out {out}")
    with open(path) as f:
        sc = scenes.validate(json.load(f), path)
    mesh_file = sc["mesh"].get("file")
    if mesh_file and not os.path.isfile(mesh_file):
        raise scenes.SceneError(f"{path}: mesh.file = {mesh_file!r}: no such file; put the mesh back there")
    done = False
    try:
        with open(os.path.join(out, "summary.json")) as f:
            done = json.load(f).get("status") == "completed"
    except (OSError, ValueError):
        pass
    return sc, done


def run_file(path, out, comm=MPI.COMM_WORLD, resume=False):
    """Run a scene file into the folder `out` with checkpoints, or (resume) continue the run in `out` from its
    checkpoint. Returns the exit code: 0 completed, 1 the run stopped (a step failed), 2 a problem in the scene
    or the folder, reported as one line on stderr before anything heavy runs (under MPI all ranks stop
    together, see checks.fail_together)."""
    from cartilage_contact import checks

    err_comm = comm.Dup() if comm.size > 1 else comm
    try:
        if resume:
            sc, done = _resume_scene(out)
            if done:
                if comm.rank == 0:
                    print(f"{out}: the run is already completed (summary.json); nothing to resume")
                return 0
            find_checkpoint(out, comm)
        else:
            sc = scenes.load(path)
            checks.output_folder(out, comm)
            checks.scene_before_mesh(sc, comm)
        result = run(sc, out, comm, checkpoint=True, resume=resume)
    except scenes.SceneError as e:   # also problems found once the mesh exists (group names, dimensions)
        return checks.fail_together(e, comm, err_comm)
    return 0 if result.summary["status"] == "completed" else 1
