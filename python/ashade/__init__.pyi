"""Type stubs of ashade's compiled module (ashade._ashade), for editors and type checkers."""

from os import PathLike
from typing import Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

class Error(Exception):
    """An ashade error: bad input, or a device failure."""

class InvalidInput(Error):
    """A bad scene, file, mesh or value (the CLI's exit 2)."""

class DeviceError(Error):
    """The Vulkan loader, device or driver failed."""

class Unsupported(Error):
    """The device lacks what was asked (a sample count, a feature)."""

class Scene:
    """A scene: camera, lights and objects, ready to render."""

    @staticmethod
    def load(path: Union[str, PathLike[str]], allow_outside_paths: bool = False) -> "Scene":
        """A scene file (.toml), a mesh (.obj) or a glTF 2.0 file (.gltf, .glb)."""
    @staticmethod
    def lecture_sphere(stacks: int = 64) -> "Scene":
        """The lecture's canonical scene: a unit sphere lit from (1, 1, 1)."""
    @property
    def size(self) -> Tuple[int, int]:
        """The output size, (width, height)."""
    @property
    def triangles(self) -> int:
        """How many triangles the scene draws."""
    @property
    def warnings(self) -> list[str]:
        """What loading noticed and went on without."""

class Frame:
    """One rendered frame."""

    color: Optional[npt.NDArray[np.uint8]]
    """(height, width, 3): the 8-bit colour the PNG would hold; None without "color"."""
    depth: Optional[npt.NDArray[np.float32]]
    """(height, width): distance along the view axis, +inf where empty; None without "depth"."""
    gpu_seconds: Optional[float]
    """Device time of the frame, where the queue has timestamps."""

class Renderer:
    """A renderer on one Vulkan device. Create it once and reuse it."""

    def __init__(self, device: Optional[str] = None, validation: bool = False) -> None: ...
    def render(
        self,
        scene: Scene,
        size: Optional[Tuple[int, int]] = None,
        mode: Optional[str] = None,
        samples: Optional[int] = None,
        passes: Sequence[str] = ("color",),
    ) -> Frame:
        """Renders a copy of `scene` with these changes; `passes`: "color", "depth"."""
    @property
    def device(self) -> str:
        """The device's name."""
    def validation_messages(self) -> Tuple[int, int]:
        """Validation-layer (errors, warnings) so far."""

__all__ = ["DeviceError", "Error", "Frame", "InvalidInput", "Renderer", "Scene", "Unsupported"]
