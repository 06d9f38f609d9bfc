#!/usr/bin/env python3
"""Render one scene with VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper) and time it.

The scene is described the way voxcast describes it, so that `voxcast bench`/`voxcast render`
with the same flags render the same image:

* the volume is a NRRD written by `voxcast convert` (read with vtkNrrdReader; its dims,
  spacing, origin and value range are checked against `--expect` when given, the JSON of
  `voxcast info --json`);
* the transfer function is voxcast's JSON format (docs/transfer-function.md): colour and
  opacity points become a vtkColorTransferFunction (RGB space, clamped) and a
  vtkPiecewiseFunction; `unit_distance` (default: the smallest spacing) becomes the scalar
  opacity unit distance, so VTK's opacity correction 1 - (1 - a)^(ds/unit) is voxcast's;
  without `--tf`, MIP uses voxcast's default: an opaque grey ramp from the data minimum to
  the maximum;
* `--step` is in voxels of the smallest spacing, as voxcast's; VTK's SampleDistance is in
  world units, so it is set to step x min spacing;
* the camera is VTK's own: ResetCamera(), Azimuth, Elevation, OrthogonalizeViewUp(),
  parallel projection, ResetCameraClippingRange(); voxcast's orbit camera copies it;
* shading is VTK's Phong (vtkEncodedGradientShader: Blinn's half vector, two-sided lighting)
  with one headlight, white, intensity 1 -- the light vtkRenderer creates by default, except
  for its ambient colour: a default vtkLight has ambient colour (0, 0, 0), and the mapper
  multiplies the ambient coefficient by it, so with the default light VTK ignores
  `SetAmbient` altogether. `--light-ambient` (default 1: white) sets it, so that ambient 0.2
  means what it means in voxcast: C * (ka + kd |N.L|) + ks |N.L|^n; `--light-ambient 0` is
  VTK's default light, which voxcast matches with `--ambient 0`.

It times `--frames` calls of renWin.Render() (each followed by WaitForCompletion) after one
warm-up frame, which also computes the gradients and tables, writes the last frame as a PNG
(vtkWindowToImageFilter + vtkPNGWriter) and prints one JSON object on stdout.

Only what the comparison needs is supported; anything else (ParaView TF files, gradient
opacity, a rotated volume, duplicated TF points) is refused with a one-line error.
"""

import argparse
import json
import math
import os
import statistics
import sys
import time


def fail(message):
    """Prints one line on stderr and exits with status 2."""
    print(f"vtk_render.py: error: {message}", file=sys.stderr)
    sys.exit(2)


# VTK picks its OpenGL window class at run time; without an X server the EGL one works with
# Mesa's software renderer. Set before vtk is imported; the caller may override it.
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")

try:
    import vtk
except ImportError as e:  # pragma: no cover - depends on the venv
    fail(f"cannot import vtk ({e}); run bench/compare-vtk.sh, which sets up the venv")


def parse_size(text):
    """`WxH` -> (w, h)."""
    try:
        w, h = text.lower().split("x")
        w, h = int(w), int(h)
    except ValueError:
        raise argparse.ArgumentTypeError(f"size '{text}' must be WxH")
    if w <= 0 or h <= 0:
        raise argparse.ArgumentTypeError(f"size '{text}' must be positive")
    return w, h


def on_off(text):
    """on/off -> bool."""
    if text in ("on", "true", "1", "yes"):
        return True
    if text in ("off", "false", "0", "no"):
        return False
    raise argparse.ArgumentTypeError(f"'{text}' must be on or off")


