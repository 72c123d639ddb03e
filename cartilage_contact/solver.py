"""PETSc SNES Newton on the blocked bulk system, with room for contact multiplier blocks.

The bulk unknowns (u, W, p of every body) form one blocked AIJ matrix assembled from UFL. Constraint
plug-ins (contact, later issues) append their own unknowns: then the Jacobian is a MatNest
[[K_bulk + K_c, B^T], [B, C]] and the SNES vector a flat MPI vector with the nest's layout (VecNest norms
are wrong in parallel). Without plug-ins the AIJ is used directly: no nest overhead for bulk-only scenes.

Linear (small-strain) systems run SNES as `ksponly` (one solve a step) and keep the factorization while the
matrix key (the step size) is unchanged. Nonlinear systems reuse the MUMPS symbolic analysis automatically
while the sparsity pattern is unchanged.
"""

import time
from dataclasses import dataclass, field

import numpy as np
from dolfinx import fem
from dolfinx.fem.petsc import (assemble_matrix_block, assemble_vector_block, create_matrix_block,
                               create_vector_block)
from petsc4py import PETSc

LINEAR_SOLVERS = {"mumps": "mumps", "superlu_dist": "superlu_dist", "petsc": "petsc", "iterative": None}

# The iterative option: FGMRES on the Jacobian (as one AIJ matrix), preconditioned by a Schur-complement
# fieldsplit over the primal unknowns (u, W) and the constraint-like ones (p and the contact multipliers):
# the u-W-p bulk block is itself a saddle point (zero p-p block), so the split is (u, W) | (p, lambda, pi),
# not bulk | multipliers. (u, W): one multiplicative sweep, GAMG on u (rigid-body near-null space; SSOR inside
# its Chebyshev smoother, eigenvalue estimates with 20 % headroom: with the default Jacobi smoother the GAMG
# cycle went indefinite on the 213k-dof joint, bone 1000x stiffer than cartilage, and FGMRES stagnated at 0.7
# of the residual; with SSOR 17-89 iterations) then Jacobi on W (a weighted mass matrix); Schur complement:
# selfp (A11 - A10 diag(A00)^-1 A01, an AIJ matrix) with block-Jacobi ILU(0). Every option can be overridden
# through solver.petsc_options.
ITERATIVE_OPTIONS = {
    "ksp_type": "fgmres", "ksp_rtol": 1e-8, "ksp_atol": 1e-50, "ksp_max_it": 1000, "ksp_gmres_restart": 100,
    "pc_type": "fieldsplit", "pc_fieldsplit_type": "schur", "pc_fieldsplit_schur_fact_type": "full",
    "pc_fieldsplit_schur_precondition": "selfp",
    "fieldsplit_uw_ksp_type": "preonly", "fieldsplit_uw_pc_type": "fieldsplit",
    "fieldsplit_uw_pc_fieldsplit_type": "multiplicative",
    "fieldsplit_uw_fieldsplit_u_ksp_type": "preonly", "fieldsplit_uw_fieldsplit_u_pc_type": "gamg",
    "fieldsplit_uw_fieldsplit_u_mg_levels_pc_type": "sor",
    "fieldsplit_uw_fieldsplit_u_mg_levels_esteig_ksp_max_it": 30,
    "fieldsplit_uw_fieldsplit_u_mg_levels_ksp_chebyshev_esteig": "0,0.1,0,1.2",
    "fieldsplit_uw_fieldsplit_w_ksp_type": "preonly", "fieldsplit_uw_fieldsplit_w_pc_type": "jacobi",
    "fieldsplit_dual_ksp_type": "preonly", "fieldsplit_dual_pc_type": "bjacobi",
    "fieldsplit_dual_sub_pc_type": "ilu",
}


@dataclass
class Timers:
    """Wall time (s) per phase, accumulated over a run."""
    jit: float = 0.0
    assemble_residual: float = 0.0
    assemble_jacobian: float = 0.0
    linear_solve: float = 0.0
    contact: float = 0.0         # contact search, projection and multiplier blocks
    newton: float = 0.0          # whole Newton solves (assembly + linear solves)
    output: float = 0.0
    counts: dict = field(default_factory=dict)

    def add(self, phase, seconds):
        setattr(self, phase, getattr(self, phase) + seconds)
        self.count(phase)

    def count(self, name, n=1):
        self.counts[name] = self.counts.get(name, 0) + n

    def as_dict(self):
        keys = ("jit", "assemble_residual", "assemble_jacobian", "contact", "linear_solve", "newton", "output")
        return {k: getattr(self, k) for k in keys} | {"counts": dict(self.counts)}


