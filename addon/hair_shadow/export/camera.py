"""The render camera as core CameraData (HSCameraDesc), framed as Cycles frames it: the matrix
without scale, sensor fit, shift in units of the fitted dimension, clip range."""
import numpy as np

from .. import native
from ..core.scene import CameraData, remove_scale

CAMERA_TYPES = {'PERSP': native.CameraType.PERSPECTIVE, 'ORTHO': native.CameraType.ORTHOGRAPHIC}
SENSOR_FITS = {'AUTO': native.SensorFit.AUTO, 'HORIZONTAL': native.SensorFit.HORIZONTAL,
               'VERTICAL': native.SensorFit.VERTICAL}


class CameraError(ValueError):
    pass


def render_size(render):
    """Pixels as Blender computes them: resolution times percentage / 100, integer division."""
    return (render.resolution_x * render.resolution_percentage // 100,
            render.resolution_y * render.resolution_percentage // 100)


def render_region(render, width, height):
    """The render region (border) in pixels, bottom-up: (x, y, w, h); the whole frame without one.
    Border * size is rounded to the nearest pixel, as Blender sizes the region's result (measured on
    3.4.1: 0.9 (0.89999998 as a float) of 120 rows ends at row 108)."""
    if not render.use_border:
        return 0, 0, width, height
    x0, x1 = round(render.border_min_x * width), round(render.border_max_x * width)
    y0, y1 = round(render.border_min_y * height), round(render.border_max_y * height)
    return x0, y0, max(1, x1 - x0), max(1, y1 - y0)


def export_camera(camera_object, render, warnings):
    """CameraData for an evaluated camera object; CameraError for what the library cannot frame."""
    if camera_object is None or camera_object.type != 'CAMERA':
        raise CameraError("the scene has no camera")
    cam = camera_object.data
    if cam.type not in CAMERA_TYPES:
        raise CameraError(f"camera '{camera_object.name}': {cam.type} cameras are not supported "
                          "(perspective and orthographic are)")
    if abs(render.pixel_aspect_x - render.pixel_aspect_y) > 1e-6:
        warnings.append("pixel aspect other than 1:1 is not supported; rendering square pixels")
    return CameraData(camera_to_world=remove_scale(np.asarray(camera_object.matrix_world, dtype=np.float64)),
                      type=CAMERA_TYPES[cam.type], sensor_fit=SENSOR_FITS[cam.sensor_fit], lens_mm=cam.lens,
                      sensor_width_mm=cam.sensor_width, sensor_height_mm=cam.sensor_height,
                      ortho_scale=cam.ortho_scale, shift_x=cam.shift_x, shift_y=cam.shift_y,
                      clip_start=cam.clip_start, clip_end=cam.clip_end)
