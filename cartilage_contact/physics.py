"""Bulk biphasic u-w-p weak form (Chen, Chen & Hisada 2005, Eq. 12), in UFL.

Unknowns per body: solid displacement u (mm), the *nominal* relative fluid flux W = J F^-1 w (fluid volume per
unit reference area per second, mm/s; w = phi_f (v_f - v_s) is the spatial flux), pore pressure p (MPa).
The pull-back makes the fluid terms linear in W and fits H(div) elements on the reference mesh:

    J div_x w = Div W,   w . n da = W . N dA,   J w . k^-1 w = W . C W / (k J).

Backward Euler over one step dt, residuals (R_w scaled by dt, R_p by -1, so the small-strain system is
symmetric):

    R_u = int P_s(F) : Grad du - p J F^-T : Grad du dX - int_Gt du . t_hat dA
    R_w = dt [ int dW . C W / (k(J) J) - (Div dW) p dX + int_Gp p_hat dW . N dA ]
    R_p = - int dp [ (J - J_n) + dt Div W ] dX

Small-strain option: F = I in the geometry, J - J_n = div(u - u_n), sigma = C : eps; linear, one solve a step.
Units: mm, N, MPa, s; k in mm^4/(N s).
"""

from dataclasses import dataclass

import basix.ufl
import ufl
from dolfinx import fem

SOLID_MODELS = ("linear_elastic", "saint_venant_kirchhoff", "neo_hookean", "holmes_mow")
PERMEABILITY_MODELS = ("constant", "holmes_mow", "none")
ELEMENT_FAMILIES = ("stable", "paper")


def lame(E, nu):
    """Lame constants (lambda, mu) in MPa from Young's modulus E (MPa) and Poisson ratio nu."""
    return E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


# ---------------------------------------------------------------------------------------------- elements

def element_names(family, cell):
    """(u, W, p) element descriptions of a family on a cell type.

    stable: P2/Q2 u, Raviart-Thomas (H(div)) W, DG0 p (no early-time pressure oscillation);
    paper:  Q1 u, Q1 W, DG0 p on quadrilaterals/hexahedra (the 4/8-node elements of the paper).
    """
    if family == "paper":
        if cell not in ("quadrilateral", "hexahedron"):
            raise ValueError(f"elements = 'paper' (Q1-Q1-DG0) needs quadrilateral or hexahedron cells, not {cell}; "
                             "use elements = 'stable' on simplices (P1-P1-DG0 has a spurious pressure mode)")
        return ("Lagrange", 1), ("Lagrange", 1), ("DG", 0)
    if family == "stable":
        rt = {"quadrilateral": "RTCF", "triangle": "RT", "hexahedron": "NCF", "tetrahedron": "N1F"}[cell]
        return ("Lagrange", 2), (rt, 1), ("DG", 0)
    raise ValueError(f"elements must be one of {ELEMENT_FAMILIES} (got {family!r})")


def quadrature_degree(family):
    """Quadrature degree of the bulk integrals: 2x2(x2) Gauss for Q1, 3x3(x3) (degree 4) for P2/Q2 u.

    UFL's estimate for the hyperelastic Jacobians (logs, inverses, exponentials) exceeds 60; a fixed degree
    that integrates the polynomial part exactly keeps assembly ~50x cheaper at no loss of convergence order."""
    return {"paper": 2, "stable": 4}[family]


def measures(msh, family, cell_tags=None, facet_tags=None):
    """(dx, ds) with the family's quadrature degree."""
    md = {"quadrature_degree": quadrature_degree(family)}
    return (ufl.Measure("dx", domain=msh, subdomain_data=cell_tags, metadata=md),
            ufl.Measure("ds", domain=msh, subdomain_data=facet_tags, metadata=md))


@dataclass
class Spaces:
    V: object   # displacement
    W: object   # nominal relative fluid flux
    Q: object   # pore pressure
    family: str
    w_is_hdiv: bool


