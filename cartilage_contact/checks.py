"""Checks of a validated scene against its mesh, cheap enough to run before the model is built, and how a
problem found on some MPI ranks stops all of them.

    scene_before_mesh(sc, comm)     group names: bodies, boundary names, output.boundaries, contact surfaces
    initial_overlap(sc, tm)         a displacement-controlled rigid obstacle must not start inside the surface
    output_folder(out, comm)        the run folder can be created and written
    scene_file_problem(path, out, c) the file loads and validates (before DOLFINx is imported)
    fail_together(error, comm, c)   exit code 2 on every rank, never a hang

Every problem is a scene.SceneError of one line: the scene file, the key, what is wrong and the fix. Group
names of generated meshes are known without building them (GENERATED_GROUPS, checked against geometry.py by
tests/test_bad_input.py); those of a .msh file are read from it with gmsh on rank 0 (no mesh is built).
Lengths in mm.
"""

import difflib
import os
import sys
import time

import numpy as np

from cartilage_contact import scene as scenes

OVERLAP_TOL = 1e-6    # mm: a rigid obstacle may start at most this far inside the slave surface

_SIDES = ("bottom", "right", "top", "left")
_SIDES_3D = ("bottom", "top", "x0", "x1", "y0", "y1")

# generator -> function(mesh table) -> (cell regions, facet groups) of the mesh geometry.py makes
GENERATED_GROUPS = {
    "layer": lambda m: ({"cartilage"}, {"bottom", "top", "left", "right"}
                        | ({"top_load", "top_free"} if "load_width" in m else set())),
    "slab": lambda m: ({"cartilage"}, {"bottom", "top", "x0", "x1", "y0", "y1"}),
    "two_layers": lambda m: ({"lower", "upper"}, {f"{b}_{s}" for b in ("lower", "upper") for s in _SIDES}),
    "two_slabs": lambda m: ({"lower", "upper"}, {f"{b}_{s}" for b in ("lower", "upper") for s in _SIDES_3D}),
    "joint_3d": lambda m: ({"lower", "upper_cartilage", "upper_bone"},
                           {f"lower_{s}" for s in _SIDES_3D} | {"upper_surface", "upper_sides", "upper_bone_sides",
                                                                "upper_top"}),
    "joint_2d": lambda m: ({"lower", "upper_cartilage", "upper_bone"},
                           {f"lower_{s}" for s in _SIDES} | {"upper_surface", "upper_sides", "upper_bone_sides",
                                                             "upper_top"}),
}


def _source(sc):
    return sc.get("_path", "scene")


