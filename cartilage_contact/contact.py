"""Lagrange-multiplier contact of biphasic tissue against rigid impermeable obstacles.

Unknowns appended to the bulk system (the constraint block z): at every slave node j the normal contact
traction lambda_j (MPa, compression positive, the mixture's) and the contact fluid pressure pi_j (MPa); and the
rigid obstacle's translation d (mm, gdim components, each prescribed or force controlled).

    R_u += - int_gs lambda_h (du . n_m) da          (slave facets, current configuration, Gauss quadrature)
    R_w += dt int_Gs pi_h (dW . N) dA               (nominal flux: a boundary fluid pressure, as p_hat)
    C_j  = A_j [lambda_j / c_n - max(0, lambda_j / c_n - g_j)]   semi-smooth complementarity (gap g_j)
    D_j  = dt A_j W_j . N_j (active: impermeable obstacle)  or  dt A_j pi_j (inactive: free draining)
    R_d  = F_contact_on_obstacle + F_applied (force control),  or  s (d - d_prescribed(t))

lambda_h = sum_j N_j lambda_j with the displacement's shape functions on the slave surface (the paper's
choice). The obstacle normal n_m is taken at each quadrature point, so the tangent holds the obstacle
curvature and the moving projection point. A_j is the reference tributary area of node j (row scaling only),
c_n = E / h the complementarity scale (changes the active-set test, never the solution).

Needs Lagrange displacement and flux of degree 1 (elements = "paper", the paper's Q1-Q1-DG0): the multipliers
share the surface nodes of u and W. 2D (segments) here; 3D facets come with the deformable pairs.
"""

from dataclasses import dataclass, field

import numba
import numpy as np
from dolfinx import fem
from mpi4py import MPI
from petsc4py import PETSc

from cartilage_contact import contact_geometry as cg

GAUSS = {n: np.polynomial.legendre.leggauss(n) for n in (2, 3, 4)}


# ------------------------------------------------------------------------------------------- obstacles

def make_obstacle(spec, gdim):
    """obstacle(x (n, gdim) mm, d (gdim,) mm) -> contact_geometry.ObstacleGap, from a scene's obstacle table."""
    shape = spec["shape"]
    if shape == "plane":
        return lambda x, d: cg.plane_obstacle(x, spec["point"], spec["normal"], d)
    if shape in ("circle", "cylinder"):
        if gdim == 2:
            return lambda x, d: cg.circle_obstacle(x, spec["centre"], spec["radius"], d)
        return lambda x, d: cg.cylinder_obstacle(x, spec["centre"], spec["radius"], spec["axis"], d)
    if shape == "sphere":
        return lambda x, d: cg.sphere_obstacle(x, spec["centre"], spec["radius"], d)
    raise ValueError(f"unknown obstacle shape {shape!r}")


# ------------------------------------------------------------------------------------- slave surface

@dataclass
class SlaveSurface:
    """The slave nodes and facets a rank works on (2D: 2-node segments of a Q1 surface).

    nodes: local block dofs of u (= of W) of the slave nodes present on this rank; owned: which are owned;
    facets: (nf, 2) indices into nodes, the slave facets of this rank's owned cells; X: (ns, gdim) reference
    coordinates; N: (ns, gdim) reference outward unit normals (tributary average); area: (ns,) reference
    tributary areas (all ranks summed); facet_normal: (nf, gdim); gnode: (ns,) global slave-node numbers.
    """
    nodes: np.ndarray
    owned: np.ndarray
    facets: np.ndarray
    X: np.ndarray
    N: np.ndarray
    area: np.ndarray
    facet_normal: np.ndarray
    gnode: np.ndarray
    n_owned: int
    n_global: int
    node_offset: int


