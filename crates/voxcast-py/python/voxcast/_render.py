"""Rendering: keyword arguments (the options of ``voxcast render``) to one scene, rendered by
the library with the GIL released and Ctrl-C honoured."""

from __future__ import annotations

import difflib
import json
import os
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Union

from . import _voxcast
from ._image import Image
from ._transfer import TransferFunction
from ._volume import Volume, as_volume

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from ._options import RenderOptions


class OptionError(TypeError, ValueError):
    """An option voxcast does not know (a ``TypeError``, as for any unknown keyword, and a
    ``ValueError``, as for any bad option)."""


#: Mode names of napari and PyVista that mean what a voxcast mode means.
MODE_ALIASES = {
    "composite": "dvr",  # PyVista's blending
    "translucent": "dvr",  # napari's rendering
    "maximum": "mip",  # PyVista
    "minimum": "minip",  # PyVista
    "isosurface": "iso",
}
#: Names of theirs with no voxcast equivalent, and why.
MODE_REFUSED = {
    "additive": "voxcast has no additive (sum) mode; mode='average' is the mean along the ray",
    "attenuated_mip": "voxcast has no attenuated MIP; mode='lmip' (local MIP) shows the first maximum above a threshold",
}
FILTER_ALIASES = {"linear": "trilinear"}


def _mode(value: Any) -> str:
    name = str(value)
    if name in MODE_REFUSED:
        raise ValueError(f"mode '{name}': {MODE_REFUSED[name]}")
    return MODE_ALIASES.get(name, name)


def _bool(value: Any) -> bool:
    if isinstance(value, str):
        if value in ("on", "true"):
            return True
        if value in ("off", "false"):
            return False
        raise ValueError(f"'{value}' must be True/False (or 'on'/'off')")
    return bool(value)


def _numbers(n: int, name: str):
    def convert(value: Any) -> List[float]:
        values = [float(v) for v in value]
        if len(values) != n:
            raise ValueError(f"{name} takes {n} numbers, not {len(values)}")
        return values

    return convert


def _size(value: Any) -> str:
    if isinstance(value, str):
        return value
    if isinstance(value, int):
        return f"{value}x{value}"
    w, h = value
    if int(w) != w or int(h) != h:
        raise ValueError(f"size {value} must be whole numbers (width, height)")
    return f"{int(w)}x{int(h)}"


def _hex(rgb: Sequence[float]) -> str:
    if len(rgb) != 3 or any(not 0 <= float(c) <= 1 for c in rgb):
        raise ValueError(f"colour {tuple(rgb)} must be three numbers in [0, 1]")
    return "#" + "".join(f"{round(float(c) * 255):02x}" for c in rgb)


def _background(value: Any) -> str:
    if isinstance(value, str):
        return value
    rgb = [float(c) for c in value]
    if len(rgb) != 3:
        raise ValueError(f"background {value} must be a name, #rrggbb or (r, g, b) in [0, 1]")
    return ",".join(repr(c) for c in rgb)


def _iso(value: Any) -> List[str]:
    """Surfaces: a value, "VALUE[:#rrggbb[:OPACITY]]", (value, colour[, opacity]), or a list."""
    items = value if isinstance(value, (list, tuple)) and not _is_surface_tuple(value) else [value]
    out = []
    for item in items:
        if isinstance(item, str):
            out.append(item)
        elif isinstance(item, (int, float)):
            out.append(repr(float(item)))
        else:
            parts = list(item)
            text = repr(float(parts[0]))
            if len(parts) > 1:
                color = parts[1] if isinstance(parts[1], str) else _hex(parts[1])
                text += ":" + color
            if len(parts) > 2:
                text += ":" + repr(float(parts[2]))
            out.append(text)
    return out


def _is_surface_tuple(value: Any) -> bool:
    return isinstance(value, tuple) and len(value) >= 2 and not isinstance(value[1], (int, float))


