"""Pure geometry of the contact module: candidate search, closest-point projection, gap linearization and
analytic rigid obstacles (method.md sections 3-6; Chen, Chen & Hisada 2005, E21-E22, E43, E52-E53).

Flat numba kernels over numpy arrays; no dolfinx here. Units: lengths in mm (gaps, radii, coordinates);
everything else is dimensionless (local coordinates, normals) or a length derivative (1/mm for curvatures).

Conventions
-----------
Master surface
    ``xm`` (num_nodes, gdim) float64 node coordinates (current configuration), ``facets`` (num_facets, nn)
    int64 node indices, one facet type per array:

    * gdim 2, nn 2: 2-node segment (x_a, x_b); xi in [-1, 1], N = ((1 - xi)/2, (1 + xi)/2).
    * gdim 3, nn 3: linear triangle (x_0, x_1, x_2); (xi, eta) with xi, eta >= 0, xi + eta <= 1,
      N = (1 - xi - eta, xi, eta).
    * gdim 3, nn 4: bilinear quad, nodes in CYCLIC order (x_0, x_1, x_2, x_3) at (xi, eta) = (-1, -1), (1, -1),
      (1, 1), (-1, 1), N_i = (1 + xi_i xi)(1 + eta_i eta)/4. DOLFINx/basix number quad vertices in tensor order
      ((0,0), (1,0), (0,1), (1,1)): convert with ``tensor_to_cyclic_quads``.

    Local coordinates are returned as arrays of length tdim = gdim - 1. Facet edges are numbered k = 0..nn-1
    from local node k to local node (k + 1) % nn (every edge of all three facet types is a straight segment).

Normal (outward normal of the master body, n_m)
    * 2D: t = x_b - x_a, n = (t_y, -t_x)/|t|: the master body lies on the LEFT of a -> b, i.e. a boundary
      traversed counter-clockwise around the master body has outward normals.
    * 3D: n = t_1 x t_2 / |t_1 x t_2|, t_alpha = dx/dxi_alpha: facet nodes counter-clockwise seen from outside.
    ``orient_facets`` reorders facets so that their normals point away from given interior points.

Gap
    g = (x_s - x_m) . n_m, positive when open, negative when penetrated (method.md section 3).
    When the closest point lies inside a facet, n_m is the facet normal there. When it is clamped to a facet
    edge or vertex (region EDGE/VERTEX), n_m is the direction of x_s - x_m (signed so that it agrees with the
    facet's outward side) and g = +-|x_s - x_m|: the signed distance. This makes g, x_m and n_m identical
    whichever of the neighbours sharing that edge/vertex is picked, and continuous when the slave point moves
    from a facet's interior region into the edge/vertex region (there x_s - x_m is parallel to the facet
    normal). It assumes neighbouring facet normals differ by less than 90 degrees (the sign of g at a vertex
    is taken from the picked facet). If |x_s - x_m| < 1e-10 x facet size in a clamped region (slave point on
    the edge), the direction is undefined: the facet normal is used and the 1/g curvature terms are omitted.

Stacked pair coordinates (node-to-segment pair: slave point + one master facet)
    X = [x_s, x_1, ..., x_nn] (node-major, length m = gdim (1 + nn)), X[gdim k + j] = component j of pair node
    k (k = 0 the slave point, k >= 1 the facet nodes in facet order). With A = [I, -N_1 I, ..., -N_nn I]
    (gdim x m): dg/dX = n^T A (E52) in every region (envelope theorem: the xi-variation drops out).
    Second derivative: d2g/dX2 = A^T dn/dX + sum_alpha b_alpha (x) dxi_alpha/dX, b_alpha = d(A^T n)/dxi_alpha
    = [0, -dN_1/dxi_alpha n, ...]. dxi/dX comes from the implicit derivative of the projection's stationarity
    (x_s - x_m) . t_alpha = 0 (closed form: 1x1 for segments, 2x2 for triangles/quads, with the quad's
    curvature term (x_s - x_m) . x_,12 in the 2x2 matrix); dn/dX from the facet normal's dependence on its
    tangents (E45-E51) plus the xi-motion; in edge/vertex regions n = (x_s - x_m)/g gives
    dn/dX = ((I - n n^T) A - e (x) ds/dX)/g. All results are exact (no finite differences); the facet-wise
    Newton is only used to find xi.

Regions (``region`` arrays): REGION_NONE (-1, no candidate within the search radius), REGION_FACE (0),
REGION_EDGE (1, 3D only), REGION_VERTEX (2).

Entry points
------------
Per Newton iteration (Python level; numpy in, numpy/NamedTuple out):
    bmin, bmax = facet_bboxes(xm, facets)
    grid = build_bucket_grid(bmin, bmax, suggest_cell_size(bmin, bmax, radius))   # rebuild if needs_rebuild
    cand = candidates(x_slave, grid, radius)                                      # CSR (offsets, indices)
    proj = project_points(x_slave, xm, facets, cand, previous_facet)              # facet, xi, x_m, n, g, region
    lin = pairs_linearization(x_slave, xm, facets, proj.facet)                    # dg, d2g, dxi, dn per pair
    plane_obstacle / circle_obstacle / cylinder_obstacle / sphere_obstacle        # rigid obstacles
njit kernels to call from numba assembly code (buffers passed in, no allocation per pair):
    closest_point_on_facet, gap_and_normal, pair_linearization_into, shape_functions, facet_kind,
    candidates_kernel, project_points_kernel, pairs_linearization_kernel, needs_rebuild.
Convenience (allocating, Python): project_on_facet, pair_linearization, gap_gradient, gap_hessian,
xi_gradient, normal_gradient, segment_gap_hessian (the closed 2D form, an independent check),
orient_facets, tensor_to_cyclic_quads. (Thin wrappers are plain Python on purpose: every njit entry point
re-links and re-optimises its callees, ~1 s each on a cold cache.)
"""

import math
from typing import NamedTuple

import numba
import numpy as np

REGION_NONE = -1
REGION_FACE = 0
REGION_EDGE = 1
REGION_VERTEX = 2

KIND_SEGMENT = 0
KIND_TRIANGLE = 1
KIND_QUAD = 2

TIE_RTOL = 1e-12        # candidates whose distances agree to this (relative) are ties: deterministic tie-break
_RADIAL_ATOL = 1e-10    # |x_s - x_m| below this x facet size in an edge/vertex region: direction undefined
_WORK = 32              # scratch floats per projection (kept outside the loops: no allocation per pair)

# Reference coordinates of the facet nodes, [kind, local node, alpha] (frozen as constants by numba).
_REF = np.array([
    [[-1.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 0.0]],      # segment
    [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]],       # triangle
    [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],   # quad (cyclic)
])
_QSX = np.array([-1.0, 1.0, 1.0, -1.0])
_QSY = np.array([-1.0, -1.0, 1.0, 1.0])


# ----------------------------------------------------------------------------------------------------------
# Small helpers
# ----------------------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def facet_kind(gdim, nn):
    """KIND_SEGMENT (gdim 2, 2 nodes), KIND_TRIANGLE (3, 3), KIND_QUAD (3, 4), or -1 if unsupported."""
    if gdim == 2 and nn == 2:
        return KIND_SEGMENT
    if gdim == 3 and nn == 3:
        return KIND_TRIANGLE
    if gdim == 3 and nn == 4:
        return KIND_QUAD
    return -1


def _check_kind(gdim, nn):
    k = facet_kind(gdim, nn)
    if k < 0:
        raise ValueError(f"unsupported master facets: gdim {gdim} with {nn} nodes per facet "
                         "(need 2D 2-node segments, 3D 3-node triangles or 3D 4-node quads)")
    return k


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def _i64(a):
    return np.ascontiguousarray(a, dtype=np.int64)


