"""Type stubs of ashade (its compiled module, ashade._ashade), for editors and type checkers."""

from os import PathLike
from typing import Any, Dict, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

Vec3 = Tuple[float, float, float]

class Error(Exception):
    """An ashade error: bad input, or a device failure."""

class InvalidInput(Error):
    """A bad scene, file, mesh array or value (the CLI's exit 2)."""

class DeviceError(Error):
    """The Vulkan loader, device or driver failed."""

class Unsupported(Error):
    """The device lacks what was asked (a sample count, a feature)."""

class Mesh:
    """A triangle mesh from arrays."""

    def __init__(
        self,
        positions: npt.ArrayLike,
        indices: npt.ArrayLike,
        normals: Optional[npt.ArrayLike] = None,
        uvs: Optional[npt.ArrayLike] = None,
        name: str = "mesh",
        colors: Optional[npt.ArrayLike] = None,
    ) -> None:
        """`positions` (n, 3), `indices` (m, 3) or flat; `normals` (n, 3), averaged face
        normals when None; `uvs` (n, 2); `colors` (n, 3) linear RGB per vertex, multiplying
        the material's colour. Any numeric dtypes; NaN, a negative colour, a wrong shape or
        an index out of range raise InvalidInput."""
    @staticmethod
    def from_trimesh(m: Any) -> "Mesh":
        """A trimesh.Trimesh's vertices, faces, vertex normals and texture coordinates."""
    @property
    def vertices(self) -> int: ...
    @property
    def triangles(self) -> int: ...

class Object:
    """A mesh placed in the world, with its colour and mode."""

    def __init__(
        self,
        mesh: Mesh,
        transform: Optional[npt.ArrayLike] = None,
        color: Optional[Vec3] = None,
        mode: Optional[str] = None,
    ) -> None:
        """`transform`: 4x4 object -> world (row-major); `mode`: flat, gouraud, phong,
        blinn-phong, textured, gooch."""

class Light:
    """A light."""

    @staticmethod
    def directional(direction: Vec3, color: Vec3 = (0.8, 0.8, 0.8)) -> "Light":
        """A distant light; `direction` points toward it."""
    @staticmethod
    def point(position: Vec3, color: Vec3 = (0.8, 0.8, 0.8), inverse_square: bool = False) -> "Light":
        """A point light; `inverse_square`: c_l / d^2, else no falloff (the lecture's)."""

class Camera:
    """A camera."""

    @staticmethod
    def look_at(
        eye: Vec3,
        target: Vec3,
        up: Vec3 = (0.0, 1.0, 0.0),
        fov_y: float = 45.0,
        near: float = 0.1,
        far: float = 100.0,
    ) -> "Camera":
        """A perspective camera, `fov_y` degrees high."""
    @staticmethod
    def intrinsics(
        fx: float,
        fy: float,
        cx: float,
        cy: float,
        size: Tuple[int, int],
        pose: Optional[npt.ArrayLike] = None,
        near: float = 0.1,
        far: float = 100.0,
    ) -> "Camera":
        """OpenCV intrinsics in pixels of `size`; `pose`: 4x4 camera -> world in OpenCV axes
        (x right, y down, z forward), identity when None."""
    @staticmethod
    def orthographic(
        eye: Vec3,
        target: Vec3,
        half_height: float,
        up: Vec3 = (0.0, 1.0, 0.0),
        near: float = 0.0,
        far: float = 100.0,
    ) -> "Camera":
        """An orthographic camera whose view is 2 half_height high."""

class Scene:
    """A scene: camera, lights and objects, ready to render."""

    def __init__(
        self,
        objects: Sequence[Union[Object, Mesh]],
        camera: Optional[Camera] = None,
        lights: Optional[Sequence[Light]] = None,
        size: Tuple[int, int] = (512, 512),
        ambient: Vec3 = (0.1, 0.1, 0.1),
        background: Vec3 = (0.0, 0.0, 0.0),
    ) -> None:
        """`camera` None: one framing every object; `lights` None: the lecture's."""
    @staticmethod
    def load(path: Union[str, PathLike[str]], allow_outside_paths: bool = False) -> "Scene":
        """A scene file (.toml), a mesh (.obj) or a glTF 2.0 file (.gltf, .glb)."""
    @staticmethod
    def lecture_sphere(stacks: int = 64) -> "Scene":
        """The lecture's canonical scene: a unit sphere lit from (1, 1, 1)."""
    def with_camera(self, camera: Camera) -> "Scene":
        """This scene seen by another camera (a renderer keeps its buffers)."""
    @property
    def size(self) -> Tuple[int, int]:
        """The output size, (width, height)."""
    @property
    def triangles(self) -> int:
        """How many triangles the scene draws."""
    @property
    def objects(self) -> list[str]:
        """The objects' names in scene order: what the id pass indexes."""
    @property
    def warnings(self) -> list[str]:
        """What loading noticed and went on without."""

