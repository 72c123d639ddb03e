"""Scene files: the TOML description of a simulation, its validation and its reference documentation.

Units, in every key: length mm, force N, stress and pressure MPa (= N/mm^2), time s, permeability
mm^4/(N s) (= mm^2/(MPa s)).

`SCHEMA` describes every key once, as plain data; `validate` (the checks and the defaults) and
`reference_markdown` (the documentation) are both generated from it, so they cannot disagree.

    scene = load("demos/confined_creep.toml")       # dict with every default filled in
    times = time_points(scene["time"])              # step end times, s
    amp = amplitude_function(scene["boundary"][0])  # t -> load factor

Problems are reported as one-line `SceneError`s naming the file, the full key path and the fix. This module
is cheap to import (no DOLFINx); mesh-dependent checks (group names, dimensions of file meshes) come later.
"""

import copy
import difflib
import math
import os
import re
import tomllib
from dataclasses import dataclass

import numpy as np


class SceneError(ValueError):
    """A problem in a scene, as one line: file, key path, what is wrong and what to do."""


# --------------------------------------------------------------------------------------------- schema types

class Per(dict):
    """A field of a Key that depends on the value of its `switch` sibling: {switch value: field value}."""


@dataclass(frozen=True)
class Derived:
    """A default computed from other keys (documented by `text`, filled in by a table rule)."""
    text: str


@dataclass(frozen=True)
class Key:
    """One key of a table.

    type      a name in TYPES ("number", "integer", "number[2]", "component[]", "amplitude", ...), or a Per
    doc       short meaning (it ends every error message about the key), or a Per
    unit      "mm", "MPa", "s", "mm^4/(N s)", "dimensionless"; "" for names, choices, counts, flags; or a Per
    default   filled in when the key is absent (None: stays absent); a Per or a Derived
    required  a missing key is an error (only where it applies, see `only` and `needs`)
    allowed   the allowed values: a tuple, or a dict {value: meaning}; or a Per
    check     a condition on the value (on each element of an array): "> 0", ">= 0 and < 1", "non-empty",
              "a .msh file"; or a Per
    switch    the sibling key that `only` and the Per fields refer to
    only      the key applies only when `switch` has one of these values
    needs     the key applies only when this sibling key is given
    excludes  the key may not be given together with this sibling key
    """
    type: object
    doc: object
    unit: object = ""
    default: object = None
    required: bool = False
    allowed: object = ()
    check: object = ""
    switch: str = ""
    only: tuple = ()
    needs: str = ""
    excludes: str = ""


@dataclass(frozen=True)
class Table:
    """A table of keys (Key or Table values).

    many      "": one table; "named": a table of named tables ([bodies.<name>]); "list": an array of tables
    min_items for "named"/"list": the least number of entries
    rules     functions rule(table, path) run after the keys, on the validated table with its defaults; they
              check relations between keys and may complete `table`. Their docstrings are the rules printed
              in the reference.
    """
    doc: str
    keys: dict
    required: bool = False
    many: str = ""
    min_items: int = 0
    rules: tuple = ()


MECHANICAL_TYPES = ("bone", "fixed", "symmetry", "displacement", "traction", "pressure")
FLUID_TYPES = ("bone", "symmetry", "impermeable", "fluid_pressure", "drained")
VALUE_TYPES = ("displacement", "traction", "pressure", "fluid_pressure")
MESH_DIMENSION = {"layer": 2, "slab": 3, "two_layers": 2, "joint_2d": 2, "two_slabs": 3, "joint_3d": 3}


# --------------------------------------------------------------------------------------------- rules

def _rule_step_kind(seg, path):
    """Each segment is either uniform (`steps`) or geometric (`dt0`, `growth`, `dt_max`)."""
    if "steps" not in seg and "dt0" not in seg:
        _fail(f"{path}: give steps (uniform steps) or dt0 (first step of geometrically growing steps, s)")


def _rule_schedule(time, path):
    """Segment ends increase strictly; the first segment starts at t = 0, each next one at the previous end;
    `dt_max` defaults to the segment length and, when given, is at least `dt0`."""
    start = 0.0
    for i, seg in enumerate(time["segments"]):
        where = f"{path}.segments[{i}]"
        if seg["end"] <= start:
            _fail(f"{where}.end = {_show(seg['end'])}: must be greater than the previous segment's end "
                  f"({_show(start)} s); segment ends are absolute times and must increase")
        if "dt0" in seg:
            if "dt_max" not in seg:
                seg["dt_max"] = seg["end"] - start
            elif seg["dt_max"] < seg["dt0"]:
                _fail(f"{where}.dt_max = {_show(seg['dt_max'])}: must be >= dt0 = {_show(seg['dt0'])} "
                      "(largest step, s); raise dt_max or lower dt0")
        start = seg["end"]


def _rule_ramp(entry, path):
    """`ramp = r` is stored as `amplitude = [[0, 0], [r, 1]]` in the validated scene."""
    if "ramp" in entry:
        entry["amplitude"] = [[0.0, 0.0], [entry.pop("ramp"), 1.0]]


def _rule_unique_outputs(output, path):
    """Each name appears once in `boundaries`."""
    names = output["boundaries"]
    for i, name in enumerate(names):
        if name in names[:i]:
            _fail(f"{path}.boundaries[{i}] = {_show(name)}: listed twice; remove the repetition")


def _rule_boundary_pairs(scene, path):
    """One name may carry one mechanical condition (bone, fixed, symmetry, displacement, traction, pressure)
    and one fluid condition (impermeable, fluid_pressure, drained); bone and symmetry are both."""
    seen = {}
    for j, entry in enumerate(scene["boundary"]):
        for kind, types in (("mechanical", MECHANICAL_TYPES), ("fluid", FLUID_TYPES)):
            if entry["type"] not in types:
                continue
            i = seen.setdefault((entry["name"], kind), j)
            if i != j:
                other = scene["boundary"][i]["type"]
                _fail(f"boundary[{j}].type = {_show(entry['type'])}: conflicts with boundary[{i}].type = "
                      f"{_show(other)} on {_show(entry['name'])} (both set the {kind} condition); a name takes "
                      f"one mechanical ({', '.join(MECHANICAL_TYPES)}) and one fluid "
                      f"({', '.join(FLUID_TYPES)}) condition: remove one of them")