@numba.njit(cache=True)
def shape_functions(kind, xi, N, dN, d2N):
    """Fill N (nn,), dN (nn, tdim) = dN/dxi, d2N (nn, tdim, tdim) at local coordinates xi (tdim,)."""
    if kind == KIND_SEGMENT:
        N[0] = 0.5 * (1.0 - xi[0])
        N[1] = 0.5 * (1.0 + xi[0])
        dN[0, 0] = -0.5
        dN[1, 0] = 0.5
        d2N[0, 0, 0] = 0.0
        d2N[1, 0, 0] = 0.0
    elif kind == KIND_TRIANGLE:
        N[0] = 1.0 - xi[0] - xi[1]
        N[1] = xi[0]
        N[2] = xi[1]
        dN[0, 0] = -1.0
        dN[0, 1] = -1.0
        dN[1, 0] = 1.0
        dN[1, 1] = 0.0
        dN[2, 0] = 0.0
        dN[2, 1] = 1.0
        for i in range(3):
            for a in range(2):
                for b in range(2):
                    d2N[i, a, b] = 0.0
    else:
        for i in range(4):
            sx = _QSX[i]
            sy = _QSY[i]
            N[i] = 0.25 * (1.0 + sx * xi[0]) * (1.0 + sy * xi[1])
            dN[i, 0] = 0.25 * sx * (1.0 + sy * xi[1])
            dN[i, 1] = 0.25 * sy * (1.0 + sx * xi[0])
            d2N[i, 0, 0] = 0.0
            d2N[i, 1, 1] = 0.0
            d2N[i, 0, 1] = 0.25 * sx * sy
            d2N[i, 1, 0] = 0.25 * sx * sy


@numba.njit(cache=True)
def _facet_size(xe):
    """Largest distance from node 0 to another facet node (mm): the length scale of tolerances."""
    h2 = 0.0
    for k in range(1, xe.shape[0]):
        s = 0.0
        for j in range(xe.shape[1]):
            t = xe[k, j] - xe[0, j]
            s += t * t
        h2 = max(h2, s)
    return math.sqrt(h2)


@numba.njit(cache=True)
def _facet_normal(xe, kind, xi, n):
    """Unit outward facet normal at xi into n (gdim,); returns |t| (2D) or |t1 x t2| (3D)."""
    if kind == KIND_SEGMENT:
        tx = xe[1, 0] - xe[0, 0]
        ty = xe[1, 1] - xe[0, 1]
        L = math.sqrt(tx * tx + ty * ty)
        n[0] = ty / L
        n[1] = -tx / L
        return L
    if kind == KIND_TRIANGLE:
        a0 = xe[1, 0] - xe[0, 0]
        a1 = xe[1, 1] - xe[0, 1]
        a2 = xe[1, 2] - xe[0, 2]
        b0 = xe[2, 0] - xe[0, 0]
        b1 = xe[2, 1] - xe[0, 1]
        b2 = xe[2, 2] - xe[0, 2]
    else:
        a0 = a1 = a2 = b0 = b1 = b2 = 0.0
        for i in range(4):
            d1 = 0.25 * _QSX[i] * (1.0 + _QSY[i] * xi[1])
            d2 = 0.25 * _QSY[i] * (1.0 + _QSX[i] * xi[0])
            a0 += d1 * xe[i, 0]
            a1 += d1 * xe[i, 1]
            a2 += d1 * xe[i, 2]
            b0 += d2 * xe[i, 0]
            b1 += d2 * xe[i, 1]
            b2 += d2 * xe[i, 2]
    c0 = a1 * b2 - a2 * b1
    c1 = a2 * b0 - a0 * b2
    c2 = a0 * b1 - a1 * b0
    L = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
    n[0] = c0 / L
    n[1] = c1 / L
    n[2] = c2 / L
    return L


# ----------------------------------------------------------------------------------------------------------
# Closest point on one facet
# ----------------------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _edge_closest(xs, xa, xb, xmp):
    """Closest point xmp on the straight segment [xa, xb] to xs; returns (s, d2), s in [0, 1] the weight of xb.

    Evaluated in a canonical orientation (lexicographically smaller end first), so that the two facets that
    share an edge, and traverse it in opposite directions, get bit-identical points and distances: ties
    between neighbours are then exact and the tie-break decides deterministically.
    """
    d = xs.shape[0]
    swap = False
    for j in range(d):
        if xa[j] != xb[j]:
            swap = xa[j] > xb[j]
            break
    p = xb if swap else xa
    q = xa if swap else xb
    ee = 0.0
    ep = 0.0
    for j in range(d):
        e = q[j] - p[j]
        ee += e * e
        ep += e * (xs[j] - p[j])
    s = ep / ee if ee > 0.0 else 0.0
    if s <= 0.0:
        s = 0.0
    elif s >= 1.0:
        s = 1.0
    d2 = 0.0
    for j in range(d):
        xmp[j] = (1.0 - s) * p[j] + s * q[j]      # exact end points at s = 0, 1
        r = xs[j] - xmp[j]
        d2 += r * r
    if swap:
        s = 1.0 - s
    return s, d2


@numba.njit(cache=True)
def _seg_closest_xy(px, py, ax, ay, bx, by):
    """2D segment, scalars only (array arguments cost ~35 ns per call in refcounting: this is the hot loop
    of the 2D search). Same canonical orientation as _edge_closest. Returns (s, mx, my, d2)."""
    swap = ax > bx or (ax == bx and ay > by)
    if swap:
        ax, bx = bx, ax
        ay, by = by, ay
    ex = bx - ax
    ey = by - ay
    ee = ex * ex + ey * ey
    s = ((px - ax) * ex + (py - ay) * ey) / ee if ee > 0.0 else 0.0
    if s <= 0.0:
        s = 0.0
    elif s >= 1.0:
        s = 1.0
    mx = (1.0 - s) * ax + s * bx
    my = (1.0 - s) * ay + s * by
    d2 = (px - mx) * (px - mx) + (py - my) * (py - my)
    if swap:
        s = 1.0 - s
    return s, mx, my, d2


@numba.njit(cache=True)
def _seg_gap_xy(px, py, ax, ay, bx, by, s, mx, my):
    """Region, gap and normal of a 2D segment projection (module Gap convention). Returns (region, entity,
    g, nx, ny, radial)."""
    tx = bx - ax
    ty = by - ay
    L = math.sqrt(tx * tx + ty * ty)
    nx = ty / L
    ny = -tx / L
    rx = px - mx
    ry = py - my
    rdn = rx * nx + ry * ny
    if 0.0 < s < 1.0:
        return REGION_FACE, 0, rdn, nx, ny, False
    entity = 0 if s <= 0.0 else 1
    rn = math.sqrt(rx * rx + ry * ry)
    if rn > _RADIAL_ATOL * L:
        sgn = 1.0 if rdn >= 0.0 else -1.0
        return REGION_VERTEX, entity, sgn * rn, sgn * rx / rn, sgn * ry / rn, True
    return REGION_VERTEX, entity, rdn, nx, ny, False


@numba.njit(cache=True)
def _segment_closest(xs, xe, xi, xmp):
    s, mx, my, d2 = _seg_closest_xy(xs[0], xs[1], xe[0, 0], xe[0, 1], xe[1, 0], xe[1, 1])
    xmp[0] = mx
    xmp[1] = my
    xi[0] = 2.0 * s - 1.0
    if s <= 0.0:
        return d2, REGION_VERTEX, 0
    if s >= 1.0:
        return d2, REGION_VERTEX, 1
    return d2, REGION_FACE, 0


@numba.njit(cache=True)
def _edges_closest(xs, xe, kind, xi, xmp, work):
    """Best point over the facet's straight edges (the facet boundary); returns (d2, region, entity)."""
    nn = xe.shape[0]
    d = xs.shape[0]
    tmp = work[0:d]
    best = np.inf
    bk = 0
    bs = 0.0
    for k in range(nn):
        s, d2 = _edge_closest(xs, xe[k], xe[(k + 1) % nn], tmp)
        if d2 < best:          # strict: the first of two edges meeting at the closest vertex wins
            best = d2
            bk = k
            bs = s
            for j in range(d):
                xmp[j] = tmp[j]
    a = bk
    b = (bk + 1) % nn
    for al in range(2):
        xi[al] = _REF[kind, a, al] + bs * (_REF[kind, b, al] - _REF[kind, a, al])
    if bs <= 0.0:
        return best, REGION_VERTEX, a
    if bs >= 1.0:
        return best, REGION_VERTEX, b
    return best, REGION_EDGE, bk


