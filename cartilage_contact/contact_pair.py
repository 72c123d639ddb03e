"""Contact between two deformable biphasic bodies: the proposed method of Chen, Chen & Hisada (2005) and the
conventional one-pass node-to-segment (NTS) scheme (method.md sections 3-6). 2D plane strain (2-node segments)
and 3D (bilinear quads of hexahedra, triangles of tetrahedra); the kernels are in pair_kernels.py.

Unknowns at the slave nodes j: lambda_j (contact traction, MPa) and, when either body carries fluid, pi_j
(contact fluid pressure, MPa).

Proposed (method = "proposed"): the contact virtual work is integrated over both surfaces, each with its own
current area vector n da (outward):
    R_u(slave k)  += int_gs lambda_h N_k n_s da,       lambda_h = sum_j N_j lambda_j on slave facets
    R_u(master k) += int_gm lambda^m_h N_k n_m da,     lambda^m_i = sum_j N_j(eta_i) lambda_j
where eta_i is the projection of master node i onto the slave surface (zero off it); likewise the fluid
pressure on both surfaces, in the nominal flux W: R_W += dt int pi_h N_k N dA. A uniform lambda gives a
uniform traction on both surfaces whatever the meshes: the contact patch test passes.
NTS (method = "nts"): concentrated forces at the slave nodes, R_u -= lambda_j A_j dg_j/dX and
R_W += dt pi_j A_j [N_j at the slave node; N_l(xi_j) N_f(xi_j) at the master facet].

Constraints at slave nodes (both methods), semi-smooth on the gap g_j = (x_j - x_m(xi_j)) . n_m:
    active:   A_j g_j = 0,                   dt A_j (q_s,j + q_m(xi_j)) = 0
    inactive: A_j lambda_j / c_n = 0,        dt A_j pi_j = 0 (free draining)
q is the outward normal fluid flux per current area: the fluid leaving one body enters the other.
A_j: reference tributary area (length in 2D) of the slave node.

Parallel: the two surfaces are small and gathered on every rank (coordinates, W, multipliers); each rank adds
the terms of the facets of its owned cells and the constraint rows of its owned slave nodes, with global
indices, and PETSc sums them.
"""

from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from petsc4py import PETSc

from cartilage_contact import contact_geometry as cg
from cartilage_contact import pair_kernels as pk
from cartilage_contact.contact import owned_facets

ADD = PETSc.InsertMode.ADD_VALUES
CYCLIC_QUAD = [0, 1, 3, 2]        # basix quadrilateral vertex order -> contact_geometry's cyclic order
ON_SURFACE_TOL = 1e-9            # x facet size: a point within this of a surface's rim is on the surface


# ------------------------------------------------------------------------------------- global surfaces

@dataclass
class GlobalSurface:
    """A boundary facet group of a Q1 (P1) mesh, gathered on every rank.

    X (n, gdim) reference node coordinates (mm); facets (nf, nn) node indices in contact_geometry's order,
    oriented so that their normals point out of the body; kind: contact_geometry facet kind; mine (nf,) bool:
    facets of this rank's owned cells; owner_here (n,) bool: nodes this rank owns; local (n,) the node's local
    block dof on this rank (-1: absent); N (n, gdim) reference outward nodal normals; area (n,) reference
    tributary areas (mm^2; mm in 2D); L0 (nf,) facet sizes (mm); rim (nr, 2) the surface's boundary: node pairs
    of rim edges (3D) or (end node, end node) pairs (2D); rim_nodes (n,) bool.
    """
    X: np.ndarray
    facets: np.ndarray
    kind: int
    mine: np.ndarray
    owner_here: np.ndarray
    local: np.ndarray
    N: np.ndarray
    area: np.ndarray
    L0: np.ndarray
    rim: np.ndarray
    rim_nodes: np.ndarray

    def gather(self, values, comm, bs=None):
        """Per-node values (n, bs) of a local unrolled array (with ghosts), from the owning ranks."""
        bs = bs or self.X.shape[1]
        out = np.zeros((len(self.X), bs))
        here = self.owner_here
        out[here] = values.reshape(-1, bs)[self.local[here]]
        return comm.allreduce(out)