def owned_facets(tm, V, name):
    """The facets of the named group that belong to this rank's owned cells (each facet integrated once, by
    the rank owning its cell): a list of (local block dofs of the facet's nodes in the facet's reference order,
    centre of its cell (mm)), and the dof coordinates (n, gdim) of V."""
    msh = tm.mesh
    tdim, gdim = msh.topology.dim, msh.geometry.dim
    msh.topology.create_connectivity(tdim - 1, tdim)
    msh.topology.create_connectivity(tdim, tdim - 1)
    f2c = msh.topology.connectivity(tdim - 1, tdim)
    c2f = msh.topology.connectivity(tdim, tdim - 1)
    n_owned_cells = msh.topology.index_map(tdim).size_local
    layout = V.dofmap.dof_layout
    x_dofs = V.tabulate_dof_coordinates()[:, :gdim]
    facets = []
    for f in tm.facets(name):
        c = f2c.links(f)[0]
        if c >= n_owned_cells:
            continue
        lf = int(np.flatnonzero(c2f.links(c) == f)[0])
        cell_dofs = V.dofmap.cell_dofs(c)
        facets.append((cell_dofs[layout.entity_closure_dofs(tdim - 1, lf)], x_dofs[cell_dofs].mean(axis=0)))
    return facets, x_dofs


def slave_surface(tm, V, name):
    msh = tm.mesh
    gdim = msh.geometry.dim
    if gdim != 2:
        raise NotImplementedError("rigid contact is 2D (plane strain) for now; 3D facets come with issue 8")
    facets, x_dofs = owned_facets(tm, V, name)
    nodes = np.unique(np.concatenate([d for d, _ in facets])) if facets else np.zeros(0, dtype=np.int32)
    where = {int(d): i for i, d in enumerate(nodes)}
    fac = np.array([[where[int(d)] for d in dofs] for dofs, _ in facets], dtype=np.int64).reshape(-1, 2)
    X = x_dofs[nodes] if len(nodes) else np.zeros((0, gdim))
    # reference facet normals pointing out of the body; nodal tributary areas and normals
    fn = np.zeros((len(fac), gdim))
    N = np.zeros((len(nodes), gdim))
    area_local = np.zeros(len(nodes))
    for e, (dofs, centre) in enumerate(facets):
        a, b = fac[e]
        t = X[b] - X[a]
        L = np.linalg.norm(t)
        n = np.array([t[1], -t[0]]) / L
        if np.dot(n, 0.5 * (X[a] + X[b]) - centre) < 0:
            n = -n
        fn[e] = n
        for j in (a, b):
            N[j] += 0.5 * L * n
            area_local[j] += 0.5 * L
    imap = V.dofmap.index_map
    owned = nodes < imap.size_local
    # sum tributary areas and normals over ranks through a scalar/vector function on V
    acc = fem.Function(V)
    arr = acc.x.array.reshape(-1, gdim)
    arr[nodes] = N
    acc.x.scatter_reverse(_add())
    acc.x.scatter_forward()
    N = arr[nodes].copy()
    arr[:] = 0.0
    arr[nodes, 0] = area_local
    acc.x.scatter_reverse(_add())
    acc.x.scatter_forward()
    area = arr[nodes, 0].copy()
    N /= np.maximum(np.linalg.norm(N, axis=1), 1e-300)[:, None]
    # global slave-node numbering: owners number their nodes, ghosts learn theirs by a forward scatter
    comm = msh.comm
    n_owned = int(owned.sum())
    offset = comm.exscan(n_owned) or 0
    n_global = comm.allreduce(n_owned)
    arr[:] = -1.0
    arr[nodes[owned], 0] = offset + np.arange(n_owned)
    acc.x.scatter_forward()
    gnode = arr[nodes, 0].astype(np.int64)
    # order owned nodes first so that local owned index i <-> global offset + i
    order = np.argsort(np.where(owned, gnode, n_global + np.arange(len(nodes))), kind="stable")
    inverse = np.empty_like(order)
    inverse[order] = np.arange(len(order))
    return SlaveSurface(nodes[order], owned[order], inverse[fac] if len(fac) else fac, X[order], N[order],
                        area[order], fn, gnode[order], n_owned, n_global, offset)


def _add():
    from dolfinx import la

    return la.InsertMode.add


# ------------------------------------------------------------------------------------------- kernels