@numba.njit(cache=True)
def _triangle_closest(xs, xe, xi, xmp, work):
    # The plane projection is the exact minimiser when it falls inside (planar convex facet); otherwise the
    # minimiser is on the boundary, i.e. on one of the three straight edges (closed form each).
    a11 = a12 = a22 = b1 = b2 = 0.0
    for j in range(3):
        t1 = xe[1, j] - xe[0, j]
        t2 = xe[2, j] - xe[0, j]
        w = xs[j] - xe[0, j]
        a11 += t1 * t1
        a12 += t1 * t2
        a22 += t2 * t2
        b1 += t1 * w
        b2 += t2 * w
    det = a11 * a22 - a12 * a12
    if det > 0.0:
        u = (a22 * b1 - a12 * b2) / det
        v = (a11 * b2 - a12 * b1) / det
        if u >= 0.0 and v >= 0.0 and u + v <= 1.0:
            xi[0] = u
            xi[1] = v
            d2 = 0.0
            for j in range(3):
                xmp[j] = (1.0 - u - v) * xe[0, j] + u * xe[1, j] + v * xe[2, j]
                r = xs[j] - xmp[j]
                d2 += r * r
            return d2, REGION_FACE, 0
    return _edges_closest(xs, xe, KIND_TRIANGLE, xi, xmp, work)


@numba.njit(cache=True)
def _quad_eval(xe, xs, u, v, w):
    """w[0:3] = r = xs - x(u, v), w[3:6] = t1, w[6:9] = t2 of the bilinear quad; returns |r|^2."""
    for j in range(3):
        w[j] = xs[j]
        w[3 + j] = 0.0
        w[6 + j] = 0.0
    for i in range(4):
        sx = _QSX[i]
        sy = _QSY[i]
        Ni = 0.25 * (1.0 + sx * u) * (1.0 + sy * v)
        d1 = 0.25 * sx * (1.0 + sy * v)
        d2 = 0.25 * sy * (1.0 + sx * u)
        for j in range(3):
            w[j] -= Ni * xe[i, j]
            w[3 + j] += d1 * xe[i, j]
            w[6 + j] += d2 * xe[i, j]
    return w[0] * w[0] + w[1] * w[1] + w[2] * w[2]


@numba.njit(cache=True)
def _quad_newton(xs, xe, u, v, w):
    """Damped Newton for min_(u,v) |xs - x(u,v)|^2 / 2 on the bilinear quad, unconstrained.

    Full Hessian K = t_a.t_b - r.x_,ab (x_,12 constant for bilinear); Gauss-Newton (t_a.t_b) when K is not
    positive definite; steps capped at 0.5 in reference units; Armijo backtracking. Returns
    (converged, u, v, d2). The caller accepts the result only inside [-1, 1]^2 and only if it beats the
    facet's boundary (edges, exact): the constrained minimiser is either such an interior stationary point
    or on the boundary.
    """
    for j in range(3):
        w[9 + j] = 0.25 * (xe[0, j] - xe[1, j] + xe[2, j] - xe[3, j])     # x_,12
    rr = _quad_eval(xe, xs, u, v, w)
    converged = False
    for it in range(60):
        g1 = -(w[0] * w[3] + w[1] * w[4] + w[2] * w[5])
        g2 = -(w[0] * w[6] + w[1] * w[7] + w[2] * w[8])
        a11 = w[3] * w[3] + w[4] * w[4] + w[5] * w[5]
        a22 = w[6] * w[6] + w[7] * w[7] + w[8] * w[8]
        a12 = w[3] * w[6] + w[4] * w[7] + w[5] * w[8]
        c = w[0] * w[9] + w[1] * w[10] + w[2] * w[11]
        k12 = a12 - c
        det = a11 * a22 - k12 * k12
        if not (det > 1e-10 * a11 * a22):
            k12 = a12
            det = a11 * a22 - a12 * a12
            if not (det > 1e-14 * a11 * a22):
                break                              # degenerate quad
        du = -(a22 * g1 - k12 * g2) / det
        dv = -(a11 * g2 - k12 * g1) / det
        step = max(abs(du), abs(dv))
        if step < 1e-13:
            # take the last (tiny) step too: it decides on which side of an edge xi lies
            u += du
            v += dv
            rr = _quad_eval(xe, xs, u, v, w)
            converged = True
            break
        if step > 0.5:
            du *= 0.5 / step
            dv *= 0.5 / step
            step = 0.5
        if step < 1e-6:
            # quadratic-convergence zone: f cannot resolve the decrease any more, take the full step
            u += du
            v += dv
            rr = _quad_eval(xe, xs, u, v, w)
        else:
            slope = g1 * du + g2 * dv
            lam = 1.0
            ok = False
            rn = rr
            for ls in range(40):
                rn = _quad_eval(xe, xs, u + lam * du, v + lam * dv, w)
                if rn <= rr + 2e-4 * lam * slope:
                    ok = True
                    break
                lam *= 0.5
            if not ok:
                break
            u += lam * du
            v += lam * dv
            rr = rn
        if abs(u) > 4.0 or abs(v) > 4.0:
            break                                  # far outside: the boundary solution applies
    return converged, u, v, rr


@numba.njit(cache=True)
def _quad_closest(xs, xe, xi, xmp, work):
    d2e, rege, ente = _edges_closest(xs, xe, KIND_QUAD, xi, xmp, work)
    e0 = xi[0]
    e1 = xi[1]
    w = work[4:]
    ok, u, v, d2i = _quad_newton(xs, xe, 0.0, 0.0, w)
    if not ok:  # fallback: restart next to the best boundary point
        ok, u, v, d2i = _quad_newton(xs, xe, 0.9 * e0, 0.9 * e1, w)
    if ok and abs(u) <= 1.0 and abs(v) <= 1.0 and d2i <= d2e:
        xi[0] = u
        xi[1] = v
        for j in range(3):
            xmp[j] = xs[j] - w[j]
        return d2i, REGION_FACE, 0
    xi[0] = e0
    xi[1] = e1
    # xmp still holds the edge point (the Newton wrote only into w)
    return d2e, rege, ente


@numba.njit(cache=True)
def closest_point_on_facet(xs, xe, kind, xi, xmp, work):
    """Closest point of the facet (clamped to the facet) to the slave point.

    xs (gdim,) slave point; xe (nn, gdim) facet node coordinates in facet order; kind from facet_kind;
    outputs xi (tdim,) local coordinates and xmp (gdim,) the master point; work (>= 32,) scratch.
    Returns (d2, region, entity): squared distance (mm^2), REGION_FACE/EDGE/VERTEX, and the local edge index
    (EDGE) or local node index (VERTEX).
    """
    if kind == KIND_SEGMENT:
        return _segment_closest(xs, xe, xi, xmp)
    if kind == KIND_TRIANGLE:
        return _triangle_closest(xs, xe, xi, xmp, work)
    return _quad_closest(xs, xe, xi, xmp, work)


@numba.njit(cache=True)
def gap_and_normal(xs, xe, kind, xi, region, xmp, n):
    """Normal n (gdim,) and gap of a projection (see the module's Gap convention).

    Returns (g, radial): g in mm (positive open); radial True when n = (x_s - x_m)/g (edge/vertex region).
    """
    if kind == KIND_SEGMENT:
        reg, ent, g, nx, ny, radial = _seg_gap_xy(xs[0], xs[1], xe[0, 0], xe[0, 1], xe[1, 0], xe[1, 1],
                                                  0.5 * (1.0 + xi[0]), xmp[0], xmp[1])
        n[0] = nx
        n[1] = ny
        return g, radial
    _facet_normal(xe, kind, xi, n)
    d = xs.shape[0]
    rn2 = 0.0
    rdn = 0.0
    for j in range(d):
        r = xs[j] - xmp[j]
        rn2 += r * r
        rdn += r * n[j]
    if region == REGION_FACE:
        return rdn, False
    rn = math.sqrt(rn2)
    if rn > _RADIAL_ATOL * _facet_size(xe):
        sgn = 1.0 if rdn >= 0.0 else -1.0
        for j in range(d):
            n[j] = sgn * (xs[j] - xmp[j]) / rn
        return sgn * rn, True
    return rdn, False