def global_surface(tm, V, name):
    msh = tm.mesh
    comm = msh.comm
    gdim = msh.geometry.dim
    imap = V.dofmap.index_map
    gl = imap.local_to_global(np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32))
    # each rank lists the facets of its owned cells by the global numbers of their nodes
    facets_here, xdof = owned_facets(tm, V, name)
    rows = []
    for dofs, centre in facets_here:
        if len(dofs) == 4:
            dofs = dofs[CYCLIC_QUAD]
        rows.append((gl[dofs], xdof[dofs], centre, comm.rank))
    allrows = [r for part in comm.allgather(rows) for r in part]
    if not allrows:
        raise ValueError(f"contact surface {name!r} has no facets")
    gids = np.unique(np.concatenate([r[0] for r in allrows]))
    where = {int(g): i for i, g in enumerate(gids)}
    n, nn = len(gids), len(allrows[0][0])
    X = np.zeros((n, gdim))
    facets = np.zeros((len(allrows), nn), dtype=np.int64)
    inside = np.zeros((len(allrows), gdim))
    mine = np.zeros(len(allrows), dtype=bool)
    for e, (g, x, centre, rank) in enumerate(allrows):
        facets[e] = [where[int(v)] for v in g]
        X[facets[e]] = x
        inside[e] = centre
        mine[e] = rank == comm.rank
    facets = cg.orient_facets(X, facets, inside)
    kind = cg.facet_kind(gdim, nn)
    local = np.full(n, -1, dtype=np.int64)
    g2l = {int(g): i for i, g in enumerate(gl)}
    for i, g in enumerate(gids):
        local[i] = g2l.get(int(g), -1)
    owner_here = (local >= 0) & (local < imap.size_local)
    # reference nodal normals and tributary areas by the facet rule
    pts, wq = pk.facet_rule(kind)
    Nq, dNq, _ = pk.shape_tables(kind, pts)
    area = np.zeros(n)
    pk.tributary_areas(X, facets, Nq, dNq, wq, area, np.zeros((len(facets), nn, nn * gdim)))
    N = np.zeros((n, gdim))
    r = np.zeros((len(facets), nn * gdim))
    pk.surface_work(X, facets, np.arange(len(facets)), np.ones(n), Nq, dNq, wq, r,
                    np.zeros((len(facets), nn * gdim, nn)), np.zeros((len(facets), nn * gdim, nn * gdim)))
    np.add.at(N, facets.ravel(), r.reshape(-1, gdim))
    N /= np.linalg.norm(N, axis=1)[:, None]
    L0 = np.max(np.linalg.norm(X[facets] - X[facets[:, :1]], axis=2), axis=1)
    rim = _rim(facets, gdim)
    rim_nodes = np.zeros(n, dtype=bool)
    rim_nodes[rim.ravel()] = True
    return GlobalSurface(X, facets, kind, mine, owner_here, local, N, area, L0, rim, rim_nodes)


