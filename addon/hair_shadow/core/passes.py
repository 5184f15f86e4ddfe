"""Library images to Blender render-pass rectangles. No bpy.

Blender's RenderPass.rect is bottom-up (row 0 at the bottom) with one row of `channels` floats per
pixel; the library writes rows top to bottom. Values stay scene-linear: Blender applies the view
transform for display and 8-bit files, and writes EXR as they are.
"""
import numpy as np

# Blender pass name -> (FrameImages attribute, channels, channel ids, Blender pass type).
COMBINED = "Combined"
DEPTH = "Depth"
HAIR_VISIBILITY = "HairVisibility"
HAIR_ALPHA = "HairAlpha"

PASSES = {
    COMBINED: ("rgba", 4, "RGBA", "COLOR"),
    DEPTH: ("depth", 1, "Z", "VALUE"),
    HAIR_VISIBILITY: ("visibility", 1, "X", "VALUE"),
    HAIR_ALPHA: ("hair_alpha", 1, "X", "VALUE"),
}
AOVS = (HAIR_VISIBILITY, HAIR_ALPHA)  # registered by update_render_passes, always written


def over_background(rgba, background):
    """Premultiplied RGBA over an opaque linear background colour (a non-transparent film)."""
    out = np.array(rgba, dtype=np.float32, copy=True)
    if background is None:
        return out
    alpha = out[..., 3:4]
    out[..., :3] += (1.0 - alpha) * np.asarray(background, dtype=np.float32)[:3]
    out[..., 3] = 1.0
    return out


def blender_rect(image):
    """(h, w[, c]) top-down -> (h * w, c) float32 bottom-up, contiguous: what rect.foreach_set takes."""
    a = np.asarray(image, dtype=np.float32)
    channels = a.shape[2] if a.ndim == 3 else 1
    return np.ascontiguousarray(a[::-1].reshape(-1, channels))


def pass_pixels(frame, pass_name, background=None):
    """The rectangle for one of PASSES from core.render_job.FrameImages."""
    attribute = PASSES[pass_name][0]
    image = getattr(frame, attribute)
    if pass_name == COMBINED:
        image = over_background(image, background)
    return blender_rect(image)


def crop(frame, x, y, width, height):
    """The part of a core.render_job.FrameImages inside a rectangle given bottom-up (Blender's render
    region: x, y of its lower-left pixel), as a new FrameImages."""
    from .render_job import FrameImages
    top = frame.height - (y + height)
    rows, cols = slice(top, top + height), slice(x, x + width)
    return FrameImages(rgba=frame.rgba[rows, cols], depth=frame.depth[rows, cols],
                       hair_alpha=frame.hair_alpha[rows, cols], visibility=frame.visibility[rows, cols],
                       stats=frame.stats, cancel_requested=frame.cancel_requested)