def project_on_facet(xs, xe):
    """Project one slave point xs (gdim,) onto one facet xe (nn, gdim) (allocating convenience wrapper of
    closest_point_on_facet + gap_and_normal, the njit kernels to call from numba code).

    Returns (g, n, xi, x_m, region, dist): gap (mm), unit normal (gdim,), local coordinates (tdim,), master
    point (gdim,), region code, distance |x_s - x_m| (mm).
    """
    xs = _f64(xs)
    xe = _f64(xe)
    d = xs.shape[0]
    kind = _check_kind(d, xe.shape[0])
    xi = np.zeros(d - 1)
    xmp = np.zeros(d)
    n = np.zeros(d)
    d2, region, entity = closest_point_on_facet(xs, xe, kind, xi, xmp, np.empty(_WORK))
    g, radial = gap_and_normal(xs, xe, kind, xi, region, xmp, n)
    return g, n, xi, xmp, int(region), math.sqrt(d2)


# ----------------------------------------------------------------------------------------------------------
# Candidate search: uniform bucket grid
# ----------------------------------------------------------------------------------------------------------

class BucketGrid(NamedTuple):
    """Uniform grid of cubic cells over the master facets' bounding boxes (CSR cell -> facets).

    origin (gdim,) mm, cell_size mm, dims (gdim,) cells per axis, cell_start (num_cells + 1,),
    cell_items (..,) facet indices, bbox_min/bbox_max (num_facets, gdim) the boxes the grid was built from.
    Cell (i, j, k) has flat index i + dims[0] (j + dims[1] k).
    """
    origin: np.ndarray
    cell_size: float
    dims: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    bbox_min: np.ndarray
    bbox_max: np.ndarray


@numba.njit(cache=True)
def facet_bboxes(xm, facets):
    """Axis-aligned bounding boxes (bmin, bmax), each (num_facets, gdim) mm, of the facets."""
    nf, nn = facets.shape
    d = xm.shape[1]
    bmin = np.empty((nf, d))
    bmax = np.empty((nf, d))
    for f in range(nf):
        for j in range(d):
            lo = np.inf
            hi = -np.inf
            for k in range(nn):
                x = xm[facets[f, k], j]
                lo = min(lo, x)
                hi = max(hi, x)
            bmin[f, j] = lo
            bmax[f, j] = hi
    return bmin, bmax


def suggest_cell_size(bbox_min, bbox_max, radius):
    """Largest facet bounding-box extent plus the search radius (mm): the cell size the grid is meant for."""
    ext = np.asarray(bbox_max) - np.asarray(bbox_min)
    return float(ext.max()) + float(radius) if ext.size else float(radius)


@numba.njit(cache=True)
def _facet_cells(bmin, bmax, f, origin, cs, dims, lo, hi):
    """Cell index range [lo, hi] (per axis, clamped to the grid) of facet f's bounding box."""
    for j in range(bmin.shape[1]):
        lo[j] = int(min(max(np.floor((bmin[f, j] - origin[j]) / cs), 0.0), dims[j] - 1.0))
        hi[j] = int(min(max(np.floor((bmax[f, j] - origin[j]) / cs), 0.0), dims[j] - 1.0))


@numba.njit(cache=True)
def _bucket_fill(bmin, bmax, origin, cs, dims):
    """CSR cell -> facets: each facet is listed in every cell its bounding box overlaps. Count, prefix sum,
    fill with start[] as the cursor, shift back: no temporaries besides the output (large fresh arrays cost
    page faults comparable to the whole search)."""
    nf = bmin.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    start = np.zeros(ncell + 1, np.int64)
    lo = np.zeros(3, np.int64)
    hi = np.zeros(3, np.int64)
    for f in range(nf):
        _facet_cells(bmin, bmax, f, origin, cs, dims, lo, hi)
        for iz in range(lo[2], hi[2] + 1):
            for iy in range(lo[1], hi[1] + 1):
                for ix in range(lo[0], hi[0] + 1):
                    start[ix + dims[0] * (iy + dims[1] * iz) + 1] += 1
    for c in range(ncell):
        start[c + 1] += start[c]
    items = np.empty(start[ncell], np.int64)
    for f in range(nf):
        _facet_cells(bmin, bmax, f, origin, cs, dims, lo, hi)
        for iz in range(lo[2], hi[2] + 1):
            for iy in range(lo[1], hi[1] + 1):
                for ix in range(lo[0], hi[0] + 1):
                    c = ix + dims[0] * (iy + dims[1] * iz)
                    items[start[c]] = f
                    start[c] += 1
    for c in range(ncell, 0, -1):    # start[c] is now the end of cell c: shift back
        start[c] = start[c - 1]
    start[0] = 0
    return start, items


def build_bucket_grid(facet_bbox_min, facet_bbox_max, cell_size, max_cells=None):
    """Uniform bucket grid over the master facets' bounding boxes (each facet listed in every cell its box
    overlaps). cell_size in mm, ~ the largest facet size plus the search radius (``suggest_cell_size``).
    The grid is capped at max_cells cells (default max(8 num_facets, 4096)) by enlarging the cells, so
    a small cell_size over a large domain cannot blow up memory. Returns a BucketGrid.
    """
    bmin = _f64(facet_bbox_min)
    bmax = _f64(facet_bbox_max)
    if bmin.ndim != 2 or bmin.shape != bmax.shape or bmin.shape[1] not in (2, 3):
        raise ValueError("facet_bbox_min/max must both be (num_facets, 2 or 3)")
    nf, d = bmin.shape
    cs = float(cell_size)
    if not cs > 0.0:
        raise ValueError(f"cell_size must be > 0, got {cell_size}")
    if nf == 0:
        origin = np.zeros(d)
        extent = np.zeros(d)
    else:
        origin = bmin.min(axis=0)
        extent = bmax.max(axis=0) - origin
    cap = max(8 * nf, 4096) if max_cells is None else max(int(max_cells), 1)
    while True:
        dims_f = np.floor(extent / cs) + 1.0
        ncell = float(np.prod(dims_f))
        if ncell <= cap:
            break
        cs *= 1.001 * (ncell / cap) ** (1.0 / d)
    dims = np.ones(3, np.int64)
    dims[:d] = dims_f.astype(np.int64)
    start, items = _bucket_fill(bmin, bmax, origin, cs, dims)
    return BucketGrid(origin, cs, dims[:d].copy(), start, items, bmin, bmax)


@numba.njit(cache=True)
def candidates_kernel(points, origin, cell_size, dims, cell_start, cell_items, bmin, bmax, radius):
    """CSR (offsets (num_points + 1,), indices) of the facets whose bounding box inflated by radius contains
    each point. Visits only the grid cells overlapping [p - radius, p + radius]; a per-facet stamp removes
    the duplicates of facets registered in several cells. One pass into a generous buffer (16 per point,
    doubled if ever full) returned as a view: only the pages used are touched."""
    n, d = points.shape
    nf = bmin.shape[0]
    stamp = np.full(nf, -1, np.int64)
    offsets = np.zeros(n + 1, np.int64)
    buf = np.empty(max(64, 16 * n), np.int64)
    pos = 0
    lo = np.zeros(3, np.int64)
    hi = np.zeros(3, np.int64)
    d0 = dims[0]
    d1 = dims[1] if d > 1 else 1
    for i in range(n):
        offsets[i] = pos
        miss = False
        for j in range(d):          # cell range of [p - radius, p + radius], scalars (no call per point)
            x = points[i, j]
            fa = np.floor((x - radius - origin[j]) / cell_size)
            fb = np.floor((x + radius - origin[j]) / cell_size)
            if not (fa <= fb) or fb < 0.0 or fa > dims[j] - 1:      # also rejects NaN
                miss = True
                break
            lo[j] = int(max(fa, 0.0))
            hi[j] = int(min(fb, dims[j] - 1.0))
        if miss:
            continue
        for iz in range(lo[2], hi[2] + 1):
            for iy in range(lo[1], hi[1] + 1):
                for ix in range(lo[0], hi[0] + 1):
                    c = ix + d0 * (iy + d1 * iz)
                    for k in range(cell_start[c], cell_start[c + 1]):
                        f = cell_items[k]
                        if stamp[f] == i:
                            continue
                        stamp[f] = i
                        inside = True
                        for j in range(d):
                            x = points[i, j]
                            if x < bmin[f, j] - radius or x > bmax[f, j] + radius:
                                inside = False
                                break
                        if inside:
                            if pos == buf.shape[0]:
                                nb = np.empty(2 * buf.shape[0], np.int64)
                                for k2 in range(pos):
                                    nb[k2] = buf[k2]
                                buf = nb
                            buf[pos] = f
                            pos += 1
    offsets[n] = pos
    return offsets, buf[:pos]


