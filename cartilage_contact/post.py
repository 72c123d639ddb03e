"""pyvista post-processing: meshes and fields to pictures (off-screen)."""

import numpy as np

from cartilage_contact.display import ensure_display

# dolfinx.plot.vtk_mesh gives Lagrange VTK cells (69/70/72); degree-1 cells as linear VTK cells draw
# quads as quads, not as two triangles.
_LINEAR_VTK = {69: 5, 70: 9, 71: 10, 72: 12, 5: 5, 9: 9, 10: 10, 12: 12}


def to_pyvista(msh, values=None, name="values"):
    """An UnstructuredGrid of a degree-1 DOLFINx mesh (process-local part), optionally with cell values."""
    import dolfinx.plot
    import pyvista as pv

    topology, cell_types, x = dolfinx.plot.vtk_mesh(msh)
    cell_types = np.array([_LINEAR_VTK.get(int(c), int(c)) for c in cell_types], dtype=np.uint8)
    grid = pv.UnstructuredGrid(topology, cell_types, x)
    if values is not None:
        grid.cell_data[name] = np.asarray(values)[: grid.n_cells]
    return grid


def screenshot(grid, path, scalars=None, window=(1200, 800), show_edges=True, cmap="viridis", title=None):
    """Render a grid off-screen to a PNG; returns the path."""
    ensure_display()
    import pyvista as pv

    pl = pv.Plotter(off_screen=True, window_size=list(window))
    pl.add_mesh(grid, scalars=scalars, show_edges=show_edges, cmap=cmap)
    if title:
        pl.add_text(title, font_size=12)
    if np.ptp(np.asarray(grid.points)[:, 2]) == 0:
        pl.view_xy()
    pl.screenshot(str(path))
    pl.close()
    return path


def snapshot_grid(snap, warp=True):
    """An UnstructuredGrid from a fields/step_*.npz snapshot (cartilage_contact.io.write_snapshot).

    Point data 'u' (mm); cell data 'p' (MPa) and 'w' (spatial relative fluid flux, mm/s, 3 components).
    With warp, the points are moved to the deformed configuration.
    """
    import pyvista as pv

    cells = np.asarray(snap["cells"])
    ctype = str(snap["cell_type"])
    # DOLFINx -> VTK vertex order (quadrilateral and hexahedron are tensor-product ordered in DOLFINx)
    perm = {"quadrilateral": [0, 1, 3, 2], "hexahedron": [0, 1, 3, 2, 4, 5, 7, 6]}.get(ctype)
    if perm is not None:
        cells = cells[:, perm]
    vtk_type = {"triangle": 5, "quadrilateral": 9, "tetrahedron": 10, "hexahedron": 12}[ctype]
    conn = np.hstack([np.full((len(cells), 1), cells.shape[1]), cells]).ravel()
    x = np.array(snap["x"], dtype=float)
    u = np.asarray(snap["u"])
    u3 = np.zeros((len(x), 3))
    u3[:, :u.shape[1]] = u
    grid = pv.UnstructuredGrid(conn, np.full(len(cells), vtk_type, dtype=np.uint8), x + u3 if warp else x)
    grid.point_data["u"] = u3
    grid.cell_data["p"] = np.asarray(snap["p"])
    w = np.asarray(snap["w"])
    w3 = np.zeros((len(w), 3))
    w3[:, :w.shape[1]] = w
    grid.cell_data["w"] = w3
    return grid


def picture_fields(snap, path, title=None, scalars="p", arrows=True, clim=None, window=(1400, 700)):
    """Deformed mesh coloured by pore pressure (MPa) with relative fluid flux arrows; writes a PNG."""
    ensure_display()
    import pyvista as pv

    grid = snapshot_grid(snap)
    pl = pv.Plotter(off_screen=True, window_size=list(window))
    pl.add_mesh(grid, scalars=scalars, show_edges=True, edge_color="gray", cmap="coolwarm", clim=clim,
                scalar_bar_args={"title": {"p": "pore pressure p (MPa)"}.get(scalars, scalars), "vertical": True})
    w = grid.cell_data["w"]
    if arrows and np.abs(w).max() > 0:
        centres = grid.cell_centers()
        centres["w"] = w
        size = grid.length * 0.06 / np.abs(w).max()
        pl.add_mesh(centres.glyph(orient="w", scale="w", factor=size), color="black")
    if title:
        pl.add_text(title, font_size=11)
    pl.view_xy()
    pl.camera.zoom(1.3)
    pl.screenshot(str(path))
    pl.close()
    return path
