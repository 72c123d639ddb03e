"""Contact between two deformable biphasic bodies: the proposed method of Chen, Chen & Hisada (2005) and the
conventional one-pass node-to-segment (NTS) scheme (method.md sections 3-6), 2D plane strain, Q1 surfaces.

Unknowns at the slave nodes j: lambda_j (contact traction, MPa) and pi_j (contact fluid pressure, MPa).

Proposed (method = "proposed"): the contact virtual work is integrated over both surfaces, each with its own
current outward normal:
    R_u(slave k)  += int_gs lambda_h N_k n_s da,       lambda_h = sum_j N_j lambda_j on slave facets
    R_u(master k) += int_gm lambda^m_h N_k n_m da,     lambda^m_i = sum_j N_j(eta_i) lambda_j
where eta_i is the projection of master node i onto the slave surface (zero outside it); likewise the fluid
pressure on both surfaces, in the nominal flux W: R_w += dt int pi_h N_k N dA. A uniform lambda gives a
uniform traction on both surfaces whatever the meshes: the contact patch test passes.
NTS (method = "nts"): concentrated forces at the slave nodes, R_u -= lambda_j A_j dg_j/dX and
R_w += dt pi_j A_j [N_s,j at the slave node; N^m(xi_j) N_m at the master facet].

Constraints at slave nodes (both methods), semi-smooth on the gap g_j = (x_j - x_m(xi_j)) . n_m:
    active:   A_j g_j = 0,                   dt A_j (q_s,j + q_m(xi_j)) = 0
    inactive: A_j lambda_j / c_n = 0,        dt A_j pi_j = 0 (free draining)
q = W . N / s is the outward normal fluid flux per current area (s = da/dA of the surface at the point): the
fluid leaving one body enters the other. A_j: reference tributary length of the slave node.

Parallel: the two surfaces are small and gathered on every rank (coordinates, W, multipliers); each rank adds
the terms of the facets of its owned cells and the constraint rows of its owned slave nodes, with global
indices, and PETSc sums them.
"""

from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from petsc4py import PETSc

from cartilage_contact import contact_geometry as cg

ROT = np.array([[0.0, 1.0], [-1.0, 0.0]])            # n da = (w/2) ROT (x_b - x_a) for a 2-node segment
MASS = np.array([[1.0 / 3.0, 1.0 / 6.0], [1.0 / 6.0, 1.0 / 3.0]])   # int N_k N_l dxi / 2 on [-1, 1]


# ------------------------------------------------------------------------------------- global surfaces

@dataclass
class GlobalSurface:
    """A boundary facet group of a Q1 mesh, gathered on every rank.

    X (n, 2) reference node coordinates (mm); facets (nf, 2) node indices, oriented so that their normal
    (contact_geometry convention) points out of the body; mine (nf,) bool: facets of this rank's owned cells;
    owner_here (n,) bool: nodes this rank owns; local (n,) the node's local block dof on this rank (-1: absent);
    u_dof/w_dof: (n, 2) local unrolled dofs (or -1); N (n, 2) reference outward nodal normals; area (n,)
    reference tributary lengths; facet_N (nf, 2) reference facet normals; L0 (nf,) reference facet lengths;
    ends (n,) bool: nodes on a single facet (the ends of an open surface).
    """
    X: np.ndarray
    facets: np.ndarray
    mine: np.ndarray
    owner_here: np.ndarray
    local: np.ndarray
    N: np.ndarray
    area: np.ndarray
    facet_N: np.ndarray
    L0: np.ndarray
    ends: np.ndarray

    def gather(self, values, comm, bs=2):
        """Per-node values (n, bs) of a local unrolled array (with ghosts), from the owning ranks."""
        out = np.zeros((len(self.X), bs))
        here = self.owner_here
        out[here] = values.reshape(-1, bs)[self.local[here]]
        return comm.allreduce(out)


