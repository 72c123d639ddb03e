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
    """displacement.bp (u) and fluid.bp (spatial relative flux w = F W / J in mm/s, pore pressure p in MPa)."""

    def __init__(self, folder, state, small_strain):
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

    def write(self, t):
        self.w.interpolate(self.w_expr)
        self.p.interpolate(self.p_expr)
        for w in self.writers:
            w.write(t)

    def close(self):
        for w in self.writers:
            w.close()
