"""VTK series through the vtk library: rectilinear grid snapshots (.vtr; a run of N > 1 ranks:
a .vtr piece per rank and the parallel index .pvtr), the .pvd index."""
from __future__ import annotations

import sys
import xml.etree.ElementTree as ET
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .atomic import atomic_path


@contextmanager
def quiet_vtk():
    """VTK's own error messages off (a damaged file is reported by the caller in one line)."""
    from vtkmodules.vtkCommonCore import vtkObject
    was = vtkObject.GetGlobalWarningDisplay()
    vtkObject.GlobalWarningDisplayOff()
    try:
        yield
    finally:
        vtkObject.SetGlobalWarningDisplay(was)


def _add_field_data(data, time=None, names=None):
    """Field data of a snapshot: TimeValue (the time ParaView and pyvista show) and the
    material names (index = the `material` point array of the particles)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkStringArray
    fd = data.GetFieldData()
    if time is not None:
        v = numpy_to_vtk(np.array([float(time)]), deep=True)
        v.SetName("TimeValue")
        fd.AddArray(v)
    if names is not None:
        s = vtkStringArray()
        s.SetName("material_names")
        for n in names:
            s.InsertNextValue(str(n))
        fd.AddArray(s)


def _add_arrays(grid, cell_data: dict, point_data: dict):
    """Cell (ny, nx) and point (ny+1, nx+1[, 3]) arrays onto a VTK grid, x fastest."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    for data, target in ((cell_data, grid.GetCellData()), (point_data, grid.GetPointData())):
        for name, a in data.items():
            a = np.asarray(a, dtype=float)
            flat = a.reshape(-1, a.shape[-1]) if a.ndim == 3 else a.ravel()
            v = numpy_to_vtk(np.ascontiguousarray(flat), deep=True)
            v.SetName(name)
            target.AddArray(v)


def _points(x, y):
    """vtkPoints at (x, y, 0) of the flattened coordinate arrays."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints
    xyz = np.zeros((np.size(x), 3))
    xyz[:, 0] = np.ravel(x)
    xyz[:, 1] = np.ravel(y)
    pts = vtkPoints()
    pts.SetData(numpy_to_vtk(xyz, deep=True))
    return pts


def _write_xml(writer, grid, path):
    """Write grid with a vtkXML*Writer, appended and LZ4-compressed, atomically (LZ4: a
    960^2 snapshot in 0.08 s against zlib's 1.3 s, 1.2x its size; docs/decisions.md,
    "Snapshots compressed with LZ4")."""
    with atomic_path(path) as tmp:
        writer.SetFileName(str(tmp))
        writer.SetInputData(grid)
        writer.SetDataModeToAppended()
        writer.EncodeAppendedDataOff()
        writer.SetCompressorTypeToLZ4()
        if writer.Write() != 1:
            raise OSError(f"could not write {path}")


def write_grid(path, xn, yn, cell_data: dict, point_data: dict, time=None, names=None,
               origin=None):
    """One snapshot: cells (ny, nx) arrays, points (ny+1, nx+1[, 3]) arrays; x fastest;
    time and material names as field data. origin = (i0, k0): the snapshot is the piece of a
    larger grid whose first point is that grid's point (i0, k0) (its extent, as the .pvtr
    index lists it); None: a whole grid, extent from 0."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonDataModel import vtkRectilinearGrid
    from vtkmodules.vtkIOXML import vtkXMLRectilinearGridWriter

    grid = vtkRectilinearGrid()
    if origin is None:
        grid.SetDimensions(len(xn), len(yn), 1)
    else:
        grid.SetExtent(*piece_extent(origin, len(xn) - 1, len(yn) - 1))
    for arr, setter in ((xn, grid.SetXCoordinates), (yn, grid.SetYCoordinates),
                        (np.zeros(1), grid.SetZCoordinates)):
        setter(numpy_to_vtk(np.ascontiguousarray(arr, dtype=float), deep=True))
    _add_arrays(grid, cell_data, point_data)
    _add_field_data(grid, time, names)
    _write_xml(vtkXMLRectilinearGridWriter(), grid, path)


