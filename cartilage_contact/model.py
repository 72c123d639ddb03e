"""From a validated scene to the discrete model: mesh, spaces, boundary conditions, forms, the SNES system.

Everything time dependent (prescribed displacements, loads, fluid pressures, the step size) is a
`fem.Constant` updated by `set_time`, so no form is recompiled during a run.
"""

from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem, la
from dolfinx import mesh as dmesh
from mpi4py import MPI

from cartilage_contact import checks, geometry, physics, scene as scenes
from cartilage_contact.solver import BlockSystem, Timers

MECHANICAL = ("bone", "fixed", "symmetry", "displacement", "traction", "pressure")


def build_mesh(sc, comm=MPI.COMM_WORLD):
    m = sc["mesh"]
    if m["generator"] == "layer":
        return geometry.layer(comm, width=m["width"], thickness=m["thickness"], nx=m["nx"], ny=m["ny"],
                              cell_type=m["cell_type"], grading=m["grading"], load_width=m.get("load_width"))
    if m["generator"] == "two_layers":
        return geometry.two_layers(comm, lower=tuple(m[f"lower_{k}"] for k in ("width", "thickness", "nx", "ny")),
                                   upper=tuple(m[f"upper_{k}"] for k in ("width", "thickness", "nx", "ny")),
                                   upper_x0=m["upper_x0"], gap=m["gap"], cell_type=m["cell_type"])
    if m["generator"] == "joint_2d":
        return geometry.joint_2d(comm, lower=tuple(m[f"lower_{k}"] for k in ("width", "thickness", "nx", "ny")),
                                 radius=m["radius"], thickness=m["upper_thickness"], half_span=m["half_span"],
                                 bone=m["bone_thickness"], upper_cells=(m["upper_nx"], m["upper_ny"], m["bone_ny"]),
                                 x_centre=m["x_centre"], gap=m["gap"], cell_type=m["cell_type"])
    if m["generator"] == "two_slabs":
        return geometry.two_slabs(comm, lower=(m["lower_size"], m["lower_cells"]), upper=(m["upper_size"], m["upper_cells"]),
                                  upper_origin=m["upper_origin"], gap=m["gap"], cell_type=m["cell_type"])
    if m["generator"] == "joint_3d":
        return geometry.joint_3d(comm, lower=(m["lower_size"], m["lower_cells"]), radius=m["radius"],
                                 thickness=m["upper_thickness"], half_span=m["half_span"], bone=m["bone_thickness"],
                                 upper_cells=m["upper_cells"], centre=m["centre"], gap=m["gap"],
                                 cell_type=m["cell_type"])
    if m["generator"] == "slab":
        lx, ly = m["size"]
        return geometry.slab(comm, size=(lx, ly, m["thickness"]), cells=tuple(m["cells"]),
                             cell_type=m["cell_type"])
    return geometry.from_file(m["file"], comm)


def boundary_axis(tm, name):
    """The coordinate axis a named boundary is normal to, or None if it is not axis-aligned (all ranks)."""
    msh = tm.mesh
    fdim = msh.topology.dim - 1
    facets = tm.facets(name)
    axes = set()
    if len(facets):
        msh.topology.create_connectivity(fdim, msh.topology.dim)
        x = msh.geometry.x[dmesh.entities_to_geometry(msh, fdim, facets)][..., :msh.geometry.dim]
        if msh.geometry.dim == 2:
            t = x[:, 1] - x[:, 0]
            n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        else:
            n = np.cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
        n /= np.linalg.norm(n, axis=1)[:, None]
        for row in np.abs(n):
            i = int(np.argmax(row))
            axes.add(i if row[i] > 1 - 1e-10 else -1)
    axes = set().union(*msh.comm.allgather(axes))
    return axes.pop() if len(axes) == 1 and -1 not in axes else None


@dataclass
class TimeValue:
    """A Constant that equals base * amplitude(t)."""
    constant: fem.Constant
    base: np.ndarray
    amplitude: object

    def update(self, t):
        self.constant.value = self.base * self.amplitude(t)


