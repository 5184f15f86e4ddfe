#!/usr/bin/env python3
"""Packages the Blender add-on with its native library, as both artefacts Blender installs:

    python3 scripts/addon/package.py --library build/libhairshadow.so --output out/addon

writes
    hair_shadow-<version>-<platform>-addon.zip      legacy add-on (3.6 .. 4.1, and "Install legacy
                                                    add-on" in 4.2+): hair_shadow/ with bl_info
    hair_shadow-<version>-<platform>-extension.zip  4.2+ extension: blender_manifest.toml at the
                                                    root, `platforms` set to this platform

Both hold the library as hair_shadow/lib/<libhairshadow.so|.dylib|hairshadow.dll> (the real file,
not the build tree's symlink chain). The library is loaded and checked first (version, exported
symbols, and with NumPy present the full struct-size check of native.py). Needs only the Python
standard library (3.11+ for tomllib; older Pythons skip the manifest parse check).
"""
import argparse
import ast
import ctypes
import io
import platform
import re
import shutil
import sys
import tempfile
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
SOURCE = REPO / "addon" / "hair_shadow"
MODULE = "hair_shadow"
EXCLUDE_DIRS = {"__pycache__", "lib"}
EXCLUDE_SUFFIXES = {".pyc", ".pyo", ".blend1"}
ZIP_DATE = (2024, 1, 1, 0, 0, 0)  # fixed timestamps: the same inputs give the same zips


def platform_tag():
    """Blender's extension platform names: linux-x64, linux-arm64, windows-x64, macos-arm64, macos-x64."""
    machine = platform.machine().lower()
    arch = {"x86_64": "x64", "amd64": "x64", "aarch64": "arm64", "arm64": "arm64"}.get(machine, machine)
    system = {"linux": "linux", "darwin": "macos", "win32": "windows"}.get(sys.platform, sys.platform)
    return f"{system}-{arch}"


def library_name(tag):
    return {"windows": "hairshadow.dll", "macos": "libhairshadow.dylib"}.get(tag.split("-")[0], "libhairshadow.so")


def addon_version():
    """bl_info["version"] from __init__.py, read without importing it (no bpy here)."""
    tree = ast.parse((SOURCE / "__init__.py").read_text())
    for node in tree.body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "bl_info" for t in node.targets):
            return ".".join(str(v) for v in ast.literal_eval(node.value)["version"])
    raise SystemExit("package.py: no bl_info in addon/hair_shadow/__init__.py")


def check_library(path):
    """Loads the library: every C API symbol, the version, and native.py's struct checks if NumPy is here."""
    dll = ctypes.CDLL(str(path))
    dll.hsGetVersionString.restype = ctypes.c_char_p
    version = dll.hsGetVersionString().decode()
    try:
        sys.path.insert(0, str(SOURCE.parent))
        from hair_shadow import native  # needs NumPy
    except ImportError as e:
        print(f"package.py: note: full binding check skipped ({e})")
        return version
    native.Library(str(path))  # raises NativeLibraryError on any mismatch
    return version


def stage(library, tag, root):
    """A copy of the add-on with the library in lib/ and the manifest's platforms set."""
    target = root / MODULE
    shutil.copytree(SOURCE, target, ignore=lambda d, names: [n for n in names if n in EXCLUDE_DIRS
                                                             or Path(n).suffix in EXCLUDE_SUFFIXES])
    (target / "lib").mkdir()
    shutil.copyfile(library, target / "lib" / library_name(tag))
    manifest = target / "blender_manifest.toml"
    text, count = re.subn(r'^platforms = \[.*\]$', f'platforms = ["{tag}"]', manifest.read_text(), flags=re.M)
    if count != 1:
        raise SystemExit("package.py: blender_manifest.toml has no single `platforms = [...]` line")
    manifest.write_text(text)
    return target


def write_zip(path, folder, prefix):
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        for file in sorted(p for p in folder.rglob("*") if p.is_file()):
            name = (Path(prefix) / file.relative_to(folder)).as_posix() if prefix else file.relative_to(folder).as_posix()
            info = zipfile.ZipInfo(name, ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if file.suffix in {".so", ".dylib", ".dll"} else 0o644) << 16
            z.writestr(info, file.read_bytes())


def require(condition, message):
    if not condition:
        raise SystemExit(f"package.py: {message}")


def validate(legacy, extension, version, tag):
    """What Blender will look for in each zip."""
    lib = library_name(tag)
    with zipfile.ZipFile(legacy) as z:
        names = set(z.namelist())
        require(f"{MODULE}/__init__.py" in names and f"{MODULE}/lib/{lib}" in names, "legacy zip layout")
        require("bl_info" in z.read(f"{MODULE}/__init__.py").decode(), "legacy zip: no bl_info")
    with zipfile.ZipFile(extension) as z:
        names = set(z.namelist())
        require("blender_manifest.toml" in names and "__init__.py" in names and f"lib/{lib}" in names,
                "extension zip layout")
        try:
            import tomllib
        except ImportError:
            return
        manifest = tomllib.load(io.BytesIO(z.read("blender_manifest.toml")))
        for key in ("schema_version", "id", "version", "name", "tagline", "maintainer", "type",
                    "blender_version_min", "license"):
            require(key in manifest, f"manifest lacks {key}")
        require(manifest["id"] == MODULE and manifest["type"] == "add-on", "manifest id/type")
        require(manifest["version"] == version, f"manifest version {manifest['version']} != bl_info {version}")
        require(manifest["platforms"] == [tag], "manifest platforms")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--library", required=True, help="the built libhairshadow (.so/.dylib/.dll)")
    p.add_argument("--output", required=True, help="folder for the two zips (created)")
    p.add_argument("--platform", default=platform_tag(), help="extension platform tag (default: this one)")
    args = p.parse_args()
    library = Path(args.library).resolve()  # the real file behind libhairshadow.so -> .so.0 -> .so.0.1.0
    if not library.is_file():
        raise SystemExit(f"package.py: {args.library} does not exist (build the `hairshadow` target first)")
    lib_version = check_library(library)
    version = addon_version()
    output = Path(args.output)
    output.mkdir(parents=True, exist_ok=True)
    legacy = output / f"{MODULE}-{version}-{args.platform}-addon.zip"
    extension = output / f"{MODULE}-{version}-{args.platform}-extension.zip"
    with tempfile.TemporaryDirectory(prefix="hairshadow-package-") as tmp:
        staged = stage(library, args.platform, Path(tmp))
        write_zip(legacy, staged, MODULE)
        write_zip(extension, staged, "")
    validate(legacy, extension, version, args.platform)
    print(f"package.py: add-on {version}, library {lib_version} ({library.name})")
    for path in (legacy, extension):
        print(f"  {path}  ({path.stat().st_size // 1024} KiB)")


if __name__ == "__main__":
    main()