def load_tf(path, value_range, min_spacing):
    """Reads voxcast's TF JSON; returns (colour points, opacity points, unit distance)."""
    try:
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    except (OSError, json.JSONDecodeError) as e:
        fail(f"cannot read transfer function {path}: {e}")
    if not isinstance(doc, dict) or any(k in doc for k in ("RGBPoints", "IndexedColors", "ColorSpace")):
        fail(f"{path}: only voxcast's JSON format is supported here, not ParaView presets")
    known = {"space", "color", "opacity", "unit_distance", "gradient_opacity"}
    unknown = sorted(set(doc) - known)
    if unknown:
        fail(f"{path}: unknown keys {unknown}")
    if doc.get("gradient_opacity") is not None:
        fail(
            f"{path}: gradient_opacity is not compared (VTK's fixed-point mapper measures "
            "gradient magnitudes in its own 8-bit scale)"
        )
    space = doc.get("space", "data")
    lo, hi = value_range
    if space == "normalized":
        if hi == lo:
            hi = lo + 1.0

        def to_data(v):
            return (1.0 - v) * lo + v * hi

    elif space == "data":

        def to_data(v):
            return v

    else:
        fail(f"{path}: space must be 'data' or 'normalized', not {space!r}")

    def points(key, width):
        pts = doc.get(key)
        if not isinstance(pts, list) or not pts:
            fail(f"{path}: '{key}' must be a non-empty list of points")
        out = []
        for i, p in enumerate(pts):
            if not isinstance(p, list) or len(p) != width or not all(
                isinstance(x, (int, float)) for x in p
            ):
                fail(f"{path}: {key} point {i} must be {width} numbers")
            out.append([to_data(float(p[0]))] + [float(x) for x in p[1:]])
        out.sort(key=lambda p: p[0])
        for a, b in zip(out, out[1:]):
            if a[0] == b[0]:
                # vtkPiecewiseFunction/vtkColorTransferFunction keep one point per value,
                # so voxcast's jumps (two points at one value) cannot be expressed.
                fail(f"{path}: two {key} points at value {a[0]}: jumps are not supported by VTK's functions")
        return out

    color = points("color", 4)
    opacity = points("opacity", 2)
    unit = doc.get("unit_distance")
    if unit is None:
        unit = min_spacing
    elif not (isinstance(unit, (int, float)) and unit > 0 and math.isfinite(unit)):
        fail(f"{path}: unit_distance must be a number > 0")
    return color, opacity, float(unit)