@numba.njit(cache=True)
def slave_side_2d(facets, x, lam, qn, qH, gw, gN, r, dr_dlam, dr_dx, dr_dd):
    """Slave-side contact virtual work on 2-node segments, current configuration.

    facets (nf, 2); x (ns, 2) current nodal coordinates (mm); lam (ns,) nodal lambda (MPa);
    qn (nf, nq, 2), qH (nf, nq, 2, 2): obstacle normal and d n / d x at the quadrature points;
    gw (nq,), gN (nq, 2): Gauss weights and shape values on [-1, 1].
    Out (added to): r (nf, 2, 2) nodal force residual -int lam_h N_k n da; dr_dlam (nf, 2, 2, 2);
    dr_dx (nf, 2, 2, 2, 2) [node k, comp i, node m, comp c]; dr_dd (nf, 2, 2, 2) [k, i, comp of d].
    """
    nf = facets.shape[0]
    nq = gw.shape[0]
    for e in range(nf):
        a = facets[e, 0]
        b = facets[e, 1]
        t0 = x[b, 0] - x[a, 0]
        t1 = x[b, 1] - x[a, 1]
        L = np.sqrt(t0 * t0 + t1 * t1)
        t0 /= L
        t1 /= L
        for q in range(nq):
            w = gw[q]
            Na = gN[q, 0]
            Nb = gN[q, 1]
            da = 0.5 * L * w
            lh = Na * lam[a] + Nb * lam[b]
            # d(da)/dx_m: node a -> -w/2 t, node b -> +w/2 t
            dda0 = (-0.5 * w * t0, -0.5 * w * t1)
            dda1 = (0.5 * w * t0, 0.5 * w * t1)
            for k in range(2):
                Nk = Na if k == 0 else Nb
                for i in range(2):
                    ni = qn[e, q, i]
                    r[e, k, i] -= lh * Nk * ni * da
                    dr_dlam[e, k, i, 0] -= Na * Nk * ni * da
                    dr_dlam[e, k, i, 1] -= Nb * Nk * ni * da
                    for c in range(2):
                        Hic = qH[e, q, i, c]
                        dr_dx[e, k, i, 0, c] -= lh * Nk * (Hic * Na * da + ni * dda0[c])
                        dr_dx[e, k, i, 1, c] -= lh * Nk * (Hic * Nb * da + ni * dda1[c])
                        dr_dd[e, k, i, c] += lh * Nk * Hic * da


def fluid_side_2d(facets, X, facet_normal, order=2):
    """dt-free reference-configuration block int_Gs N_j N_k N_i dA: (nf, 2 [k], 2 [i], 2 [j])."""
    gx, gw = GAUSS[order]
    out = np.zeros((len(facets), 2, 2, 2))
    for e, (a, b) in enumerate(facets):
        L = np.linalg.norm(X[b] - X[a])
        for xi, w in zip(gx, gw):
            N = np.array([(1 - xi) / 2, (1 + xi) / 2])
            out[e] += 0.5 * L * w * np.einsum("k,i,j->kij", N, facet_normal[e], N)
    return out


# ------------------------------------------------------------------------------------- the plug-in

@dataclass
class Motion:
    """Rigid obstacle motion per component: 'displacement' (mm) or 'force' (N; N/mm in plane strain),
    each value times its amplitude(t)."""
    control: list
    value: np.ndarray
    amplitude: object