_prefix_counter = [0]


class BlockSystem:
    """Residual/Jacobian callbacks of a blocked nonlinear system and the SNES that solves it."""

    def __init__(self, residuals, jacobian, unknowns, bcs, linear=False, options=None, timers=None,
                 constraint=None):
        self.timers = timers or Timers()
        t0 = time.perf_counter()
        self.F = fem.form(residuals)
        self.J = fem.form(jacobian)
        self.timers.add("jit", time.perf_counter() - t0)
        self.unknowns = unknowns
        self.bcs = bcs
        self.constraint = constraint
        self.linear = linear and constraint is None    # contact makes any scene nonlinear (active set)
        self.iterative = (options or {}).get("linear_solver") == "iterative"
        self.A00 = create_matrix_block(self.J)
        self.b_bulk = create_vector_block(self.F)
        self.x_bulk = self.b_bulk.duplicate()
        if constraint is None:
            self.A, self.b, self.x = self.A00, self.b_bulk, self.x_bulk
        else:
            self._make_nest(constraint)
        self.matrix_key = None      # linear systems: reassemble only when this changes
        self._pc_reset = True       # the PC has not been set up since it was created or reset
        self._assembled_key = object()
        self.norms = []
        self.block_norms = []
        self.rtol = (options or {}).get("rtol", 1e-9)
        self.atol = (options or {}).get("atol", 1e-12)
        self.max_it = (options or {}).get("max_it", 25)
        sizes = [f.x.petsc_vec.getLocalSize() for f in unknowns]
        if constraint is not None:
            sizes.append(constraint.n_local)
        self.block_ranges = list(zip(np.cumsum([0] + sizes[:-1]), np.cumsum(sizes)))
        self.P = self.A
        if self.iterative and constraint is not None:
            # fieldsplit needs the Jacobian as one AIJ matrix (its splits cut through the bulk block): an empty
            # one now (assembling the nest's blocks empty would lose their preallocation), filled from the nest
            # by every Jacobian evaluation
            self.P = PETSc.Mat().createAIJ((self.A.getSizes()), nnz=0, comm=self.A.getComm())
            self.P.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
            self.P.assemble()
        self._splits_set = False     # the fieldsplit's index sets are set (PETSc's reset destroys them)
        self._splits = None
        self.snes = self._make_snes(options or {})

    def _make_nest(self, con):
        """MatNest [[K_bulk + K_c, B], [C, Z]] and a flat vector with its layout [bulk owned | z owned]."""
        import dolfinx.cpp.la.petsc as cpp_petsc

        comm = self.A00.getComm()
        # deformable pairs couple nodes of different bodies: their entries lie outside the bulk pattern
        # (_ContactStiffness merges them; this only allows it)
        self.A00.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        n_b = self.x_bulk.getLocalSize()
        n_z = con.n_local
        self.n_bulk = n_b
        self.z = con.initial_z()

        # global bulk indices of u and W at the slave nodes
        lg = self.A00.getLGMap()[0]
        iss = cpp_petsc.create_index_sets([(f.function_space.dofmap.index_map, f.function_space.dofmap.index_map_bs)
                                           for f in self.unknowns])
        def to_global(field):
            def apply(idx):
                idx = np.asarray(idx)
                if idx.size == 0:
                    return idx.astype(np.int64)
                return lg.apply(iss[field].indices[idx.ravel()].astype(np.int32)).reshape(idx.shape)
            return apply

        u_global, w_global = to_global(0), to_global(1)     # local unrolled dofs of u / W -> global rows
        con.bind(u_global, w_global)
        # the multiplier blocks are preallocated per row (the rows the contact couples get room); the bulk
        # block's contact entries go through _ContactStiffness (see there)
        rows, extra, z_row = con.coupling()
        r0, r1 = self.A00.getOwnershipRange()
        rows = np.unique(rows[(rows >= r0) & (rows < r1)]) - r0
        self.K_c = _ContactStiffness(self.A00)
        room = np.zeros(n_b, dtype=PETSc.IntType)
        room[rows] = extra
        self.B = _aij(comm, n_b, n_z, np.maximum(room, 1))
        self.C = _aij(comm, n_z, n_b, np.full(n_z, z_row, dtype=PETSc.IntType))
        self.Z = _aij(comm, n_z, n_z, np.full(n_z, 4, dtype=PETSc.IntType))
        self.b_z = PETSc.Vec().createMPI((n_z, PETSc.DECIDE), comm=comm)
        self.A = PETSc.Mat().createNest([[self.A00, self.B], [self.C, self.Z]], comm=comm)
        self.x = PETSc.Vec().createMPI((n_b + n_z, PETSc.DECIDE), comm=comm)
        self.b = self.x.duplicate()

    # ---- vector <-> Functions
    def _scatter_to_functions(self, x):
        offset = 0
        arr = x.getArray(readonly=True)
        for f in self.unknowns:
            n = f.x.petsc_vec.getLocalSize()
            f.x.array[:n] = arr[offset:offset + n]
            f.x.scatter_forward()
            offset += n
        if self.constraint is not None:
            self.z = arr[offset:].copy()

    def functions_to_vector(self, x=None):
        x = x or self.x
        arr = x.getArray()
        offset = 0
        for f in self.unknowns:
            n = f.x.petsc_vec.getLocalSize()
            arr[offset:offset + n] = f.x.array[:n]
            offset += n
        if self.constraint is not None:
            arr[offset:] = self.z
        else:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        return x

    def z_full(self):
        """The constraint unknowns of all ranks, in global order (small: gathered on every rank)."""
        comm = self.A.getComm().tompi4py()
        return np.concatenate(comm.allgather(self.z))

    def save(self):
        return [f.x.array.copy() for f in self.unknowns] + ([self.z.copy()] if self.constraint else [])

    def restore(self, saved):
        for f, a in zip(self.unknowns, saved):
            f.x.array[:] = a
        if self.constraint is not None:
            self.z = saved[-1].copy()

    # ---- SNES callbacks
    def residual(self, snes, x, b):
        t0 = time.perf_counter()
        if self.constraint is None:
            x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
            self._scatter_to_functions(x)
            with b.localForm() as bl:
                bl.set(0.0)
            assemble_vector_block(b, self.F, self.J, bcs=self.bcs, x0=x, alpha=-1.0)
            self.timers.add("assemble_residual", time.perf_counter() - t0)
            return
        xa = x.getArray(readonly=True)
        self.x_bulk.getArray()[:] = xa[:self.n_bulk]
        self.x_bulk.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        self._scatter_to_functions(x)
        with self.b_bulk.localForm() as bl:
            bl.set(0.0)
        assemble_vector_block(self.b_bulk, self.F, self.J, bcs=self.bcs, x0=self.x_bulk, alpha=-1.0)
        self.timers.add("assemble_residual", time.perf_counter() - t0)
        t1 = time.perf_counter()
        self.b_z.zeroEntries()
        self.constraint.residual(self.z_full(), self.b_bulk, self.b_z)
        self.b_bulk.assemble()
        self.b_z.assemble()
        ba = b.getArray()
        ba[:self.n_bulk] = self.b_bulk.getArray(readonly=True)
        ba[self.n_bulk:] = self.b_z.getArray(readonly=True)
        self.timers.add("contact", time.perf_counter() - t1)

    def jacobian(self, snes, x, A, P):
        if not (self.linear and self.matrix_key == self._assembled_key):   # else PETSc keeps the factors
            self._assemble_jacobian()
        if self.iterative and not self._splits_set:
            self._set_up_fieldsplit()        # after a PC reset too (linear-solve time: outside the timers)

    def _assemble_jacobian(self):
        t0 = time.perf_counter()
        self.A00.zeroEntries()
        assemble_matrix_block(self.A00, self.J, bcs=self.bcs, diagonal=1.0)
        self.A00.assemble()
        self._assembled_key = self.matrix_key
        self.timers.add("assemble_jacobian", time.perf_counter() - t0)
        if self.constraint is not None:
            t1 = time.perf_counter()
            for M in (self.B, self.C, self.Z):
                M.zeroEntries()
            self.constraint.jacobian(self.K_c, self.B, self.C, self.Z)
            self.K_c.add_to_matrix()
            for M in (self.A00, self.B, self.C, self.Z):
                M.assemble()
            self.A.assemble()
            # New contact pairs (sliding) add nonzeros; the nest does not tell the LU that its pattern
            # changed, so drop the factorization then: the next solve redoes the symbolic analysis.
            # A changed active set also changes rows fundamentally (gap row <-> multiplier row): the reused
            # factors would make a poor preconditioner, so refactor then too.
            nnz = sum(int(M.getInfo()["nz_used"]) for M in (self.A00, self.B, self.C, self.Z))
            active = np.asarray(self.constraint.active)
            moved = getattr(self, "_factored_active", None)
            moved = moved is None or moved.shape != active.shape or bool(np.any(moved != active))
            moved = bool(self.A.getComm().tompi4py().allreduce(int(moved)))
            pc = self.snes.getKSP().getPC()
            new_pattern = nnz != getattr(self, "_nnz", None)
            if self.iterative:
                self._copy_to_aij(new_pattern)
            if new_pattern:
                if getattr(self, "_nnz", None) is not None:
                    pc.reset()                       # new pattern: symbolic analysis and factorization
                    self._splits_set = False         # (a reset fieldsplit forgets its index sets)
                self._nnz = nnz
                self._factored_active = active.copy()
            elif moved and not self._pc_reset:
                self.timers.add("contact", time.perf_counter() - t1)
                pc.setReusePreconditioner(False)     # same pattern: a numeric refactorization now
                pc.setUp()                           # (linear-solve time, not contact time)
                t1 = time.perf_counter()
                self._factored_active = active.copy()
            # a reset PC is set up by the coming linear solve; from then on it can be refactored here
            self._pc_reset = False
            self.timers.add("contact", time.perf_counter() - t1)

    # ---- the iterative option
    def _copy_to_aij(self, new_pattern):
        """The nest's values into the AIJ matrix P (kept as one object: the SNES and the PC hold it)."""
        if not new_pattern:
            self.A.convert("aij", out=self.P)
            return
        fresh = self.A.convert("aij", out=PETSc.Mat())
        self.P.zeroEntries()
        self.P.axpy(1.0, fresh, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        self.P.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        fresh.destroy()

    def _field_sets(self):
        """Index sets (global rows of P) of the splits: (u, W) and (p, multipliers); and, within the (u, W)
        block's own numbering, u and W."""
        comm = self.P.getComm()
        r0 = self.P.getOwnershipRange()[0]
        n_u, n_w = (f.x.petsc_vec.getLocalSize() for f in self.unknowns[:2])
        n = self.P.getLocalSize()[0]

        def rows(start, stop):
            return PETSc.IS().createGeneral(np.arange(start, stop, dtype=PETSc.IntType), comm=comm)
        uw_start = comm.tompi4py().exscan(n_u + n_w) or 0   # the (u, W) block's rows: ranks in order
        return (rows(r0, r0 + n_u + n_w), rows(r0 + n_u + n_w, r0 + n),
                rows(uw_start, uw_start + n_u), rows(uw_start + n_u, uw_start + n_u + n_w))

    def _rigid_body_modes(self):
        """The near-null space of elasticity (translations, rotations) on the owned u dofs, for GAMG."""
        V = self.unknowns[0].function_space
        gdim = V.mesh.geometry.dim
        n = V.dofmap.index_map.size_local
        X = V.tabulate_dof_coordinates()[:n, :gdim]
        modes = [np.zeros((n, gdim)) for _ in range(3 if gdim == 2 else 6)]
        for i in range(gdim):
            modes[i][:, i] = 1.0
        for k, (i, j) in enumerate([(0, 1)] if gdim == 2 else [(0, 1), (1, 2), (2, 0)]):
            modes[gdim + k][:, i], modes[gdim + k][:, j] = -X[:, j], X[:, i]
        comm = self.P.getComm()
        mpi = comm.tompi4py()
        basis = []                      # orthonormal (PETSc's null-space object expects it): Gram-Schmidt
        for m in modes:
            m = m.ravel()
            for q in basis:
                m = m - mpi.allreduce(float(q @ m)) * q
            basis.append(m / np.sqrt(mpi.allreduce(float(m @ m))))
        vecs = []
        for m in basis:
            v = PETSc.Vec().createMPI((n * gdim, PETSc.DECIDE), comm=comm)
            v.getArray()[:] = m
            vecs.append(v)
        return PETSc.NullSpace().create(vectors=vecs, comm=comm)

    def _set_up_fieldsplit(self):
        """Define the splits and set the PC up, here: the inner (u | W) split can only be named after the outer
        one has made its sub-solvers. Again after every PC reset (PCReset_FieldSplit destroys the splits)."""
        ksp = self.snes.getKSP()
        pc = ksp.getPC()
        if self._splits is None:             # fixed layout and reference coordinates: made once
            self._splits = self._field_sets()
            self._splits[2].compose("nearnullspace", self._rigid_body_modes())
        uw, dual, u, w = self._splits
        pc.setFieldSplitIS(("uw", uw), ("dual", dual))
        ksp.setOperators(self.P, self.P)
        pc.setUp()
        pc.getFieldSplitSubKSP()[0].getPC().setFieldSplitIS(("u", u), ("w", w))
        self._splits_set = True

    # ---- SNES set-up
    def _make_snes(self, opts):
        comm = self.A.getComm()
        snes = PETSc.SNES().create(comm)
        _prefix_counter[0] += 1
        prefix = f"cc{_prefix_counter[0]}_"
        snes.setOptionsPrefix(prefix)
        self.A.setOptionsPrefix(prefix)   # MUMPS reads its mat_mumps_* options through the matrix prefix
        o = PETSc.Options()
        # one linear solve a step only when it is exact (LU); an iterative solve is checked by the Newton test
        one_solve = self.linear and not self.iterative
        o[prefix + "snes_type"] = "ksponly" if one_solve else "newtonls"
        if not one_solve:
            o[prefix + "snes_linesearch_type"] = opts.get("linesearch", "basic")
        o[prefix + "snes_rtol"] = opts.get("rtol", 1e-9)
        o[prefix + "snes_atol"] = opts.get("atol", 1e-12)
        o[prefix + "snes_stol"] = 0.0
        o[prefix + "snes_max_it"] = opts.get("max_it", 25)
        o[prefix + "snes_divergence_tolerance"] = -1
        o[prefix + "ksp_type"] = "preonly"
        if not self.linear:
            # a step's later Newton iterations reuse the factors of its first one: GMRES on the exact Jacobian,
            # preconditioned by that LU, converges in a few iterations and keeps Newton's quadratic rate
            # (the factorization is most of an iteration's cost). A new pattern (contact pairs) refactors.
            o[prefix + "snes_lag_preconditioner"] = 1000
            o[prefix + "ksp_type"] = "gmres"
            o[prefix + "ksp_gmres_restart"] = 100
            o[prefix + "ksp_rtol"] = 1e-12
            o[prefix + "ksp_atol"] = 1e-50
            o[prefix + "ksp_max_it"] = 100
        solver = LINEAR_SOLVERS[opts.get("linear_solver", "mumps")]
        if solver is None:
            for name, value in ITERATIVE_OPTIONS.items():
                o[prefix + name] = value
        else:
            o[prefix + "pc_type"] = "lu"
            o[prefix + "pc_factor_mat_solver_type"] = solver
        if solver == "mumps":
            o[prefix + "mat_mumps_icntl_14"] = 100   # workspace headroom (percent)
            o[prefix + "mat_mumps_icntl_24"] = 1     # detect null pivots instead of failing
        for item in opts.get("petsc_options", []):   # the scene's own options override the defaults
            name, value = item.split("=", 1)
            o[prefix + name] = value
        u_pc = prefix + "fieldsplit_uw_fieldsplit_u_pc_type"
        if solver is None and o.getString(u_pc, "gamg") != "gamg":
            for name in ITERATIVE_OPTIONS:           # GAMG's own settings would be left unused (and reported)
                if name.startswith("fieldsplit_uw_fieldsplit_u_mg_"):
                    o.delValue(prefix + name)
        snes.setFromOptions()
        snes.setFunction(self.residual, self.b)
        snes.setJacobian(self.jacobian, self.P, self.P)
        snes.setMonitor(lambda s, it, norm: self.norms.append(norm))
        if not one_solve:
            snes.setConvergenceTest(self._converged)
        return snes

    def _converged(self, snes, it, norms_xyf):
        """Blockwise test: every field's residual is below rtol times the largest it had in this step, or
        below atol. A global norm would let the dt-scaled flux block hide an unconverged displacement."""
        r = snes.getFunction()[0].getArray(readonly=True)
        local = np.array([np.dot(r[a:b], r[a:b]) for a, b in self.block_ranges])
        norms = np.sqrt(self.A.getComm().tompi4py().allreduce(local))
        if not np.all(np.isfinite(norms)):
            return PETSc.SNES.ConvergedReason.DIVERGED_FNORM_NAN
        self._ref = norms if it == 0 else np.maximum(self._ref, norms)
        self.block_norms.append(norms)
        settled = self.constraint is None or not self.constraint.active_changed
        small = np.all((norms <= self.rtol * self._ref) | (norms <= self.atol))
        if small and not settled and getattr(self.constraint, "correct_frozen", lambda: False)():
            # converged on a frozen active set that breaks the contact conditions: corrected; the residual
            # at this point with the corrected set drives the next iteration
            self.residual(snes, snes.getSolution(), snes.getFunction()[0])
            return PETSc.SNES.ConvergedReason.ITERATING
        if settled and small:
            return (PETSc.SNES.ConvergedReason.CONVERGED_FNORM_ABS if it == 0
                    else PETSc.SNES.ConvergedReason.CONVERGED_FNORM_RELATIVE)
        if it >= self.max_it:
            return PETSc.SNES.ConvergedReason.DIVERGED_MAX_IT
        return PETSc.SNES.ConvergedReason.ITERATING

    def solve(self):
        """One Newton solve from the current Functions; returns (converged, iterations, residual norms)."""
        self.norms = []
        self.block_norms = []
        self.functions_to_vector()
        t0 = time.perf_counter()
        assembly0 = self.timers.assemble_residual + self.timers.assemble_jacobian + self.timers.contact
        try:
            self.snes.solve(None, self.x)
            reason = self.snes.getConvergedReason()
        except PETSc.Error as e:
            if e.__cause__ is not None:    # a bug in a Python callback: never hide it as a "failed step"
                raise e.__cause__
            reason = -100   # a PETSc failure inside the solve, e.g. a factorization on NaNs
        newton = time.perf_counter() - t0
        self.timers.add("newton", newton)
        self.timers.count("krylov_iterations", self.snes.getLinearSolveIterations())
        assembly = self.timers.assemble_residual + self.timers.assemble_jacobian + self.timers.contact - assembly0
        self.timers.add("linear_solve", newton - assembly)   # factorizations, triangular solves, SNES
        ok = reason > 0
        if reason == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE and self.iterative:
            ksp = self.snes.getKSP()
            reason = (f"the iterative linear solver did not converge (KSP reason {ksp.getConvergedReason()} after "
                      f"{ksp.getIterationNumber()} iterations); it needs every body held apart from contact "
                      "(a body carried by one or two contact nodes, e.g. at first touch under load control, "
                      "slows it most): use solver.linear_solver = 'mumps' if memory allows, or start the scene in "
                      "contact or displacement-controlled")
        if ok:
            self._scatter_to_functions(self.x)
        else:
            # a failed factorization leaves the PC failed: start the retried (shorter) step from a clean LU
            self.snes.getKSP().getPC().reset()
            self._pc_reset = True
            self._splits_set = False
        return ok, self.snes.getIterationNumber(), list(self.norms), reason

    def destroy(self):
        for obj in (self.snes, self.A, self.b, self.x):
            obj.destroy()


def _aij(comm, rows, cols, nnz):
    """An AIJ matrix preallocated with nnz (per local row) entries in each of its diagonal and off-diagonal
    parts; more may be inserted (at a cost)."""
    n_cols = comm.tompi4py().allreduce(cols)
    d_nnz = np.minimum(nnz, cols).astype(PETSc.IntType)           # PETSc refuses more than a row can hold
    o_nnz = np.minimum(nnz, n_cols - cols).astype(PETSc.IntType)
    M = PETSc.Mat().createAIJ(((rows, None), (cols, None)), nnz=(d_nnz, o_nnz if comm.size > 1 else 0), comm=comm)
    M.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
    M.setUp()
    return M


class _ContactStiffness:
    """Collects the contact plug-in's bulk-block entries (it calls setValuesRCV on this as on a Mat) and adds
    them to the bulk matrix A. While their pattern is the one already merged into A they are inserted
    directly; a new pattern (new pairs while sliding) is first merged as a matrix of its own (preallocated
    exactly by a MATPREALLOCATOR pass, then MatAXPY with a different pattern: one O(nnz) rebuild), because
    entries inserted beyond a row's preallocation make PETSc copy the whole matrix, once per overflowing row."""

    def __init__(self, A):
        self.A = A
        self.lgmaps = A.getLGMap()
        self.blocks = []
        self.signature = None

    def setValuesRCV(self, R, C, V, addv=None):
        self.blocks.append((np.ascontiguousarray(R, dtype=PETSc.IntType), np.ascontiguousarray(C, dtype=PETSc.IntType),
                            np.ascontiguousarray(V, dtype=PETSc.ScalarType)))

    def add_to_matrix(self):
        A, blocks = self.A, self.blocks
        self.blocks = []
        IT = PETSc.IntType
        rows = np.concatenate([np.repeat(R[:, :, None], C.shape[1], axis=2).ravel() for R, C, _ in blocks] or [np.zeros(0, IT)])
        cols = np.concatenate([np.repeat(C[:, None, :], R.shape[1], axis=1).ravel() for R, C, _ in blocks] or [np.zeros(0, IT)])
        n = A.getSize()[1]
        keys = np.unique(rows.astype(np.int64) * n + cols)
        signature = (len(keys), hash(keys.tobytes()))
        # every rank takes the same branch (the merge is collective), new if any rank's pattern is new
        new_pattern = bool(A.getComm().tompi4py().allreduce(int(signature != self.signature)))
        if not new_pattern:
            for R, C, V in blocks:
                A.setValuesRCV(R, C, V, addv=PETSc.InsertMode.ADD_VALUES)
            return
        comm = A.getComm()
        P = PETSc.Mat().create(comm=comm)         # MATPREALLOCATOR: counts the entries (any rank's rows)
        P.setSizes(A.getSizes())
        P.setType(PETSc.Mat.Type.PREALLOCATOR)
        P.setUp()
        K = PETSc.Mat().create(comm=comm)
        K.setSizes(A.getSizes())
        K.setType(PETSc.Mat.Type.AIJ)
        for M in (P, K):
            if M is K:
                P.preallocatorPreallocate(K, fill=True)
            for R, C, V in blocks:
                M.setValuesRCV(R, C, V, addv=PETSc.InsertMode.ADD_VALUES)
            M.assemble()
        P.destroy()
        A.assemble()
        A.axpy(1.0, K, structure=PETSc.Mat.Structure.DIFFERENT_NONZERO_PATTERN)
        A.setLGMap(*self.lgmaps)          # the merged matrix keeps the bulk assembly's local numbering
        A.setOption(PETSc.Mat.Option.NEW_NONZERO_ALLOCATION_ERR, False)
        K.destroy()
        self.signature = signature


def convergence_rate(norms):
    """Observed order of Newton's convergence: the largest q = log(r_k+1/r_k) / log(r_k/r_k-1) over
    consecutive decreasing residual norms above the round-off floor (2e-13 of the largest norm).

    The largest, because the first ratios mix in the load increment and the last may sit on round-off;
    a Newton with a wrong tangent gives q ~ 1 throughout."""
    import math

    r = [n for n in norms if n > 2e-13 * max(norms, default=0.0)]
    qs = []
    for a, b, c in zip(r, r[1:], r[2:]):
        if a > b > c:
            qs.append(math.log(c / b) / math.log(b / a))
    return max(qs) if qs else float("nan")
