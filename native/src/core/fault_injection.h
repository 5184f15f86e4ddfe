// Test-only fault points, one at every pass of a build or a render on both backends (the CPU's
// tile stages, the device's dispatches): arm(pass) makes the next point of that name throw as a
// failed allocation would (Status::OutOfMemory), once. Disarmed, the default, a point costs one
// relaxed atomic load. The fault tests (tests/native/test_faults.cpp) arm every pass of every
// method in turn and check that the call fails cleanly and the context stays usable.
#pragma once

#include <string>

namespace hs::fault {

void arm(const std::string& pass);
void disarm();
// Whether the armed point has thrown since arm().
bool fired();
// The point of `pass`: throws hs::Error(OutOfMemory) when that pass is armed.
void point(const std::string& pass);

}  // namespace hs::fault
