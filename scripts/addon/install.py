#!/usr/bin/env python3
"""Installs the add-on into a Blender user folder that you name (nothing has a default, so the real
~/.config/blender is touched only if you pass it):

    # from a legacy add-on zip written by package.py
    python3 scripts/addon/install.py --zip out/addon/hair_shadow-0.1.0-linux-x64-addon.zip \
        --user-scripts /tmp/bu/scripts --user-config /tmp/bu/config --enable
    # from the source tree, with a built library copied into lib/ (or --link: a symlink to the
    # source, the library then comes from $HAIRSHADOW_LIBRARY at run time)
    python3 scripts/addon/install.py --library build/libhairshadow.so \
        --user-scripts /tmp/bu/scripts --user-config /tmp/bu/config --enable

The add-on lands in <user-scripts>/addons/hair_shadow. --enable then starts background Blender
with BLENDER_USER_SCRIPTS / BLENDER_USER_CONFIG set to these folders, enables it and saves the
preferences there, so that afterwards

    BLENDER_USER_SCRIPTS=/tmp/bu/scripts BLENDER_USER_CONFIG=/tmp/bu/config \
        blender -b scene.blend -E HAIR_SHADOW -o //out_#### -F OPEN_EXR_MULTILAYER -a

renders with it (without --factory-startup, which would ignore those preferences). Blender 4.2+
extension zips are installed by Blender itself:
`blender --command extension install-file -r user_default <extension zip>`.
"""
import argparse
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SOURCE = REPO / "addon" / "hair_shadow"
MODULE = "hair_shadow"

ENABLE_SCRIPT = f"""
import sys, addon_utils, bpy
errors = []
if addon_utils.enable("{MODULE}", default_set=True, handle_error=errors.append) is None:
    print("install.py: enabling failed:", *errors)
    sys.exit(1)
bpy.ops.wm.save_userpref()
print("install.py: enabled {MODULE} and saved preferences in", bpy.utils.user_resource('CONFIG'))
"""


def blender_env(user_scripts, user_config):
    env = dict(os.environ, BLENDER_USER_SCRIPTS=str(user_scripts), BLENDER_USER_CONFIG=str(user_config))
    # Debian's Blender finds its Python home through `python3` on PATH; keep the system one first.
    env["PATH"] = "/usr/bin:" + env.get("PATH", "")
    return env


def warn_if_real_config(path):
    real = Path.home() / ".config" / "blender"
    if path == real or real in path.parents:
        print(f"install.py: warning: {path} is inside your real Blender configuration ({real})")


def install_zip(zip_path, addons):
    with zipfile.ZipFile(zip_path) as z:
        names = z.namelist()
        if "blender_manifest.toml" in names:
            raise SystemExit("install.py: that is the 4.2+ extension zip; give the -addon.zip, or install it "
                             "with `blender --command extension install-file -r user_default ZIP`")
        if f"{MODULE}/__init__.py" not in names:
            raise SystemExit(f"install.py: {zip_path} has no {MODULE}/__init__.py")
        z.extractall(addons)


def install_source(library, addons, link):
    target = addons / MODULE
    if link:
        target.symlink_to(SOURCE, target_is_directory=True)
        print(f"install.py: linked {target} -> {SOURCE}; set HAIRSHADOW_LIBRARY when running Blender")
        return
    shutil.copytree(SOURCE, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "lib"))
    (target / "lib").mkdir()
    name = "hairshadow.dll" if sys.platform.startswith("win") else (
        "libhairshadow.dylib" if sys.platform == "darwin" else "libhairshadow.so")
    shutil.copyfile(Path(library).resolve(), target / "lib" / name)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    source = p.add_mutually_exclusive_group(required=True)
    source.add_argument("--zip", help="a legacy add-on zip from package.py")
    source.add_argument("--library", help="install from addon/ with this built library")
    p.add_argument("--link", action="store_true", help="with --library: symlink the source instead of copying")
    p.add_argument("--user-scripts", required=True, help="BLENDER_USER_SCRIPTS to install into")
    p.add_argument("--user-config", required=True, help="BLENDER_USER_CONFIG for --enable's preferences")
    p.add_argument("--enable", action="store_true", help="enable it and save the preferences there")
    p.add_argument("--blender", default=shutil.which("blender") or "blender")
    args = p.parse_args()

    user_scripts, user_config = Path(args.user_scripts).resolve(), Path(args.user_config).resolve()
    for path in (user_scripts, user_config):
        warn_if_real_config(path)
    addons = user_scripts / "addons"
    addons.mkdir(parents=True, exist_ok=True)
    user_config.mkdir(parents=True, exist_ok=True)
    target = addons / MODULE
    if target.is_symlink() or target.is_file():
        target.unlink()
    elif target.exists():
        shutil.rmtree(target)
    if args.zip:
        install_zip(args.zip, addons)
    else:
        install_source(args.library, addons, args.link)
    print(f"install.py: installed {target}")
    if args.enable:
        result = subprocess.run([args.blender, "-b", "--python-exit-code", "1", "--python-expr", ENABLE_SCRIPT],
                                env=blender_env(user_scripts, user_config), stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        print("\n".join(line for line in result.stdout.splitlines() if "install.py" in line or "Error" in line))
        if result.returncode != 0:
            print(result.stdout[-3000:])
            raise SystemExit(f"install.py: Blender could not enable {MODULE}")


if __name__ == "__main__":
    main()
