"""Packaging end to end: package.py writes both zips with the library inside; install.py puts the
legacy one into throwaway user folders and enables it; a batch render then finds the bundled
library with no $HAIRSHADOW_LIBRARY and no --factory-startup."""
import io
import os
import runpy
import shutil
import subprocess
import sys
import tempfile
import tomllib
import unittest
import zipfile
from contextlib import redirect_stdout
from pathlib import Path

import bpy

import helpers

SCRIPTS = helpers.REPO / "scripts" / "addon"


def run_script(name, *args):
    """Runs scripts/addon/<name> in this Python (Blender's, which has NumPy) with argv; returns stdout."""
    saved = sys.argv
    sys.argv = [str(SCRIPTS / name), *map(str, args)]
    out = io.StringIO()
    try:
        with redirect_stdout(out):
            runpy.run_path(str(SCRIPTS / name), run_name="__main__")
    finally:
        sys.argv = saved
    return out.getvalue()


class PackagingTest(unittest.TestCase):
    def setUp(self):
        self.tmp = Path(tempfile.mkdtemp(prefix="hairshadow-package-"))

    def tearDown(self):
        shutil.rmtree(self.tmp, ignore_errors=True)

    def test_package_install_and_batch_render(self):
        library = os.environ["HAIRSHADOW_LIBRARY"]
        run_script("package.py", "--library", library, "--output", self.tmp / "dist")
        legacy = next((self.tmp / "dist").glob("hair_shadow-*-addon.zip"))
        extension = next((self.tmp / "dist").glob("hair_shadow-*-extension.zip"))
        with zipfile.ZipFile(legacy) as z:
            self.assertIn("hair_shadow/lib/libhairshadow.so", z.namelist())
            self.assertEqual(z.read("hair_shadow/lib/libhairshadow.so"), Path(library).resolve().read_bytes())
        with zipfile.ZipFile(extension) as z:
            self.assertIn("lib/libhairshadow.so", z.namelist())
            manifest = tomllib.loads(z.read("blender_manifest.toml").decode())
        self.assertEqual(manifest["id"], "hair_shadow")
        self.assertEqual(manifest["blender_version_min"], "4.2.0")
        self.assertEqual(len(manifest["platforms"]), 1)

        scripts, config = self.tmp / "user" / "scripts", self.tmp / "user" / "config"
        out = run_script("install.py", "--zip", legacy, "--user-scripts", scripts, "--user-config", config,
                         "--enable", "--blender", bpy.app.binary_path)
        self.assertIn("enabled hair_shadow", out)
        self.assertTrue((config / "userpref.blend").is_file())
        self.assertTrue((scripts / "addons" / "hair_shadow" / "lib" / "libhairshadow.so").is_file())

        helpers.new_scene()
        helpers.add_camera()
        helpers.add_hair_emitter(parents=100)
        helpers.add_light('SUN')
        blend = self.tmp / "scene.blend"
        bpy.ops.wm.save_as_mainfile(filepath=str(blend), copy=True)
        env = dict(os.environ, BLENDER_USER_SCRIPTS=str(scripts), BLENDER_USER_CONFIG=str(config))
        env.pop("HAIRSHADOW_LIBRARY")
        env["PATH"] = "/usr/bin:" + env.get("PATH", "")
        result = subprocess.run([bpy.app.binary_path, "-b", str(blend), "-E", "HAIR_SHADOW", "-o",
                                 str(self.tmp / "out_####"), "-F", "PNG", "-f", "1"], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, timeout=300)
        self.assertEqual(result.returncode, 0, result.stdout[-3000:])
        self.assertIn("Hair Shadow: frame 1:", result.stdout)
        self.assertIn(f"Read prefs: {config / 'userpref.blend'}", result.stdout)  # the throwaway prefs
        self.assertTrue((self.tmp / "out_0001.png").is_file())