def _rule_value_dimension(scene, path):
    """For generated meshes (layer: 2D, slab: 3D) a displacement or traction `value` has one entry per
    coordinate; for file meshes this is checked when the mesh is read."""
    dim = MESH_DIMENSION.get(scene["mesh"]["generator"])
    for j, entry in enumerate(scene["boundary"]):
        if dim and entry["type"] in ("displacement", "traction") and len(entry["value"]) != dim:
            _fail(f"boundary[{j}].value = {_show(entry['value'])}: has {len(entry['value'])} components but a "
                  f"{scene['mesh']['generator']} mesh is {dim}D; give {dim} ({_about(_VALUE_KEY, entry['type'])})")


def _rule_paper_cells(scene, path):
    """`elements = "paper"` needs quadrilateral or hexahedral cells."""
    cell = scene["mesh"].get("cell_type")
    if scene["formulation"]["elements"] == "paper" and cell in ("triangle", "tetrahedron"):
        _fail(f"formulation.elements = 'paper': needs quadrilateral or hexahedral cells (mesh.cell_type = "
              f"{_show(cell)}); use elements = 'stable', or a quadrilateral/hexahedron cell_type")


def _rule_contact_motion(entry, path):
    """`control` and `value` have one entry per component of the obstacle's translation; each control is
    displacement or force."""
    if "control" not in entry or "value" not in entry:
        if ("control" in entry) != ("value" in entry):
            _fail(f"{path}: give control and value together")
        return
    for i, c in enumerate(entry["control"]):
        if c not in ("displacement", "force"):
            _fail(f"{path}.control[{i}] = {_show(c)}: must be 'displacement' (prescribed, mm) or 'force' "
                  "(applied to the obstacle, N; N/mm in plane strain)")
    if len(entry["control"]) != len(entry["value"]):
        _fail(f"{path}.value = {_show(entry['value'])}: needs one entry per component of control = "
              f"{_show(entry['control'])}")


def _rule_contact_scene(scene, path):
    """Contact needs the paper's elements (Lagrange Q1 u and W share the surface nodes with the multipliers);
    each pair names exactly one of obstacle (rigid) or master (deformable); vectors have the mesh dimension."""
    dim = MESH_DIMENSION.get(scene["mesh"]["generator"])
    for j, entry in enumerate(scene.get("contact", [])):
        if scene["formulation"]["elements"] != "paper":
            _fail(f"contact[{j}]: contact needs formulation.elements = 'paper' (Q1-Q1-DG0: the multipliers live "
                  "on the surface nodes of u and W); set it")
        if ("obstacle" in entry) == ("master" in entry):
            _fail(f"contact[{j}]: give either obstacle (a rigid obstacle) or master (the facet group of the "
                  "other deformable body), exactly one")
        if "master" in entry:
            if entry["master"] == entry["slave"]:
                _fail(f"contact[{j}].master = {_show(entry['master'])}: must differ from slave")
            if "control" in entry:
                _fail(f"contact[{j}]: control/value move a rigid obstacle; a deformable pair takes none (load the "
                      "bodies through [[boundary]] entries)")
            continue
        if "control" not in entry:
            _fail(f"contact[{j}]: a rigid obstacle needs control and value (its prescribed displacement or "
                  "applied force per component)")
        if dim and len(entry["control"]) != dim:
            _fail(f"contact[{j}].control = {_show(entry['control'])}: a {scene['mesh']['generator']} mesh is "
                  f"{dim}D; give {dim} components")
        for key in ("centre", "point", "normal"):
            ob = entry["obstacle"]
            if key in ob and dim and len(ob[key]) != dim:
                _fail(f"contact[{j}].obstacle.{key} = {_show(ob[key])}: needs {dim} components ({dim}D mesh)")


# --------------------------------------------------------------------------------------------- the schema

_ONLY_LAYER = dict(switch="generator", only=("layer",))
_PAIRS = ("two_layers", "joint_2d")
_PAIRS_3D = ("two_slabs", "joint_3d")
_JOINTS = ("joint_2d", "joint_3d")
_ONLY_SLAB = dict(switch="generator", only=("slab",))

_VALUE_KEY = Key(
    type=Per(displacement="component[]", traction="number[]", pressure="number", fluid_pressure="number"),
    doc=Per(displacement="displacement per component, a number or \"free\" each",
            traction="nominal traction vector (force per reference area)",
            pressure="normal pressure, positive pushes into the body",
            fluid_pressure="prescribed pore pressure"),
    unit=Per(displacement="mm", traction="MPa", pressure="MPa", fluid_pressure="MPa"),
    required=True, switch="type", only=VALUE_TYPES)

_ROUND = ("circle", "cylinder", "sphere")

