"""The README's Python example: a gyroid in a ball, a numpy array rendered in place.

    python crates/voxcast-py/examples/gyroid.py docs/images/python-gyroid.png
"""

import sys

import numpy as np
import voxcast

z, y, x = np.mgrid[-1:1:160j, -1:1:160j, -1:1:160j]
gyroid = np.sin(6 * x) * np.cos(6 * y) + np.sin(6 * y) * np.cos(6 * z) + np.sin(6 * z) * np.cos(6 * x)
field = np.clip(gyroid - 8 * np.clip(x * x + y * y + z * z - 0.6, 0, None), -1.5, None).astype(np.float32)
image = voxcast.render(field, cmap="magma", opacity=[0, 0, 0, 0.5, 1], shading=True, zoom=1.3, azimuth=30, elevation=20, size=(320, 320))
image.save(sys.argv[1] if len(sys.argv) > 1 else "gyroid.png")