def make_spaces(msh, family):
    cell = msh.topology.cell_name()
    gdim = msh.geometry.dim
    (fu, du), (fw, dw), (fp, dp) = element_names(family, cell)
    V = fem.functionspace(msh, basix.ufl.element(fu, cell, du, shape=(gdim,)))
    hdiv = fw != "Lagrange"
    W = fem.functionspace(msh, basix.ufl.element(fw, cell, dw) if hdiv
                          else basix.ufl.element(fw, cell, dw, shape=(gdim,)))
    Q = fem.functionspace(msh, basix.ufl.element(fp, cell, dp, discontinuous=True))
    return Spaces(V, W, Q, family, hdiv)


# ------------------------------------------------------------------------------------------ kinematics

def as_3d(A, gdim):
    """Embed a plane-strain 2x2 tensor as 3x3 with a unit out-of-plane entry (for F)."""
    if gdim == 3:
        return A
    return ufl.as_matrix([[A[0, 0], A[0, 1], 0], [A[1, 0], A[1, 1], 0], [0, 0, 1]])


def in_plane(P, gdim):
    if gdim == 3:
        return P
    return ufl.as_matrix([[P[0, 0], P[0, 1]], [P[1, 0], P[1, 1]]])


def deformation_gradient(u):
    return ufl.Identity(len(u)) + ufl.grad(u)


# ------------------------------------------------------------------------------------------- materials

def strain_energy(F3, solid):
    """Drained solid strain energy per reference volume (MPa) of a 3x3 deformation gradient."""
    lam, mu = lame(solid["E"], solid["nu"])
    C = F3.T * F3
    J = ufl.det(F3)
    I1 = ufl.tr(C)
    model = solid["model"]
    if model == "saint_venant_kirchhoff":
        E = 0.5 * (C - ufl.Identity(3))
        return 0.5 * lam * ufl.tr(E) ** 2 + mu * ufl.inner(E, E)
    if model == "neo_hookean":
        return 0.5 * mu * (I1 - 3) - mu * ufl.ln(J) + 0.5 * lam * ufl.ln(J) ** 2
    if model == "holmes_mow":  # FEBio's form
        beta = solid["beta"]
        I2 = 0.5 * (I1 ** 2 - ufl.inner(C, C))
        HA = lam + 2 * mu
        Q = beta / HA * ((2 * mu - lam) * (I1 - 3) + lam * (I2 - 3) - HA * ufl.ln(J ** 2))
        return 0.5 * HA / (2 * beta) * (ufl.exp(Q) - 1)
    raise ValueError(f"solid model {model!r} has no strain energy for large deformation; "
                     f"use one of {SOLID_MODELS[1:]} (or kinematics = 'small_strain')")


def first_piola(u, solid):
    """Nominal stress P_s = dPsi/dF of the solid skeleton (MPa), in the dimension of the mesh."""
    gdim = len(u)
    F3 = ufl.variable(as_3d(deformation_gradient(u), gdim))
    return in_plane(ufl.diff(strain_energy(F3, solid), F3), gdim)


def small_strain_stress(u, solid):
    lam, mu = lame(solid["E"], solid["nu"])
    eps = ufl.sym(ufl.grad(u))
    return lam * ufl.tr(eps) * ufl.Identity(len(u)) + 2 * mu * eps


def permeability(J, perm):
    """Spatial isotropic permeability k(J) in mm^4/(N s)."""
    if perm["model"] == "constant":
        return perm["k"]
    if perm["model"] == "holmes_mow":
        phi0, alpha, M = perm["phi0"], perm["alpha"], perm["M"]
        return perm["k"] * ((J - phi0) / (1 - phi0)) ** alpha * ufl.exp(0.5 * M * (J ** 2 - 1))
    raise ValueError(f"permeability model must be one of {PERMEABILITY_MODELS}")


# ------------------------------------------------------------------------------------------ weak form

@dataclass
class BulkState:
    u: fem.Function
    W: fem.Function
    p: fem.Function
    u_n: fem.Function
    dt: fem.Constant


