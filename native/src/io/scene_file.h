// JSON scene files: hair, meshes, lights, camera, render and shadow settings in one document.
// docs/SCENE_FORMAT.md is the user-facing version of this comment; keep the two in step.
//
//   {
//     "hair": [ { "file": "hair.tfx", "up": "y", "name": "...", "transform": <transform>,
//                 "radius": 1e-4, "opacity": 1.0,
//                 "material": { "color": [r,g,b] } | { "melanin": 0.8, "melanin_redness": 1.0,
//                                                      "tint": [1,1,1] },
//                             (+ optional "roughness", "radial_roughness", "opacity", "radius_scale") } ],
//     "meshes": [ { "file": "head.obj", "up": "y", "transform": <transform>, "color": [r,g,b],
//                   "name": "..." } ],
//     "lights": [ { "type": "sun"|"point"|"spot"|"area", "name": "...",
//                   "direction": [x,y,z] | "look_at": [x,y,z], "position": [x,y,z],
//                   "color": [r,g,b], "power": W (sun: W/m^2), "spot_size_deg": 45, "spot_blend": 0.15,
//                   "angle_deg": 0 (sun), "size": 0 (point/spot/area), "shadow_resolution": 0 } ],
//     "camera": { "type": "perspective"|"orthographic",
//                 "position": [..], "look_at": [..], "up": [0,0,1]  |  "transform": <transform>,
//                 "lens_mm": 50, "sensor_width_mm": 36, "sensor_height_mm": 24,
//                 "sensor_fit": "auto"|"horizontal"|"vertical", "ortho_scale": 7.3142,
//                 "shift": [0,0], "clip_start": 0.1, "clip_end": 100 },
//     "render": { "width": 1280, "height": 720, "method": "dc", "ambient": 0.05, "background": [r,g,b],
//                 "oit": "clustered"|"sorted", "oit_clusters": 4, "camera_filter": 0.5 },
//                 (numeric ranges: hs::render_params(), README "Parameters")
//     "settings": { "shadow_resolution": 1024, ... any hs::settings_params() entry }
//   }
//
// Every section and key is optional unless stated; absent values keep the defaults in
// core/scene.h and core/settings.h. Required: hair[].file, meshes[].file, lights[].type,
// lights[].power, lights[].position for point/spot/area, and in "camera" either "transform" or
// "position" with "look_at". An empty object is a valid scene (rendering refuses it later).
//
// <transform> is either
//   - 16 numbers, COLUMN-MAJOR: element k is row k % 4, column k / 4, so elements 12, 13, 14 are
//     the translation and 3, 7, 11, 15 the bottom row, which must be 0, 0, 0, 1. This is the order
//     of glm::value_ptr(mat4) and of Blender's matrix_world transposed and flattened:
//     [v for col in obj.matrix_world.col for v in col]; or
//   - {"translate": [x,y,z], "rotate_deg": [x,y,z], "scale": s | [sx,sy,sz]}: scale, then rotate
//     (XYZ Euler, Blender's default: about X first, then Y, then Z, world axes, i.e.
//     R = Rz * Ry * Rx), then translate: M = T * R * S.
// Transforms must be finite and non-singular. Hair and mesh transforms apply after the up-axis
// conversion (the file's "up" is turned to +Z first), with the convention of the C API
// (core/ingest.h): "radius" and the file's radii are in the hair object's space, scaled by
// cbrt(|det|) of the 3x3 part (the object's uniform scale); mesh normals use the inverse
// transpose, and a mirroring transform (det < 0) also reverses triangle winding so that winding
// and normals keep agreeing.
//
// Lights (Blender's conventions): "direction" is the way light travels (sun, spot axis, area
// normal); "look_at" with "position" gives it instead. Neither = straight down, (0, 0, -1).
// spot_size_deg is the full cone angle, (0, 180]; angle_deg is the sun's angular diameter,
// [0, 180]; size is the soft radius of a point or spot, or the side of an area light. Fields that
// do not apply to the light's type (a sun's position, a point's direction, spot_size_deg on a
// sun, ...) are errors. Default name: "lights[i]". Hair and mesh default names: the file's stem.
//
// Camera: Blender's model, camera_to_world looks down local -Z with +Y up. From look_at, -Z
// points at the target and +Y is the direction closest to "up" (which must not be parallel to
// the view direction).
//
// Hair material: "color" selects HairMaterial::Mode::Color, "melanin" Mode::Melanin (not both;
// melanin_redness and tint need melanin). Its opacity and radius_scale stay in HairMaterial; they
// are not baked into the strands (the renderer applies them).
//
// Hair loading: "radius" and "opacity" are HairLoadOptions' defaults, used where the file has no
// thickness or transparency of its own (.tfx: radius = "radius" x the strand's thickness).
//
// Paths inside the file are relative to the folder of the scene file (parse_scene_json: to
// base_dir). Keys starting with "_" are comments and are skipped anywhere; any other unknown key,
// and any key given twice in one object, is an error, so a typo never passes silently.
//
// Errors (all hs::Error), each message "NAME: JSON.PATH: what", e.g.
//   scene.json: lights[1].power: expected a number >= 0, got "bright"
//   Status::Io               file missing or unreadable; malformed JSON (with nlohmann's byte
//                            position); a hair or mesh loader's Io error, prefixed with the path of
//                            its "file" key (e.g. "hair[0].file: cannot open '...': ...")
//   Status::InvalidArgument  a wrong type, a value out of range, an unknown key or enum name; bad
//                            settings (hs::set_param's message prefixed with "settings.NAME: ")
//   Status::OutOfMemory      from the hair and mesh loaders' size guards
#pragma once

#include <string>

#include "core/scene.h"
#include "core/settings.h"

namespace hs::io {

struct SceneFile {
  Scene scene;
  RenderSettings render;
  Settings settings;
  std::string path;  // load_scene_file: the path as given; parse_scene_json: `name`
};

// Reads and parses `path`; relative paths inside resolve against the file's folder.
SceneFile load_scene_file(const std::string& path);

// Parses a scene from memory. Relative paths inside resolve against `base_dir` (empty = the
// working directory); `name` prefixes every message.
SceneFile parse_scene_json(const std::string& text, const std::string& base_dir, const std::string& name);

}  // namespace hs::io