def global_surface(tm, V, name):
    msh = tm.mesh
    comm = msh.comm
    tdim = msh.topology.dim
    if msh.geometry.dim != 2:
        raise NotImplementedError("deformable contact pairs are 2D (plane strain) for now")
    msh.topology.create_connectivity(tdim - 1, tdim)
    msh.topology.create_connectivity(tdim, tdim - 1)
    f2c = msh.topology.connectivity(tdim - 1, tdim)
    c2f = msh.topology.connectivity(tdim, tdim - 1)
    n_owned_cells = msh.topology.index_map(tdim).size_local
    imap = V.dofmap.index_map
    layout = V.dofmap.dof_layout
    xdof = V.tabulate_dof_coordinates()[:, :2]
    # each rank lists the facets of its owned cells by the global numbers of their nodes
    gl = imap.local_to_global(np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32))
    rows = []
    for f in tm.facets(name):
        c = f2c.links(f)[0]
        if c >= n_owned_cells:
            continue
        lf = int(np.flatnonzero(c2f.links(c) == f)[0])
        cell_dofs = V.dofmap.cell_dofs(c)
        dofs = cell_dofs[layout.entity_closure_dofs(tdim - 1, lf)]
        centre = xdof[cell_dofs].mean(axis=0)
        rows.append((gl[dofs], xdof[dofs], centre, comm.rank))
    allrows = [r for part in comm.allgather(rows) for r in part]
    if not allrows:
        raise ValueError(f"contact surface {name!r} has no facets")
    gids = np.unique(np.concatenate([r[0] for r in allrows]))
    where = {int(g): i for i, g in enumerate(gids)}
    n = len(gids)
    X = np.zeros((n, 2))
    facets = np.zeros((len(allrows), 2), dtype=np.int64)
    inside = np.zeros((len(allrows), 2))
    mine = np.zeros(len(allrows), dtype=bool)
    for e, (g, x, centre, rank) in enumerate(allrows):
        facets[e] = [where[int(v)] for v in g]
        X[facets[e]] = x
        inside[e] = centre
        mine[e] = rank == comm.rank
    facets = cg.orient_facets(X, facets, inside)
    # local presence and ownership of the nodes
    local = np.full(n, -1, dtype=np.int64)
    g2l = {int(g): i for i, g in enumerate(gl)}
    for i, g in enumerate(gids):
        local[i] = g2l.get(int(g), -1)
    owner_here = (local >= 0) & (local < imap.size_local)
    t = X[facets[:, 1]] - X[facets[:, 0]]
    L0 = np.linalg.norm(t, axis=1)
    facet_N = (t @ ROT.T) / L0[:, None]
    N = np.zeros((n, 2))
    area = np.zeros(n)
    count = np.zeros(n, dtype=int)
    for e, (a, b) in enumerate(facets):
        for j in (a, b):
            N[j] += 0.5 * L0[e] * facet_N[e]
            area[j] += 0.5 * L0[e]
            count[j] += 1
    N /= np.linalg.norm(N, axis=1)[:, None]
    return GlobalSurface(X, facets, mine, owner_here, local, N, area, facet_N, L0, count == 1)


# ---------------------------------------------------------------------------------------- the plug-in