def _planes(value: Any) -> List[List[float]]:
    planes = [value] if len(value) == 6 and all(isinstance(v, (int, float)) for v in value) else value
    return [_numbers(6, "a clip plane (x, y, z, a, b, c)")(p) for p in planes]


#: keyword -> (scene key, conversion). Coordinates (crop, clip planes, slice plane) are
#: voxcast's x, y, z, as on the command line (x is numpy's last axis).
_KEYS: Dict[str, Any] = {
    "mode": ("mode", _mode),
    "step": ("step", float),
    "order": ("order", str),
    "ert": ("ert", float),
    "jitter": ("jitter", _bool),
    "filter": ("filter", lambda v: FILTER_ALIASES.get(str(v), str(v))),
    "strategy": ("strategy", str),
    "traversal": ("traversal", str),
    "empty_space_skipping": ("empty-space-skipping", _bool),
    "adaptive_step": ("adaptive-step", _bool),
    "ray_packets": ("ray-packets", _bool),
    "gradients": ("gradients", str),
    "gradient_budget": ("gradient-budget", int),
    "bricks": ("bricks", _bool),
    "brick": ("brick", int),
    "lmip_threshold": ("lmip-threshold", float),
    "iso": ("iso", _iso),
    "slice_origin": ("slice-origin", _numbers(3, "slice_origin")),
    "slice_normal": ("slice-normal", _numbers(3, "slice_normal")),
    "crop": ("crop", _numbers(6, "crop (x0, x1, y0, y1, z0, z1)")),
    "clip_plane": ("clip-plane", _planes),
    "clip_planes": ("clip-plane", _planes),
    "tf2d": ("tf2d", os.fspath),
    "preintegrated": ("preintegrated", _bool),
    "shading": ("shading", _bool),
    "ambient": ("ambient", float),
    "diffuse": ("diffuse", float),
    "specular": ("specular", float),
    "shininess": ("shininess", float),
    "view": ("view", str),
    "space": ("space", str),
    "azimuth": ("azimuth", float),
    "elevation": ("elevation", float),
    "roll": ("roll", float),
    "zoom": ("zoom", float),
    "fov": ("fov", float),
    "pan": ("pan", _numbers(2, "pan")),
    "dolly": ("dolly", float),
    "projection": ("projection", str),
    "size": ("size", _size),
    "background": ("background", _background),
}
#: Keywords that are not the scene's: the transfer function's, the thread count, the dtype.
_OWN = ("tf", "preset", "cmap", "opacity", "threads", "dtype")
#: The CLI's input options, which belong to voxcast.open (or to Volume).
_INPUT = ("input", "dims", "type", "spacing", "endian", "header_bytes", "frame", "channel", "level", "series")


def _scene(options: Dict[str, Any]) -> tuple:
    """The scene (JSON), the inline transfer function and the render's own options."""
    scene: Dict[str, Any] = {}
    for key, value in options.items():
        if value is None or key in _OWN:
            continue
        if key in _INPUT:
            raise OptionError(
                f"{key} is an input option: pass it to voxcast.open() (or make a voxcast.Volume)"
            )
        if key not in _KEYS:
            near = difflib.get_close_matches(key, list(_KEYS) + list(_OWN), n=1)
            hint = f" (did you mean {near[0]}?)" if near else ""
            raise OptionError(f"unknown option {key}{hint}")
        name, convert = _KEYS[key]
        try:
            scene[name] = convert(value)
        except (TypeError, ValueError) as e:
            raise ValueError(f"{key}={value!r}: {e}") from None
    inline = None
    tf, preset, cmap, opacity = (options.get(k) for k in ("tf", "preset", "cmap", "opacity"))
    given = [k for k, v in (("tf", tf), ("preset", preset), ("cmap", cmap)) if v is not None]
    if len(given) > 1:
        raise ValueError(f"{' and '.join(given)} both give the transfer function: give one")
    if opacity is not None and (tf is not None or preset is not None):
        raise ValueError("opacity goes with cmap (or alone, over grey); tf and preset have their own")
    if cmap is not None or opacity is not None:
        tf = TransferFunction.from_cmap("gray" if cmap is None else cmap, opacity)
    if isinstance(tf, TransferFunction):
        if tf.preset is not None:
            scene["preset"] = tf.preset
        else:
            inline = tf.to_json()
    elif isinstance(tf, dict):
        inline = json.dumps(tf)
    elif tf is not None:
        scene["tf"] = os.fspath(tf)
    if preset is not None:
        scene["preset"] = str(preset)
    dtype = options.get("dtype") or "uint8"
    if str(dtype) not in ("uint8", "float32"):
        raise ValueError(f"dtype={dtype!r} must be 'uint8' or 'float32'")
    threads = options.get("threads")
    if threads is not None and (int(threads) != threads or threads < 0):
        raise ValueError(f"threads={threads!r} must be a whole number ≥ 0 (0: all cores)")
    return json.dumps(scene), inline, threads, str(dtype) == "float32"