SCHEMA = Table(doc="the top level of a scene file",
               rules=(_rule_boundary_pairs, _rule_value_dimension, _rule_paper_cells, _rule_contact_scene), keys={
    "title": Key("string", "title of the scene, used in logs and reports"),
    "mesh": Table(doc="the mesh: generated (layer, slab) or read from a gmsh file", required=True,
                  keys={
        "generator": Key("string", "how the mesh is made", required=True, allowed={
            "layer": "2D rectangle width x thickness (y up); facet groups bottom, top, left, right; "
                     "cell region cartilage",
            "slab": "3D box lx x ly x thickness (z up); facet groups bottom, top, x0, x1, y0, y1; "
                    "cell region cartilage",
            "two_layers": "two stacked 2D layers with non-matching meshes (contact between them); regions lower, "
                          "upper; facet groups lower_bottom, lower_top, lower_left, lower_right, upper_bottom, "
                          "upper_top, upper_left, upper_right",
            "joint_2d": "the paper's second example: a flat lower layer on bone and a curved upper body (cartilage "
                        "layer under bone); regions lower, upper_cartilage, upper_bone; facet groups lower_bottom, "
                        "lower_top, lower_left, lower_right, upper_surface, upper_sides, upper_bone_sides, upper_top",
            "two_slabs": "two stacked 3D boxes with non-matching meshes (contact between them); regions lower, "
                         "upper; facet groups lower_{bottom,top,x0,x1,y0,y1}, upper_{bottom,top,x0,x1,y0,y1}",
            "joint_3d": "a 3D joint: a flat plateau layer on bone and a convex condyle (spherical cap cartilage "
                        "layer under bone); regions lower, upper_cartilage, upper_bone; facet groups lower_bottom, "
                        "lower_top, lower_x0, lower_x1, lower_y0, lower_y1, upper_surface, upper_sides, "
                        "upper_bone_sides, upper_top",
            "file": "gmsh .msh file; its physical groups name the cell regions and facet groups"}),
        "width": Key("number", "width of the layer (x)", "mm", default=1.0, check="> 0", **_ONLY_LAYER),
        "thickness": Key("number", "thickness of the layer or slab (y in 2D, z in 3D)", "mm", required=True,
                         check="> 0", switch="generator", only=("layer", "slab")),
        "nx": Key("integer", "cells across the layer (x)", default=4, check=">= 1", **_ONLY_LAYER),
        "ny": Key("integer", "cells through the thickness of the layer (y)", default=8, check=">= 1",
                  **_ONLY_LAYER),
        "size": Key("number[2]", "lateral size [lx, ly] of the slab", "mm", default=[1.0, 1.0], check="> 0",
                    **_ONLY_SLAB),
        "cells": Key("integer[3]", "cells [nx, ny, nz] of the slab, nz through the thickness", default=[2, 2, 8],
                     check=">= 1", **_ONLY_SLAB),
        "cell_type": Key("string", "cell shape", switch="generator", only=("layer", "slab") + _PAIRS + _PAIRS_3D,
                         default=Per(layer="quadrilateral", slab="hexahedron", two_layers="quadrilateral",
                                     joint_2d="quadrilateral", two_slabs="hexahedron", joint_3d="hexahedron"),
                         allowed=Per(layer=("quadrilateral", "triangle"), slab=("hexahedron", "tetrahedron"),
                                     two_layers=("quadrilateral", "triangle"), joint_2d=("quadrilateral",),
                                     two_slabs=("hexahedron", "tetrahedron"),
                                     joint_3d=("hexahedron", "tetrahedron"))),
        "grading": Key("number", "ratio of successive cell heights through the layer; > 1 refines toward the top",
                       "dimensionless", default=1.0, check="> 0", **_ONLY_LAYER),
        "load_width": Key("number", "width of the loaded part of the top, from the left edge (a whole number "
                          "of cells); splits top into top_load and top_free", "mm", check="> 0", **_ONLY_LAYER),
        **{f"{body}_{key}": Key(kind, f"{what} of the {body} layer", unit, required=True, check=check,
                                switch="generator", only=only)
           for body in ("lower", "upper")
           for key, kind, what, unit, check, only in (
               ("width", "number", "width (x)", "mm", "> 0", ("two_layers",) if body == "upper" else _PAIRS),
               ("thickness", "number", "thickness (y; joint_3d: of the condyle's cartilage)", "mm", "> 0",
                _PAIRS + (("joint_3d",) if body == "upper" else ())),
               ("nx", "integer", "cells across (along the arc for joint_2d)", "", ">= 1", _PAIRS),
               ("ny", "integer", "cells through the thickness", "", ">= 1", _PAIRS))},
        "lower_size": Key("number[3]", "size [lx, ly, thickness] of the lower box (plateau)", "mm", required=True,
                          check="> 0", switch="generator", only=_PAIRS_3D),
        "lower_cells": Key("integer[3]", "cells [nx, ny, nz] of the lower box", required=True, check=">= 1",
                           switch="generator", only=_PAIRS_3D),
        "upper_size": Key("number[3]", "size [lx, ly, thickness] of the upper box", "mm", required=True,
                          check="> 0", switch="generator", only=("two_slabs",)),
        "upper_cells": Key("integer[3]", "cells of the upper body: [nx, ny, nz] (two_slabs); [per side of the "
                           "footprint, through the cartilage, through the bone] (joint_3d)", required=True,
                           check=">= 1", switch="generator", only=_PAIRS_3D),
        "upper_origin": Key("number[2]", "[x, y] of the upper box's corner", "mm", default=[0.0, 0.0],
                            switch="generator", only=("two_slabs",)),
        "centre": Key("number[2]", "[x, y] of the condyle's axis (its lowest point) at t = 0", "mm",
                      default=[8.0, 8.0], switch="generator", only=("joint_3d",)),
        "upper_x0": Key("number", "x of the upper layer's left edge", "mm", default=0.0, switch="generator",
                        only=("two_layers",)),
        "gap": Key("number", "initial gap between the layers (joints: below the upper body's lowest point)", "mm",
                   default=0.0, check=">= 0", switch="generator", only=_PAIRS + _PAIRS_3D),
        "radius": Key("number", "radius of the upper body's convex cartilage surface", "mm", default=30.0,
                      check="> 0", switch="generator", only=_JOINTS),
        "half_span": Key("number", "half of the upper body's extent in x (joint_3d: half the side of its square "
                         "footprint)", "mm", default=6.0, check="> 0", switch="generator", only=_JOINTS),
        "x_centre": Key("number", "x of the upper body's axis (its lowest point) at t = 0", "mm", default=8.0,
                        switch="generator", only=("joint_2d",)),
        "bone_thickness": Key("number", "thickness of the upper body's bone above its cartilage ends", "mm",
                              default=2.0, check="> 0", switch="generator", only=_JOINTS),
        "bone_ny": Key("integer", "cells through the upper bone", default=3, check=">= 1", switch="generator",
                       only=("joint_2d",)),
        "file": Key("string", "gmsh mesh file, relative to the scene file's folder", required=True,
                    check="a .msh file", switch="generator", only=("file",)),
    }),
    "formulation": Table(doc="the discretization", keys={
        "kinematics": Key("string", "kinematics", default="large", allowed={
            "large": "finite deformation, total Lagrangian (Newton iterations)",
            "small_strain": "linearized, infinitesimal strain (one linear solve per step)"}),
        "elements": Key("string", "finite elements of (u, W, p)", default="stable", allowed={
            "stable": "P2/Q2 displacement, Raviart-Thomas flux W, DG0 pressure (inf-sup stable)",
            "paper": "Q1 u, Q1 W, DG0 p as in Chen, Chen & Hisada (2005); quadrilateral/hexahedral cells only"}),
    }),
    "bodies": Table(doc="one table per cell region (physical group) of the mesh, named after the region",
                    required=True, many="named", min_items=1, keys={
        "solid": Table(doc="the drained solid skeleton", required=True, keys={
            "model": Key("string", "constitutive model of the solid", required=True, allowed={
                "linear_elastic": "Hooke's law (small strain)",
                "saint_venant_kirchhoff": "Saint Venant-Kirchhoff (Hooke's law in Green-Lagrange strain)",
                "neo_hookean": "compressible neo-Hookean",
                "holmes_mow": "Holmes-Mow exponential strain stiffening (needs beta)"}),
            "E": Key("number", "Young's modulus of the drained solid", "MPa", required=True, check="> 0"),
            "nu": Key("number", "Poisson's ratio of the drained solid; below 0.5, as the drained skeleton "
                      "is compressible", "dimensionless", required=True, check="> -1 and < 0.5"),
            "beta": Key("number", "Holmes-Mow exponential stiffening coefficient", "dimensionless",
                        required=True, check="> 0", switch="model", only=("holmes_mow",)),
        }),
        "permeability": Table(doc="Darcy permeability of the solid to the fluid", required=True, keys={
            "model": Key("string", "permeability model", required=True, allowed={
                "constant": "k everywhere, at every strain",
                "holmes_mow": "k ((J - phi0)/(1 - phi0))^alpha exp(M (J^2 - 1)/2)",
                "none": "no fluid: an elastic body (e.g. bone); its flux W and pressure p are zero and its "
                        "surfaces impermeable"}),
            "k": Key("number", "permeability in the reference state", "mm^4/(N s)", required=True, check="> 0",
                     switch="model", only=("constant", "holmes_mow")),
            "phi0": Key("number", "solid volume fraction in the reference state", "dimensionless",
                        required=True, check=">= 0 and < 1", switch="model", only=("holmes_mow",)),
            "alpha": Key("number", "power-law exponent of the Holmes-Mow permeability", "dimensionless",
                         default=0.0, check=">= 0", switch="model", only=("holmes_mow",)),
            "M": Key("number", "exponential coefficient of the Holmes-Mow permeability", "dimensionless",
                     default=0.0, check=">= 0", switch="model", only=("holmes_mow",)),
        }),
    }),
    "boundary": Table(doc="boundary conditions, each on a named facet group of the mesh; free surfaces are "
                      "drained (p = 0) and traction free", many="list", rules=(_rule_ramp,), keys={
        "name": Key("string", "facet group (physical group) of the mesh", required=True, check="non-empty"),
        "type": Key("string", "kind of condition", required=True, allowed={
            "bone": "u = 0 and W.N = 0 (bonded to impermeable bone)",
            "fixed": "u = 0, drained",
            "symmetry": "u.N = 0 and W.N = 0",
            "impermeable": "W.N = 0, no fluid flux through the surface",
            "displacement": "prescribed displacement components (value, mm)",
            "traction": "prescribed nominal traction (value, MPa)",
            "pressure": "normal pressure (value, MPa), positive pushes into the body",
            "fluid_pressure": "prescribed pore pressure (value, MPa)",
            "drained": "p = 0 (the default of every free surface)"}),
        "value": _VALUE_KEY,
        "amplitude": Key("amplitude", "time function [[t, a], ...] multiplying value, linear between points, "
                         "held after the last", "s, dimensionless", default=[[0.0, 1.0]], switch="type",
                         only=VALUE_TYPES, excludes="ramp"),
        "ramp": Key("number", "ramp time, shortcut for amplitude = [[0, 0], [ramp, 1]]", "s", check="> 0",
                    switch="type", only=VALUE_TYPES, excludes="amplitude"),
    }),
    "contact": Table(doc="contact of a slave surface with a rigid impermeable obstacle (frictionless; "
                     "Lagrange multipliers lambda (contact traction) and pi (contact fluid pressure) at the "
                     "slave nodes)", many="list", rules=(_rule_ramp, _rule_contact_motion), keys={
        "slave": Key("string", "facet group of the mesh that meets the obstacle (the slave surface)",
                     required=True, check="non-empty"),
        "master": Key("string", "facet group of the other deformable body (the master surface), instead of "
                      "an obstacle", check="non-empty"),
        "method": Key("string", "discretization of a deformable pair", default="proposed", allowed={
            "proposed": "contact work integrated over both surfaces (Chen, Chen & Hisada 2005): passes the "
                        "contact patch test",
            "nts": "conventional one-pass node-to-segment, concentrated forces at the slave nodes"}),
        "search_radius": Key("number", "radius of the contact search around each node; default 2 facet sizes",
                             "mm", check="> 0"),
        "obstacle": Table(doc="the rigid impermeable obstacle (the master surface)", keys={
            "shape": Key("string", "shape of the obstacle", required=True, allowed={
                "plane": "a plane through point with outward normal (toward the body)",
                "circle": "a disc (2D) of radius about centre",
                "cylinder": "a cylinder of radius about centre and axis (3D; in 2D the same as circle)",
                "sphere": "a ball of radius about centre"}),
            "centre": Key("number[]", "centre of the circle, cylinder or sphere at t = 0", "mm", required=True,
                          switch="shape", only=_ROUND),
            "radius": Key("number", "radius", "mm", required=True, check="> 0", switch="shape", only=_ROUND),
            "axis": Key("number[]", "axis of the cylinder (3D)", "dimensionless", default=[0.0, 0.0, 1.0],
                        switch="shape", only=("cylinder",)),
            "point": Key("number[]", "a point of the plane at t = 0", "mm", required=True, switch="shape",
                         only=("plane",)),
            "normal": Key("number[]", "outward normal of the plane, pointing toward the body", "dimensionless",
                          required=True, switch="shape", only=("plane",)),
        }),
        "control": Key("string[]", "per component of the obstacle's translation: 'displacement' (prescribed) "
                       "or 'force' (applied to the obstacle; the translation is then an unknown and the run "
                       "starts from first touch); rigid obstacles only"),
        "value": Key("number[]", "per component: the obstacle's displacement (mm) or the force applied to it "
                     "(N; N per mm of thickness in plane strain), times amplitude; rigid obstacles only",
                     "mm or N"),
        "amplitude": Key("amplitude", "time function [[t, a], ...] multiplying value, linear between points, "
                         "held after the last", "s, dimensionless", default=[[0.0, 1.0]], excludes="ramp"),
        "ramp": Key("number", "ramp time, shortcut for amplitude = [[0, 0], [ramp, 1]]", "s", check="> 0",
                    excludes="amplitude"),
        "complementarity_scale": Key("number", "c_n of the active-set test lambda/c_n - gap > 0; default E/h "
                                     "of the slave body (changes the active-set iteration, not the solution)",
                                     "MPa/mm", check="> 0"),
    }),
    "time": Table(doc="the time schedule", required=True, rules=(_rule_schedule,), keys={
        "segments": Table(doc="segments of the schedule in order, as inline tables", required=True, many="list",
                          min_items=1, rules=(_rule_step_kind,), keys={
            "end": Key("number", "end time of the segment", "s", required=True, check="> 0"),
            "steps": Key("integer", "number of equal steps (uniform segment)", check=">= 1", excludes="dt0"),
            "dt0": Key("number", "first step (geometric segment)", "s", check="> 0", excludes="steps"),
            "growth": Key("number", "ratio of successive steps (geometric segment)", "dimensionless",
                          default=1.0, check=">= 1", needs="dt0"),
            "dt_max": Key("number", "largest step (geometric segment)", "s", default=Derived("the segment length"),
                          check="> 0", needs="dt0"),
        }),
    }),
    "solver": Table(doc="the nonlinear and linear solvers", keys={
        "rtol": Key("number", "Newton relative tolerance on the residual norm", "dimensionless", default=1e-9,
                    check="> 0 and < 1"),
        "atol": Key("number", "Newton absolute tolerance on the residual norm", "as the residual norm (mixed)",
                    default=1e-12, check="> 0"),
        "max_it": Key("integer", "Newton iterations per step", default=25, check=">= 1"),
        "max_cutbacks": Key("integer", "step halvings before giving up", default=8, check=">= 0"),
        "linear_solver": Key("string", "linear solver of the Newton iterations", default="mumps", allowed={
            "mumps": "MUMPS (direct LU)", "superlu_dist": "SuperLU_DIST (direct LU)",
            "petsc": "PETSc's own LU (serial runs)",
            "iterative": "FGMRES with a block preconditioner: Schur-complement fieldsplit over (u, W) | (p, "
                         "contact multipliers), GAMG on u, Jacobi on W, block-Jacobi ILU(0) on the Schur "
                         "complement (selfp); memory grows with the matrix, not its factors: for 3D beyond LU "
                         "(options under fieldsplit_uw_fieldsplit_u_, fieldsplit_uw_fieldsplit_w_, "
                         "fieldsplit_dual_ in solver.petsc_options)"}),
        "petsc_options": Key("string[]", "extra PETSc options for the Newton solver and its linear solver, "
                             "\"name=value\" each, without the leading dash (e.g. \"ksp_type=gmres\", "
                             "\"pc_type=bjacobi\", \"ksp_monitor=\"); applied after the defaults, so they override "
                             "them (the direct or the iterative solver)", default=[], check="name=value"),
    }),
    "output": Table(doc="what a run writes", rules=(_rule_unique_outputs,), keys={
        "boundaries": Key("string[]", "facet groups tracked in history.csv (mean displacement, reaction force)",
                          default=[], check="non-empty"),
        "fields": Key("boolean", "write fields (VTX) for ParaView", default=True),
        "field_every": Key("integer", "write fields every N steps", default=1, check=">= 1"),
    }),
})