def candidates(points, grid, radius):
    """Candidate master facets of each slave point: CSR (offsets, indices), int64.

    points (n, gdim) mm; grid a BucketGrid; radius (mm) the search radius (a facet is a candidate when its
    bounding box inflated by radius contains the point, so every facet within distance radius is listed).
    If the master has moved by up to tol since the grid was built (needs_rebuild(x, x_build, tol) False),
    pass radius + tol to keep that guarantee.
    """
    pts = _f64(points)
    return candidates_kernel(pts, grid.origin, float(grid.cell_size), grid.dims, grid.cell_start,
                             grid.cell_items, grid.bbox_min, grid.bbox_max, float(radius))


@numba.njit(cache=True)
def needs_rebuild(x_now, x_at_build, tol):
    """True if some node moved by more than tol (mm, Euclidean) since the grid was built.

    x_now, x_at_build (num_nodes, gdim). Early exit at the first such node.
    """
    tol2 = tol * tol
    n, d = x_now.shape
    for i in range(n):
        s = 0.0
        for j in range(d):
            t = x_now[i, j] - x_at_build[i, j]
            s += t * t
        if s > tol2:
            return True
    return False


# ----------------------------------------------------------------------------------------------------------
# Projection of many slave points
# ----------------------------------------------------------------------------------------------------------

class Projection(NamedTuple):
    """Per slave point: facet (n,) int64 (-1: none within the radius), xi (n, tdim), x_m (n, gdim) mm,
    normal (n, gdim) unit outward master normal, gap (n,) mm (+inf when no candidate), region (n,) int64."""
    facet: np.ndarray
    xi: np.ndarray
    x_m: np.ndarray
    normal: np.ndarray
    gap: np.ndarray
    region: np.ndarray


@numba.njit(cache=True)
def _pick(dist, indices, a, b, dmin, tol, prev):
    """Deterministic tie-break: among the candidates within tol of the best distance dmin, keep the previous
    facet if it is one of them, else the lowest facet index. Neighbours that share the closest edge/vertex
    give (bit-)equal distances, so the choice cannot flip for tiny perturbations, and it does not depend on
    the candidate order."""
    chosen = -1
    for c in range(a, b):
        if dist[c - a] <= dmin + tol:
            f = indices[c]
            if f == prev:
                return f
            if chosen < 0 or f < chosen:
                chosen = f
    return chosen


@numba.njit(cache=True)
def project_points_kernel(points, xm, facets, offsets, indices, previous, rtol,
                          out_facet, out_xi, out_xm, out_n, out_g, out_region):
    """Closest-point projection of each slave point onto its candidate facets (see project_points).
    Ties: candidates within rtol (dmin + size of the best facet) of the smallest distance dmin."""
    n, d = points.shape
    nn = facets.shape[1]
    kind = facet_kind(d, nn)
    xe = np.empty((nn, d))
    xi = np.zeros(max(d - 1, 1))
    xmp = np.empty(d)
    nrm = np.empty(d)
    work = np.empty(_WORK)
    maxc = 0
    for i in range(n):
        maxc = max(maxc, offsets[i + 1] - offsets[i])
    dist = np.empty(maxc)
    for i in range(n):
        a = offsets[i]
        b = offsets[i + 1]
        if a == b:
            out_facet[i] = -1
            out_region[i] = REGION_NONE
            out_g[i] = np.inf
            for j in range(d):
                out_xm[i, j] = np.nan
                out_n[i, j] = 0.0
            for j in range(d - 1):
                out_xi[i, j] = 0.0
            continue
        dmin = np.inf
        fbest = -1
        if kind == KIND_SEGMENT:
            # 2D: scalar code over the candidates (the search's inner loop)
            px = points[i, 0]
            py = points[i, 1]
            for c in range(a, b):
                f = indices[c]
                ia = facets[f, 0]
                ib = facets[f, 1]
                s, mx, my, d2 = _seg_closest_xy(px, py, xm[ia, 0], xm[ia, 1], xm[ib, 0], xm[ib, 1])
                dist[c - a] = math.sqrt(d2)
                if dist[c - a] < dmin:
                    dmin = dist[c - a]
                    fbest = f
            ia = facets[fbest, 0]
            ib = facets[fbest, 1]
            h = math.sqrt((xm[ib, 0] - xm[ia, 0]) ** 2 + (xm[ib, 1] - xm[ia, 1]) ** 2)
            f = _pick(dist, indices, a, b, dmin, rtol * (dmin + h), previous[i])
            ia = facets[f, 0]
            ib = facets[f, 1]
            ax = xm[ia, 0]
            ay = xm[ia, 1]
            bx = xm[ib, 0]
            by = xm[ib, 1]
            s, mx, my, d2 = _seg_closest_xy(px, py, ax, ay, bx, by)
            reg, ent, g, nx, ny, radial = _seg_gap_xy(px, py, ax, ay, bx, by, s, mx, my)
            out_facet[i] = f
            out_region[i] = reg
            out_g[i] = g
            out_xi[i, 0] = 2.0 * s - 1.0
            out_xm[i, 0] = mx
            out_xm[i, 1] = my
            out_n[i, 0] = nx
            out_n[i, 1] = ny
            continue
        xs = points[i]
        for c in range(a, b):
            f = indices[c]
            for k in range(nn):
                for j in range(d):
                    xe[k, j] = xm[facets[f, k], j]
            d2, reg, ent = closest_point_on_facet(xs, xe, kind, xi, xmp, work)
            dist[c - a] = math.sqrt(d2)
            if dist[c - a] < dmin:
                dmin = dist[c - a]
                fbest = f
        for k in range(nn):
            for j in range(d):
                xe[k, j] = xm[facets[fbest, k], j]
        f = _pick(dist, indices, a, b, dmin, rtol * (dmin + _facet_size(xe)), previous[i])
        for k in range(nn):
            for j in range(d):
                xe[k, j] = xm[facets[f, k], j]
        d2, reg, ent = closest_point_on_facet(xs, xe, kind, xi, xmp, work)
        g, radial = gap_and_normal(xs, xe, kind, xi, reg, xmp, nrm)
        out_facet[i] = f
        out_region[i] = reg
        out_g[i] = g
        for j in range(d - 1):
            out_xi[i, j] = xi[j]
        for j in range(d):
            out_xm[i, j] = xmp[j]
            out_n[i, j] = nrm[j]


def project_points(points, xm, facets, cand, previous_facet=None, rtol=TIE_RTOL):
    """Closest-point projection of slave points onto the master surface.

    points (n, gdim) slave points, mm; xm (num_nodes, gdim) master node coordinates, mm; facets
    (num_facets, nn) master facets (module conventions); cand = (offsets, indices) from candidates();
    previous_facet (n,) int, the facet picked at the last call (-1: none) for the tie-break.
    For each point, picks among its candidates the facet with the smallest distance to the clamped closest
    point; near-ties (relative rtol) keep previous_facet, else the lowest facet index. Returns a Projection.
    """
    pts = _f64(points)
    X = _f64(xm)
    F = _i64(facets)
    n, d = pts.shape
    _check_kind(d, F.shape[1])
    offsets, indices = (_i64(c) for c in cand)
    if offsets.shape[0] != n + 1:
        raise ValueError("candidate offsets must have num_points + 1 entries")
    prev = np.full(n, -1, np.int64) if previous_facet is None else _i64(previous_facet)
    out = Projection(np.empty(n, np.int64), np.empty((n, d - 1)), np.empty((n, d)), np.empty((n, d)),
                     np.empty(n), np.empty(n, np.int64))
    project_points_kernel(pts, X, F, offsets, indices, prev, float(rtol), out.facet, out.xi, out.x_m,
                          out.normal, out.gap, out.region)
    return out