class Frame:
    """One rendered frame; each pass not asked for is None."""

    color: Optional[Union[npt.NDArray[np.uint8], npt.NDArray[np.float32]]]
    """(height, width, 3): uint8 as the PNG holds it, or float32 unclamped with float=True;
    an RGB view of the RGBA readback (4 values a pixel apart)."""
    depth: Optional[npt.NDArray[np.float32]]
    """(height, width): distance along the view axis, +inf where nothing is drawn."""
    depth_ray: Optional[npt.NDArray[np.float32]]
    """(height, width): distance from the eye along each pixel's ray, +inf where empty."""
    normal: Optional[npt.NDArray[np.float32]]
    """(height, width, 3): the shading normal in world space, 0 where nothing is drawn."""
    id: Optional[npt.NDArray[np.uint32]]
    """(height, width): the object's index in the scene, 2**32 - 1 where none."""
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
        float: bool = False,
        camera: Optional[Camera] = None,
        max_error: Optional[float] = None,
        shadows: Optional[bool] = None,
        shadow_map: Optional[int] = None,
    ) -> Frame:
        """Renders a copy of `scene` with these changes. `passes`: color, depth, depth-ray,
        normal, id (with samples > 1, depth and id are one sample's); `max_error`: an error
        budget over the scene's own. The same scene again reuses its buffers."""
        ...
    def plan(
        self,
        scene: Scene,
        size: Optional[Tuple[int, int]] = None,
        mode: Optional[str] = None,
        samples: Optional[int] = None,
        passes: Sequence[str] = ("color",),
        float: bool = False,
        max_error: Optional[float] = None,
        shadows: Optional[bool] = None,
        shadow_map: Optional[int] = None,
    ) -> Dict[str, Any]:
        """What rendering `scene` so creates on this device, as `ashade render --explain`
        prints it (`text`): pipelines, uploads, targets, descriptor sets, culling, the
        budget's choice."""
    @property
    def device(self) -> str:
        """The device's name."""
    def stage_times(self) -> list[Tuple[str, float]]:
        """Seconds of each stage the last time it ran ("frame on the device", "readback", ...)."""
    def validation_messages(self) -> Tuple[int, int]:
        """Validation-layer (errors, warnings) so far."""
    def batch(
        self,
        manifest: Union[str, PathLike[str]],
        out: Union[str, PathLike[str]] = "batch-out",
        records: Optional[Union[str, PathLike[str]]] = None,
        shard: Optional[str] = None,
        items: Optional[Sequence[int]] = None,
    ) -> dict[str, Any]:
        """Runs a batch manifest (ashade batch) on this renderer; a summary dict."""
    def conform(self, filter: Optional[str] = None) -> list[dict[str, Any]]:
        """The conformance cases whose names contain `filter`, run on this device."""

def compare(actual: npt.NDArray[np.uint8], expected: npt.NDArray[np.uint8]) -> dict[str, float]:
    """The CLI's compare figures (max, rmse, psnr, flip_mean) of two (h, w, 3) uint8 images."""

def manifest_items(manifest: Union[str, PathLike[str]]) -> list[str]:
    """The names of a batch manifest's items, in order."""

def merge_records(
    manifest: Union[str, PathLike[str]], files: Sequence[Union[str, PathLike[str]]], out: Union[str, PathLike[str]]
) -> list[dict[str, Any]]:
    """Joins shards' record files into `out`, every item exactly once (ashade batch --merge)."""

def conform(device: Optional[str] = None, filter: Optional[str] = None) -> list[dict[str, Any]]:
    """The conformance cases (names containing `filter`) on a new renderer on `device`."""

__all__ = [
    "Camera",
    "DeviceError",
    "Error",
    "Frame",
    "InvalidInput",
    "Light",
    "Mesh",
    "Object",
    "Renderer",
    "Scene",
    "Unsupported",
    "compare",
    "conform",
    "manifest_items",
    "merge_records",
]