class Renderer:
    """Renders one volume again and again: the volume's derived data (value range,
    macrocells for empty-space skipping) is made once and kept, so an orbit of 36 frames
    costs 36 renders, not 36 set-ups. ``options`` are defaults for every frame
    (:func:`render`'s keywords); a frame's keywords win over them."""

    def __init__(self, volume: Union[Volume, Any], **options: Unpack[RenderOptions]) -> None:
        self.volume = as_volume(volume)
        _scene(options)  # checks them now
        self.options = dict(options)

    def render(self, **options: Unpack[RenderOptions]) -> Image:
        """One frame (keywords as :func:`render`'s, over this renderer's)."""
        merged = {**self.options, **options}
        if merged.get("space") is None and self.volume.space is not None:
            # The volume's patient space: the sides of view= and the anterior first orbit.
            merged["space"] = self.volume.space
        scene, inline, threads, as_float = _scene(merged)
        array, transparent = _voxcast.render(self.volume._native, scene, inline, threads, as_float)
        return Image(array, transparent)

    def work(self, **options: Unpack[RenderOptions]) -> Dict[str, int]:
        """The work of a frame (keywords as :meth:`render`'s), known before it renders:
        ``{"rays": width·height, "samples_per_ray": the most samples a ray can take,
        "samples": their product}`` — the kept box's diagonal over the step (the library's
        estimate, the one the viewer's budget and the long-frame warning use)."""
        scene, inline, _, _ = _scene({**self.options, **options})
        rays, per_ray, samples = _voxcast.work(self.volume._native, scene, inline)
        return {"rays": rays, "samples_per_ray": per_ray, "samples": samples}

    def orbit(
        self,
        frames: int = 36,
        *,
        path: Optional[Union[str, os.PathLike]] = None,
        delay_ms: int = 100,
        start: float = 0.0,
        degrees: float = 360.0,
        **options: Unpack[RenderOptions],
    ) -> List[Image]:
        """``frames`` frames turning about the view-up axis by ``degrees`` in all (azimuth
        ``start``, ``start + degrees/frames``, …); with ``path`` (.gif, or .png for APNG)
        also written as an animation, ``delay_ms`` per frame, looping."""
        if int(frames) != frames or not 1 <= frames <= 3600:
            raise ValueError(f"frames={frames!r} must be a whole number from 1 to 3600")
        if "azimuth" in options or "view" in options:
            raise ValueError("an orbit sets the azimuth itself (start= gives the first); it takes no view=")
        if not 1 <= int(delay_ms) <= 65535:
            raise ValueError(f"delay_ms={delay_ms!r} must be from 1 to 65535")
        images = [
            self.render(azimuth=start + degrees * i / frames, **options) for i in range(int(frames))
        ]
        if path is not None:
            save_animation(images, path, delay_ms=delay_ms)
        return images