INTERNAL_KEYS = ("_path",)   # added by load(); passed through by validate()


# --------------------------------------------------------------------------------------------- value types

class _Invalid(Exception):
    """A scene problem, message without the source (validate adds it)."""


class _Bad(Exception):
    """A value problem found by a type converter: problem text, and the array index it is at (or None)."""

    def __init__(self, problem, index=None, got=None):
        super().__init__(problem)
        self.problem, self.index, self.got = problem, index, got


def _fail(message):
    raise _Invalid(message)


def _kind(v):
    """TOML's name of the type of v, with its article."""
    for t, name in ((bool, "a boolean"), (int, "an integer"), (float, "a float"), (str, "a string"),
                    (list, "an array"), (dict, "a table")):
        if isinstance(v, t):
            return name
    return "a date/time"


def _number(v):
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise _Bad(f"must be a number, not {_kind(v)}")
    if not math.isfinite(v):
        raise _Bad("must be a finite number")
    return float(v)


def _integer(v):
    if isinstance(v, float) and v.is_integer():
        raise _Bad(f"must be an integer (write {int(v)}, not {v})")
    if isinstance(v, bool) or not isinstance(v, int):
        raise _Bad(f"must be an integer, not {_kind(v)}")
    return v


def _string(v):
    if not isinstance(v, str):
        raise _Bad(f"must be a string, not {_kind(v)}")
    return v


