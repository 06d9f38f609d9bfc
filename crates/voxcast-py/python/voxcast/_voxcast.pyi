"""Type stubs of the native module (crates/voxcast-py/src): what the Python layer calls."""

from typing import Optional, Sequence, Tuple

import numpy as np

__version__: str
PRESETS: list[str]
MAX_COPY_VOXELS: int
MAX_COPY_BYTES: int
MAX_VOXELS: int

Matrix = Sequence[Sequence[float]]

class NativeVolume:
    @staticmethod
    def from_array(
        array: np.ndarray,
        spacing: Sequence[float],
        origin: Sequence[float],
        direction: Matrix,
        space: Optional[str] = None,
    ) -> "NativeVolume": ...
    @staticmethod
    def from_scalars(
        bytes: np.ndarray,
        scalar: str,
        dims: Sequence[int],
        spacing: Sequence[float],
        origin: Sequence[float],
        direction: Matrix,
        space: Optional[str] = None,
    ) -> "NativeVolume": ...
    @staticmethod
    def open(options: str) -> "NativeVolume": ...
    @property
    def dims(self) -> Tuple[int, int, int]: ...
    @property
    def spacing(self) -> Tuple[float, float, float]: ...
    @property
    def origin(self) -> Tuple[float, float, float]: ...
    @property
    def direction(self) -> list[list[float]]: ...
    @property
    def voxel_type(self) -> str: ...
    @property
    def value_range(self) -> Tuple[float, float, float]: ...
    @property
    def format(self) -> Optional[str]: ...
    @property
    def space(self) -> Optional[str]: ...
    @property
    def orientation(self) -> Optional[str]: ...
    @property
    def warnings(self) -> list[str]: ...
    @property
    def shares_array(self) -> bool: ...
    def array(self) -> np.ndarray: ...
    def histogram(self, bins: int) -> list[int]: ...

def render(
    volume: NativeVolume,
    scene: str,
    tf: Optional[str] = None,
    threads: Optional[int] = None,
    float: bool = False,
) -> Tuple[np.ndarray, bool]: ...
def work(volume: NativeVolume, scene: str, tf: Optional[str] = None) -> Tuple[int, int, int]: ...
def encode_image(image: np.ndarray, alpha: bool = False, depth: int = 8) -> bytes: ...
def save_image(path: str, image: np.ndarray, alpha: bool = False, depth: int = 8) -> None: ...
def encode_frames(
    frames: Sequence[np.ndarray],
    delay_ms: int = 100,
    alpha: bool = False,
    format: Optional[str] = None,
    path: Optional[str] = None,
) -> Optional[bytes]: ...