def write_structured(path, X, Y, cell_data: dict, point_data: dict, time=None, names=None):
    """One snapshot of a moving (Lagrangian) mesh: node coordinates X, Y (ny+1, nx+1), cells
    (ny, nx) arrays, points (ny+1, nx+1[, 3]) arrays; x fastest (.vts)."""
    from vtkmodules.vtkCommonDataModel import vtkStructuredGrid
    from vtkmodules.vtkIOXML import vtkXMLStructuredGridWriter

    ny1, nx1 = X.shape
    grid = vtkStructuredGrid()
    grid.SetDimensions(nx1, ny1, 1)
    grid.SetPoints(_points(X, Y))
    _add_arrays(grid, cell_data, point_data)
    _add_field_data(grid, time, names)
    _write_xml(vtkXMLStructuredGridWriter(), grid, path)


def piece_extent(origin, nx, ny):
    """VTK's extent (i0, i1, k0, k1, 0, 0) of a piece of nx x ny cells whose first point is
    the whole grid's point origin = (i0, k0): in point indices, so that neighbouring pieces
    share their boundary points."""
    i0, k0 = origin
    return (int(i0), int(i0) + int(nx), int(k0), int(k0) + int(ny), 0, 0)


def write_pgrid(path, nx, ny, pieces, cell_data: dict, point_data: dict):
    """The parallel index (.pvtr) of a grid snapshot of nx x ny cells written as pieces
    (write_grid with an origin): pieces = [(extent, file name relative to the index)], in
    rank order; cell_data, point_data: the pieces' arrays (their names and component counts
    are declared, the data stay in the pieces). The layout of vtkXMLPRectilinearGridWriter's
    summary file (PRectilinearGrid: WholeExtent, GhostLevel 0, PPointData, PCellData,
    PCoordinates, a Piece per file), written here with ElementTree because that writer learns
    the pieces' extents through VTK's own MPI controller, which VTK's wheel does not have."""
    order = "LittleEndian" if sys.byteorder == "little" else "BigEndian"
    root = ET.Element("VTKFile", type="PRectilinearGrid", version="0.1", byte_order=order,
                      header_type="UInt32", compressor="vtkZLibDataCompressor")
    pg = ET.SubElement(root, "PRectilinearGrid",
                       WholeExtent=" ".join(map(str, piece_extent((0, 0), nx, ny))),
                       GhostLevel="0")
    for tag, data, lead in (("PPointData", point_data, 2), ("PCellData", cell_data, 2)):
        block = ET.SubElement(pg, tag)
        for name, a in data.items():
            a = np.asarray(a)
            attrs = dict(type="Float64", Name=name)  # (write_grid writes every array as float)
            if a.ndim > lead:
                attrs["NumberOfComponents"] = str(a.shape[-1])
            ET.SubElement(block, "PDataArray", **attrs)
    coords = ET.SubElement(pg, "PCoordinates")
    for _ in range(3):
        ET.SubElement(coords, "PDataArray", type="Float64")
    for extent, source in pieces:
        ET.SubElement(pg, "Piece", Extent=" ".join(map(str, extent)), Source=str(source))
    ET.indent(root)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, xml_declaration=True, encoding="utf-8")


def snapshot_files(path):
    """The files a snapshot is made of: itself, and for a .pvtr index its pieces (as the index
    names them; an unreadable index: itself alone)."""
    path = Path(path)
    if path.suffix != ".pvtr" or not path.is_file():
        return [path]
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError:
        return [path]
    return [path] + [path.parent / p.get("Source") for p in root.iter("Piece")]