def read_volume(path, expect):
    """Reads the NRRD and checks it against `voxcast info --json` output, if given."""
    if not os.path.isfile(path):
        fail(f"volume {path} does not exist")
    reader = vtk.vtkNrrdReader()
    reader.SetFileName(path)
    reader.Update()
    image = reader.GetOutput()
    dims = list(image.GetDimensions())
    if dims == [0, 0, 0] or image.GetPointData().GetScalars() is None:
        fail(f"vtkNrrdReader could not read {path}")
    if image.GetNumberOfScalarComponents() != 1:
        fail(f"{path}: only one-component volumes are compared")
    spacing = list(image.GetSpacing())
    origin = list(image.GetOrigin())
    scalar_range = list(image.GetScalarRange())
    if expect is not None:
        direction = expect.get("direction")
        if direction is not None:
            flat = [float(x) for row in direction for x in row] if isinstance(direction[0], list) else [
                float(x) for x in direction
            ]
            if any(abs(a - b) > 1e-9 for a, b in zip(flat, [1, 0, 0, 0, 1, 0, 0, 0, 1])):
                fail(f"{path}: the volume has a rotated direction {direction}; only axis-aligned volumes are compared")
        checks = [
            ("dims", dims, expect.get("dims"), 0.0),
            ("spacing", spacing, expect.get("spacing"), 1e-6),
            ("origin", origin, expect.get("origin"), 1e-6),
        ]
        for name, got, want, tol in checks:
            if want is None:
                continue
            if len(got) != len(want) or any(abs(g - w) > tol * max(1.0, abs(w)) for g, w in zip(got, want)):
                fail(f"{path}: VTK reads {name} {got}, voxcast {want}")
        want_range = [expect.get("min"), expect.get("max")]
        if None not in want_range and any(abs(g - w) > 1e-6 * max(1.0, abs(w)) for g, w in zip(scalar_range, want_range)):
            fail(f"{path}: VTK reads the value range {scalar_range}, voxcast {want_range}")
    return reader, image, dims, spacing, origin, scalar_range


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--volume", required=True, help="NRRD file (from `voxcast convert`)")
    ap.add_argument("--expect", help="JSON of `voxcast info --json` to check the geometry against")
    ap.add_argument("--tf", help="voxcast JSON transfer function (default for mip: grey ramp)")
    ap.add_argument("--mode", choices=["dvr", "mip"], default="dvr")
    ap.add_argument("--shading", type=on_off, default=False)
    ap.add_argument("--ambient", type=float, default=0.2)
    ap.add_argument("--diffuse", type=float, default=0.7)
    ap.add_argument("--specular", type=float, default=0.2)
    ap.add_argument("--shininess", type=float, default=10.0)
    ap.add_argument(
        "--light-ambient",
        type=float,
        default=1.0,
        help="grey level of the headlight's ambient colour (VTK's default light: 0)",
    )
    ap.add_argument("--azimuth", type=float, default=0.0)
    ap.add_argument("--elevation", type=float, default=0.0)
    ap.add_argument("--size", type=parse_size, default=(512, 512))
    ap.add_argument("--step", type=float, default=0.5, help="voxels of the smallest spacing")
    ap.add_argument("--interpolation", choices=["linear", "nearest"], default="linear")
    ap.add_argument("--threads", type=int, default=0, help="0: VTK's default (all cores)")
    ap.add_argument("--frames", type=int, default=10, help="timed frames after one warm-up")
    ap.add_argument("--png", help="write the last frame here")
    ap.add_argument(
        "--mapper",
        choices=["fixed-point", "gpu"],
        default="fixed-point",
        help="vtkFixedPointVolumeRayCastMapper (CPU, the default) or vtkGPUVolumeRayCastMapper "
        "(OpenGL; bench/gpu.sh)",
    )
    args = ap.parse_args()

    if args.frames < 1:
        fail("--frames must be at least 1")
    if args.step <= 0 or not math.isfinite(args.step):
        fail("--step must be a number > 0")
    if args.threads < 0:
        fail("--threads must be >= 0")
    if not (0.0 <= args.light_ambient <= 1.0):
        fail("--light-ambient must be in [0, 1]")
    if args.mode == "mip" and args.shading:
        fail("--shading applies to dvr, not mip")

    expect = None
    if args.expect:
        try:
            with open(args.expect, encoding="utf-8") as f:
                expect = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            fail(f"cannot read {args.expect}: {e}")

    reader, image, dims, spacing, origin, scalar_range = read_volume(args.volume, expect)
    min_spacing = min(spacing)

    # Threads: the mapper's own vtkMultiThreader casts the rays; SMP tools and the global
    # thread cap cover the helper filters (space-leaping min/max volume).
    if args.threads > 0:
        vtk.vtkMultiThreader.SetGlobalMaximumNumberOfThreads(args.threads)
        vtk.vtkMultiThreader.SetGlobalDefaultNumberOfThreads(args.threads)
        vtk.vtkSMPTools.Initialize(args.threads)

    # Classification.
    color = vtk.vtkColorTransferFunction()
    color.SetColorSpaceToRGB()
    color.ClampingOn()
    opacity = vtk.vtkPiecewiseFunction()
    opacity.ClampingOn()
    if args.tf:
        cpts, opts, unit = load_tf(args.tf, scalar_range, min_spacing)
    elif args.mode == "mip":
        lo, hi = scalar_range
        cpts = [[lo, 0.0, 0.0, 0.0], [hi if hi > lo else lo + 1.0, 1.0, 1.0, 1.0]]
        opts = [[lo, 1.0], [hi if hi > lo else lo + 1.0, 1.0]]
        unit = min_spacing
    else:
        fail("--tf is needed for dvr")
    for v, r, g, b in cpts:
        color.AddRGBPoint(v, r, g, b)
    for v, a in opts:
        opacity.AddPoint(v, a)

    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(unit)
    prop.IndependentComponentsOn()
    if args.interpolation == "linear":
        prop.SetInterpolationTypeToLinear()
    else:
        prop.SetInterpolationTypeToNearest()
    if args.shading:
        prop.ShadeOn()
        prop.SetAmbient(args.ambient)
        prop.SetDiffuse(args.diffuse)
        prop.SetSpecular(args.specular)
        prop.SetSpecularPower(args.shininess)
    else:
        prop.ShadeOff()

    if args.mapper == "gpu":
        # The OpenGL ray caster (vtkOpenGLGPUVolumeRayCastMapper behind the factory): the
        # same fixed sample distance, no automatic adjustment, full-resolution image.
        mapper = vtk.vtkGPUVolumeRayCastMapper()
        mapper.SetInputConnection(reader.GetOutputPort())
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetLockSampleDistanceToInputSpacing(0)
        mapper.SetSampleDistance(args.step * min_spacing)
        mapper.SetImageSampleDistance(1.0)
    else:
        mapper = vtk.vtkFixedPointVolumeRayCastMapper()
        mapper.SetInputConnection(reader.GetOutputPort())
        mapper.SetAutoAdjustSampleDistances(0)
        mapper.SetLockSampleDistanceToInputSpacing(0)
        mapper.SetSampleDistance(args.step * min_spacing)
        mapper.SetInteractiveSampleDistance(args.step * min_spacing)
        mapper.SetImageSampleDistance(1.0)
        mapper.SetIntermixIntersectingGeometry(0)
    if args.mode == "mip":
        mapper.SetBlendModeToMaximumIntensity()
    else:
        mapper.SetBlendModeToComposite()
    if args.threads > 0 and args.mapper != "gpu":
        mapper.SetNumberOfThreads(args.threads)

    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    ren = vtk.vtkRenderer()
    ren.SetBackground(0.0, 0.0, 0.0)
    # The light vtkRenderer would create (a headlight, white, intensity 1), made here so that
    # its ambient colour can be set; two-sided lighting is the renderer's default.
    ren.AutomaticLightCreationOff()
    light = vtk.vtkLight()
    light.SetLightTypeToHeadlight()
    light.SetColor(1.0, 1.0, 1.0)
    light.SetIntensity(1.0)
    light.SetAmbientColor(args.light_ambient, args.light_ambient, args.light_ambient)
    ren.AddLight(light)
    ren.TwoSidedLightingOn()
    ren.AddVolume(volume)
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.SetMultiSamples(0)
    win.SetSize(*args.size)
    win.AddRenderer(ren)

    # VTK's default framing, then the orbit.
    ren.ResetCamera()
    cam = ren.GetActiveCamera()
    cam.ParallelProjectionOn()
    cam.Azimuth(args.azimuth)
    cam.Elevation(args.elevation)
    cam.OrthogonalizeViewUp()
    ren.ResetCameraClippingRange()

    # Warm-up: gradients, tables, space-leaping volume, GL context.
    win.Render()
    win.WaitForCompletion()
    size = list(win.GetSize())
    if size != list(args.size):
        fail(f"the render window is {size}, not the requested {list(args.size)}")

    times = []
    mapper_times = []
    for _ in range(args.frames):
        start = time.perf_counter()
        win.Render()
        win.WaitForCompletion()
        times.append((time.perf_counter() - start) * 1e3)
        if hasattr(mapper, "GetTimeToDraw"):
            mapper_times.append(mapper.GetTimeToDraw() * 1e3)

    if args.png:
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.SetInputBufferTypeToRGB()
        grab.ReadFrontBufferOff()
        grab.Update()
        writer = vtk.vtkPNGWriter()
        writer.SetFileName(args.png)
        writer.SetInputConnection(grab.GetOutputPort())
        writer.Write()

    out = {
        "renderer": mapper.GetClassName(),
        "vtk_version": vtk.vtkVersion.GetVTKVersion(),
        "window_class": win.GetClassName(),
        "median_ms": statistics.median(times),
        "min_ms": min(times),
        "mapper_median_ms": statistics.median(mapper_times) if mapper_times else None,
        "times_ms": times,
        "frames": args.frames,
        "threads": mapper.GetNumberOfThreads() if args.mapper != "gpu" else 0,
        "width": size[0],
        "height": size[1],
        "sample_distance": mapper.GetSampleDistance(),
        "opacity_unit_distance": prop.GetScalarOpacityUnitDistance(),
        "light_ambient": args.light_ambient,
        "parallel_scale": cam.GetParallelScale(),
        "camera_position": list(cam.GetPosition()),
        "focal_point": list(cam.GetFocalPoint()),
        "view_up": list(cam.GetViewUp()),
        "clipping_range": list(cam.GetClippingRange()),
        "dims": dims,
        "spacing": spacing,
        "origin": origin,
        "scalar_range": scalar_range,
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