def _boolean(v):
    if not isinstance(v, bool):
        raise _Bad(f"must be true or false, not {_kind(v)}")
    return v


def _component(v):
    if v == "free":
        return v
    try:
        return _number(v)
    except _Bad:
        got = repr(v) if isinstance(v, str) else _kind(v)
        raise _Bad(f"must be a number or \"free\", not {got}") from None


def _amplitude(v):
    """[[t, a], ...]: at least one point, times >= 0 and strictly increasing."""
    if not isinstance(v, list) or not v:
        raise _Bad("must be a non-empty array of [t, a] points" + (f", not {_kind(v)}" if v != [] else ""))
    out = []
    for i, point in enumerate(v):
        try:
            if not isinstance(point, list) or len(point) != 2:
                raise _Bad("")
            t, a = _number(point[0]), _number(point[1])
        except _Bad:
            raise _Bad("each point must be [t, a], two numbers (time in s, factor)", i, point) from None
        if t < 0:
            raise _Bad("times must be >= 0", i, point)
        if out and t <= out[-1][0]:
            raise _Bad(f"times must increase strictly (t = {_show(t)} after {_show(out[-1][0])})", i, point)
        out.append([t, a])
    return out


_SCALARS = {"number": (_number, "number"), "integer": (_integer, "integer"), "string": (_string, "string"),
            "boolean": (_boolean, "boolean"), "component": (_component, "number or \"free\"")}
