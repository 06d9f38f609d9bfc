"""Transfer functions: colour and opacity control points, a voxcast or ParaView JSON file, a
preset, or a colormap name with an opacity ramp (the way PyVista users write it)."""

from __future__ import annotations

import json
import math
import os
from typing import Any, Iterable, Optional, Sequence, Union

from . import _voxcast
from ._colormaps import COLORMAPS

#: The opacity of the presets (and of a colormap given without ``opacity``), over the
#: normalized range: 0 up to 10 %, then rising linearly to 0.05 at the maximum.
PRESET_OPACITY = [(0.0, 0.0), (0.1, 0.0), (1.0, 0.05)]

#: How many points a named opacity ramp (``"sigmoid"``, ``"geom"``) is sampled at.
RAMP_POINTS = 33

Opacity = Union[str, float, Sequence[float], None]


def _ramp(name: str) -> list:
    """The named opacity ramps, over x in [0, 1] of the normalized range (``_r``: reversed).

    - ``linear``: x.
    - ``geom``: (10^(2x) − 1) / 99, a geometric rise from 0 to 1.
    - ``sigmoid``: 1 / (1 + e^(−10 (x − 0.5))), rescaled to run from exactly 0 to exactly 1.
    """
    base, reverse = (name[:-2], True) if name.endswith("_r") else (name, False)
    if base == "linear":
        points = [(0.0, 0.0), (1.0, 1.0)]
    elif base in ("geom", "sigmoid"):
        xs = [i / (RAMP_POINTS - 1) for i in range(RAMP_POINTS)]
        if base == "geom":
            ys = [(10 ** (2 * x) - 1) / 99 for x in xs]
        else:
            s = [1 / (1 + math.exp(-10 * (x - 0.5))) for x in xs]
            ys = [(v - s[0]) / (s[-1] - s[0]) for v in s]
        points = list(zip(xs, ys))
    else:
        raise ValueError(
            f"opacity '{name}' must be linear, geom or sigmoid (with _r to reverse), a number or a list"
        )
    if reverse:
        points = [(x, y) for (x, _), (_, y) in zip(points, reversed(points))]
    return points


def opacity_points(opacity: Opacity) -> list:
    """Opacity control points (normalized value, alpha) for an ``opacity`` argument: a ramp
    name, one number (constant), or a list of alphas spread evenly over the range."""
    if opacity is None:
        return list(PRESET_OPACITY)
    if isinstance(opacity, str):
        return _ramp(opacity)
    if isinstance(opacity, (int, float)):
        return [(0.0, float(opacity)), (1.0, float(opacity))]
    values = [float(v) for v in opacity]
    if not values:
        raise ValueError("opacity list is empty")
    if len(values) == 1:
        return [(0.0, values[0]), (1.0, values[0])]
    return [(i / (len(values) - 1), v) for i, v in enumerate(values)]


def colormap_colors(cmap: Any) -> list:
    """Colour control points (normalized value, r, g, b) of a colormap: a built-in name
    (``COLORMAP_NAMES``, each with ``_r`` reversed), any matplotlib name or Colormap object
    where matplotlib is installed (sampled at 256 points), or a list of colours."""
    if isinstance(cmap, str):
        base, reverse = (cmap[:-2], True) if cmap.endswith("_r") else (cmap, False)
        base = "gray" if base == "grey" else base
        if base in COLORMAPS:
            rgb = COLORMAPS[base]
            rgb = list(reversed(rgb)) if reverse else rgb
            return [(i / (len(rgb) - 1),) + tuple(c) for i, c in enumerate(rgb)]
        try:
            import matplotlib
        except ImportError:
            raise ValueError(
                f"colormap '{cmap}' is not built in ({', '.join(COLORMAP_NAMES)}); "
                "install matplotlib for its other colormaps"
            ) from None
        try:
            cmap = matplotlib.colormaps[cmap]
        except KeyError:
            raise ValueError(f"colormap '{cmap}' is neither built in nor one of matplotlib's") from None
    if hasattr(cmap, "N") and callable(cmap):
        n = 256
        return [(i / (n - 1),) + tuple(float(c) for c in cmap(i / (n - 1))[:3]) for i in range(n)]
    colors = [tuple(float(v) for v in c) for c in cmap]
    if not colors or any(len(c) not in (3, 4) for c in colors):
        raise ValueError("a colormap list holds (r, g, b) colours in [0, 1]")
    if len(colors) == 1:
        colors = colors * 2
    return [(i / (len(colors) - 1),) + c[:3] for i, c in enumerate(colors)]


