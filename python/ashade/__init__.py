"""ashade: an offscreen Vulkan renderer of the classic shading models, from Python.

    import ashade
    r = ashade.Renderer()                     # once: device, pipelines and buffers are reused
    frame = r.render(ashade.Scene.lecture_sphere(64), size=(256, 256), mode="phong",
                     passes=("color", "depth", "normal", "id"))
    frame.color                               # numpy uint8, (height, width, 3)
    frame.depth                               # numpy float32, (height, width)

Scenes come from files (Scene.load: TOML, OBJ, glTF) or from arrays (Mesh, Object, Light,
Camera). Errors are raised as ashade.Error with the message the command line prints:
InvalidInput for a bad scene, array or value, Unsupported for what the device lacks,
DeviceError for Vulkan.
"""

from ._ashade import (
    Camera,
    DeviceError,
    Error,
    Frame,
    InvalidInput,
    Light,
    Mesh,
    Object,
    Renderer,
    Scene,
    Unsupported,
    compare,
    manifest_items,
    merge_records,
)


def conform(device=None, filter=None):
    """Runs the conformance cases whose names match the shell glob `filter` (all when None)
    on a new renderer on `device`: a list of dicts with name, status, detail and seconds."""
    return Renderer(device=device).conform(filter)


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
