// Wavefront OBJ meshes (occluders and shadow receivers). Only the polygonal subset is read:
//
//   v x y z [w | r g b]   position (extra numbers are checked but ignored)
//   vn x y z              normal (normalised on load)
//   f a b c ...           polygon, fan-triangulated; corners as i, i/t, i//n or i/t/n, 1-based, or
//                         negative = relative to the vertices defined so far
//   # ...                 comment; blank lines and CRLF line ends are fine
//
// vt, o, g, s, usemtl, mtllib, l and p (and a few other attribute-only statements) are ignored;
// any other statement, free-form geometry included, is an error so that missing geometry is
// never silent. Indices must refer to vertices defined earlier in the file.
//
// Normals: OBJ normals belong to face corners, Mesh normals to vertices. When the faces carry
// normals the output has one vertex per distinct (position, normal) pair, in order of first use.
// When no face carries normals, `normals` is empty and positions are the file's `v` list, in
// file order. A file that mixes both kinds of face is refused.
//
// Errors (all hs::Error):
//   Status::Io           missing or unreadable file (path and strerror); malformed content,
//                        reported as "NAME:LINE: what" (a bad or out-of-range index, index 0, a
//                        malformed or non-finite number, a zero-length normal, a face with fewer
//                        than 3 corners, an unknown statement); a file with no faces
//                        ("NAME: no triangles ...")
//   Status::OutOfMemory  more than kMaxObjVertices positions, normals or output vertices, or more
//                        than kMaxObjTriangles triangles, or an allocation failure
#pragma once

#include <cstddef>
#include <string>

#include "core/scene.h"
#include "io/hair_files.h"  // UpAxis

namespace hs::io {

constexpr size_t kMaxObjVertices = size_t(64) << 20;
constexpr size_t kMaxObjTriangles = size_t(128) << 20;

// Y-up files are turned to Z-up as (x, y, z) -> (x, -z, y), positions and normals alike (the same
// rotation as the hair loaders). Mesh::name is the file's stem; colour keeps Mesh's default.
Mesh load_obj(const std::string& path, UpAxis up);

// The same from memory; `name` prefixes every message and becomes Mesh::name.
Mesh parse_obj(const std::string& text, const std::string& name, UpAxis up);

}  // namespace hs::io