def save_animation(
    images: Sequence[Image], path: Union[str, os.PathLike], *, delay_ms: int = 100
) -> None:
    """Writes frames as an animated GIF (``.gif``) or PNG (``.png``/``.apng``, lossless),
    looping, whole or not at all."""
    frames = [im._pixels() if isinstance(im, Image) else Image(im)._pixels() for im in images]
    transparent = any(getattr(im, "transparent", False) for im in images)
    _voxcast.encode_frames(frames, int(delay_ms), transparent, None, os.fspath(path))


def render(volume: Union[Volume, Any], **options: Unpack[RenderOptions]) -> Image:
    """Renders a volume (a :class:`Volume`, a 3D numpy array read in place, or a path) with
    the options of ``voxcast render``, as keywords; returns an :class:`Image`.

    Modes: ``mode="dvr"`` (default; alias ``composite``, ``translucent``), ``"mip"``
    (``maximum``), ``"minip"`` (``minimum``), ``"average"``, ``"lmip"`` (with
    ``lmip_threshold``), ``"iso"`` (``iso=value`` or a list of values, "V:#rrggbb:A" or
    (value, (r, g, b), alpha)), ``"slice"`` (``slice_origin``, ``slice_normal``).
    Transfer function: ``tf`` (a :class:`TransferFunction`, a dict of voxcast JSON, or a
    voxcast/ParaView JSON file), ``preset`` (``voxcast.PRESETS``, or ``"auto"``), or ``cmap``
    (a colormap name) with ``opacity`` (``"linear"``, ``"geom"``, ``"sigmoid"``, a number or
    a list); with none of them DVR uses ``"auto"``, derived from the volume's histogram
    (docs/transfer-function.md). Camera: ``azimuth``, ``elevation``, ``roll`` (degrees),
    ``zoom``, ``pan``, ``dolly``, ``projection`` ("orthographic" or "perspective"), ``fov``,
    or ``view`` ("x", "-z", …: an axis view; "anterior", …, "inferior": a side of the
    patient, where the volume's ``space`` or ``space=`` is known — such data starts from
    anterior); ``size=(width, height)`` (default 512x512). Sampling: ``step`` (voxels
    of the smallest spacing, default 0.5), ``jitter`` (default on for orbit views), ``filter`` ("trilinear",
    "nearest"), ``order``, ``ert``, ``strategy``, ``traversal``, ``empty_space_skipping``,
    ``adaptive_step``, ``ray_packets``, ``gradients``, ``gradient_budget``, ``bricks``, ``brick``, ``preintegrated``,
    ``tf2d``. Shading: ``shading=True`` with ``ambient``, ``diffuse``, ``specular``,
    ``shininess``. Clipping: ``crop=(x0, x1, y0, y1, z0, z1)`` in voxels and
    ``clip_planes`` ((x, y, z, a, b, c), world) — voxcast's x, y, z, as on the command
    line (x is numpy's last axis). ``background`` ("black", "white", "transparent",
    "#rrggbb" or (r, g, b)). ``threads`` (default all cores), ``dtype`` ("uint8" or
    "float32").

    Errors are ``ValueError`` (bad options; :class:`OptionError` for an unknown one) and
    ``OSError`` (files). The GIL is released while the frame renders, and Ctrl-C stops it
    (``KeyboardInterrupt``).
    """
    return Renderer(volume).render(**options)


def work(volume: Union[Volume, Any], **options: Unpack[RenderOptions]) -> Dict[str, int]:
    """The work a frame of :func:`render` with these keywords would take, known before it
    starts (see :meth:`Renderer.work`); :func:`render` warns (``UserWarning``) before a
    frame over 2·10¹⁰ samples."""
    return Renderer(volume).work(**options)


def orbit(
    volume: Union[Volume, Any], frames: int = 36, **options: Unpack[RenderOptions]
) -> List[Image]:
    """Renders ``frames`` views around the volume (see :meth:`Renderer.orbit`): one volume
    set-up, ``frames`` renders; ``path=`` writes them as an animated GIF or PNG."""
    return Renderer(volume).orbit(frames, **options)
