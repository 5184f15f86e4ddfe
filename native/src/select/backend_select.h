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

// `device` wrapped with the CPU behind it, as create_backend wraps its device backends:
// `cpu_for_unsupported` (what "auto" does) builds the methods the device does not support on the
// CPU (with a notice); without it (what "vulkan" does) the device's Unsupported error stands.
// A null `device` is the CPU alone. Exposed for the tests, which wrap a lavapipe device.
std::unique_ptr<Backend> with_cpu_fallback(std::unique_ptr<Backend> device, NoticeSink notices,
                                           bool cpu_for_unsupported);

// Notices on stderr as "hairshadow: MESSAGE", each distinct message once per process (contexts
// are created often: every Blender render makes one).
NoticeSink stderr_notices();

}  // namespace hs