@dataclass
class Model:
    scene: dict
    tm: geometry.TaggedMesh
    spaces: physics.Spaces
    state: physics.BulkState
    bcs: list
    timed: list
    system: BlockSystem
    reaction_form: object
    tracked: dict = field(default_factory=dict)   # boundary name -> {"area", "u_forms", "dofs"}
    timers: Timers = field(default_factory=Timers)
    contact: object = None                         # a contact plug-in (cartilage_contact.contact)

    @property
    def comm(self):
        return self.tm.mesh.comm

    def set_time(self, t, dt):
        self.state.dt.value = dt
        # equal steps differ by round-off (t_{i+1} - t_i): key on 12 digits so they share one factorization
        self.system.matrix_key = float(f"{float(dt):.12g}")
        for tv in self.timed:
            tv.update(t)
        if self.contact is not None:
            self.contact.set_time(t)

    def min_det_F(self):
        """The smallest det F (dimensionless) over the quadrature points and vertices of all cells (all ranks);
        <= 0 means an inverted element. Large deformation only (small strain: None)."""
        if self.scene["formulation"]["kinematics"] == "small_strain":
            return None
        if getattr(self, "_det_expr", None) is None:
            import basix

            msh = self.tm.mesh
            cell = msh.basix_cell()
            gauss, _ = basix.make_quadrature(cell, 2)
            points = np.vstack([gauss, basix.geometry(cell)])
            self._det_expr = fem.Expression(ufl.det(physics.deformation_gradient(self.state.u)), points)
            n = msh.topology.index_map(msh.topology.dim).size_local
            self._det_cells = np.arange(n, dtype=np.int32)
        local = self._det_expr.eval(self.tm.mesh, self._det_cells)
        value = float(local.min()) if local.size else np.inf
        return self.comm.allreduce(value if np.isfinite(value) else -np.inf, op=MPI.MIN)

    def num_dofs(self):
        return {n: S.dofmap.index_map.size_global * S.dofmap.index_map_bs
                for n, S in (("u", self.spaces.V), ("W", self.spaces.W), ("p", self.spaces.Q))}


def _ds(tm, family="stable"):
    return physics.measures(tm.mesh, family, facet_tags=tm.facet_tags)[1]


def _zero_w_normal(tm, spaces, name, facets):
    """BC W.N = 0 on a boundary (H(div): the facet dofs; Lagrange W: the normal component, axis-aligned)."""
    fdim = tm.mesh.topology.dim - 1
    W = spaces.W
    if spaces.w_is_hdiv:
        # RT elements have a vector value shape: the zero is a Function, not a scalar
        return [fem.dirichletbc(fem.Function(W), fem.locate_dofs_topological(W, fdim, facets))]
    axis = boundary_axis(tm, name)
    if axis is None:
        raise scenes.SceneError(f"boundary {name!r}: W.N = 0 with elements = 'paper' (Lagrange W) needs an "
                                "axis-aligned boundary; use elements = 'stable' for curved or oblique ones")
    return [fem.dirichletbc(np.float64(0.0), fem.locate_dofs_topological(W.sub(axis), fdim, facets), W.sub(axis))]


def _zero_u_normal(tm, spaces, name, facets):
    axis = boundary_axis(tm, name)
    if axis is None:
        raise scenes.SceneError(f"boundary {name!r}: type = 'symmetry' needs a plane boundary normal to a "
                                "coordinate axis")
    fdim = tm.mesh.topology.dim - 1
    V = spaces.V
    return [fem.dirichletbc(np.float64(0.0), fem.locate_dofs_topological(V.sub(axis), fdim, facets), V.sub(axis))]


