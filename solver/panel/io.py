"""VTK output of the unsteady BEM state (meshio) and a ParaView .pvd time series.

One unstructured-grid file per state holds two quad cell blocks: the body (in the inertial
frame, at its current pitch and position) and the wake. Cell fields: ``part`` (0 body,
1 wake), ``mu`` (doublet strength, both blocks), ``Cp`` and ``velocity`` (total velocity
relative to the body, inertial components; zero on the wake). A series is a directory of
``.vtu`` files and a ``.pvd`` collection with their times, which ParaView opens directly.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING
from xml.sax.saxutils import quoteattr

import numpy as np

from solver import validate

if TYPE_CHECKING:
    import meshio

    from solver.panel.state import SwimmerState
    from solver.panel.stepper import Swimmer

__all__ = ["VTKOutput", "VTKSeries", "swimmer_mesh", "write_swimmer_vtk"]


def _state(source: Swimmer | SwimmerState) -> SwimmerState:
    """The :class:`solver.panel.stepper.SwimmerState` of a Swimmer, or the state itself."""
    return source.state() if hasattr(source, "state") else source


def swimmer_mesh(source: Swimmer | SwimmerState) -> meshio.Mesh:
    """A meshio.Mesh of the body and wake of a Swimmer or of its :meth:`state` snapshot.

    Drawn at the pose the wake's attached rows belong to (after the last step), so body
    and wake meet at the trailing edge; mu, Cp and velocity are those of the last solve.
    Only the public :class:`solver.panel.stepper.SwimmerState` is read.
    """
    import meshio

    st = _state(source)
    body_pts = st.body_vertices
    nb = st.panels.shape[0]
    wq = st.wake_quads().reshape(-1, 3)
    wmu = st.wake_mu.ravel()
    nw = wmu.size
    points = np.concatenate([body_pts, wq])
    wake_cells = body_pts.shape[0] + np.arange(4 * nw).reshape(nw, 4)
    cells = [("quad", st.panels.astype(np.int64))]
    data = {
        "part": [np.zeros(nb)],
        "mu": [np.asarray(st.mu, dtype=float)],
        "Cp": [np.asarray(st.cp, dtype=float)],
        "velocity": [np.asarray(st.velocity, dtype=float)],
    }
    if nw:
        cells.append(("quad", wake_cells))
        data["part"].append(np.ones(nw))
        data["mu"].append(wmu)
        data["Cp"].append(np.zeros(nw))
        data["velocity"].append(np.zeros((nw, 3)))
    return meshio.Mesh(points, cells, cell_data=data)


def write_swimmer_vtk(source: Swimmer | SwimmerState, path: str | os.PathLike) -> Path:
    """Write the body and wake of a Swimmer (or a state snapshot) to ``path`` (.vtu or any
    meshio format); returns the path."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    swimmer_mesh(source).write(p)
    return p


class VTKSeries:
    """Per-step VTK files in ``directory`` and a ParaView collection ``<prefix>.pvd``.

    A step callback of :class:`solver.panel.stepper.Swimmer` (``swimmer.add_step_callback(
    series)``, or ``swimmer.start_vtk_series``): every ``every``-th call writes
    ``<prefix>_<step>.vtu`` and rewrites the .pvd (so it stays valid if a run is killed).
    """

    def __init__(
        self, directory: str | os.PathLike, every: int = 1, prefix: str = "swimmer"
    ) -> None:
        validate.integer("every", every, lo=1)
        self.directory = Path(directory)
        self.directory.mkdir(parents=True, exist_ok=True)
        self.every = int(every)
        self.prefix = prefix
        self.entries: list[tuple[float, str]] = []
        self._calls = 0

    @property
    def pvd_path(self) -> Path:
        """Path of the .pvd collection file."""
        return self.directory / f"{self.prefix}.pvd"

    def __call__(self, swimmer: Swimmer, record: dict | None = None) -> None:
        """Step-callback form of :meth:`write` (``record`` is not needed)."""
        self.write(swimmer)

    def write(self, source: Swimmer | SwimmerState) -> None:
        """Write the state after a step (every ``every`` calls) and update the .pvd."""
        self._calls += 1
        if (self._calls - 1) % self.every:
            return
        st = _state(source)
        name = f"{self.prefix}_{st.step_index:06d}.vtu"
        write_swimmer_vtk(st, self.directory / name)
        self.entries.append((float(st.t), name))
        lines = [
            '<?xml version="1.0"?>',
            '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
            "  <Collection>",
            *(
                f'    <DataSet timestep="{t:.9g}" part="0" file={quoteattr(f)}/>'
                for t, f in self.entries
            ),
            "  </Collection>",
            "</VTKFile>",
        ]
        tmp = self.pvd_path.with_suffix(".pvd.tmp")
        tmp.write_text("\n".join(lines) + "\n")
        os.replace(tmp, self.pvd_path)


class VTKOutput:
    """The Swimmer's VTK methods (a mixin: it needs ``state()``, ``add_step_callback`` and
    ``remove_step_callback``, and sets ``_vtk_callback``)."""

    _vtk_callback: VTKSeries | None = None

    def write_vtk(self, path: str | os.PathLike) -> None:
        """Write the body (mu, Cp, velocity) and wake (mu) of the current state to VTK."""
        write_swimmer_vtk(self.state(), path)

    def start_vtk_series(
        self, directory: str | os.PathLike, every: int = 1, prefix: str = "swimmer"
    ) -> None:
        """Write a VTK file every ``every`` steps into ``directory`` plus a ParaView .pvd.

        A step callback (:class:`solver.panel.io.VTKSeries`); replaces a running series.
        """
        self.stop_vtk_series()
        self._vtk_callback = VTKSeries(directory, every=every, prefix=prefix)
        self.add_step_callback(self._vtk_callback)

    def stop_vtk_series(self) -> None:
        """Stop writing the per-step series (the .pvd stays valid)."""
        if self._vtk_callback is not None:
            self.remove_step_callback(self._vtk_callback)
            self._vtk_callback = None