#: The colormaps built in (matplotlib's, as control points; ``grey`` is ``gray``).
COLORMAP_NAMES = tuple(sorted(COLORMAPS))


class TransferFunction:
    """A 1D transfer function: colour and opacity, piecewise linear between control points.

    Make one from points (``TransferFunction(color=[(v, r, g, b), ...], opacity=[(v, a),
    ...])``), from a file (:meth:`from_file`, voxcast or ParaView JSON), from a preset
    (:meth:`from_preset`) or from a colormap and an opacity ramp (:meth:`from_cmap`).
    ``space="normalized"`` places values as fractions of the volume's value range (0 the
    minimum, 1 the maximum); ``"data"`` (the default) in data units. An opacity is that of a
    slab ``unit_distance`` thick (default: one voxel of the smallest spacing); the renderer
    corrects it for the step. docs/transfer-function.md has the full rules.
    """

    def __init__(
        self,
        color: Iterable[Sequence[float]],
        opacity: Iterable[Sequence[float]],
        *,
        space: str = "data",
        unit_distance: Optional[float] = None,
        gradient_opacity: Optional[Iterable[Sequence[float]]] = None,
    ) -> None:
        if space not in ("data", "normalized"):
            raise ValueError(f"space '{space}' must be data or normalized")
        doc: dict = {
            "space": space,
            "color": [[float(v) for v in p] for p in color],
            "opacity": [[float(v) for v in p] for p in opacity],
        }
        if unit_distance is not None:
            doc["unit_distance"] = float(unit_distance)
        if gradient_opacity is not None:
            doc["gradient_opacity"] = [[float(v) for v in p] for p in gradient_opacity]
        self._json: Optional[str] = json.dumps(doc)
        self._preset: Optional[str] = None

    @classmethod
    def from_json(cls, text: str) -> "TransferFunction":
        """A transfer function from JSON text: voxcast's format or a ParaView colour map
        (checked when it is used, against the volume's range)."""
        tf = cls.__new__(cls)
        tf._json, tf._preset = str(text), None
        return tf

    @classmethod
    def from_file(cls, path: Union[str, os.PathLike]) -> "TransferFunction":
        """A transfer function from a voxcast or ParaView JSON file (``OSError`` if it cannot
        be read)."""
        with open(path, encoding="utf-8") as f:
            return cls.from_json(f.read())

    @classmethod
    def from_preset(cls, name: str) -> "TransferFunction":
        """A preset (``voxcast.PRESETS``): CT presets in Hounsfield units, the others over the
        volume's value range; ``NAME:relative`` spreads a CT preset's points over the data
        range instead (docs/transfer-function.md)."""
        base, _, placement = name.partition(":")
        if base not in _voxcast.PRESETS or placement not in ("", "relative"):
            raise ValueError(
                f"unknown preset '{name}' (known: {', '.join(_voxcast.PRESETS)}, each also as NAME:relative)"
            )
        tf = cls.__new__(cls)
        tf._json, tf._preset = None, name
        return tf

    @classmethod
    def from_cmap(
        cls,
        cmap: Any = "gray",
        opacity: Opacity = None,
        *,
        unit_distance: Optional[float] = None,
    ) -> "TransferFunction":
        """Colours from a colormap, opacity from a ramp, both over the volume's value range.

        ``cmap``: a built-in name (``COLORMAP_NAMES``; ``_r`` reverses), another matplotlib
        name or Colormap where matplotlib is installed, or a list of (r, g, b).
        ``opacity``: ``"linear"``, ``"geom"``, ``"sigmoid"`` (``_r`` reverses), one number,
        or a list of alphas spread evenly over the range; ``None``: the presets' ramp (0 up
        to 10 % of the range, then up to 0.05).
        """
        return cls(
            colormap_colors(cmap),
            opacity_points(opacity),
            space="normalized",
            unit_distance=unit_distance,
        )

    @property
    def preset(self) -> Optional[str]:
        """The preset's name, for a preset."""
        return self._preset

    def to_json(self) -> Optional[str]:
        """The JSON the renderer reads (``None`` for a preset, which is resolved by name)."""
        return self._json

    def save(self, path: Union[str, os.PathLike]) -> None:
        """Writes the transfer function as a voxcast JSON file (what ``--tf`` reads)."""
        if self._json is None:
            raise ValueError("a preset is named, not written: use preset=… (or --preset)")
        with open(path, "w", encoding="utf-8") as f:
            f.write(self._json)

    def __repr__(self) -> str:
        if self._preset is not None:
            return f"TransferFunction.from_preset({self._preset!r})"
        return f"TransferFunction.from_json({self._json[:60]!r}…)"
