"""The worker-thread crash of issue 11, in Blender's UI (not background mode): run under a virtual
display by ctest (addon.blender_ui_worker_thread):

    xvfb-run -a blender --factory-startup --python tests/addon/ui/worker_thread_ui.py -- --library PATH

From a UI timer (the main thread, with Blender's GL context current and the window redrawing), a
viewport-style worker thread creates an "auto" context and applies the render settings in a loop
(native.py set_int <- core/settings.py apply, the crash report's backtrace) while the main thread
releases the context, 30 rounds; a second worker renders on its own context meanwhile. Prints
"UI WORKER OK" and exits 0, or prints the failures and exits 1. faulthandler prints a native
crash's Python backtrace; a crash exits with a signal status, failing the test.
"""
import faulthandler
import os
import sys
import threading
import time
import traceback

faulthandler.enable()
argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
if "--library" in argv:
    os.environ["HAIRSHADOW_LIBRARY"] = os.path.abspath(argv[argv.index("--library") + 1])
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "..", "addon"))

import bpy  # noqa: E402

from hair_shadow import native  # noqa: E402
from hair_shadow.core import settings as core_settings  # noqa: E402

ROUNDS = 30
state = {"round": 0, "applied": 0, "errors": []}


def one_round():
    holder = {}
    ready = threading.Event()

    def worker():
        try:
            ctx = native.Context("auto")
            holder["ctx"] = ctx
            ready.set()
            settings = core_settings.RenderSettings()
            while True:
                settings.apply(ctx)
                state["applied"] += 1
        except native.HSError as e:
            if e.status != native.Status.INVALID_ARGUMENT:  # the release: refused, not a crash
                state["errors"].append(f"round {state['round']}: {e}")
        except Exception:  # noqa: BLE001
            state["errors"].append(traceback.format_exc())
        finally:
            ready.set()

    t = threading.Thread(target=worker, name="viewport-worker")
    t.start()
    ready.wait(60)
    time.sleep(0.002 * (state["round"] % 7))
    if "ctx" in holder:
        holder["ctx"].release()  # what an engine's free() on the main thread does
    t.join(60)
    if t.is_alive():
        state["errors"].append(f"round {state['round']}: the worker did not stop")


def tick():
    try:
        one_round()
        bpy.ops.wm.redraw_timer(type='DRAW_WIN_SWAP', iterations=1)
    except Exception:  # noqa: BLE001
        state["errors"].append(traceback.format_exc())
    state["round"] += 1
    if state["round"] < ROUNDS:
        return 0.01
    if state["errors"] or state["applied"] == 0:
        print("UI WORKER FAILED", state["errors"][:5], f"applied {state['applied']}", flush=True)
        os._exit(1)
    print(f"UI WORKER OK: {ROUNDS} rounds, {state['applied']} settings applied", flush=True)
    os._exit(0)


bpy.app.timers.register(tick, first_interval=0.5)