@dataclass
class ContactPair:
    """Contact of a slave and a master surface of deformable bodies (a constraint plug-in of BlockSystem)."""
    slave: GlobalSurface
    master: GlobalSurface
    method: str                 # "proposed" | "nts"
    c_n: float
    u: fem.Function
    W: fem.Function
    dt: fem.Constant
    u_bc_mask: np.ndarray
    w_bc_mask: np.ndarray
    search_radius: float
    fluid: bool = True          # False: neither side carries fluid; pi = 0 everywhere (no flux constraint)
    gdim: int = 2
    t: float = 0.0
    active_changed: bool = True
    changes_in_step: int = 0
    state: dict = field(default_factory=dict)

    def __post_init__(self):
        s = self.slave
        comm = self.comm
        owned_nodes = np.flatnonzero(s.owner_here)
        self.n_owned = len(owned_nodes)
        self.n_local = 2 * self.n_owned
        sizes = comm.allgather(self.n_local)
        start = int(np.sum(sizes[:comm.rank]))
        self.z_size = int(np.sum(sizes))
        IT = PETSc.IntType
        # z numbering: on each rank [lambda of its owned slave nodes, pi of them]
        lam_index = np.full(len(s.X), -1, dtype=np.int64)
        pi_index = np.full(len(s.X), -1, dtype=np.int64)
        lam_index[owned_nodes] = start + np.arange(self.n_owned)
        pi_index[owned_nodes] = start + self.n_owned + np.arange(self.n_owned)
        self.lam_index = comm.allreduce(np.where(lam_index >= 0, lam_index, 0)).astype(IT)
        self.pi_index = comm.allreduce(np.where(pi_index >= 0, pi_index, 0)).astype(IT)
        self.owned_nodes = owned_nodes
        self.active = np.zeros(len(s.X), dtype=bool)          # meaningful at owned nodes
        self.previous_facet = np.full(len(s.X), -1, dtype=np.int64)
        self.previous_master_facet = np.full(len(self.master.X), -1, dtype=np.int64)
        self.h_ref = float(np.mean(s.L0))
        self.slave_facets_of = [[] for _ in range(len(s.X))]
        for e, (a, b) in enumerate(s.facets):
            self.slave_facets_of[a].append(e)
            self.slave_facets_of[b].append(e)

    @property
    def comm(self):
        return self.u.function_space.mesh.comm

    def bind(self, u_global, w_global):
        """Global bulk indices of u and W at every node of both surfaces (gathered)."""
        comm = self.comm
        for surf, key in ((self.slave, "s"), (self.master, "m")):
            ug = np.zeros((len(surf.X), 2), dtype=np.int64)
            wg = np.zeros((len(surf.X), 2), dtype=np.int64)
            here = surf.owner_here
            idx = surf.local[here][:, None] * 2 + np.arange(2)[None, :]
            ug[here] = u_global(idx)
            wg[here] = w_global(idx)
            setattr(self, f"u_{key}", comm.allreduce(ug).astype(PETSc.IntType))
            setattr(self, f"w_{key}", comm.allreduce(wg).astype(PETSc.IntType))
            keep_u = np.ones((len(surf.X), 2))
            keep_w = np.ones((len(surf.X), 2))
            keep_u[here] = self.u_bc_mask[idx]
            keep_w[here] = self.w_bc_mask[idx]
            setattr(self, f"keep_u_{key}", comm.allreduce(keep_u - 1) + 1)
            setattr(self, f"keep_w_{key}", comm.allreduce(keep_w - 1) + 1)

    FREEZE_AFTER = 8     # active-set changes within one Newton solve before the set is frozen for that solve

    def set_time(self, t):
        self.t = t
        self.changes_in_step = 0
        self.frozen = False

    def initial_z(self):
        return np.zeros(self.n_local)

    # ------------------------------------------------------------------------------ geometry per state
    def _geometry(self, z_full):
        comm = self.comm
        s, m = self.slave, self.master
        u, W = self.u.x.array, self.W.x.array
        xs = s.X + s.gather(u, comm)
        xm = m.X + m.gather(u, comm)
        Ws = s.gather(W, comm)
        Wm = m.gather(W, comm)
        lam = z_full[self.lam_index]
        pi = z_full[self.pi_index]
        # slave nodes on the master surface
        proj = self._project(xs, xm, m.facets, self.previous_facet)
        self.previous_facet = proj.facet.copy()
        geo = {"xs": xs, "xm": xm, "Ws": Ws, "Wm": Wm, "lam": lam, "pi": pi, "proj": proj,
               "stretch": self._stretch_slave(xs)}
        self.state_geo = geo
        if self.method == "proposed":
            back = self._project(xm, xs, s.facets, self.previous_master_facet)
            self.previous_master_facet = back.facet.copy()
            geo["back"] = back
        return geo

    def _project(self, points, xnodes, facets, previous):
        bmin, bmax = cg.facet_bboxes(xnodes, facets)
        grid = cg.build_bucket_grid(bmin, bmax, cg.suggest_cell_size(bmin, bmax, self.search_radius))
        cand = cg.candidates(points, grid, self.search_radius)
        return cg.project_points(points, xnodes, facets, cand, previous)

    def _stretch_slave(self, xs):
        """s_j = current / reference tributary length at the slave nodes."""
        s = self.slave
        L = np.linalg.norm(xs[s.facets[:, 1]] - xs[s.facets[:, 0]], axis=1)
        cur = np.zeros(len(s.X))
        np.add.at(cur, s.facets[:, 0], 0.5 * L)
        np.add.at(cur, s.facets[:, 1], 0.5 * L)
        return cur / s.area

    def update_active(self, geo):
        proj = geo["proj"]
        lam = geo["lam"]
        # a slave node beyond the ends of the master surface has no partner: it stays inactive
        found = np.array([proj.facet[j] >= 0 and not _beyond_end(proj, j, self.master, geo["xm"], geo["xs"])
                          for j in range(len(proj.facet))], dtype=bool)
        # touching nodes (gap zero to round-off) count as active: a body resting on one node is supported
        active = found & (lam / self.c_n - proj.gap > -1e-12 * self.h_ref)
        mine = self.slave.owner_here
        if getattr(self, "frozen", False):
            # chattering guard: a node flipping back and forth at the contact edge (sliding over a master
            # vertex) keeps its state for the rest of this solve. The frozen set must still satisfy the
            # contact conditions at the converged state (active: lambda >= 0; inactive: gap >= 0, both to a
            # small tolerance), else the step does not converge and is cut back.
            tol_l = 1e-6 * max(float(np.abs(lam).max()), 1e-300)
            tol_g = 1e-6 * self.h_ref
            bad = (self.active & (lam < -tol_l)) | (~self.active & found & (proj.gap < -tol_g))
            self.active_changed = bool(self.comm.allreduce(int(np.any(bad[mine]))))
            return
        changed = self.comm.allreduce(int(np.any(active[mine] != self.active[mine])))
        self.active_changed = bool(changed)
        self.changes_in_step += self.active_changed
        self.active = active
        if self.changes_in_step >= self.FREEZE_AFTER:
            self.frozen = True
            self.frozen_steps = getattr(self, "frozen_steps", 0) + 1

    # ------------------------------------------------------------------------------------- residual
    def residual(self, z_full, b_bulk, b_z):
        geo = self._geometry(z_full)
        self.update_active(geo)
        self.state = geo
        ADD = PETSc.InsertMode.ADD_VALUES
        dt = float(self.dt.value)
        if self.method == "proposed":
            self._proposed_residual(geo, b_bulk, dt)
        else:
            self._nts_residual(geo, b_bulk, dt)
        rows_l, vals_l, rows_p, vals_p = self._constraint_rows(geo, dt)
        b_z.setValues(rows_l, vals_l, addv=ADD)
        b_z.setValues(rows_p, vals_p, addv=ADD)

    def _master_values(self, geo, values):
        """lambda^m (or pi^m) at the master nodes: slave values interpolated at the master nodes' projections
        onto the slave surface; zero where the projection falls off the slave surface."""
        back = geo["back"]
        s = self.slave
        out = np.zeros(len(self.master.X))
        for i, (f, xi, reg) in enumerate(zip(back.facet, back.xi[:, 0], back.region)):
            if f < 0 or self._off_surface(back, i):
                continue
            a, b = s.facets[f]
            out[i] = 0.5 * (1 - xi) * values[a] + 0.5 * (1 + xi) * values[b]
        return out

    def _off_surface(self, back, i):
        """A master node projects off the slave surface (and carries nothing) when beyond its ends."""
        return _beyond_end(back, i, self.slave, self.state_geo["xs"], self.state_geo["xm"])

    def _proposed_residual(self, geo, b, dt):
        s, m = self.slave, self.master
        ADD = PETSc.InsertMode.ADD_VALUES
        lam_m = self._master_values(geo, geo["lam"])
        pi_m = self._master_values(geo, geo["pi"])
        for surf, x, lam, pi, key in ((s, geo["xs"], geo["lam"], geo["pi"], "s"), (m, geo["xm"], lam_m, pi_m, "m")):
            ug, wg = getattr(self, f"u_{key}"), getattr(self, f"w_{key}")
            ku, kw = getattr(self, f"keep_u_{key}"), getattr(self, f"keep_w_{key}")
            for e in np.flatnonzero(surf.mine):
                a, bb = surf.facets[e]
                nodes = [a, bb]
                nda = ROT @ (x[bb] - x[a])                      # n da / (w/2), current
                NdA = ROT @ (surf.X[bb] - surf.X[a])            # N dA / (w/2), reference
                lk = MASS @ lam[nodes]
                pk = MASS @ pi[nodes]
                r_u = np.outer(lk, nda)
                r_w = dt * np.outer(pk, NdA)
                b.setValues(ug[nodes].ravel(), (r_u * ku[nodes]).ravel(), addv=ADD)
                b.setValues(wg[nodes].ravel(), (r_w * kw[nodes]).ravel(), addv=ADD)

    def _nts_residual(self, geo, b, dt):
        s, m = self.slave, self.master
        ADD = PETSc.InsertMode.ADD_VALUES
        proj = geo["proj"]
        for j in self.owned_nodes:
            f = proj.facet[j]
            if f < 0:
                continue
            lin = cg.pair_linearization(geo["xs"][j], geo["xm"][m.facets[f]])
            dg = _dg(lin)
            nodes_m = m.facets[f]
            xi = proj.xi[j, 0]
            Nm = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
            A = s.area[j]
            lam, pi = geo["lam"][j], geo["pi"][j]
            rows = np.concatenate([self.u_s[j], self.u_m[nodes_m].ravel()])
            keep = np.concatenate([self.keep_u_s[j], self.keep_u_m[nodes_m].ravel()])
            b.setValues(rows, -lam * A * dg * keep, addv=ADD)
            rw = np.concatenate([dt * pi * A * s.N[j], dt * pi * A * np.outer(Nm, m.facet_N[f]).ravel()])
            rows_w = np.concatenate([self.w_s[j], self.w_m[nodes_m].ravel()])
            keep_w = np.concatenate([self.keep_w_s[j], self.keep_w_m[nodes_m].ravel()])
            b.setValues(rows_w, rw * keep_w, addv=ADD)

    def _flux(self, geo, j):
        """q_s,j + q_m(xi_j): outward normal fluxes per current area of both bodies at slave node j."""
        s, m = self.slave, self.master
        proj = geo["proj"]
        f = proj.facet[j]
        a, b = m.facets[f]
        xi = proj.xi[j, 0]
        Nm = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
        stretch_s = geo["stretch"][j]
        stretch_m = np.linalg.norm(geo["xm"][b] - geo["xm"][a]) / m.L0[f]
        q_s = geo["Ws"][j] @ s.N[j] / stretch_s
        q_m = (Nm @ geo["Wm"][[a, b]]) @ m.facet_N[f] / stretch_m
        return q_s + q_m

    def _constraint_rows(self, geo, dt):
        s = self.slave
        proj = geo["proj"]
        rows_l, vals_l, rows_p, vals_p = [], [], [], []
        for j in self.owned_nodes:
            A = s.area[j]
            rows_l.append(self.lam_index[j])
            rows_p.append(self.pi_index[j])
            if self.active[j]:
                vals_l.append(A * proj.gap[j])
            else:
                vals_l.append(A * geo["lam"][j] / self.c_n)
            if self.active[j] and self.fluid:
                vals_p.append(dt * A * self._flux(geo, j))
            else:
                vals_p.append(dt * A * geo["pi"][j])
        IT = PETSc.IntType
        return np.array(rows_l, IT), np.array(vals_l), np.array(rows_p, IT), np.array(vals_p)

    # ------------------------------------------------------------------------------------- Jacobian
    def jacobian(self, A00, B, C, Z):
        geo = self.state
        dt = float(self.dt.value)
        ADD = PETSc.InsertMode.ADD_VALUES
        if self.method == "proposed":
            self._proposed_jacobian(geo, dt, A00, B)
        else:
            self._nts_jacobian(geo, dt, A00, B)
        self._constraint_jacobian(geo, dt, C, Z, ADD)

    def _proposed_jacobian(self, geo, dt, A00, B):
        s, m = self.slave, self.master
        ADD = PETSc.InsertMode.ADD_VALUES
        # slave side: r_k = (M lam)_k ROT (x_b - x_a); pi side constant in the state
        x = geo["xs"]
        for e in np.flatnonzero(s.mine):
            nodes = list(s.facets[e])
            a, b = nodes
            nda = ROT @ (x[b] - x[a])
            NdA = ROT @ (s.X[b] - s.X[a])
            lk = MASS @ geo["lam"][nodes]
            rows = self.u_s[nodes].ravel()
            keep = self.keep_u_s[nodes].ravel()[:, None]
            # d r / d x: node b +ROT, node a -ROT, scaled by (M lam)_k
            A00.setValues(rows, self.u_s[nodes].ravel(), _segment_stiffness(lk) * keep, addv=ADD)
            Bl = np.einsum("kl,i->kil", MASS, nda).reshape(4, 2)
            B.setValues(rows, self.lam_index[nodes], Bl * keep, addv=ADD)
            Bp = dt * np.einsum("kl,i->kil", MASS, NdA).reshape(4, 2)
            B.setValues(self.w_s[nodes].ravel(), self.pi_index[nodes], Bp * self.keep_w_s[nodes].ravel()[:, None],
                        addv=ADD)
        # master side: values lambda^m_i = N(eta_i) . lambda(slave facet of i): derivatives in lambda and in
        # the coordinates of node i and of its slave facet (through eta_i)
        back = geo["back"]
        lam_m = self._master_values(geo, geo["lam"])
        dval = self._master_value_derivatives(geo, back)
        xm = geo["xm"]
        for e in np.flatnonzero(m.mine):
            nodes = list(m.facets[e])
            a, b = nodes
            nda = ROT @ (xm[b] - xm[a])
            NdA = ROT @ (m.X[b] - m.X[a])
            lk = MASS @ lam_m[nodes]
            rows = self.u_m[nodes].ravel()
            keep = self.keep_u_m[nodes].ravel()[:, None]
            rows_w = self.w_m[nodes].ravel()
            keep_w = self.keep_w_m[nodes].ravel()[:, None]
            A00.setValues(rows, self.u_m[nodes].ravel(), _segment_stiffness(lk) * keep, addv=ADD)
            for l_local, i in enumerate(nodes):          # chain rule through lambda^m_i (and pi^m_i)
                d = dval[i]
                if d is None:
                    continue
                coef_u = np.outer(MASS[:, l_local], nda).reshape(4)        # d r_u / d lambda^m_i
                coef_w = dt * np.outer(MASS[:, l_local], NdA).reshape(4)   # d r_w / d pi^m_i
                B.setValues(rows, self.lam_index[d["slave_nodes"]], np.outer(coef_u, d["N"]) * keep, addv=ADD)
                B.setValues(rows_w, self.pi_index[d["slave_nodes"]], np.outer(coef_w, d["N"]) * keep_w, addv=ADD)
                cols = np.concatenate([self.u_m[i], self.u_s[d["slave_nodes"]].ravel()])
                dlam_dX = d["dN"] @ geo["lam"][d["slave_nodes"]] * d["dxi"]    # (6,)
                dpi_dX = d["dN"] @ geo["pi"][d["slave_nodes"]] * d["dxi"]
                A00.setValues(rows, cols, np.outer(coef_u, dlam_dX) * keep, addv=ADD)
                A00.setValues(rows_w, cols, np.outer(coef_w, dpi_dX) * keep_w, addv=ADD)

    def _master_value_derivatives(self, geo, back):
        """Per master node: slave facet nodes, N(eta), dN/deta and d eta / dX over [x_i, x_a, x_b]."""
        s = self.slave
        out = [None] * len(self.master.X)
        for i in range(len(self.master.X)):
            f = back.facet[i]
            if f < 0 or self._off_surface(back, i):
                continue
            nodes = s.facets[f]
            xi = back.xi[i, 0]
            N = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
            if back.region[i] == cg.REGION_FACE:
                dxi = cg.xi_gradient(geo["xm"][i], geo["xs"][nodes])[0]
            else:
                dxi = np.zeros(6)                               # clamped at a vertex: xi does not move
            out[i] = {"slave_nodes": nodes, "N": N, "dN": np.array([-0.5, 0.5]), "dxi": dxi}
        return out

    def _nts_jacobian(self, geo, dt, A00, B):
        s, m = self.slave, self.master
        ADD = PETSc.InsertMode.ADD_VALUES
        proj = geo["proj"]
        for j in self.owned_nodes:
            f = proj.facet[j]
            if f < 0:
                continue
            nodes_m = m.facets[f]
            lin = cg.pair_linearization(geo["xs"][j], geo["xm"][nodes_m])
            dg, d2g, dxi = _dg(lin), _d2g(lin), _dxi(lin)
            A = s.area[j]
            lam, pi = geo["lam"][j], geo["pi"][j]
            rows = np.concatenate([self.u_s[j], self.u_m[nodes_m].ravel()])
            keep = np.concatenate([self.keep_u_s[j], self.keep_u_m[nodes_m].ravel()])[:, None]
            A00.setValues(rows, rows, -lam * A * d2g * keep, addv=ADD)
            B.setValues(rows, [self.lam_index[j]], (-A * dg)[:, None] * keep, addv=ADD)
            # fluid: slave row fixed; master rows move with xi
            xi = proj.xi[j, 0]
            Nm = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
            rows_w = np.concatenate([self.w_s[j], self.w_m[nodes_m].ravel()])
            keep_w = np.concatenate([self.keep_w_s[j], self.keep_w_m[nodes_m].ravel()])[:, None]
            col = np.concatenate([A * s.N[j], A * np.outer(Nm, m.facet_N[f]).ravel()]) * dt
            B.setValues(rows_w, [self.pi_index[j]], col[:, None] * keep_w, addv=ADD)
            dNm = np.array([-0.5, 0.5])
            dcol = np.concatenate([np.zeros(2), dt * pi * A * np.outer(dNm, m.facet_N[f]).ravel()])
            A00.setValues(rows_w, rows, np.outer(dcol, dxi) * keep_w, addv=ADD)

    def _constraint_jacobian(self, geo, dt, C, Z, ADD):
        s, m = self.slave, self.master
        proj = geo["proj"]
        stretch = geo["stretch"]
        for j in self.owned_nodes:
            A = s.area[j]
            lj, pj = self.lam_index[j], self.pi_index[j]
            f = proj.facet[j]
            if not self.active[j]:
                Z.setValues([lj], [lj], [A / self.c_n], addv=ADD)
                Z.setValues([pj], [pj], [dt * A], addv=ADD)
                continue
            nodes_m = m.facets[f]
            lin = cg.pair_linearization(geo["xs"][j], geo["xm"][nodes_m])
            cols = np.concatenate([self.u_s[j], self.u_m[nodes_m].ravel()])
            C.setValues([lj], cols, (A * _dg(lin))[None, :], addv=ADD)
            Z.setValues([lj], [lj], [0.0], addv=ADD)
            if not self.fluid:
                Z.setValues([pj], [pj], [dt * A], addv=ADD)
                continue
            Z.setValues([pj], [pj], [0.0], addv=ADD)
            # flux row: q_s = W_j . N_j / s_j,  q_m = (N(xi) W_m) . N_f / s_f
            a, b = nodes_m
            xi = proj.xi[j, 0]
            Nm = np.array([0.5 * (1 - xi), 0.5 * (1 + xi)])
            s_f = np.linalg.norm(geo["xm"][b] - geo["xm"][a]) / m.L0[f]
            t_f = (geo["xm"][b] - geo["xm"][a]) / (m.L0[f] * s_f)
            Wm_xi = Nm @ geo["Wm"][[a, b]]
            q_m = Wm_xi @ m.facet_N[f] / s_f
            q_s = geo["Ws"][j] @ s.N[j] / stretch[j]
            cw = np.concatenate([s.N[j] / stretch[j], (np.outer(Nm, m.facet_N[f]) / s_f).ravel()])
            C.setValues([pj], np.concatenate([self.w_s[j], self.w_m[nodes_m].ravel()]), dt * A * cw[None, :],
                        addv=ADD)
            # geometry: xi moves (sliding), the master facet and the slave tributary lengths stretch
            dq_dxi = (0.5 * (geo["Wm"][b] - geo["Wm"][a])) @ m.facet_N[f] / s_f
            dxi = _dxi(lin)                                                  # over [x_j, x_a, x_b]
            dsf = np.concatenate([-t_f, t_f]) / m.L0[f]                      # d s_f / d [x_a, x_b]
            row = dq_dxi * dxi
            row[2:] += -q_m / s_f * dsf
            C.setValues([pj], cols, dt * A * row[None, :], addv=ADD)
            # slave stretch: s_j = sum over its facets of L_e / 2 / A_j
            for e in self.slave_facets_of[j]:
                sa, sb = s.facets[e]
                te = geo["xs"][sb] - geo["xs"][sa]
                te = te / np.linalg.norm(te)
                ds = 0.5 * np.concatenate([-te, te]) / s.area[j]
                C.setValues([pj], self.u_s[[sa, sb]].ravel(), (-dt * A * q_s / stretch[j] * ds)[None, :],
                            addv=ADD)

    # ---------------------------------------------------------------------------------------- outputs
    def report(self, z_full):
        geo = self._geometry(z_full)
        s = self.slave
        proj = geo["proj"]
        lam, pi = geo["lam"], geo["pi"]
        lam_max = float(np.abs(lam).max()) if len(lam) else 0.0
        loaded = lam > 1e-10 * lam_max
        width = float(np.sum(s.area[loaded]))
        force = np.zeros(2)
        fluid = np.zeros(2)
        for a, b in s.facets:
            nda = ROT @ (geo["xs"][b] - geo["xs"][a])
            force += -(MASS @ lam[[a, b]]).sum() * nda       # on the slave body
            fluid += -(MASS @ pi[[a, b]]).sum() * nda
        fls = float(np.dot(fluid, force) / np.dot(force, force)) if np.dot(force, force) > 0 else 0.0
        WN = np.einsum("ji,ji->j", geo["Ws"], s.N)
        prof = np.column_stack([s.X, geo["xs"], lam, pi, proj.gap, WN, self.active.astype(float)])
        # active flags are known by owners only
        act = self.comm.allreduce(np.where(s.owner_here, self.active, False).astype(int))
        prof[:, 8] = act
        return {"force": force, "contact_width": width, "fluid_load_support": fls,
                "n_active": int(act.sum()), "profile": prof[np.argsort(prof[:, 0])],
                "obstacle_d": np.zeros(2), "active_set_changes": self.changes_in_step,
                "frozen_steps": getattr(self, "frozen_steps", 0)}


