"""voxcast: direct volume rendering for numpy arrays and volume files.

    import numpy as np, voxcast
    volume = voxcast.Volume(array, spacing=(2.0, 0.8, 0.8))   # (z, y, x), read in place
    image = voxcast.render(volume, preset="ct-bone", shading=True, azimuth=30)
    image.save("bone.png")                                     # or show it in Jupyter

The renderer is voxcast's library (the CLI's, the same pixels); the options are those of
``voxcast render``, as keyword arguments. See docs/python.md in the repository.
"""

from ._image import Image
from ._options import RenderOptions
from ._render import MODE_ALIASES, OptionError, Renderer, orbit, render, save_animation, work
from ._transfer import COLORMAP_NAMES, TransferFunction
from ._voxcast import PRESETS, __version__
from ._volume import CONVERTED_DTYPES, NATIVE_DTYPES, Volume, open

PRESETS = tuple(PRESETS)

__all__ = [
    "COLORMAP_NAMES",
    "CONVERTED_DTYPES",
    "Image",
    "MODE_ALIASES",
    "NATIVE_DTYPES",
    "OptionError",
    "RenderOptions",
    "PRESETS",
    "Renderer",
    "TransferFunction",
    "Volume",
    "__version__",
    "open",
    "orbit",
    "render",
    "save_animation",
    "work",
]