# ----------------------------------------------------------------------------------------------------------
# Gap linearization of one node-to-segment pair
# ----------------------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _lin_radial(xe, kind, region, entity, g, n, r, N, coef, P, dxi, dn, d2g):
    """Edge/vertex region, n = r/g with r = x_s - x_m: dn = (I - n n^T) dr / g with dr = A dX - e ds (edge)
    or A dX (vertex). Fills dxi, dn and the xi-term b (x) ds of d2g (b = d(A^T n)/ds)."""
    nn, d = xe.shape
    m = d * (nn + 1)
    for k in range(nn + 1):
        for i in range(d):
            for j in range(d):
                dn[i, d * k + j] = coef[k] * P[i, j] / g
    if region != REGION_EDGE:
        return
    a = entity
    bn = (entity + 1) % nn
    s = N[bn]                        # along the edge N_a = 1 - s, N_b = s, the others 0
    e = np.empty(d)
    ee = 0.0
    for j in range(d):
        e[j] = xe[bn, j] - xe[a, j]
        ee += e[j] * e[j]
    # stationarity r.e = 0  =>  ds = (e^T A + r^T de/dX) dX / |e|^2
    ds = np.zeros(m)
    for j in range(d):
        ds[j] = e[j] / ee
        ds[d * (a + 1) + j] = (-(1.0 - s) * e[j] - r[j]) / ee
        ds[d * (bn + 1) + j] = (-s * e[j] + r[j]) / ee
    for al in range(d - 1):
        dref = _REF[kind, bn, al] - _REF[kind, a, al]
        for q in range(m):
            dxi[al, q] = dref * ds[q]
    for i in range(d):
        for q in range(m):
            dn[i, q] -= e[i] * ds[q] / g     # (I - n n^T) e = e since e is orthogonal to r
    for q in range(m):                        # b = d(A^T n)/ds: +n at node a, -n at node b
        for j in range(d):
            d2g[d * (a + 1) + j, q] = n[j] * ds[q]
            d2g[d * (bn + 1) + j, q] = -n[j] * ds[q]


@numba.njit(cache=True)
def _lin_facet(xe, region, n, r, N, dN, d2N, P, dxi, dn, d2g):
    """Facet normal (face region, or clamped with x_s on the edge: xi held fixed). dxi from the implicit
    derivative of R_alpha = r . t_alpha = 0: K dxi = dR/dX dX with K_ab = t_a.t_b - r.x_,ab and
    dR_alpha/dX = t_alpha^T A + [0, dN_k,alpha r^T]_k; dn from dt_alpha = [0, dN_k,alpha I]_k dX + x_,ab dxi_b
    (E45-E51). Fills dxi, dn and the xi-term sum_alpha b_alpha (x) dxi_alpha of d2g."""
    nn, d = xe.shape
    td = d - 1
    m = d * (nn + 1)
    t = np.zeros((td, d))            # tangents t_alpha and second derivatives x_,ab at xi
    x2 = np.zeros((td, td, d))
    for k in range(nn):
        for al in range(td):
            for j in range(d):
                t[al, j] += dN[k, al] * xe[k, j]
                for be in range(td):
                    x2[al, be, j] += d2N[k, al, be] * xe[k, j]
    if region == REGION_FACE:
        K = np.zeros((td, td))
        for al in range(td):
            for be in range(td):
                acc = 0.0
                for j in range(d):
                    acc += t[al, j] * t[be, j] - r[j] * x2[al, be, j]
                K[al, be] = acc
        dR = np.zeros((td, m))
        for al in range(td):
            for j in range(d):
                dR[al, j] = t[al, j]
                for k in range(nn):
                    dR[al, d * (k + 1) + j] = -N[k] * t[al, j] + dN[k, al] * r[j]
        if td == 1:
            for q in range(m):
                dxi[0, q] = dR[0, q] / K[0, 0]
        else:
            det = K[0, 0] * K[1, 1] - K[0, 1] * K[1, 0]
            for q in range(m):
                dxi[0, q] = (K[1, 1] * dR[0, q] - K[0, 1] * dR[1, q]) / det
                dxi[1, q] = (-K[1, 0] * dR[0, q] + K[0, 0] * dR[1, q]) / det
    T = np.zeros((td, d, m))         # dt_alpha/dX
    for al in range(td):
        for k in range(nn):
            for j in range(d):
                T[al, j, d * (k + 1) + j] += dN[k, al]
        for be in range(td):
            for j in range(d):
                for q in range(m):
                    T[al, j, q] += x2[al, be, j] * dxi[be, q]
    Dc = np.empty((d, m))
    if d == 2:
        # n = R t/|t|, R v = (v_y, -v_x): dn = (I - n n^T) R dt / |t|
        tl = math.sqrt(t[0, 0] ** 2 + t[0, 1] ** 2)
        for q in range(m):
            Dc[0, q] = T[0, 1, q] / tl
            Dc[1, q] = -T[0, 0, q] / tl
    else:
        # c = t1 x t2, dc = t1 x dt2 - t2 x dt1, dn = (I - n n^T) dc / |c|
        c0 = t[0, 1] * t[1, 2] - t[0, 2] * t[1, 1]
        c1 = t[0, 2] * t[1, 0] - t[0, 0] * t[1, 2]
        c2 = t[0, 0] * t[1, 1] - t[0, 1] * t[1, 0]
        cl = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2)
        for q in range(m):
            u0 = T[0, 0, q]
            u1 = T[0, 1, q]
            u2 = T[0, 2, q]
            v0 = T[1, 0, q]
            v1 = T[1, 1, q]
            v2 = T[1, 2, q]
            Dc[0, q] = ((t[0, 1] * v2 - t[0, 2] * v1) - (t[1, 1] * u2 - t[1, 2] * u1)) / cl
            Dc[1, q] = ((t[0, 2] * v0 - t[0, 0] * v2) - (t[1, 2] * u0 - t[1, 0] * u2)) / cl
            Dc[2, q] = ((t[0, 0] * v1 - t[0, 1] * v0) - (t[1, 0] * u1 - t[1, 1] * u0)) / cl
    for i in range(d):
        for q in range(m):
            acc = 0.0
            for j in range(d):
                acc += P[i, j] * Dc[j, q]
            dn[i, q] = acc
    for k in range(nn):              # b_alpha = d(A^T n)/dxi_alpha = [0, -dN_k,alpha n]_k
        for j in range(d):
            for q in range(m):
                acc = 0.0
                for al in range(td):
                    acc -= dN[k, al] * dxi[al, q]
                d2g[d * (k + 1) + j, q] = n[j] * acc