def _beyond_end(proj, i, target, x_target, x_points):
    """Whether point i, projected on the target surface at a vertex, lies beyond an end of that surface
    (its unclamped local coordinate on the picked end facet is outside [-1, 1])."""
    if proj.facet[i] < 0:
        return True
    if proj.region[i] != cg.REGION_VERTEX:
        return False
    a, b = target.facets[proj.facet[i]]
    end = a if proj.xi[i, 0] < 0 else b
    if not target.ends[end]:
        return False
    t = x_target[b] - x_target[a]
    xi_raw = 2.0 * np.dot(x_points[i] - x_target[a], t) / np.dot(t, t) - 1.0
    return abs(xi_raw) > 1.0 + 1e-9


def _segment_stiffness(lk):
    """d r / d [x_a, x_b] (4 x 4) of the segment forces r_k = lk_k ROT (x_b - x_a)."""
    K = np.zeros((4, 4))
    for k in range(2):
        K[2 * k:2 * k + 2, 0:2] = -lk[k] * ROT
        K[2 * k:2 * k + 2, 2:4] = lk[k] * ROT
    return K


# contact_geometry.pair_linearization returns (g, n, xi, x_m, region, dg, d2g, dxi, dn)
def _dg(lin):
    return np.asarray(lin[5])


def _d2g(lin):
    return np.asarray(lin[6])


def _dxi(lin):
    return np.asarray(lin[7])[0]