def make_state(spaces, msh):
    u, W, p = (fem.Function(S, name=n) for S, n in ((spaces.V, "u"), (spaces.W, "W"), (spaces.Q, "p")))
    u_n = fem.Function(spaces.V, name="u_n")
    return BulkState(u, W, p, u_n, fem.Constant(msh, 1.0))


def bulk_residuals(state, bodies, small_strain, loads=(), fluid_pressures=()):
    """[R_u, R_w, R_p] and R_u without external loads (for reactions).

    bodies: [(dx measure restricted to the body, solid dict, permeability dict)].
    loads: [(ds, kind, value)]: kind 'traction' (value: UFL vector, nominal MPa) or 'pressure'
           (value: UFL scalar, MPa, a follower load on the current surface in large deformation).
    fluid_pressures: [(ds, p_hat)]: prescribed boundary fluid pressure (MPa); free draining is p_hat = 0
           and needs no term.
    """
    u, W, p, u_n, dt = state.u, state.W, state.p, state.u_n, state.dt
    du = ufl.TestFunction(u.function_space)
    dW = ufl.TestFunction(W.function_space)
    dp = ufl.TestFunction(p.function_space)
    msh = u.function_space.mesh
    N = ufl.FacetNormal(msh)
    R_int = R_w = R_p = 0
    for dx, solid, perm in bodies:
        if perm["model"] == "none":      # elastic body: no fluid terms (its W and p are fixed to zero)
            if small_strain:
                R_int += ufl.inner(small_strain_stress(u, solid), ufl.sym(ufl.grad(du))) * dx
            else:
                R_int += ufl.inner(first_piola(u, solid), ufl.grad(du)) * dx
            continue
        if small_strain:
            R_int += ufl.inner(small_strain_stress(u, solid), ufl.sym(ufl.grad(du))) * dx
            R_int -= p * ufl.div(du) * dx
            R_w += dt * (ufl.inner(dW, W) / permeability(1.0, perm) - ufl.div(dW) * p) * dx
            R_p -= dp * (ufl.div(u - u_n) + dt * ufl.div(W)) * dx
        else:
            F = deformation_gradient(u)
            J, Jn = ufl.det(F), ufl.det(deformation_gradient(u_n))
            C = F.T * F
            R_int += ufl.inner(first_piola(u, solid) - p * J * ufl.inv(F).T, ufl.grad(du)) * dx
            R_w += dt * (ufl.inner(dW, C * W) / (permeability(J, perm) * J) - ufl.div(dW) * p) * dx
            R_p -= dp * ((J - Jn) + dt * ufl.div(W)) * dx
    R_u = R_int
    for ds, kind, value in loads:
        if kind == "traction":
            R_u -= ufl.inner(value, du) * ds
        elif kind == "pressure":
            if small_strain:
                R_u += value * ufl.inner(N, du) * ds
            else:
                F = deformation_gradient(u)
                R_u += value * ufl.inner(ufl.det(F) * ufl.inv(F).T * N, du) * ds
        else:
            raise ValueError(f"unknown load kind {kind!r}")
    for ds, p_hat in fluid_pressures:
        R_w += dt * p_hat * ufl.inner(dW, N) * ds
    # no body with fluid: W and p are fixed to zero; zero forms keep the blocks (and their diagonals)
    zero = fem.Constant(msh, 0.0)
    if isinstance(R_w, int):
        R_w = zero * ufl.inner(dW, W) * ufl.dx
    if isinstance(R_p, int):
        R_p = zero * dp * p * ufl.dx
    return [R_u, R_w, R_p], R_int


def jacobian_blocks(residuals, unknowns):
    """The UFL Jacobian blocks d R_i / d x_j, with None for structurally zero blocks."""
    J = []
    for R in residuals:
        row = []
        for x in unknowns:
            d = ufl.algorithms.expand_derivatives(ufl.derivative(R, x, ufl.TrialFunction(x.function_space)))
            row.append(None if d.empty() else d)
        J.append(row)
    return J