def _boundary_conditions(sc, tm, spaces, state):
    """Dirichlet BCs, load terms and fluid-pressure terms of the scene's [[boundary]] entries."""
    msh = tm.mesh
    gdim = msh.geometry.dim
    fdim = msh.topology.dim - 1
    ds = _ds(tm, spaces.family)
    V = spaces.V
    bc_u, bc_w, timed, loads, fluid = [], [], [], [], []
    for entry in sc.get("boundary", []):
        name, kind = entry["name"], entry["type"]
        if name not in tm.boundaries:
            raise scenes.SceneError(f"boundary name {name!r} is not a facet group of the mesh; "
                                    f"the mesh has {sorted(tm.boundaries)}")
        facets = tm.facets(name)
        amp = scenes.amplitude_function(entry)
        if kind in ("bone", "fixed"):
            dofs = fem.locate_dofs_topological(V, fdim, facets)
            bc_u.append(fem.dirichletbc(np.zeros(gdim), dofs, V))
        if kind == "bone" and not spaces.w_is_hdiv:   # Lagrange W: no flux at all at the bone (method.md)
            bc_w.append(fem.dirichletbc(np.zeros(gdim), fem.locate_dofs_topological(spaces.W, fdim, facets),
                                        spaces.W))
        elif kind in ("bone", "symmetry", "impermeable"):
            bc_w += _zero_w_normal(tm, spaces, name, facets)
        if kind == "symmetry":
            bc_u += _zero_u_normal(tm, spaces, name, facets)
        elif kind == "displacement":
            values = entry["value"]
            if len(values) != gdim:
                raise scenes.SceneError(f"boundary {name!r}: value has {len(values)} components; this mesh is "
                                        f"{gdim}D: give {gdim} (a number in mm or \"free\" each)")
            for i, v in enumerate(values):
                if v == "free":
                    continue
                c = fem.Constant(msh, 0.0)
                timed.append(TimeValue(c, np.float64(v), amp))
                dofs = fem.locate_dofs_topological(V.sub(i), fdim, facets)
                bc_u.append(fem.dirichletbc(c, dofs, V.sub(i)))
        elif kind == "traction":
            if len(entry["value"]) != gdim:
                raise scenes.SceneError(f"boundary {name!r}: traction value needs {gdim} components (MPa)")
            c = fem.Constant(msh, np.zeros(gdim))
            timed.append(TimeValue(c, np.asarray(entry["value"], dtype=np.float64), amp))
            loads.append((ds(tm.boundaries[name]), "traction", c))
        elif kind == "pressure":
            c = fem.Constant(msh, 0.0)
            timed.append(TimeValue(c, np.float64(entry["value"]), amp))
            loads.append((ds(tm.boundaries[name]), "pressure", c))
        elif kind == "fluid_pressure":
            c = fem.Constant(msh, 0.0)
            timed.append(TimeValue(c, np.float64(entry["value"]), amp))
            fluid.append((ds(tm.boundaries[name]), c))
    return {"u": bc_u, "W": bc_w}, timed, loads, fluid


def _bodies(sc, tm):
    dx = physics.measures(tm.mesh, sc["formulation"]["elements"], cell_tags=tm.cell_tags)[0]
    small = sc["formulation"]["kinematics"] == "small_strain"
    out = []
    for region, body in sc["bodies"].items():
        if region not in tm.regions:
            raise scenes.SceneError(f"bodies.{region}: no cell group {region!r} in the mesh; "
                                    f"the mesh has {sorted(tm.regions)}")
        solid, perm = body["solid"], body["permeability"]
        if not small and solid["model"] == "linear_elastic":
            raise scenes.SceneError(f"bodies.{region}.solid.model = 'linear_elastic' needs formulation.kinematics "
                                    "= 'small_strain'; for large deformation use 'saint_venant_kirchhoff' "
                                    "or 'neo_hookean'")
        if small and perm["model"] == "holmes_mow":
            raise scenes.SceneError(f"bodies.{region}.permeability.model = {perm['model']!r} is strain dependent "
                                    "and needs formulation.kinematics = 'large'")
        out.append((dx(tm.regions[region]), solid, perm))
    covered = sum(tm.mesh.comm.allreduce(len(tm.cells(r))) for r in sc["bodies"])
    total = tm.mesh.topology.index_map(tm.mesh.topology.dim).size_global
    if covered != total:
        raise scenes.SceneError(f"bodies cover {covered} of the mesh's {total} cells; give a [bodies.<region>] "
                                f"table for each of {sorted(tm.regions)}")
    return out


def _no_fluid_bcs(sc, tm, spaces):
    """W = 0 and p = 0 in the cells of elastic bodies (permeability model 'none')."""
    tdim = tm.mesh.topology.dim
    tm.mesh.topology.create_connectivity(tdim, tdim)
    out = {"W": [], "p": []}
    for region, body in sc["bodies"].items():
        if body["permeability"]["model"] != "none":
            continue
        cells = tm.cells(region)
        W, Q = spaces.W, spaces.Q
        zero_w = fem.Function(W)
        out["W"].append(fem.dirichletbc(zero_w, fem.locate_dofs_topological(W, tdim, cells)))
        out["p"].append(fem.dirichletbc(fem.Function(Q), fem.locate_dofs_topological(Q, tdim, cells)))
    return out


