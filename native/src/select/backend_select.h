// The backend a context, the CLI or a test computes with, chosen by name:
//   "cpu"     the CPU reference
//   "vulkan"  Vulkan on any device, lavapipe included; throws hs::Error(Unsupported) when the
//             backend is not built in, or when there is no loader, driver or usable device
//   "auto"    a discrete or integrated GPU through Vulkan, else the CPU (a notice says why)
// A device backend is wrapped with the CPU as its fallback: a device lost during a build or a
// camera view moves the backend to the CPU for good, and the work that lost it is redone there;
// a camera view the device cannot run (Unsupported: too few storage-buffer bindings, a driver loop
// limit the frame would exceed) runs on the CPU for that frame (CameraImages::camera_backend).
// Each of these is said through the notice sink.
#pragma once

#include <memory>
#include <string>

#include "backend/backend.h"

namespace hs {

// Throws InvalidArgument for an unknown name, Unsupported as described above. An empty `notices`
// means stderr_notices().
std::unique_ptr<Backend> create_backend(const std::string& name, NoticeSink notices = {});

// Notices on stderr as "hairshadow: MESSAGE", each distinct message once per process (contexts
// are created often: every Blender render makes one).
NoticeSink stderr_notices();

}  // namespace hs
