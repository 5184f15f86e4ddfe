"""The bpy-free core of the add-on: NumPy and the ctypes binding only, testable without Blender.

    settings.py   the engine's settings and the names the library accepts (one source of truth)
    hair.py       strands from co_hair blocks and CSR curves; Cycles' particle radius profile
    materials.py  hair material values (colour, melanin, absorption) and opacity from a mix factor
    scene.py      a frame's scene as plain arrays, and submitting it to a native context
    render_job.py the native render on a worker thread, cancellable from the caller's thread
    passes.py     library images to Blender pass rectangles (row flip, background, channels)
"""