TYPES = {name: label for name, (_, label) in _SCALARS.items()}
TYPES.update({"number[2]": "array of 2 numbers", "number[3]": "array of 3 numbers", "integer[3]": "array of 3 integers",
              "number[]": "array of numbers", "component[]": "array of numbers or \"free\"",
              "string[]": "array of strings", "amplitude": "array of [t, a] points"})


def _convert(type_name, v):
    """The value v converted to `type_name` (floats for numbers, new lists), or _Bad."""
    if type_name == "amplitude":
        return _amplitude(v)
    m = re.fullmatch(r"(\w+)\[(\d*)\]", type_name)
    if not m:
        return _SCALARS[type_name][0](v)
    convert, n = _SCALARS[m[1]][0], m[2]
    if not isinstance(v, list):
        raise _Bad(f"must be an {TYPES[type_name]}, not {_kind(v)}")
    if n and len(v) != int(n):
        raise _Bad(f"must have {n} entries (got {len(v)})")
    out = []
    for i, x in enumerate(v):
        try:
            out.append(convert(x))
        except _Bad as e:
            raise _Bad(e.problem, i, x) from None
    return out


_COMPARE = {">": float.__gt__, ">=": float.__ge__, "<": float.__lt__, "<=": float.__le__}


def _passes(check, x):
    """Whether x satisfies the check string ("> 0 and < 1", "non-empty", "a .msh file")."""
    if check == "non-empty":
        return bool(x.strip())
    if check == "a .msh file":
        return x.lower().endswith(".msh")
    if check == "name=value":
        name = x.split("=", 1)[0]
        return "=" in x and bool(name) and not name.startswith("-") and " " not in name
    for part in check.split(" and "):
        op, bound = part.split()
        if not _COMPARE[op](float(x), float(bound)):
            return False
    return True


# --------------------------------------------------------------------------------------------- validation

