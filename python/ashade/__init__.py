"""ashade: an offscreen Vulkan renderer of the classic shading models, from Python.

    import ashade
    r = ashade.Renderer()                     # once: device, pipelines and buffers are reused
    frame = r.render(ashade.Scene.lecture_sphere(64), size=(256, 256), mode="phong")
    frame.color                               # numpy uint8, (height, width, 3)

Errors are raised as ashade.Error with the message the command line prints: InvalidInput
for a bad scene or value, Unsupported for what the device lacks, DeviceError for Vulkan.
"""

from ._ashade import DeviceError, Error, Frame, InvalidInput, Renderer, Scene, Unsupported

__all__ = ["DeviceError", "Error", "Frame", "InvalidInput", "Renderer", "Scene", "Unsupported"]
