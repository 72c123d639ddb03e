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