def read_grid(path):
    """Read a snapshot (.vtr, .vts, or a .pvtr index and its pieces): dict with 'x', 'y' node
    coordinates and every cell/point array, cell arrays shaped (ny, nx), point arrays
    (ny+1, nx+1[, 3])."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import (vtkXMLPRectilinearGridReader, vtkXMLRectilinearGridReader,
                                     vtkXMLStructuredGridReader)

    if str(path).endswith(".vts"):  # a moving mesh: 'X', 'Y' node coordinates (ny+1, nx+1)
        r = vtkXMLStructuredGridReader()
        r.SetFileName(str(path))
        with quiet_vtk():
            r.Update()
        g = r.GetOutput()
        dims = [0, 0, 0]
        g.GetDimensions(dims)
        nx1, ny1 = dims[0], dims[1]
        xyz = vtk_to_numpy(g.GetPoints().GetData()).reshape(ny1, nx1, 3)
        out = {"X": xyz[..., 0].copy(), "Y": xyz[..., 1].copy()}
        x, y = np.zeros(nx1), np.zeros(ny1)
    else:
        r = (vtkXMLPRectilinearGridReader() if str(path).endswith(".pvtr")
             else vtkXMLRectilinearGridReader())
        r.SetFileName(str(path))
        with quiet_vtk():
            r.Update()
        g = r.GetOutput()
        x = vtk_to_numpy(g.GetXCoordinates()).copy()
        y = vtk_to_numpy(g.GetYCoordinates()).copy()
        out = {"x": x, "y": y}
    for data, shape in ((g.GetCellData(), (len(y) - 1, len(x) - 1)),
                        (g.GetPointData(), (len(y), len(x)))):
        for j in range(data.GetNumberOfArrays()):
            a = vtk_to_numpy(data.GetArray(j)).copy()
            out[data.GetArrayName(j)] = a.reshape(shape + a.shape[1:])
    return out


def write_pvd(path, entries):
    """entries: list of (time, grid file name[, particle file name]) relative to the .pvd:
    the grid is part 0 and the particle cloud of the same time part 1, so ParaView and
    pyvista open both as one multiblock series."""
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    for t, *names in entries:
        for part, name in enumerate(names):
            if name:
                ET.SubElement(coll, "DataSet", timestep=repr(float(t)), group="",
                              part=str(part), file=name)
    ET.indent(root)
    with atomic_path(path) as tmp:
        ET.ElementTree(root).write(tmp, xml_declaration=True, encoding="utf-8")


def read_series(path, part=0):
    """(time, Path) of every dataset of one part (0: grids, 1: particle clouds) a .pvd (or
    its folder's run.pvd) lists, in order."""
    path = Path(path)
    if path.is_dir():
        path = path / "run.pvd"
    root = ET.parse(path).getroot()
    return [(float(d.get("timestep")), path.parent / d.get("file"))
            for d in root.iter("DataSet") if int(d.get("part", "0")) == part]


def write_points(path, x, y, point_data: dict, time=None, names=None):
    """Particles as a point cloud (.vtp): one vertex per particle with its point arrays;
    time and material names as field data."""
    from vtkmodules.util.numpy_support import numpy_to_vtk, numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    n = len(x)
    poly = vtkPolyData()
    poly.SetPoints(_points(x, y))
    verts = vtkCellArray()
    verts.SetData(numpy_to_vtkIdTypeArray(np.arange(n + 1, dtype=np.int64), deep=True),
                  numpy_to_vtkIdTypeArray(np.arange(n, dtype=np.int64), deep=True))
    poly.SetVerts(verts)
    for name, a in point_data.items():
        v = numpy_to_vtk(np.ascontiguousarray(a), deep=True)
        v.SetName(name)
        poly.GetPointData().AddArray(v)
    _add_field_data(poly, time, names)
    _write_xml(vtkXMLPolyDataWriter(), poly, path)


def read_points(path):
    """Read a particle snapshot: dict with 'x', 'y' and every point array."""
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    r = vtkXMLPolyDataReader()
    r.SetFileName(str(path))
    with quiet_vtk():
        r.Update()
    p = r.GetOutput()
    out = {}
    if p.GetNumberOfPoints():
        xyz = vtk_to_numpy(p.GetPoints().GetData())
        out["x"], out["y"] = xyz[:, 0].copy(), xyz[:, 1].copy()
    else:
        out["x"] = out["y"] = np.zeros(0)
    d = p.GetPointData()
    for j in range(d.GetNumberOfArrays()):
        out[d.GetArrayName(j)] = vtk_to_numpy(d.GetArray(j)).copy()
    return out