def _suggest(name, names):
    close = difflib.get_close_matches(name, sorted(names), n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _file_groups(path, comm=None):
    """(dimension, {dim: set of physical group names}) of a gmsh file, read on rank 0 and broadcast (comm None:
    this process only); or (None, error text) when gmsh cannot read it."""
    result = None
    if comm is None or comm.rank == 0:
        import gmsh

        if not gmsh.isInitialized():
            gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.clear()
        try:
            gmsh.merge(str(path))
            names = {}
            for dim, tag in gmsh.model.getPhysicalGroups():
                names.setdefault(dim, set()).add(gmsh.model.getPhysicalName(dim, tag))
            result = (gmsh.model.getDimension(), names)
        except Exception as e:          # gmsh raises plain Exceptions with its log message
            result = (None, str(e).splitlines()[0] if str(e) else "unreadable")
        gmsh.clear()
    return result if comm is None else comm.bcast(result, root=0)


def mesh_groups(sc, comm=None):
    """(cell region names, facet group names, description) of the scene's mesh, or None when they are only
    known once the mesh is built (a generator this module does not know). comm None: no MPI (a file mesh is
    read by this process)."""
    m = sc["mesh"]
    if m["generator"] in GENERATED_GROUPS:
        regions, facets = GENERATED_GROUPS[m["generator"]](m)
        return regions, facets, f"the {m['generator']} mesh"
    if m["generator"] != "file":
        return None
    src, name = _source(sc), m["file"]
    dim, names = _file_groups(name, comm)
    if dim is None:
        raise scenes.SceneError(f"{src}: mesh.file = {name!r}: gmsh cannot read it ({names}); give a gmsh .msh "
                                "file with physical groups")
    where = f"mesh.file {os.path.basename(name)}"
    regions, facets = {n for n in names.get(dim, ()) if n}, {n for n in names.get(dim - 1, ()) if n}
    if not regions:
        shape = {2: "Surface", 3: "Volume"}.get(dim, "Surface")
        raise scenes.SceneError(f"{src}: mesh.file = {name!r}: has no named physical groups of dimension {dim} (the "
                                f"cell regions that [bodies.<name>] tables refer to); name them in gmsh, e.g. "
                                f"Physical {shape}(\"{next(iter(sc['bodies']))}\") = {{...}};")
    return regions, facets, where


def scene_before_mesh(sc, comm=None):
    """Every group name the scene uses exists in its mesh, and every cell region has its [bodies.<name>].
    Collective on comm (None: no MPI)."""
    groups = mesh_groups(sc, comm)
    if groups is None:
        return
    regions, facets, where = groups
    src = _source(sc)
    for name in sc["bodies"]:
        if name not in regions:
            raise scenes.SceneError(f"{src}: bodies.{name}: no cell region {name!r} in {where} (it has "
                                    f"{sorted(regions)}){_suggest(name, regions)}; name the table after a region")
    missing = sorted(regions - set(sc["bodies"]))
    if missing:
        raise scenes.SceneError(f"{src}: the cell region {missing[0]!r} of {where} has no [bodies.{missing[0]}] "
                                "table; add one (its solid and permeability)")
    uses = [(f"boundary[{i}].name", b["name"]) for i, b in enumerate(sc.get("boundary", []))]
    uses += [(f"output.boundaries[{i}]", n) for i, n in enumerate(sc["output"]["boundaries"])]
    uses += [(f"contact[{i}].{k}", c[k]) for i, c in enumerate(sc.get("contact", [])) for k in ("slave", "master")
             if k in c]
    for key, name in uses:
        if name not in facets:
            raise scenes.SceneError(f"{src}: {key} = {name!r}: not a facet group of {where} (it has "
                                    f"{sorted(facets)}){_suggest(name, facets)}; use one of those names")


def _slave_coordinates(tm, name):
    """Reference coordinates (n, gdim) in mm of the vertices of this rank's facets of a facet group."""
    from dolfinx import mesh as dmesh

    msh = tm.mesh
    tdim, gdim = msh.topology.dim, msh.geometry.dim
    facets = tm.facets(name)
    if len(facets) == 0:
        return np.zeros((0, gdim))
    msh.topology.create_connectivity(tdim - 1, tdim)
    nodes = np.unique(dmesh.entities_to_geometry(msh, tdim - 1, facets).ravel())
    return msh.geometry.x[nodes, :gdim]


def initial_overlap(sc, tm, tol=OVERLAP_TOL):
    """A rigid obstacle whose translation is prescribed in every component (control all "displacement") must
    not start inside its slave surface: the gap at t = 0 (obstacle at value x amplitude(0)) is >= -tol (mm) at
    every slave node. Collective (all ranks raise the same SceneError)."""
    from cartilage_contact.contact import make_obstacle

    comm = tm.mesh.comm
    gdim = tm.mesh.geometry.dim
    for j, entry in enumerate(sc.get("contact", [])):
        if "obstacle" not in entry or any(c != "displacement" for c in entry["control"]):
            continue
        if entry["slave"] not in tm.boundaries:
            continue       # reported by the name checks / the model
        x = _slave_coordinates(tm, entry["slave"])
        d = np.asarray(entry["value"], dtype=float) * scenes.amplitude_function(entry)(0.0)
        gap = make_obstacle(entry["obstacle"], gdim)(x, d).gap if len(x) else np.zeros(0)
        k = int(np.argmin(gap)) if len(gap) else -1
        worst = min(comm.allgather((float(gap[k]), tuple(x[k])) if k >= 0 else (np.inf, ())))
        if worst[0] < -tol:
            at = ", ".join(f"{v:.4g}" for v in worst[1])
            key = "centre" if "centre" in entry["obstacle"] else "point"
            raise scenes.SceneError(
                f"{_source(sc)}: contact[{j}].obstacle starts {-worst[0]:.3g} mm inside the slave surface "
                f"{entry['slave']!r} (at x = ({at}) mm; tolerance {tol:g} mm); move obstacle.{key} away from the "
                "body by at least that much, or control the obstacle by force (it then starts from first touch)")


def output_folder(out, comm):
    """The run folder `out` is a folder or can be created, and can be written (checked on rank 0)."""
    problem = None
    if comm.rank == 0:
        path = os.path.abspath(out)
        existing = path
        while not os.path.exists(existing):
            existing = os.path.dirname(existing)
        if not os.path.isdir(existing):
            problem = f"{existing} is a file, not a folder"
        elif not os.access(existing, os.W_OK | os.X_OK):
            problem = f"{existing} is not writable"
    problem = comm.bcast(problem, root=0)
    if problem:
        raise scenes.SceneError(f"--out {out}: {problem}; give a folder that can be created and written")


def scene_file_problem(path, out, comm):
    """Exit code 2 (after fail_together) if the scene file does not load and validate or the run folder cannot
    be written, else None. Imports nothing heavy: `cartilage-contact run` calls it before loading DOLFINx, so
    that most mistakes are reported in a fraction of a second; run.run_file checks everything again."""
    err_comm = comm.Dup() if comm.size > 1 else comm
    try:
        sc = scenes.load(path)
        output_folder(out, comm)
        if sc["mesh"]["generator"] != "file":     # group names of generated meshes (files: in run_file)
            scene_before_mesh(sc, comm)
    except scenes.SceneError as e:
        return fail_together(e, comm, err_comm)
    return None


def fail_together(error, comm, err_comm, wait=5.0):
    """Exit code 2 for a scene problem on every MPI rank.

    When all ranks found it (the usual case: the checks are collective), rank 0 prints it once on stderr and
    every rank returns 2. When only some did (the others are waiting in a collective operation and would hang
    for ever), after `wait` seconds each failing rank prints its message and calls MPI_Abort(2), which stops
    every rank; mpirun then exits with 2. err_comm is a duplicate of comm made before anything could fail, so
    that this agreement never matches another collective operation."""
    if comm.size == 1:
        print(f"error: {error}", file=sys.stderr)
        return 2
    request = err_comm.Ibarrier()
    t0 = time.monotonic()
    while not request.Test():
        if time.monotonic() - t0 > wait:
            print(f"error: {error}", file=sys.stderr, flush=True)
            err_comm.Abort(2)
        time.sleep(0.005)
    if comm.rank == 0:
        print(f"error: {error}", file=sys.stderr, flush=True)
    return 2