def _show(v):
    """A value as it appears in messages: 'text', true, 1.0, [1.0, 'free']."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, list):
        text = "[" + ", ".join(_show(x) for x in v) + "]"
        return text if len(text) <= 60 else text[:56] + " ...]"
    if isinstance(v, dict):
        return "{...}"
    return repr(v)


def _pick(field, switch_value):
    return field.get(switch_value) if isinstance(field, Per) else field


def _about(key, switch_value=None):
    """'meaning, unit' of a key, closing its error messages."""
    doc, unit = _pick(key.doc, switch_value), _pick(key.unit, switch_value)
    return f"{doc}, {unit}" if unit else doc or ""


def _join(path, name):
    return f"{path}.{name}" if path else name


def _label(path):
    """How a table is named in messages: [mesh], boundary[2], the top level."""
    if not path:
        return "the top level"
    return path if path.endswith("]") else f"[{path}]"


def _alternatives(values):
    values = [_show(v) for v in values]
    return values[0] if len(values) == 1 else ", ".join(values[:-1]) + " or " + values[-1]


def _suggest(name, candidates):
    close = difflib.get_close_matches(name, [str(c) for c in candidates], n=1)
    return f"; did you mean {close[0]!r}?" if close else ""


def _value(key, v, path, sw):
    """The validated value of a given key."""
    try:
        out = _convert(_pick(key.type, sw), v)
    except _Bad as e:
        where, got = (path, v) if e.index is None else (f"{path}[{e.index}]", e.got)
        _fail(f"{where} = {_show(got)}: {e.problem} ({_about(key, sw)})")
    allowed = _pick(key.allowed, sw)
    if allowed and out not in allowed:
        _fail(f"{path} = {_show(v)}: must be one of {', '.join(_show(a) for a in allowed)}"
              f"{_suggest(out, allowed)} ({_about(key, sw)})")
    check = _pick(key.check, sw)
    if check:
        items = list(enumerate(out)) if isinstance(out, list) else [(None, out)]
        for i, x in items:
            if x != "free" and not _passes(check, x):
                where = path if i is None else f"{path}[{i}]"
                _fail(f"{where} = {_show(x)}: must be {check} ({_about(key, sw)})")
    return out


def _key(key, name, given, out, path):
    """The validated value of key `name` of a table (None: absent)."""
    p = _join(path, name)
    sw = out.get(key.switch) if key.switch else None
    applies = not key.only or sw in key.only
    if name in given:
        v = given[name]
        if not applies:
            about = _about(key, sw)
            _fail(f"{p} = {_show(v)}: only allowed with {key.switch} = {_alternatives(key.only)} (here "
                  f"{key.switch} = {_show(sw)}); remove it" + (f" ({about})" if about else ""))
        if key.needs and key.needs not in given:
            _fail(f"{p} = {_show(v)}: only allowed together with {key.needs}; remove it or give "
                  f"{key.needs} ({_about(key, sw)})")
        if key.excludes and key.excludes in given:
            _fail(f"{_label(path)}: give either {name} or {key.excludes}, not both; remove one")
        return _value(key, v, p, sw)
    if not applies or (key.needs and key.needs not in given):
        return None
    if key.required:
        _fail(f"missing required key {p} ({_about(key, sw)}); add it to {_label(path)}")
    default = _pick(key.default, sw)
    return None if isinstance(default, Derived) else copy.deepcopy(default)


def _table(spec, given, path):
    """A new validated table: known keys only, checked, defaults filled in, rules applied."""
    for name in given:
        if name not in spec.keys:
            hint = _suggest(name, spec.keys) or "; remove it or fix its name"
            _fail(f"unknown key {name!r} in {_label(path)}{hint} (allowed: {', '.join(spec.keys)})")
    out = {}
    for name, sub in spec.keys.items():
        p = _join(path, name)
        if isinstance(sub, Table):
            if name in given:
                out[name] = _section(sub, given[name], p)
            elif sub.required:
                what = {"list": "array of tables", "named": "table"}.get(sub.many, "table")
                _fail(f"missing required {what} {p} ({sub.doc}); add {_header(sub, p)} to the scene")
            elif sub.many == "" and any(isinstance(k, Key) and k.required and not k.only for k in sub.keys.values()):
                pass     # an optional table with required keys is absent when not given (e.g. contact.obstacle)
            else:
                out[name] = [] if sub.many == "list" else {} if sub.many == "named" else _table(sub, {}, p)
        else:
            value = _key(sub, name, given, out, path)
            if value is not None:
                out[name] = value
    for rule in spec.rules:
        rule(out, path)
    return out


def _section(spec, v, path):
    """A validated sub-table, array of tables or table of named tables."""
    if spec.many == "list":
        if not isinstance(v, list) or not all(isinstance(x, dict) for x in v):
            _fail(f"{path} = {_show(v)}: must be an array of tables ({spec.doc}); write {_header(spec, path)}")
        if len(v) < spec.min_items:
            _fail(f"{path} = {_show(v)}: needs at least {spec.min_items} entry ({spec.doc}); add one")
        return [_table(spec, x, f"{path}[{i}]") for i, x in enumerate(v)]
    if not isinstance(v, dict):
        _fail(f"{path} = {_show(v)}: must be a table ({spec.doc}), not {_kind(v)}")
    if spec.many != "named":
        return _table(spec, v, path)
    if len(v) < spec.min_items:
        _fail(f"{path}: needs at least {spec.min_items} entry ({spec.doc}); add {_header(spec, path)}")
    out = {}
    for name, item in v.items():
        if not isinstance(item, dict):
            _fail(f"{path}.{name} = {_show(item)}: must be a table ({spec.doc}), not {_kind(item)}")
        out[name] = _table(spec, item, f"{path}.{name}")
    return out


def _header(spec, path):
    """The TOML header of a table: [mesh], [[boundary]], [bodies.<name>]."""
    path = re.sub(r"\[\d+\]", "", path)
    return {"list": f"[[{path}]]", "named": f"[{path}.<name>]"}.get(spec.many, f"[{path}]")


def validate(data, source="scene"):
    """A new, validated scene dict with every default filled in; the input is not modified.

    Raises SceneError (one line: source, key path, problem, fix) on the first problem found.
    """
    if not isinstance(data, dict):
        raise SceneError(f"{source}: a scene must be a table of keys, not {_kind(data)}")
    given = {k: v for k, v in data.items() if k not in INTERNAL_KEYS}
    try:
        out = _table(SCHEMA, given, "")
    except _Invalid as e:
        raise SceneError(f"{source}: {e}") from None
    out.update({k: data[k] for k in INTERNAL_KEYS if k in data})
    return out


def load(path):
    """Read, validate and complete a scene file (TOML). mesh.file becomes an absolute path (given relative to the
    scene file's folder) and must exist; `_path` holds the scene file's absolute path."""
    source = os.fspath(path)
    try:
        with open(source, "rb") as f:
            text = f.read().decode("utf-8")
        data = tomllib.loads(text)
    except OSError as e:
        raise SceneError(f"{source}: cannot read the scene file ({e.strerror}); check the path") from None
    except UnicodeDecodeError as e:
        raise SceneError(f"{source}: not UTF-8 text (byte {e.start}); save the scene file as UTF-8") from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError(_syntax_message(source, e, text)) from None
    scene = validate(data, source)
    folder = os.path.dirname(os.path.abspath(source))
    mesh = scene["mesh"]
    if mesh["generator"] == "file":
        resolved = os.path.normpath(os.path.join(folder, mesh["file"]))
        if not os.path.isfile(resolved):
            raise SceneError(f"{source}: mesh.file = {_show(mesh['file'])}: no such file {resolved}; give the path "
                             f"relative to the scene file's folder ({folder})")
        mesh["file"] = resolved
    scene["_path"] = os.path.abspath(source)
    return scene


def _syntax_message(source, err, text):
    """'file: line L, column C: invalid TOML (reason); fix ...' from a TOMLDecodeError on text."""
    message = str(err)
    m = re.search(r"\s*\(at line (\d+), column (\d+)\)$", message)
    if m:
        where, reason = f"line {m[1]}, column {m[2]}", message[:m.start()]
    else:   # "(at end of document)": an unclosed string, array or table
        where, reason = f"line {text.count(chr(10)) + 1} (end of file)", re.sub(r"\s*\(at end.*\)$", "", message)
    return f"{source}: {where}: invalid TOML ({reason}); fix the syntax there (see https://toml.io)"


# --------------------------------------------------------------------------------------------- helpers

MERGE_FRACTION = 1e-3   # a last step shorter than this fraction of the previous one is merged into it


def _uniform_points(start, end, steps):
    return [start + (end - start) * i / steps for i in range(1, steps)] + [end]


def _geometric_points(start, end, dt0, growth, dt_max):
    """dt_k = min(dt0 growth^k, dt_max); the last step lands on `end` (merged into the previous one if tiny)."""
    points, t, dt, previous = [], start, min(dt0, dt_max), None
    while True:
        remaining = end - t
        if dt >= remaining * (1 - 1e-12):
            if previous is not None and remaining < MERGE_FRACTION * previous:
                points[-1] = end
            else:
                points.append(end)
            return points
        t += dt
        points.append(t)
        previous, dt = dt, min(dt * growth, dt_max)


def time_points(time_table):
    """The step end times (s) of a [time] table, increasing, the last one exactly the last segment's end.

    Uniform segments: `steps` equal steps. Geometric segments: dt_k = min(dt0 growth^k, dt_max), k = 0, 1, ...
    within the segment, the last step shortened to land on `end`; a last step shorter than 1e-3 of the previous
    one is merged into the previous step (which then ends on `end`).
    """
    points, start = [], 0.0
    for seg in time_table["segments"]:
        end = float(seg["end"])
        if "steps" in seg:
            points += _uniform_points(start, end, int(seg["steps"]))
        else:
            points += _geometric_points(start, end, float(seg["dt0"]), float(seg.get("growth", 1.0)),
                                        float(seg.get("dt_max", end - start)))
        start = end
    return points


def amplitude_function(entry):
    """The time function a(t) of a [[boundary]] entry: piecewise linear through its amplitude points, held
    constant before the first and after the last; `ramp` r means [[0, 0], [r, 1]]; neither means a(t) = 1."""
    if "ramp" in entry:
        points = [[0.0, 0.0], [float(entry["ramp"]), 1.0]]
    else:
        points = entry.get("amplitude") or [[0.0, 1.0]]
    times = np.array([p[0] for p in points], dtype=float)
    values = np.array([p[1] for p in points], dtype=float)

    def amplitude(t):
        """The load factor at time t (s)."""
        return float(np.interp(t, times, values))

    return amplitude


# --------------------------------------------------------------------------------------------- documentation

def _toml(v):
    """A value in TOML syntax, for the reference."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml(x) for x in v) + "]"
    return repr(v)