@dataclass
class RigidContact:
    """Contact of one slave surface with one rigid impermeable obstacle (a constraint plug-in)."""
    surface: SlaveSurface
    obstacle: object
    motion: Motion
    c_n: float
    u: fem.Function
    W: fem.Function
    dt: fem.Constant
    gdim: int
    u_bc_mask: np.ndarray = None      # local unrolled u dofs under Dirichlet conditions
    w_bc_mask: np.ndarray = None
    d0: np.ndarray = None             # obstacle translation where the run starts (first touch)
    fluid: bool = True                # False: the slave body has no fluid; pi = 0 everywhere
    t: float = 0.0
    active: np.ndarray = None
    active_changed: bool = True
    state: dict = field(default_factory=dict)

    def __post_init__(self):
        s = self.surface
        comm = self.comm
        self.ns_owned = s.n_owned
        self.n_d = self.gdim if comm.rank == 0 else 0
        self.n_local = 2 * s.n_owned + self.n_d
        sizes = comm.allgather(self.n_local)
        self.z_start = int(np.sum(sizes[:comm.rank]))
        self.z_size = int(np.sum(sizes))
        starts = np.cumsum([0] + sizes[:-1])
        ns_by_rank = comm.allgather(s.n_owned)
        node_starts = np.cumsum([0] + ns_by_rank[:-1])
        # global z index of lambda / pi of a global slave node, and of d (on rank 0)
        owner = np.searchsorted(node_starts, s.gnode, side="right") - 1
        within = s.gnode - node_starts[owner]
        IT = PETSc.IntType
        self.lam_index = (starts[owner] + within).astype(IT)
        self.pi_index = (starts[owner] + np.asarray(ns_by_rank)[owner] + within).astype(IT)
        self.d_index = (starts[0] + 2 * ns_by_rank[0] + np.arange(self.gdim)).astype(IT)
        self.active = np.zeros(s.n_owned, dtype=bool)
        self.changes_in_step = 0
        self.fluid_block = fluid_side_2d(s.facets, s.X, s.facet_normal)
        gx, gw = GAUSS[3]
        self.gw = gw
        self.gN = np.stack([(1 - gx) / 2, (1 + gx) / 2], axis=1)
        if self.d0 is None:
            self.d0 = np.zeros(self.gdim)
        self.d = self.d0.copy()
        k = len(self.surface.facets)
        X = self.surface.X
        lengths = np.linalg.norm(X[self.surface.facets[:, 1]] - X[self.surface.facets[:, 0]], axis=1) if k else []
        self.h_ref = self.comm.allreduce(float(np.sum(lengths))) / max(self.comm.allreduce(k), 1)

    @property
    def comm(self):
        return self.u.function_space.mesh.comm

    # ---- global indices of the bulk unknowns at the slave nodes (set by the system)
    def bind(self, u_global, w_global):
        """u_global/w_global: functions from local unrolled dofs of u / W to global rows of the bulk block."""
        gd = self.gdim
        idx = self.surface.nodes[:, None] * gd + np.arange(gd)[None, :]
        self.u_global = np.asarray(u_global(idx), dtype=PETSc.IntType)
        self.w_global = np.asarray(w_global(idx), dtype=PETSc.IntType)
        self._keep_u = self.u_bc_mask[idx]
        self._keep_w = self.w_bc_mask[idx]
        total_area = self.comm.allreduce(float(self.surface.area[:self.surface.n_owned].sum()))
        self.d_scale = self.c_n * total_area      # prescribed-position rows, scaled like force rows

    def coupling(self):
        """The solver's preallocation hint (see ContactPair.coupling): a rigid obstacle couples no bodies; its
        constraint rows hold a node's gdim + 1 entries (the force rows are denser and grow)."""
        return np.zeros(0, dtype=np.int64), 0, 4 * self.gdim + 8

    # ---- state
    def set_time(self, t):
        """Start of a step (or of a retried step): reset the count of active-set changes."""
        self.t = t
        self.changes_in_step = 0

    def _current(self, z_full):
        s = self.surface
        gd = self.gdim
        x = s.X + self.u.x.array.reshape(-1, gd)[s.nodes]
        W = self.W.x.array.reshape(-1, gd)[s.nodes]
        lam = z_full[self.lam_index]
        pi = z_full[self.pi_index]
        d = z_full[self.d_index]
        return x, W, lam, pi, d

    def prescribed_d(self, t):
        return self.d0 + self.motion.value * self.motion.amplitude(t)

    def force_components(self):
        return np.array([c == "force" for c in self.motion.control])

    def initial_z(self):
        """Multipliers zero, obstacle at d0 (+ its prescribed motion at t)."""
        z = np.zeros(self.n_local)
        if self.comm.rank == 0:
            z[2 * self.ns_owned:] = self.d
        return z

    def update_active(self, x, lam, d):
        """Semi-smooth active set at owned nodes; keeps the closest node active under force control."""
        s = self.surface
        k = s.n_owned
        gap = self.obstacle(x[:k], d).gap if k else np.zeros(0)
        active = lam[:k] / self.c_n - gap > 0
        if self.force_components().any() and np.any(self.motion.value * self.motion.amplitude(self.t) != 0):
            n_active = self.comm.allreduce(int(active.sum()))
            if n_active == 0:   # first touch: the obstacle cannot be in equilibrium without contact
                gmin = gap.min() if k else np.inf
                gall = self.comm.allreduce(gmin, op=MPI.MIN)
                if k and gmin == gall:
                    active[int(np.argmin(gap))] = True
        changed = self.comm.allreduce(int(np.any(active != self.active)))
        self.active_changed = bool(changed)
        self.changes_in_step += self.active_changed
        self.active = active
        return gap

    # ---- residual
    def residual(self, z_full, b_bulk, b_z):
        s = self.surface
        gd = self.gdim
        dt = float(self.dt.value)
        x, W, lam, pi, d = self._current(z_full)
        gap = self.update_active(x, lam, d)
        k = s.n_owned
        q = self._quadrature(x, d)
        r = np.zeros((len(s.facets), 2, gd))
        self._kernel_out = (r, np.zeros((len(s.facets), 2, gd, 2)), np.zeros((len(s.facets), 2, gd, 2, gd)),
                            np.zeros((len(s.facets), 2, gd, gd)))
        slave_side_2d(s.facets, x, lam, q.normal.reshape(len(s.facets), -1, gd),
                      q.d2g_dx2.reshape(len(s.facets), -1, gd, gd), self.gw, self.gN, *self._kernel_out)
        # bulk rows: contact forces on u, contact fluid pressure on W
        rows_u = self.u_global[s.facets].reshape(-1)
        vals_u = r.reshape(-1) * self._keep_u[s.facets].reshape(-1)
        b_bulk.setValues(rows_u, vals_u, addv=PETSc.InsertMode.ADD_VALUES)
        rw = dt * np.einsum("ekij,ej->eki", self.fluid_block, pi[s.facets])
        rows_w = self.w_global[s.facets].reshape(-1)
        b_bulk.setValues(rows_w, rw.reshape(-1) * self._keep_w[s.facets].reshape(-1),
                         addv=PETSc.InsertMode.ADD_VALUES)
        # constraint rows at owned nodes
        A = s.area[:k]
        act = self.active
        c_lam = np.where(act, A * gap, A * lam[:k] / self.c_n)
        flux_rows = act & self.fluid
        c_pi = np.where(flux_rows, dt * A * np.einsum("ji,ji->j", W[:k], s.N[:k]), dt * A * pi[:k])
        b_z.setValues(self.lam_index[:k], c_lam, addv=PETSc.InsertMode.ADD_VALUES)
        b_z.setValues(self.pi_index[:k], c_pi, addv=PETSc.InsertMode.ADD_VALUES)
        # obstacle rows: force balance (force control) or prescribed position, on rank 0's d entries
        force_on_obstacle = r.sum(axis=(0, 1))
        b_z.setValues(self.d_index, self._d_rows_residual(force_on_obstacle, d), addv=PETSc.InsertMode.ADD_VALUES)
        self.state.update(x=x, W=W, lam=lam, pi=pi, d=d, gap=gap)

    def _d_rows_residual(self, force_on_obstacle, d):
        out = np.zeros(self.gdim)
        fc = self.force_components()
        applied = self.motion.value * self.motion.amplitude(self.t)
        for i in range(self.gdim):
            if fc[i]:   # every rank adds its facets' share; PETSc sums them in the row
                out[i] = force_on_obstacle[i] + (applied[i] if self.comm.rank == 0 else 0.0)
            elif self.comm.rank == 0:
                out[i] = self.d_scale * (d[i] - self.prescribed_d(self.t)[i])
        return out

    def _quadrature(self, x, d):
        s = self.surface
        xa, xb = x[s.facets[:, 0]], x[s.facets[:, 1]]
        xq = (xa[:, None, :] * self.gN[None, :, 0, None] + xb[:, None, :] * self.gN[None, :, 1, None])
        return self.obstacle(xq.reshape(-1, self.gdim), d)

    # ---- Jacobian
    def jacobian(self, A00, B, C, Z):
        """Adds K_c to A00 and fills the coupling blocks (after residual() at the same state)."""
        s = self.surface
        gd = self.gdim
        dt = float(self.dt.value)
        r, dr_dlam, dr_dx, dr_dd = self._kernel_out
        ADD = PETSc.InsertMode.ADD_VALUES
        IT = PETSc.IntType
        F = s.facets
        nf = len(F)
        if nf:
            ru = self.u_global[F].reshape(nf, 2 * gd)
            kr = self._keep_u[F].reshape(nf, 2 * gd)[:, :, None]
            _rcv(A00, ru, ru, dr_dx.reshape(nf, 2 * gd, 2 * gd) * kr, addv=ADD)
            _rcv(B, ru, self.lam_index[F], dr_dlam.reshape(nf, 2 * gd, 2) * kr, addv=ADD)
            d_cols = np.broadcast_to(self.d_index, (nf, gd)).astype(IT)
            _rcv(B, ru, d_cols, dr_dd.reshape(nf, 2 * gd, gd) * kr, addv=ADD)
            rw = self.w_global[F].reshape(nf, 2 * gd)
            kw = self._keep_w[F].reshape(nf, 2 * gd)[:, :, None]
            _rcv(B, rw, self.pi_index[F], dt * self.fluid_block.reshape(nf, 2 * gd, 2) * kw, addv=ADD)
            # obstacle force rows: d(sum of the facet forces)/d(x, lambda, d); explicit zeros keep the pattern
            fc = self.force_components()
            for i in range(gd):
                on = 1.0 if fc[i] else 0.0
                row = np.full((nf, 1), self.d_index[i], dtype=IT)
                _rcv(C, row, ru, on * dr_dx[:, :, i].sum(axis=1).reshape(nf, 1, 2 * gd), addv=ADD)
                _rcv(Z, row, self.lam_index[F], on * dr_dlam[:, :, i].sum(axis=1).reshape(nf, 1, 2), addv=ADD)
                _rcv(Z, row, d_cols, on * dr_dd[:, :, i].sum(axis=1).reshape(nf, 1, gd), addv=ADD)
        k = s.n_owned
        if k:
            x, d = self.state["x"], self.state["d"]
            n = self.obstacle(x[:k], d).normal
            A = s.area[:k]
            act = self.active[:k]
            flux = act & self.fluid
            lam_rows, pi_rows = self.lam_index[:k, None], self.pi_index[:k, None]
            # columns of Dirichlet dofs keep their values (the bulk rows are fixed)
            _rcv(C, lam_rows, self.u_global[:k], (np.where(act, A, 0.0)[:, None] * n)[:, None, :], addv=ADD)
            _rcv(Z, lam_rows, lam_rows, np.where(act, 0.0, A / self.c_n)[:, None, None], addv=ADD)
            _rcv(Z, lam_rows, np.broadcast_to(self.d_index, (k, gd)).astype(IT),
                           (-np.where(act, A, 0.0)[:, None] * n)[:, None, :], addv=ADD)
            _rcv(C, pi_rows, self.w_global[:k], (np.where(flux, dt * A, 0.0)[:, None] * s.N[:k])[:, None, :],
                           addv=ADD)
            _rcv(Z, pi_rows, pi_rows, np.where(flux, 0.0, dt * A)[:, None, None], addv=ADD)
        if self.comm.rank == 0:
            fc = self.force_components()
            for i in range(gd):
                if not fc[i]:
                    Z.setValues([self.d_index[i]], [self.d_index[i]], [self.d_scale], addv=ADD)
                else:
                    Z.setValues([self.d_index[i]], [self.d_index[i]], [0.0], addv=ADD)

    # ---- outputs
    def report(self, z_full):
        """Contact force on the body (N, or N/mm in plane strain), contact width (mm; area in 3D), fluid load
        support (share of the contact force carried by the fluid pressure), and the slave-node profile
        (columns PROFILE_COLUMNS), evaluated at the current state."""
        s = self.surface
        k = s.n_owned
        x, W, lam, pi, d = self._current(z_full)
        gap = self.obstacle(x[:k], d).gap if k else np.zeros(0)
        active = (lam[:k] / self.c_n - gap > 0) | (np.abs(gap) < 1e-12 * self.h_ref)
        force = self._resultant(x, lam, d)
        fluid = self._resultant(x, pi, d)
        fls = float(np.dot(fluid, force) / np.dot(force, force)) if np.dot(force, force) > 0 else 0.0
        lam_max = self.comm.allreduce(float(lam[:k].max()) if k else 0.0, op=MPI.MAX)
        loaded = lam[:k] > 1e-10 * lam_max          # round-off multipliers do not count as contact
        width = self.comm.allreduce(float(np.sum(s.area[:k][loaded])))
        prof = np.column_stack([s.X[:k], x[:k], lam[:k], pi[:k], gap, np.einsum("ji,ji->j", W[:k], s.N[:k]),
                                active.astype(float)])
        prof = np.concatenate(self.comm.allgather(prof))
        return {"force": force, "contact_width": width, "fluid_load_support": fls,
                "n_active": self.comm.allreduce(int(active.sum())), "profile": prof[np.argsort(prof[:, 0])],
                "obstacle_d": d.copy(), "active_set_changes": self.changes_in_step}

    def _resultant(self, x, values, d):
        """int_gs values_h n_m da: the resultant (on the body) of a nodal normal traction field."""
        s = self.surface
        if len(s.facets) == 0:
            return self.comm.allreduce(np.zeros(self.gdim))
        q = self._quadrature(x, d)
        r = np.zeros((len(s.facets), 2, self.gdim))
        dummy = (np.zeros((len(s.facets), 2, self.gdim, 2)), np.zeros((len(s.facets), 2, self.gdim, 2, self.gdim)),
                 np.zeros((len(s.facets), 2, self.gdim, self.gdim)))
        slave_side_2d(s.facets, x, values, q.normal.reshape(len(s.facets), -1, self.gdim),
                      q.d2g_dx2.reshape(len(s.facets), -1, self.gdim, self.gdim), self.gw, self.gN, r, *dummy)
        return -self.comm.allreduce(r.sum(axis=(0, 1)))