@numba.njit(cache=True)
def pair_linearization_into(xs, xe, xi, xmp, n, dg, d2g, dxi, dn):
    """Gap, normal and their derivatives for one pair (slave point xs, master facet xe), into given arrays.

    xs (gdim,), xe (nn, gdim) mm. Outputs: xi (tdim,), xmp (gdim,) mm, n (gdim,), dg (m,) = dg/dX,
    d2g (m, m) = d2g/dX2 in 1/mm (symmetric), dxi (tdim, m) = dxi/dX in 1/mm, dn (gdim, m) = dn/dX in 1/mm,
    X = [x_s, x_1, ..., x_nn] (m = gdim (nn + 1)). Returns (g, region). The facet is re-projected here
    (same kernel as project_points, so the same xi/region). The formulas are in the module docstring:
    dg = n^T A, d2g = A^T dn/dX + sum_alpha b_alpha (x) dxi_alpha/dX.
    """
    d = xs.shape[0]
    nn = xe.shape[0]
    kind = facet_kind(d, nn)
    if kind < 0:
        raise ValueError("unsupported facet (gdim, nodes): need (2, 2), (3, 3) or (3, 4)")
    td = d - 1
    m = d * (nn + 1)
    d2, region, entity = closest_point_on_facet(xs, xe, kind, xi, xmp, np.empty(_WORK))
    g, radial = gap_and_normal(xs, xe, kind, xi, region, xmp, n)
    N = np.empty(nn)
    dN = np.empty((nn, td))
    d2N = np.empty((nn, td, td))
    shape_functions(kind, xi, N, dN, d2N)
    coef = np.empty(nn + 1)          # A = coef (x) I: dx_s - sum N_k dx_k
    coef[0] = 1.0
    for k in range(nn):
        coef[k + 1] = -N[k]
    r = np.empty(d)
    for j in range(d):
        r[j] = xs[j] - xmp[j]
    P = np.empty((d, d))             # tangential projector I - n n^T
    for i in range(d):
        for j in range(d):
            P[i, j] = (1.0 if i == j else 0.0) - n[i] * n[j]
    for k in range(nn + 1):          # dg/dX = n^T A (E52)
        for j in range(d):
            dg[d * k + j] = coef[k] * n[j]
    for q in range(m):               # explicit loops: slice assignment is slow to compile in numba
        for al in range(td):
            dxi[al, q] = 0.0
        for i in range(d):
            dn[i, q] = 0.0
        for p in range(m):
            d2g[p, q] = 0.0
    if radial:
        _lin_radial(xe, kind, region, entity, g, n, r, N, coef, P, dxi, dn, d2g)
    else:
        _lin_facet(xe, region, n, r, N, dN, d2N, P, dxi, dn, d2g)
    for k in range(nn + 1):          # + A^T dn
        for i in range(d):
            for q in range(m):
                d2g[d * k + i, q] += coef[k] * dn[i, q]
    for p in range(m):               # the exact Hessian is symmetric: remove the rounding asymmetry
        for q in range(p + 1, m):
            h = 0.5 * (d2g[p, q] + d2g[q, p])
            d2g[p, q] = h
            d2g[q, p] = h
    return g, region


def pair_linearization(xs, xe):
    """Allocating wrapper of pair_linearization_into (call that one from numba code, with buffers).

    xs (gdim,), xe (nn, gdim) mm. Returns (g, n, xi, x_m, region, dg, d2g, dxi, dn) with shapes (), (gdim,),
    (tdim,), (gdim,), (), (m,), (m, m), (tdim, m), (gdim, m); X = [x_s, x_1, ..., x_nn], m = gdim (nn + 1).
    """
    xs = _f64(xs)
    xe = _f64(xe)
    d, nn = xs.shape[0], xe.shape[0]
    _check_kind(d, nn)
    m = d * (nn + 1)
    xi, xmp, n = np.zeros(d - 1), np.zeros(d), np.zeros(d)
    dg, d2g, dxi, dn = np.zeros(m), np.zeros((m, m)), np.zeros((d - 1, m)), np.zeros((d, m))
    g, region = pair_linearization_into(xs, xe, xi, xmp, n, dg, d2g, dxi, dn)
    return g, n, xi, xmp, int(region), dg, d2g, dxi, dn


def gap_gradient(xs, xe):
    """dg/dX (m,) = n^T [I, -N_1 I, ..., -N_nn I] (E52) for the pair (xs, xe); X = [x_s, x_1, ...]."""
    return pair_linearization(xs, xe)[5]


def gap_hessian(xs, xe):
    """d2g/dX2 (m, m), 1/mm: geometric stiffness with the variations of n and xi (symmetric)."""
    return pair_linearization(xs, xe)[6]


def xi_gradient(xs, xe):
    """dxi/dX (tdim, m), 1/mm: motion of the projection's local coordinates (sliding)."""
    return pair_linearization(xs, xe)[7]


def normal_gradient(xs, xe):
    """dn/dX (gdim, m), 1/mm: variation of the master normal n_m at the projection point."""
    return pair_linearization(xs, xe)[8]


def segment_gap_hessian(xs, xa, xb):
    """Closed-form d2g/dX2 (6, 6) of a 2D slave point / master segment pair, X = [x_s, x_a, x_b] (numpy).

    Interior projection (|xi| < 1), with l = |x_b - x_a|, tau = (x_b - x_a)/l, n = (tau_y, -tau_x),
    c = (1, -N_a, -N_b), D = (0, -1, 1) (so A = c (x) I and d(x_b - x_a) = (D (x) I) dX):
        d2g = -(1/l) [ (c (x) D) (tau n^T) + (D (x) c) (n tau^T) ] - (g / l^2) (D (x) D) (n n^T)
    (from dxi = (2/l) tau^T A dX + (2 g / l^2) n^T (D (x) I) dX and dn = -tau n^T (D (x) I) dX / l).
    Vertex region: d2g = (c (x) c) (I - n n^T)/g with n = (x_s - x_v)/g. pair_linearization_into gives the
    same (general route); this one documents the formula and serves as an independent check.
    """
    xa = _f64(xa)
    xb = _f64(xb)
    g, n, xi, xmp, region, dist = project_on_facet(xs, np.array([xa, xb]))
    c = np.array([1.0, -0.5 * (1.0 - xi[0]), -0.5 * (1.0 + xi[0])])
    if region == REGION_VERTEX:
        return np.kron(np.outer(c, c), np.eye(2) - np.outer(n, n)) / g
    D = np.array([0.0, -1.0, 1.0])
    L = np.linalg.norm(xb - xa)
    tau = (xb - xa) / L
    return (-(np.kron(np.outer(c, D), np.outer(tau, n)) + np.kron(np.outer(D, c), np.outer(n, tau))) / L
            - g / L ** 2 * np.kron(np.outer(D, D), np.outer(n, n)))


class PairLinearization(NamedTuple):
    """Batched pair_linearization: gap (n,), normal (n, gdim), xi (n, tdim), x_m (n, gdim), region (n,),
    dg (n, m), d2g (n, m, m), dxi (n, tdim, m), dn (n, gdim, m). Rows with facet -1 are zero, region -1."""
    gap: np.ndarray
    normal: np.ndarray
    xi: np.ndarray
    x_m: np.ndarray
    region: np.ndarray
    dg: np.ndarray
    d2g: np.ndarray
    dxi: np.ndarray
    dn: np.ndarray


@numba.njit(cache=True)
def pairs_linearization_kernel(points, xm, facets, facet_of_point, gap, normal, xi, x_m, region,
                               dg, d2g, dxi, dn):
    n, d = points.shape
    nn = facets.shape[1]
    xe = np.empty((nn, d))
    for i in range(n):
        f = facet_of_point[i]
        if f < 0:
            gap[i] = np.inf
            region[i] = REGION_NONE
            continue
        for k in range(nn):
            for j in range(d):
                xe[k, j] = xm[facets[f, k], j]
        g, reg = pair_linearization_into(points[i], xe, xi[i], x_m[i], normal[i], dg[i], d2g[i], dxi[i],
                                         dn[i])
        gap[i] = g
        region[i] = reg


def pairs_linearization(points, xm, facets, facet_of_point):
    """pair_linearization for each slave point i and its master facet facet_of_point[i] (e.g. the facet of a
    Projection). Pair coordinates X_i = [points[i], xm[facets[f, 0]], ..., xm[facets[f, nn-1]]].
    Returns a PairLinearization."""
    pts = _f64(points)
    X = _f64(xm)
    F = _i64(facets)
    fp = _i64(facet_of_point)
    n, d = pts.shape
    nn = F.shape[1]
    _check_kind(d, nn)
    m = d * (nn + 1)
    out = PairLinearization(np.zeros(n), np.zeros((n, d)), np.zeros((n, d - 1)), np.zeros((n, d)),
                            np.zeros(n, np.int64), np.zeros((n, m)), np.zeros((n, m, m)),
                            np.zeros((n, d - 1, m)), np.zeros((n, d, m)))
    pairs_linearization_kernel(pts, X, F, fp, *out)
    return out