def surface_has_fluid(sc, tm, name):
    """Whether any cell along the facet group `name` belongs to a body with fluid (all ranks agree)."""
    tdim = tm.mesh.topology.dim
    tm.mesh.topology.create_connectivity(tdim - 1, tdim)
    f2c = tm.mesh.topology.connectivity(tdim - 1, tdim)
    fluid_tags = {tm.regions[r] for r, b in sc["bodies"].items() if b["permeability"]["model"] != "none"}
    cells = np.array([f2c.links(f)[0] for f in tm.facets(name)], dtype=np.int32)
    tags = tm.cell_tags.values[np.isin(tm.cell_tags.indices, cells)] if len(cells) else []
    return bool(tm.mesh.comm.allreduce(int(any(int(t) in fluid_tags for t in tags)), op=MPI.MAX))


def _tracking(sc, tm, spaces, state):
    ds = _ds(tm)
    fdim = tm.mesh.topology.dim - 1
    gdim = tm.mesh.geometry.dim
    V = spaces.V
    nowned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
    out = {}
    for name in sc["output"]["boundaries"]:
        if name not in tm.boundaries:
            raise scenes.SceneError(f"output.boundaries: {name!r} is not a facet group of the mesh; "
                                    f"the mesh has {sorted(tm.boundaries)}")
        m = ds(tm.boundaries[name])
        area = tm.mesh.comm.allreduce(fem.assemble_scalar(fem.form(1.0 * m)), op=MPI.SUM)
        dofs = []
        for i in range(gdim):
            d = fem.locate_dofs_topological(V.sub(i), fdim, tm.facets(name))
            dofs.append(d[d < nowned])
        out[name] = {"area": area, "u_forms": [fem.form(state.u[i] * m) for i in range(gdim)], "dofs": dofs}
    return out


def build_model(sc, comm=MPI.COMM_WORLD, timers=None):
    """The discrete model of a validated scene dict (see cartilage_contact.scene)."""
    timers = timers or Timers()
    tm = build_mesh(sc, comm)
    checks.initial_overlap(sc, tm)       # a displacement-controlled obstacle must not start inside the body
    spaces = physics.make_spaces(tm.mesh, sc["formulation"]["elements"])
    state = physics.make_state(spaces, tm.mesh)
    small = sc["formulation"]["kinematics"] == "small_strain"
    bodies = _bodies(sc, tm)
    bc_fields, timed, loads, fluid = _boundary_conditions(sc, tm, spaces, state)
    no_fluid = _no_fluid_bcs(sc, tm, spaces)
    bc_fields["W"] += no_fluid["W"]
    bcs = bc_fields["u"] + bc_fields["W"] + no_fluid["p"]
    residuals, r_int = physics.bulk_residuals(state, bodies, small, loads, fluid)
    unknowns = [state.u, state.W, state.p]
    jac = physics.jacobian_blocks(residuals, unknowns)
    zero = fem.Constant(tm.mesh, 0.0)
    if no_fluid["p"] and jac[2][2] is None:     # p = 0 rows of elastic bodies need a (zero) diagonal block
        Q = spaces.Q
        jac[2][2] = zero * ufl.TrialFunction(Q) * ufl.TestFunction(Q) * ufl.dx
    some_fluid = any(b["permeability"]["model"] != "none" for b in sc["bodies"].values())
    if no_fluid["W"] and some_fluid and jac[1][1] is not None:   # (without fluid the W form spans every cell)
        # the Darcy block lives on the fluid regions only: without this zero term over every cell, the unit
        # diagonal of the W = 0 rows of elastic bodies falls outside the matrix pattern, and inserting it
        # costs PETSc a copy of the whole matrix per row (137 s for a 200k-dof 3D joint)
        dx = physics.measures(tm.mesh, sc["formulation"]["elements"], cell_tags=tm.cell_tags)[0]
        jac[1][1] = jac[1][1] + zero * ufl.inner(ufl.TrialFunction(spaces.W), ufl.TestFunction(spaces.W)) * dx
    contact = _contact(sc, tm, spaces, state, bc_fields) if sc.get("contact") else None
    system = BlockSystem(residuals, jac, unknowns, bcs, linear=small, options=sc["solver"], timers=timers,
                         constraint=contact)
    import time

    t0 = time.perf_counter()
    reaction_form = fem.form(r_int)
    tracked = _tracking(sc, tm, spaces, state)
    timers.add("jit", time.perf_counter() - t0)
    return Model(sc, tm, spaces, state, bcs, timed, system, reaction_form, tracked, timers, contact)