def _rcv(M, R, C, V, addv=None):
    """M.setValuesRCV with the C-contiguous arrays PETSc needs."""
    IT = PETSc.IntType
    M.setValuesRCV(np.ascontiguousarray(R, dtype=IT), np.ascontiguousarray(C, dtype=IT), np.ascontiguousarray(V),
                   addv=addv)


def profile_columns(gdim):
    """Columns of a slave-node profile: reference and current coordinates (mm), lambda (MPa), pi (MPa),
    gap (mm), W.N (nominal normal fluid flux, mm/s), active (1/0)."""
    ref = ["X", "Y", "Z"][:gdim]
    cur = ["x", "y", "z"][:gdim]
    return ref + cur + ["lambda", "pi", "gap", "WN", "active"]


def bc_keep_mask(bcs, V):
    """1.0 for the local unrolled dofs of V not under one of the Dirichlet conditions bcs (all on V or its
    sub-spaces), 0.0 for those that are: contact terms are not added to constrained rows."""
    n = (V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts) * V.dofmap.index_map_bs
    keep = np.ones(n)
    for bc in bcs:
        keep[bc.dof_indices()[0]] = 0.0
    return keep


def first_touch(obstacle, X, d0, direction, tol=1e-12):
    """The translation d0 + s e (s >= 0 along the unit load direction e) at which the obstacle first
    touches the slave nodes X: min gap = 0 (bisection; the gap decreases as the obstacle advances)."""
    e = np.asarray(direction, float) / np.linalg.norm(direction)
    gmin = lambda s: obstacle(X, d0 + s * e).gap.min()   # noqa: E731
    g0 = gmin(0.0)
    if g0 <= 0:
        return d0
    lo, hi = 0.0, g0
    while gmin(hi) > 0:
        hi *= 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if gmin(mid) > 0 else (lo, mid)
        if hi - lo < tol * max(1.0, hi):
            break
    return d0 + hi * e