# ----------------------------------------------------------------------------------------------------------
# Analytic rigid obstacles (impermeable)
# ----------------------------------------------------------------------------------------------------------

class ObstacleGap(NamedTuple):
    """Gap of slave points against a rigid obstacle translated by d.

    gap (n,) mm (positive open); normal (n, gdim) outward normal of the obstacle at the closest point;
    dg_dx (n, gdim) = dg/dx_s (= normal); d2g_dx2 (n, gdim, gdim) 1/mm (curvature term);
    dg_dd (n, gdim) = dg/dd = -dg/dx_s. Second derivatives in d follow: d2g/dd2 = d2g/dx2,
    d2g/dx dd = -d2g/dx2.
    """
    gap: np.ndarray
    normal: np.ndarray
    dg_dx: np.ndarray
    d2g_dx2: np.ndarray
    dg_dd: np.ndarray


@numba.njit(cache=True)
def _plane_kernel(xs, point, normal, disp, g, n, d2g):
    npts, d = xs.shape
    L = 0.0
    for j in range(d):
        L += normal[j] * normal[j]
    L = math.sqrt(L)
    for i in range(npts):
        s = 0.0
        for j in range(d):
            n[i, j] = normal[j] / L
            s += (xs[i, j] - point[j] - disp[j]) * n[i, j]
        g[i] = s
    for i in range(npts):
        for p in range(d):
            for q in range(d):
                d2g[i, p, q] = 0.0


@numba.njit(cache=True)
def _round_kernel(xs, centre, radius, axis, disp, g, n, d2g):
    """Circle (2D) / sphere (3D) when axis is all zero, cylinder (3D) about the unit axis otherwise."""
    npts, d = xs.shape
    a = np.zeros(d)
    al = 0.0
    for j in range(d):
        al += axis[j] * axis[j]
    if al > 0.0:
        for j in range(d):
            a[j] = axis[j] / math.sqrt(al)
    y = np.empty(d)
    for i in range(npts):
        ya = 0.0
        for j in range(d):
            y[j] = xs[i, j] - centre[j] - disp[j]
            ya += y[j] * a[j]
        rho = 0.0
        for j in range(d):
            y[j] -= ya * a[j]          # distance to the axis for a cylinder (a = 0: to the centre)
            rho += y[j] * y[j]
        rho = math.sqrt(rho)
        g[i] = rho - radius
        if rho > 0.0:
            for j in range(d):
                n[i, j] = y[j] / rho
            # d2g/dx2 = (I - a a^T - n n^T) / rho  (a = 0 for circle/sphere: (I - n n^T)/|x_s - c|)
            for p in range(d):
                for q in range(d):
                    d2g[i, p, q] = ((1.0 if p == q else 0.0) - a[p] * a[q] - n[i, p] * n[i, q]) / rho
        else:
            # on the centre/axis: normal undefined; pick a direction orthogonal to the axis, no curvature
            for j in range(d):
                n[i, j] = 0.0
            k = 0
            if d == 3 and abs(a[0]) > 0.9:
                k = 1
            n[i, k] = 1.0
            s = n[i, k] * a[k]
            nn2 = 0.0
            for j in range(d):
                n[i, j] -= s * a[j]
                nn2 += n[i, j] * n[i, j]
            for j in range(d):
                n[i, j] /= math.sqrt(nn2)
            for p in range(d):
                for q in range(d):
                    d2g[i, p, q] = 0.0


def _obstacle_out(xs, disp):
    pts = _f64(np.atleast_2d(xs))
    n, d = pts.shape
    dd = np.zeros(d) if disp is None else _f64(disp).reshape(d)
    return pts, dd, np.empty(n), np.empty((n, d)), np.empty((n, d, d))


def _obstacle_result(g, n, d2g):
    return ObstacleGap(g, n, n.copy(), d2g, -n)


def plane_obstacle(xs, point, normal, disp=None):
    """Rigid plane through point (gdim,) mm with outward normal (gdim,) (normalised here), translated by
    disp (gdim,) mm: g = (x_s - point - disp) . n, d2g/dx2 = 0. Returns an ObstacleGap."""
    pts, dd, g, n, d2g = _obstacle_out(xs, disp)
    _plane_kernel(pts, _f64(point), _f64(normal), dd, g, n, d2g)
    return _obstacle_result(g, n, d2g)


def circle_obstacle(xs, centre, radius, disp=None):
    """Rigid disc (2D), centre (2,) mm, radius mm, translated by disp: g = |x_s - c - d| - R,
    n = (x_s - c - d)/|..|, d2g/dx2 = (I - n n^T)/|x_s - c - d|. Returns an ObstacleGap."""
    pts, dd, g, n, d2g = _obstacle_out(xs, disp)
    if pts.shape[1] != 2:
        raise ValueError("circle_obstacle is 2D; use cylinder_obstacle or sphere_obstacle in 3D")
    _round_kernel(pts, _f64(centre), float(radius), np.zeros(2), dd, g, n, d2g)
    return _obstacle_result(g, n, d2g)


def sphere_obstacle(xs, centre, radius, disp=None):
    """Rigid ball (3D; in 2D the same as circle_obstacle): g = |x_s - c - d| - R, n radial,
    d2g/dx2 = (I - n n^T)/|x_s - c - d|. Returns an ObstacleGap."""
    pts, dd, g, n, d2g = _obstacle_out(xs, disp)
    _round_kernel(pts, _f64(centre), float(radius), np.zeros(pts.shape[1]), dd, g, n, d2g)
    return _obstacle_result(g, n, d2g)


def cylinder_obstacle(xs, centre, radius, axis, disp=None):
    """Rigid infinite cylinder (3D) through centre (3,) mm about axis (3,) (normalised), radius mm,
    translated by disp: with y = P (x_s - c - d), P = I - a a^T: g = |y| - R, n = y/|y|,
    d2g/dx2 = (P - n n^T)/|y|. In 2D this is circle_obstacle (axis ignored). Returns an ObstacleGap."""
    pts, dd, g, n, d2g = _obstacle_out(xs, disp)
    ax = np.zeros(pts.shape[1]) if pts.shape[1] == 2 else _f64(axis)
    if pts.shape[1] == 3 and not np.linalg.norm(ax) > 0.0:
        raise ValueError("cylinder axis must be non-zero")
    _round_kernel(pts, _f64(centre), float(radius), ax, dd, g, n, d2g)
    return _obstacle_result(g, n, d2g)


# ----------------------------------------------------------------------------------------------------------
# Facet ordering helpers (numpy; called once per mesh)
# ----------------------------------------------------------------------------------------------------------

def tensor_to_cyclic_quads(facets):
    """DOLFINx/basix quadrilateral vertex order ((0,0), (1,0), (0,1), (1,1)) -> this module's cyclic order."""
    F = _i64(facets)
    return np.ascontiguousarray(F[:, [0, 1, 3, 2]])


def orient_facets(xm, facets, inside_points):
    """Copy of facets with each facet's node order reversed where needed so that its normal (module
    convention, at the facet centre) points away from inside_points[f] (e.g. the midpoint of the master cell
    the facet bounds). xm (num_nodes, gdim), facets (num_facets, nn), inside_points (num_facets, gdim) or
    (gdim,) for all."""
    X = _f64(xm)
    F = _i64(facets).copy()
    nf, nn = F.shape
    d = X.shape[1]
    kind = _check_kind(d, nn)
    P = np.broadcast_to(_f64(inside_points), (nf, d))
    centre_xi = {KIND_SEGMENT: np.array([0.0]), KIND_TRIANGLE: np.array([1.0, 1.0]) / 3.0,
                 KIND_QUAD: np.zeros(2)}[kind]
    flip = {KIND_SEGMENT: [1, 0], KIND_TRIANGLE: [0, 2, 1], KIND_QUAD: [0, 3, 2, 1]}[kind]
    n = np.empty(d)
    for f in range(nf):
        xe = np.ascontiguousarray(X[F[f]])
        _facet_normal(xe, kind, centre_xi, n)
        if np.dot(xe.mean(axis=0) - P[f], n) < 0.0:
            F[f] = F[f][flip]
    return F
