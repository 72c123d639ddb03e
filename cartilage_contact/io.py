"""Run outputs: history.csv (a row per step, flushed as written), summary.json (rewritten atomically),
fields for ParaView (VTX/ADIOS2). Rank 0 writes the CSV and JSON; fields go through the parallel writer.
Nothing already written is ever lost when a run stops early.
"""

import csv
import json
import os

import basix.ufl
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.io import VTXWriter


def write_json(path, data, comm):
    """Atomic JSON write on rank 0 (a reader never sees half a file)."""
    if comm.rank != 0:
        return
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, default=_json_default)
    os.replace(tmp, path)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


class History:
    """history.csv: one row per converged step; the header is fixed by the first row."""

    def __init__(self, path, comm):
        self.comm = comm
        self.path = path
        self.rows = []
        self._file = None
        self._writer = None

    def append(self, row):
        self.rows.append(row)
        if self.comm.rank != 0 or self.path is None:
            return
        if self._writer is None:
            self._file = open(self.path, "w", newline="")
            self._writer = csv.DictWriter(self._file, fieldnames=list(row))
            self._writer.writeheader()
        self._writer.writerow({k: (f"{v:.12g}" if isinstance(v, float) else v) for k, v in row.items()})
        self._file.flush()

    def close(self):
        if self._file:
            self._file.close()


class Fields:
    """displacement.bp (u) and fluid.bp (spatial relative flux w = F W / J in mm/s, pore pressure p in MPa)
    for ParaView, and fields/step_*.npz snapshots for `cartilage-contact plot`."""

    def __init__(self, folder, state, small_strain):
        self.folder, self.state, self.small_strain = folder, state, small_strain
        msh = state.u.function_space.mesh
        cell = msh.topology.cell_name()
        gdim = msh.geometry.dim
        Wd = fem.functionspace(msh, basix.ufl.element("DG", cell, 1, shape=(gdim,)))
        Pd = fem.functionspace(msh, basix.ufl.element("DG", cell, 1))
        self.w = fem.Function(Wd, name="w")
        self.p = fem.Function(Pd, name="p")
        u, W = state.u, state.W
        if small_strain:
            w_expr = W
        else:
            F = ufl.Identity(gdim) + ufl.grad(u)
            w_expr = F * W / ufl.det(F)
        self.w_expr = fem.Expression(w_expr, Wd.element.interpolation_points())
        self.p_expr = fem.Expression(state.p, Pd.element.interpolation_points())
        self.u = state.u
        self.writers = [VTXWriter(msh.comm, os.path.join(folder, "displacement.bp"), [state.u], engine="BP4"),
                        VTXWriter(msh.comm, os.path.join(folder, "fluid.bp"), [self.w, self.p], engine="BP4")]

    def write(self, t, step):
        self.w.interpolate(self.w_expr)
        self.p.interpolate(self.p_expr)
        for w in self.writers:
            w.write(t)
        write_snapshot(self.folder, step, t, self.state, self.small_strain, self.u.function_space.mesh.comm)

    def close(self):
        for w in self.writers:
            w.close()


def gather_snapshot(state, small_strain):
    """The fields of all ranks on rank 0, on the degree-1 nodes: a dict of numpy arrays (None elsewhere).

    x (nodes, 3) reference coordinates in mm, cells (cells, nodes per cell) node indices (DOLFINx order),
    u (nodes, gdim) displacement in mm, p (cells,) pore pressure in MPa, w (cells, gdim) spatial relative
    fluid flux at cell midpoints in mm/s.
    """
    msh = state.u.function_space.mesh
    comm = msh.comm
    gdim = msh.geometry.dim
    tdim = msh.topology.dim
    cell = msh.topology.cell_name()
    V1 = fem.functionspace(msh, basix.ufl.element("Lagrange", cell, 1, shape=(gdim,)))
    W0 = fem.functionspace(msh, basix.ufl.element("DG", cell, 0, shape=(gdim,)))
    u1 = fem.Function(V1)
    u1.interpolate(state.u)
    w0 = fem.Function(W0)
    u, W = state.u, state.W
    F = ufl.Identity(gdim) + ufl.grad(u)
    w0.interpolate(fem.Expression(W if small_strain else F * W / ufl.det(F), W0.element.interpolation_points()))
    imap = V1.dofmap.index_map
    n_owned_nodes = imap.size_local
    n_owned_cells = msh.topology.index_map(tdim).size_local
    node_global = imap.local_to_global(np.arange(n_owned_nodes, dtype=np.int32))
    cells_global = imap.local_to_global(V1.dofmap.list[:n_owned_cells].ravel()).reshape(n_owned_cells, -1)
    x = V1.tabulate_dof_coordinates()[:n_owned_nodes]
    Q = state.p.function_space
    p_cells = state.p.x.array[Q.dofmap.list[:n_owned_cells, 0]]
    w_cells = w0.x.array.reshape(-1, gdim)[W0.dofmap.list[:n_owned_cells, 0]]
    parts = comm.gather((node_global, x, u1.x.array.reshape(-1, gdim)[:n_owned_nodes], cells_global, p_cells,
                         w_cells), root=0)
    if comm.rank != 0:
        return None
    n_nodes = imap.size_global
    X = np.zeros((n_nodes, 3))
    U = np.zeros((n_nodes, gdim))
    for g, xg, ug, *_ in parts:
        X[g], U[g] = xg, ug
    return {"x": X, "u": U, "cells": np.concatenate([q[3] for q in parts]), "cell_type": cell,
            "p": np.concatenate([q[4] for q in parts]), "w": np.concatenate([q[5] for q in parts])}


def write_snapshot(folder, step, t, state, small_strain, comm):
    """fields/step_NNNNNN.npz for the pyvista post-processing (rank 0 writes)."""
    snap = gather_snapshot(state, small_strain)
    if comm.rank == 0:
        os.makedirs(os.path.join(folder, "fields"), exist_ok=True)
        path = os.path.join(folder, "fields", f"step_{step:06d}.npz")
        np.savez_compressed(path + ".tmp.npz", t=t, step=step, **snap)
        os.replace(path + ".tmp.npz", path)


def write_contact_profile(folder, step, t, report, comm):
    """contact/step_NNNNNN.csv: one row per slave node, sorted by reference x (rank 0 writes)."""
    if comm.rank != 0:
        return
    from cartilage_contact.contact import profile_columns

    os.makedirs(os.path.join(folder, "contact"), exist_ok=True)
    prof = report["profile"]
    gdim = (prof.shape[1] - 5) // 2
    path = os.path.join(folder, "contact", f"step_{step:06d}.csv")
    header = f"# t = {t:.12g} s\n" + ",".join(profile_columns(gdim))
    np.savetxt(path + ".tmp", prof, delimiter=",", header=header, comments="", fmt="%.12g")
    os.replace(path + ".tmp", path)


def read_contact_profile(path):
    """(t, {column: array}) of a contact/step_NNNNNN.csv written by write_contact_profile."""
    with open(path) as f:
        t = float(f.readline().split("=")[1].split()[0])
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=2, ndmin=2)
    return t, {n: data[:, i] for i, n in enumerate(names)}
