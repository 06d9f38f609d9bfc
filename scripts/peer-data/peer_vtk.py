"""VTK image files (pyvista's examples) against VTK's own readers (`vtkXMLImageDataReader`,
`vtkDataSetReader`): the active point scalars, spacing, origin and direction. Datasets other
than image data (polydata, rectilinear and unstructured grids) must be refused."""

import numpy as np

from peer_common import NotCompared, Refuses, Reference, affine_grid

try:
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkIOLegacy import vtkDataSetReader
    from vtkmodules.vtkIOXML import vtkXMLImageDataReader
except ImportError as e:  # the vtk wheel is not installed (run.sh says why)
    VTK_MISSING = str(e)
else:
    VTK_MISSING = None


def is_vtk(path):
    return path.suffix.lower() in (".vtk", ".vti")


def reference(path):
    if VTK_MISSING is not None:
        raise NotCompared(f"vtk is not installed here ({VTK_MISSING})")
    if path.suffix.lower() == ".vti":
        reader = vtkXMLImageDataReader()
    else:
        reader = vtkDataSetReader()
        reader.ReadAllScalarsOn()
    reader.SetFileName(str(path))
    reader.Update()
    image = reader.GetOutput()
    kind = image.GetClassName()
    if kind not in ("vtkImageData", "vtkStructuredPoints"):
        raise Refuses(f"a {kind}, not image data")
    point_data = image.GetPointData()
    scalars = point_data.GetScalars()
    if scalars is None and point_data.GetNumberOfArrays() > 0:
        scalars = point_data.GetArray(0)  # no active scalars: the first array, as pyvista does
    if scalars is None:
        raise Refuses("no point data (cell data only)")
    if scalars.GetNumberOfComponents() != 1:
        raise Refuses(f"{scalars.GetNumberOfComponents()}-component scalars")
    nx, ny, nz = image.GetDimensions()
    values = vtk_to_numpy(scalars).reshape(nz, ny, nx)
    voxels = np.transpose(values, (2, 1, 0))
    spacing = np.array(image.GetSpacing())
    direction = np.array([[image.GetDirectionMatrix().GetElement(r, c) for c in range(3)] for r in range(3)])
    axes = (direction * spacing).T  # row i: the step of voxel axis i
    e = image.GetExtent()
    origin = np.array(image.GetOrigin()) + direction @ (spacing * np.array(e[::2], dtype=float))
    return Reference(voxels, affine_grid(axes, origin))