def _per(field, render):
    """A field for the reference: rendered directly, or 'switch value: rendered' for each entry of a Per."""
    if isinstance(field, Per):
        return "; ".join(f"{k}: {render(v)}" for k, v in field.items())
    return render(field)


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def _key_row(name, key):
    default = _per(key.default, lambda d: d.text if isinstance(d, Derived) else
                   "–" if d is None else f"`{_toml(d)}`")
    if key.required:
        default = "required"
    allowed = _per(key.allowed, lambda a: ", ".join(f"`{_toml(x)}`" for x in a))
    check = _per(key.check, str)
    limits = "; ".join(x for x in (allowed, check) if x) or "–"
    meaning = _per(key.doc, str)
    notes = []
    if key.only:
        notes.append(f"Only with {key.switch} = {', '.join(_toml(x) for x in key.only)}.")
    if key.needs:
        notes.append(f"Only together with `{key.needs}`.")
    if key.excludes:
        notes.append(f"Not together with `{key.excludes}`.")
    cells = (f"`{name}`", _per(key.type, lambda t: TYPES[t]), _per(key.unit, lambda u: u or "–"), default,
             limits, " ".join([meaning + "."] + notes))
    return "| " + " | ".join(_cell(c) for c in cells) + " |"


def _section_markdown(title, spec, path, lines):
    """Append the reference of one table (and then of its sub-tables) to lines."""
    lines += ["", f"## {title}", "", spec.doc[0].upper() + spec.doc[1:] + "."
              + (" Required." if spec.required else "") + (f" At least {spec.min_items}." if spec.min_items else "")]
    rows, subs = [], []
    for name, sub in spec.keys.items():
        if isinstance(sub, Table):
            subs.append((name, sub))
            kind = {"list": "array of tables", "named": "table of named tables"}.get(sub.many, "table")
            default = "required" if sub.required else "`[]`" if sub.many == "list" else "defaults"
            rows.append(f"| `{name}` | {kind} | – | {default} | – | "
                        f"{_cell(sub.doc)}; see {_cell(_header(sub, _join(path, name)))}. |")
        else:
            rows.append(_key_row(name, sub))
    if rows:
        lines += ["", "| key | type | unit | default | allowed | meaning |", "| --- | --- | --- | --- | --- | --- |"]
        lines += rows
    for name, sub in spec.keys.items():
        if isinstance(sub, Key) and isinstance(sub.allowed, dict) and not isinstance(sub.allowed, Per):
            lines += ["", f"Values of `{name}`:", ""]
            lines += [f"- `{_toml(v)}`: {text}" for v, text in sub.allowed.items()]
    if spec.rules:
        lines += ["", "Rules:", ""] + [f"- {' '.join(r.__doc__.split())}" for r in spec.rules]
    for name, sub in subs:
        p = _join(path, name) + (".<name>" if sub.many == "named" else "")
        _section_markdown(_header(sub, _join(path, name)), sub, p, lines)


def reference_markdown():
    """The scene file reference (Markdown), generated from SCHEMA."""
    lines = ["# Scene file reference", "",
             "A scene is a TOML file. Units everywhere: length mm, force N, stress and pressure MPa (= N/mm²), "
             "time s, permeability mm⁴/(N·s). Keys not listed here are errors; absent optional keys take their "
             "defaults. Entries of arrays of tables are numbered from 0 in error messages (`boundary[0]`).",
             "", "*Generated from `cartilage_contact.scene.SCHEMA`.*"]
    _section_markdown("Top level", SCHEMA, "", lines)
    return "\n".join(lines) + "\n"