def _rim(facets, gdim):
    """The boundary of a surface: in 2D its end nodes (as (j, j) pairs), in 3D the edges of a single facet."""
    if gdim == 2:
        nodes, count = np.unique(facets.ravel(), return_counts=True)
        ends = nodes[count == 1]
        return np.column_stack([ends, ends])
    edges = np.sort(np.stack([facets, np.roll(facets, -1, axis=1)], axis=2).reshape(-1, 2), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    return uniq[count == 1]


def off_surface(proj, points, target, x_target):
    """(n,) bool: points whose projection onto the target surface is missing or lies beyond its rim (clamped
    to a rim edge/vertex with a tangential offset): such points have no partner."""
    off = proj.facet < 0
    clamped = np.flatnonzero(~off & (proj.region != cg.REGION_FACE))
    if len(clamped) == 0:
        return off
    h = float(np.mean(target.L0))
    tol = ON_SURFACE_TOL * h
    a, b = x_target[target.rim[:, 0]], x_target[target.rim[:, 1]]
    ab = b - a
    ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
    normal = np.zeros(points.shape[1])
    for i in clamped:
        xm = proj.x_m[i]
        s = np.clip(np.einsum("ij,ij->i", xm - a, ab) / ab2, 0.0, 1.0)
        if np.min(np.linalg.norm(a + s[:, None] * ab - xm, axis=1)) > tol:
            continue                       # clamped to an interior edge/vertex: a kink of the surface
        xe = np.ascontiguousarray(x_target[target.facets[proj.facet[i]]])
        cg._facet_normal(xe, target.kind, np.ascontiguousarray(proj.xi[i]), normal)
        r = points[i] - xm
        off[i] = np.linalg.norm(r - np.dot(r, normal) * normal) > tol
    return off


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
    fluid: bool = True          # False: neither side carries fluid: no pi unknowns, no flux constraint
    t: float = 0.0
    active_changed: bool = True
    changes_in_step: int = 0
    state: dict = field(default_factory=dict)

    FREEZE_AFTER = 4     # active-set changes within one Newton solve before the set is frozen for that solve

    def __post_init__(self):
        s = self.slave
        comm = self.comm
        self.gdim = s.X.shape[1]
        owned_nodes = np.flatnonzero(s.owner_here)
        self.n_owned = len(owned_nodes)
        per_node = 2 if self.fluid else 1
        self.n_local = per_node * self.n_owned
        sizes = comm.allgather(self.n_local)
        start = int(np.sum(sizes[:comm.rank]))
        self.z_size = int(np.sum(sizes))
        IT = PETSc.IntType
        # z numbering: on each rank [lambda of its owned slave nodes, pi of them]
        lam_index = np.full(len(s.X), -1, dtype=np.int64)
        lam_index[owned_nodes] = start + np.arange(self.n_owned)
        self.lam_index = comm.allreduce(np.where(lam_index >= 0, lam_index, 0)).astype(IT)
        if self.fluid:
            pi_index = np.full(len(s.X), -1, dtype=np.int64)
            pi_index[owned_nodes] = start + self.n_owned + np.arange(self.n_owned)
            self.pi_index = comm.allreduce(np.where(pi_index >= 0, pi_index, 0)).astype(IT)
        self.owned_nodes = owned_nodes.astype(np.int64)
        self.active = np.zeros(len(s.X), dtype=bool)          # meaningful at owned nodes
        self.previous_facet = np.full(len(s.X), -1, dtype=np.int64)
        self.previous_master_facet = np.full(len(self.master.X), -1, dtype=np.int64)
        self.h_ref = float(np.mean(s.L0))
        self.rules = {}
        for surf in (s, self.master):
            pts, wq = pk.facet_rule(surf.kind)
            Nq, dNq, _ = pk.shape_tables(surf.kind, pts)
            self.rules[surf.kind] = (Nq, dNq, wq)
        # reference (dt-free) fluid blocks int N_k N_l N dA of both surfaces' own facets
        self.fluid_coef = {}
        for key, surf in (("s", s), ("m", self.master)):
            which = np.flatnonzero(surf.mine)
            self.fluid_coef[key] = self._work(surf, surf.X, np.zeros(len(surf.X)), which)[1]

    @property
    def comm(self):
        return self.u.function_space.mesh.comm

    def _work(self, surf, x, values, which):
        nn, d = surf.facets.shape[1], self.gdim
        r = np.zeros((len(which), nn * d))
        coef = np.zeros((len(which), nn * d, nn))
        dr_dx = np.zeros((len(which), nn * d, nn * d))
        pk.surface_work(x, surf.facets, which.astype(np.int64), values, *self.rules[surf.kind], r, coef, dr_dx)
        return r, coef, dr_dx

    def bind(self, u_global, w_global):
        """Global bulk indices of u and W at every node of both surfaces (gathered)."""
        comm = self.comm
        d = self.gdim
        for surf, key in ((self.slave, "s"), (self.master, "m")):
            ug = np.zeros((len(surf.X), d), dtype=np.int64)
            wg = np.zeros((len(surf.X), d), dtype=np.int64)
            here = surf.owner_here
            idx = surf.local[here][:, None] * d + np.arange(d)[None, :]
            ug[here] = u_global(idx)
            wg[here] = w_global(idx)
            setattr(self, f"u_{key}", comm.allreduce(ug).astype(PETSc.IntType))
            setattr(self, f"w_{key}", comm.allreduce(wg).astype(PETSc.IntType))
            keep_u = np.ones((len(surf.X), d))
            keep_w = np.ones((len(surf.X), d))
            keep_u[here] = self.u_bc_mask[idx]
            keep_w[here] = self.w_bc_mask[idx]
            setattr(self, f"keep_u_{key}", comm.allreduce(keep_u - 1) + 1)
            setattr(self, f"keep_w_{key}", comm.allreduce(keep_w - 1) + 1)

    def coupling(self):
        """(global bulk rows that the pair couples across bodies, room per such row for new entries in the
        bulk and multiplier blocks, entries per constraint row): the solver preallocates from it."""
        rows = np.concatenate([getattr(self, f"{f}_{k}").ravel() for f in ("u", "w") for k in ("s", "m")])
        return rows.astype(np.int64), (100 if self.gdim == 3 else 24), (64 if self.gdim == 3 else 24)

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
        lam = z_full[self.lam_index]
        pi = z_full[self.pi_index] if self.fluid else np.zeros(len(s.X))
        proj = self._project(xs, xm, m.facets, self.previous_facet)
        self.previous_facet = proj.facet.copy()
        geo = {"xs": xs, "xm": xm, "lam": lam, "pi": pi, "proj": proj, "off": off_surface(proj, xs, m, xm),
               "stretch": np.ones(len(s.X))}
        if self.fluid:       # the flux rows: fluxes per current area need the slave surface's stretch
            geo["Ws"] = s.gather(W, comm)
            geo["Wm"] = m.gather(W, comm)
            area = np.zeros(len(s.X))
            darea = np.zeros((len(s.facets), s.facets.shape[1], s.facets.shape[1] * self.gdim))
            pk.tributary_areas(xs, s.facets, *self.rules[s.kind], area, darea)
            geo.update(stretch=area / s.area, darea=darea)
        if self.method == "proposed":
            back = self._project(xm, xs, s.facets, self.previous_master_facet)
            self.previous_master_facet = back.facet.copy()
            geo["back"] = back
            geo["back_off"] = off_surface(back, xm, s, xs)
        return geo

    def _project(self, points, xnodes, facets, previous):
        bmin, bmax = cg.facet_bboxes(xnodes, facets)
        grid = cg.build_bucket_grid(bmin, bmax, cg.suggest_cell_size(bmin, bmax, self.search_radius))
        cand = cg.candidates(points, grid, self.search_radius)
        return cg.project_points(points, xnodes, facets, cand, previous)

    def update_active(self, geo):
        proj = geo["proj"]
        lam = geo["lam"]
        found = ~geo["off"]        # a slave node beyond the master surface's rim has no partner: inactive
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
            lost = self.active & ~found          # slid off the master surface: no gap to hold (it would be inf)
            self.active = self.active & found
            self.violators = bad & mine
            self.active_changed = bool(self.comm.allreduce(int(np.any((bad | lost)[mine]))))
            return
        changed = self.comm.allreduce(int(np.any(active[mine] != self.active[mine])))
        self.active_changed = bool(changed)
        self.changes_in_step += self.active_changed
        self.active = active
        if self.changes_in_step >= self.FREEZE_AFTER:
            self.frozen = True
            self.frozen_steps = getattr(self, "frozen_steps", 0) + 1

    def correct_frozen(self):
        """Called when Newton has converged with a frozen active set that violates the contact conditions:
        flip only the violators (active with lambda < 0 -> inactive, inactive and penetrating -> active) and
        let Newton go on from there, instead of failing the step. Returns whether anything was flipped."""
        if not getattr(self, "frozen", False):
            return False
        flip = getattr(self, "violators", np.zeros(len(self.active), dtype=bool))
        if not self.comm.allreduce(int(np.any(flip))) and not self.active_changed:
            return False
        self.active = self.active ^ flip
        self.frozen_corrections = getattr(self, "frozen_corrections", 0) + 1
        return True

    # ------------------------------------------------------------------------------------- residual
    def residual(self, z_full, b_bulk, b_z):
        geo = self._geometry(z_full)
        self.update_active(geo)
        self.state = geo
        dt = float(self.dt.value)
        if self.method == "proposed":
            self._proposed_terms(geo, dt)
        else:
            self._nts_terms(geo, dt)
        self._constraint_terms(geo, dt)
        for rows, vals in geo["bulk_rhs"]:
            b_bulk.setValues(rows, vals, addv=ADD)
        k = self.owned_nodes
        b_z.setValues(self.lam_index[k], geo["res_lam"], addv=ADD)
        if self.fluid:
            b_z.setValues(self.pi_index[k], geo["res_pi"], addv=ADD)

    def _proposed_terms(self, geo, dt):
        """Facet integrals over both surfaces (residual contributions and the blocks for the Jacobian)."""
        s, m = self.slave, self.master
        d = self.gdim
        back = geo["back"]
        nm, nn_s = len(m.X), s.facets.shape[1]
        lam_m, pi_m = np.zeros(nm), np.zeros(nm)
        shape = np.zeros((nm, nn_s))
        dlam, dpi = np.zeros((nm, d * (nn_s + 1))), np.zeros((nm, d * (nn_s + 1)))
        back_facet = np.zeros(nm, dtype=np.int64)
        pk.master_values(geo["xm"], geo["xs"], s.facets, back.facet, ~geo["back_off"], geo["lam"], geo["pi"],
                         lam_m, pi_m, shape, dlam, dpi, back_facet)
        geo.update(lam_m=lam_m, pi_m=pi_m, shape_m=shape, dlam_m=dlam, dpi_m=dpi, back_facet=back_facet)
        rhs = []
        for key, surf, x, lam, pi in (("s", s, geo["xs"], geo["lam"], geo["pi"]), ("m", m, geo["xm"], lam_m, pi_m)):
            which = np.flatnonzero(surf.mine)
            r, coef, dr_dx = self._work(surf, x, lam, which)
            F = surf.facets[which]
            ug, ku = _per_facet(getattr(self, f"u_{key}"), F), _per_facet(getattr(self, f"keep_u_{key}"), F)
            rhs.append((ug.ravel(), (r * ku).ravel()))
            geo[f"work_{key}"] = (which, F, coef, dr_dx, ug, ku)
            if self.fluid:
                wg, kw = _per_facet(getattr(self, f"w_{key}"), F), _per_facet(getattr(self, f"keep_w_{key}"), F)
                rw = dt * np.einsum("epl,el->ep", self.fluid_coef[key], pi[F])
                rhs.append((wg.ravel(), (rw * kw).ravel()))
                geo[f"fluid_{key}"] = (wg, kw)
        geo["bulk_rhs"] = rhs

    def _nts_terms(self, geo, dt):
        s, m = self.slave, self.master
        d = self.gdim
        k = self.owned_nodes
        mm = d * (m.facets.shape[1] + 1)
        nj = len(k)
        ru, rw = np.zeros((nj, mm)), np.zeros((nj, mm))
        dru_dx, drw_dx = np.zeros((nj, mm, mm)), np.zeros((nj, mm, mm))
        dru_dlam, drw_dpi = np.zeros((nj, mm)), np.zeros((nj, mm))
        pfacet = geo["proj"].facet
        pk.nts_terms(geo["xs"], geo["xm"], m.X, m.facets, k, pfacet, geo["lam"], geo["pi"], s.area, s.N,
                     dt, ru, dru_dx, dru_dlam, rw, drw_dpi, drw_dx)
        has = pfacet[k] >= 0
        kk, F = k[has], m.facets[pfacet[k[has]]]
        rows_u = _stack(self.u_s[kk], self.u_m[F])
        keep_u = _stack(self.keep_u_s[kk], self.keep_u_m[F])
        rhs = [(rows_u.ravel(), (ru[has] * keep_u).ravel())]
        nts = {"nodes": kk, "rows_u": rows_u, "keep_u": keep_u, "dru_dx": dru_dx[has], "dru_dlam": dru_dlam[has]}
        if self.fluid:
            rows_w = _stack(self.w_s[kk], self.w_m[F])
            keep_w = _stack(self.keep_w_s[kk], self.keep_w_m[F])
            rhs.append((rows_w.ravel(), (rw[has] * keep_w).ravel()))
            nts.update(rows_w=rows_w, keep_w=keep_w, drw_dx=drw_dx[has], drw_dpi=drw_dpi[has])
        geo["nts"] = nts
        geo["bulk_rhs"] = rhs

    def _constraint_terms(self, geo, dt):
        s, m = self.slave, self.master
        d = self.gdim
        k = self.owned_nodes
        nj, mm = len(k), d * (m.facets.shape[1] + 1)
        res_lam, res_pi, q_s = np.zeros(nj), np.zeros(nj), np.zeros(nj)
        gap_row, flux_w, flux_x = np.zeros((nj, mm)), np.zeros((nj, mm)), np.zeros((nj, mm))
        Ws = geo["Ws"] if self.fluid else np.zeros_like(geo["xs"])
        Wm = geo["Wm"] if self.fluid else np.zeros_like(geo["xm"])
        pk.constraint_rows(geo["xs"], geo["xm"], Ws, Wm, m.X, m.facets, k, geo["proj"].facet, self.active,
                           self.fluid, geo["lam"], geo["pi"], s.area, s.N, geo["stretch"], self.c_n, dt,
                           res_lam, res_pi, gap_row, flux_w, flux_x, q_s)
        geo.update(res_lam=res_lam, res_pi=res_pi, gap_row=gap_row, flux_w=flux_w, flux_x=flux_x, q_s=q_s)

    # ------------------------------------------------------------------------------------- Jacobian
    def jacobian(self, A00, B, C, Z):
        geo = self.state
        dt = float(self.dt.value)
        if self.method == "proposed":
            self._proposed_jacobian(geo, dt, A00, B)
        else:
            self._nts_jacobian(geo, A00, B)
        self._constraint_jacobian(geo, dt, C, Z)

    def _proposed_jacobian(self, geo, dt, A00, B):
        s = self.slave
        IT = PETSc.IntType
        for key in ("s", "m"):
            which, F, coef, dr_dx, ug, ku = geo[f"work_{key}"]
            if len(F) == 0:
                continue
            A00.setValuesRCV(ug, ug, dr_dx * ku[:, :, None], addv=ADD)
            if key == "s":
                B.setValuesRCV(ug, self.lam_index[F], coef * ku[:, :, None], addv=ADD)
                if self.fluid:
                    wg, kw = geo["fluid_s"]
                    B.setValuesRCV(wg, self.pi_index[F], dt * self.fluid_coef["s"] * kw[:, :, None], addv=ADD)
                continue
            # master side: lambda^m_i = N(eta_i) . lambda(slave facet of i): derivatives in the slave lambdas
            # and, through eta_i, in the coordinates of node i and of its slave facet
            e_idx, l_idx = np.nonzero(geo["back_facet"][F] >= 0)
            if len(e_idx) == 0:
                continue
            nodes = F[e_idx, l_idx]
            sf = s.facets[geo["back_facet"][nodes]]
            c_u = coef[e_idx, :, l_idx] * ku[e_idx]                    # d r_u / d lambda^m_i, (nb, nn d)
            rows = ug[e_idx]
            B.setValuesRCV(rows, self.lam_index[sf], c_u[:, :, None] * geo["shape_m"][nodes][:, None, :], addv=ADD)
            cols = _stack(self.u_m[nodes], self.u_s[sf])
            A00.setValuesRCV(rows, cols.astype(IT), c_u[:, :, None] * geo["dlam_m"][nodes][:, None, :], addv=ADD)
            if self.fluid:
                wg, kw = geo["fluid_m"]
                c_w = dt * self.fluid_coef["m"][e_idx, :, l_idx] * kw[e_idx]
                B.setValuesRCV(wg[e_idx], self.pi_index[sf], c_w[:, :, None] * geo["shape_m"][nodes][:, None, :],
                               addv=ADD)
                A00.setValuesRCV(wg[e_idx], cols.astype(IT), c_w[:, :, None] * geo["dpi_m"][nodes][:, None, :],
                                 addv=ADD)

    def _nts_jacobian(self, geo, A00, B):
        nts = geo["nts"]
        kk = nts["nodes"]
        if len(kk) == 0:
            return
        rows_u, keep_u = nts["rows_u"], nts["keep_u"]
        A00.setValuesRCV(rows_u, rows_u, nts["dru_dx"] * keep_u[:, :, None], addv=ADD)
        B.setValuesRCV(rows_u, self.lam_index[kk][:, None], (nts["dru_dlam"] * keep_u)[:, :, None], addv=ADD)
        if self.fluid:
            rows_w, keep_w = nts["rows_w"], nts["keep_w"]
            B.setValuesRCV(rows_w, self.pi_index[kk][:, None], (nts["drw_dpi"] * keep_w)[:, :, None], addv=ADD)
            A00.setValuesRCV(rows_w, rows_u, nts["drw_dx"] * keep_w[:, :, None], addv=ADD)

    def _constraint_jacobian(self, geo, dt, C, Z):
        s, m = self.slave, self.master
        IT = PETSc.IntType
        k = self.owned_nodes
        if len(k) == 0:
            return
        act = self.active[k]
        A = s.area[k]
        lam_rows = self.lam_index[k]
        # diagonal Z entries (explicit zeros on active rows keep the pattern)
        Z.setValuesRCV(lam_rows[:, None], lam_rows[:, None], np.where(act, 0.0, A / self.c_n)[:, None, None],
                       addv=ADD)
        ka = k[act]
        if len(ka):
            F = m.facets[geo["proj"].facet[ka]]
            cols_u = _stack(self.u_s[ka], self.u_m[F]).astype(IT)
            C.setValuesRCV(self.lam_index[ka][:, None], cols_u, geo["gap_row"][act][:, None, :], addv=ADD)
        if not self.fluid:
            return
        pi_rows = self.pi_index[k]
        Z.setValuesRCV(pi_rows[:, None], pi_rows[:, None], np.where(act, 0.0, dt * A)[:, None, None], addv=ADD)
        if len(ka) == 0:
            return
        cols_w = _stack(self.w_s[ka], self.w_m[F]).astype(IT)
        prow = self.pi_index[ka][:, None]
        C.setValuesRCV(prow, cols_w, geo["flux_w"][act][:, None, :], addv=ADD)
        C.setValuesRCV(prow, cols_u, geo["flux_x"][act][:, None, :], addv=ADD)
        # slave stretch: s_j = (sum over its facets of their share of area_j) / A_j
        row_of = np.full(len(s.X), -1)
        row_of[ka] = np.arange(len(ka))
        e_idx, l_idx = np.nonzero(row_of[s.facets] >= 0)
        r = row_of[s.facets[e_idx, l_idx]]
        j = ka[r]
        coef = -dt * A[act][r] * geo["q_s"][act][r] / geo["stretch"][j] / s.area[j]
        cols = _per_facet(self.u_s, s.facets[e_idx])
        C.setValuesRCV(self.pi_index[j][:, None], cols, (coef[:, None] * geo["darea"][e_idx, l_idx])[:, None, :],
                       addv=ADD)

    # ---------------------------------------------------------------------------------------- outputs
    def report(self, z_full):
        geo = self._geometry(z_full)
        s = self.slave
        d = self.gdim
        proj = geo["proj"]
        lam, pi = geo["lam"], geo["pi"]
        lam_max = float(np.abs(lam).max()) if len(lam) else 0.0
        loaded = lam > 1e-10 * lam_max
        width = float(np.sum(s.area[loaded]))
        every = np.arange(len(s.facets))
        force = -self._work(s, geo["xs"], lam, every)[0].reshape(-1, d).sum(axis=0)     # on the slave body
        fluid = -self._work(s, geo["xs"], pi, every)[0].reshape(-1, d).sum(axis=0)
        fls = float(np.dot(fluid, force) / np.dot(force, force)) if np.dot(force, force) > 0 else 0.0
        WN = np.einsum("ji,ji->j", geo["Ws"], s.N) if self.fluid else np.zeros(len(s.X))
        act = self.comm.allreduce(np.where(s.owner_here, self.active, False).astype(int))
        prof = np.column_stack([s.X, geo["xs"], lam, pi, proj.gap, WN, act.astype(float)])
        return {"force": force, "contact_width": width, "fluid_load_support": fls,
                "n_active": int(act.sum()), "profile": prof[np.lexsort(prof[:, :d].T[::-1])],
                "obstacle_d": np.zeros(d), "active_set_changes": self.changes_in_step,
                "frozen_steps": getattr(self, "frozen_steps", 0)}


def _per_facet(nodal, F):
    """(nf, nn * bs) rows of a per-node (n, bs) array at the facets' nodes F (nf, nn)."""
    return nodal[F].reshape(len(F), F.shape[1] * nodal.shape[1])


def _stack(first, rest):
    """(nj, (1 + nn) bs): a slave node's entries (nj, bs) then its facet's (nj, nn, bs)."""
    return np.concatenate([first[:, None, :], rest], axis=1).reshape(len(first), (1 + rest.shape[1]) * first.shape[1])