def _contact(sc, tm, spaces, state, bc_fields):
    """The contact plug-in of the scene's [[contact]] entry: a rigid obstacle or a deformable pair."""
    if len(sc["contact"]) > 1:
        raise scenes.SceneError("contact: one [[contact]] pair per scene for now; remove the others")
    entry = sc["contact"][0]
    for key in ("slave", "master"):
        if key in entry and entry[key] not in tm.boundaries:
            raise scenes.SceneError(f"contact[0].{key} = {entry[key]!r} is not a facet group of the mesh; the mesh "
                                    f"has {sorted(tm.boundaries)}")
    if "master" in entry:
        return _contact_pair(sc, entry, tm, spaces, state, bc_fields)
    return _rigid_contact(sc, entry, tm, spaces, state, bc_fields)


def _contact_pair(sc, entry, tm, spaces, state, bc_fields):
    from cartilage_contact import contact as ct
    from cartilage_contact import contact_pair as cp

    slave = cp.global_surface(tm, spaces.V, entry["slave"])
    master = cp.global_surface(tm, spaces.V, entry["master"])
    h = float(np.mean(slave.L0))
    E = max(b["solid"]["E"] for b in sc["bodies"].values())
    fluid = surface_has_fluid(sc, tm, entry["slave"]) or surface_has_fluid(sc, tm, entry["master"])
    return cp.ContactPair(slave, master, entry["method"], entry.get("complementarity_scale") or E / h,
                          state.u, state.W, state.dt, ct.bc_keep_mask(bc_fields["u"], spaces.V),
                          ct.bc_keep_mask(bc_fields["W"], spaces.W),
                          entry.get("search_radius") or 2.0 * max(float(np.max(slave.L0)), float(np.max(master.L0))),
                          fluid=fluid)


def _rigid_contact(sc, entry, tm, spaces, state, bc_fields):
    """A rigid obstacle against the slave surface."""
    from cartilage_contact import contact as ct

    name = entry["slave"]
    gdim = tm.mesh.geometry.dim
    comm = tm.mesh.comm
    surface = ct.slave_surface(tm, spaces.V, name)
    obstacle = ct.make_obstacle(entry["obstacle"], gdim)
    motion = ct.Motion(entry["control"], np.asarray(entry["value"], dtype=float), scenes.amplitude_function(entry))
    # complementarity scale: E / h of the stiffest body and the mean slave facet length
    k = len(surface.facets)
    lengths = np.linalg.norm(surface.X[surface.facets[:, 1]] - surface.X[surface.facets[:, 0]], axis=1) if k else []
    h = comm.allreduce(float(np.sum(lengths))) / max(comm.allreduce(k), 1)
    E = max(b["solid"]["E"] for b in sc["bodies"].values())
    c_n = entry.get("complementarity_scale") or E / h
    # force control starts from first touch: move the obstacle along the force until it meets the surface
    X_all = np.concatenate(comm.allgather(surface.X[:surface.n_owned]))
    d0 = np.zeros(gdim)
    force = np.array([c == "force" for c in entry["control"]])
    if force.any():
        direction = np.where(force, motion.value, 0.0)
        if np.linalg.norm(direction) > 0:
            d0 = ct.first_touch(obstacle, X_all, d0, direction)
    return ct.RigidContact(surface, obstacle, motion, c_n, state.u, state.W, state.dt, gdim,
                           u_bc_mask=ct.bc_keep_mask(bc_fields["u"], spaces.V),
                           w_bc_mask=ct.bc_keep_mask(bc_fields["W"], spaces.W), d0=d0,
                           fluid=surface_has_fluid(sc, tm, name))


def boundary_values(model):
    """{name: {"u": mean displacement (mm), "reaction": force on the body from its support/load (N, or N/mm
    in plane strain)}} for the tracked boundaries."""
    if not model.tracked:
        return {}
    comm = model.comm
    f = fem.assemble_vector(model.reaction_form)
    f.scatter_reverse(la.InsertMode.add)
    out = {}
    for name, tr in model.tracked.items():
        u = [comm.allreduce(fem.assemble_scalar(form), op=MPI.SUM) / tr["area"] for form in tr["u_forms"]]
        r = [comm.allreduce(float(f.array[d].sum()), op=MPI.SUM) for d in tr["dofs"]]
        out[name] = {"u": u, "reaction": r}
    return out
