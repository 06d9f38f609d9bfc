"""The keywords of a render, typed and documented for editors: ``render(volume, **options)``
takes a :class:`RenderOptions` (PEP 692), so an editor completes and documents every one.
They are the flags of ``voxcast render`` (``--lmip-threshold`` is ``lmip_threshold``), with
the same defaults; ``None`` (or leaving one out) means the default."""

from __future__ import annotations

import os
from typing import Any, Literal, Sequence, Tuple, TypedDict, Union

Number = Union[int, float]
OnOff = Union[bool, Literal["on", "off"]]
Mode = Literal[
    "dvr", "mip", "minip", "average", "lmip", "iso", "slice",
    "composite", "translucent", "maximum", "minimum", "isosurface",
]
Surface = Union[Number, str, Tuple[Number, Any], Tuple[Number, Any, Number]]


class RenderOptions(TypedDict, total=False):
    """Every option of a frame (all optional)."""

    #: dvr (default), mip, minip, average, lmip, iso, slice; aliases composite and
    #: translucent (dvr), maximum (mip), minimum (minip), isosurface (iso).
    mode: Mode
    #: A TransferFunction, a dict of voxcast JSON, or a voxcast/ParaView JSON file.
    tf: Any
    #: A preset name (voxcast.PRESETS).
    preset: str
    #: A colormap: a built-in name (voxcast.COLORMAP_NAMES, ``_r`` reverses), another
    #: matplotlib name or Colormap (with matplotlib installed), or a list of (r, g, b).
    cmap: Any
    #: With cmap: "linear", "geom", "sigmoid" (``_r`` reverses), a number, or a list of
    #: alphas over the value range [default: the presets' ramp].
    opacity: Union[str, Number, Sequence[Number]]
    #: Distance between samples, in voxels of the smallest spacing [default: 0.5].
    step: Number
    #: "front-to-back" or "back-to-front" [default: front-to-back].
    order: Literal["front-to-back", "back-to-front"]
    #: Early ray termination at this opacity; 1 turns it off [default: 0.99].
    ert: Number
    #: Offset each ray's first sample by a per-pixel fraction of the step [default: off].
    jitter: OnOff
    #: "trilinear" (alias "linear") or "nearest" [default: trilinear].
    filter: Literal["trilinear", "linear", "nearest"]
    #: raycast, splat, slice2d, slice3d, shear-warp or fourier [default: raycast].
    strategy: Literal["raycast", "splat", "slice2d", "slice3d", "shear-warp", "fourier"]
    #: Ray casting: uniform, dda, template, template-18 or template-6 [default: uniform].
    traversal: Literal["uniform", "dda", "template", "template-18", "template-6"]
    #: Ray casting: leap over invisible macrocells [default: on].
    empty_space_skipping: OnOff
    #: DVR ray casting: longer steps in low-opacity macrocells [default: off].
    adaptive_step: OnOff
    #: Ray casting: eight rays at a time in SIMD lanes where the CPU has AVX2 [default: on].
    ray_packets: OnOff
    #: Shaded DVR ray casting: normals computed at every sample, precomputed per voxel
    #: (2 bytes each, nearest voxel's, as VTK does) or auto (precomputed for orthographic
    #: views within gradient_budget) [default: on-the-fly].
    gradients: Literal["on-the-fly", "precomputed", "auto"]
    #: The most bytes gradients="auto" may give the precomputed normals [default: 1 GiB].
    gradient_budget: int
    #: Ray casting brick by brick, partial images composited [default: off].
    bricks: OnOff
    #: Brick side in cells [default: 256].
    brick: int
    #: LMIP: the threshold a local maximum must rise above (data units) [default: 0].
    lmip_threshold: Number
    #: Iso: a surface value, "V:#rrggbb:A", (value, (r, g, b)[, alpha]), or a list of them.
    iso: Union[Surface, Sequence[Surface]]
    #: Slice: a point on the plane, world x, y, z [default: the centre].
    slice_origin: Sequence[Number]
    #: Slice: the plane normal, world x, y, z [default: 0, 0, 1].
    slice_normal: Sequence[Number]
    #: Keep voxels x0..x1, y0..y1, z0..z1 (voxcast's x, y, z: x is numpy's last axis).
    crop: Sequence[Number]
    #: Keep the side of each plane (x, y, z, a, b, c) that the normal a, b, c points into.
    clip_planes: Sequence[Sequence[Number]]
    #: The same as clip_planes (the CLI's name).
    clip_plane: Sequence[Sequence[Number]]
    #: A 2D transfer function file over (value, gradient magnitude), for dvr.
    tf2d: Union[str, os.PathLike]
    #: Pre-integrated classification of the 1D transfer function (dvr) [default: off].
    preintegrated: OnOff
    #: Blinn–Phong shading with the gradient as normal [default: off].
    shading: OnOff
    #: Ambient coefficient [default: 0.2].
    ambient: Number
    #: Diffuse coefficient [default: 0.7].
    diffuse: Number
    #: Specular coefficient [default: 0.2].
    specular: Number
    #: Specular exponent [default: 10].
    shininess: Number
    #: An axis view: x, y, z, -x, -y or -z (orthographic, one pixel per voxel); or a side
    #: of the patient (an orbit that azimuth/elevation/roll turn from; needs the space).
    view: Literal[
        "x", "y", "z", "-x", "-y", "-z",
        "anterior", "posterior", "left", "right", "superior", "inferior",
    ]
    #: The patient space of the world coordinates, "ras", "las" or "lps" [default: the
    #: volume's, where it has one].
    space: str
    #: Degrees about the view-up axis [default: 0].
    azimuth: Number
    #: Degrees about the camera's right axis [default: 0].
    elevation: Number
    #: Degrees about the direction of projection [default: 0].
    roll: Number
    #: Magnification [default: 1].
    zoom: Number
    #: Perspective vertical field of view, degrees [default: 30].
    fov: Number
    #: Move the focal point along the camera's right and up axes, in bounding radii.
    pan: Sequence[Number]
    #: Move the camera to 1/F of its distance from the focal point [default: 1].
    dolly: Number
    #: "orthographic" or "perspective" [default: orthographic].
    projection: Literal["orthographic", "perspective"]
    #: (width, height), one number (square) or "WxH" [default: 512x512].
    size: Union[int, str, Sequence[int]]
    #: black, white, grey, transparent, #rrggbb or (r, g, b) in [0, 1] [default: black].
    background: Union[str, Sequence[Number]]
    #: Worker threads [default: all cores].
    threads: int
    #: "uint8" (default) or "float32" (straight RGBA).
    dtype: Literal["uint8", "float32"]
