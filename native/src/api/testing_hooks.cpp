#include "api/testing_hooks.h"

#include "core/fault_injection.h"

// Nothing may throw across the C boundary: a failed arm leaves the hook disarmed.
extern "C" HS_API void hsTestingArmFault(const char* pass) {
  try {
    if (pass) hs::fault::arm(pass);
    else hs::fault::disarm();
  } catch (...) {
    hs::fault::disarm();
  }
}

extern "C" HS_API int hsTestingFaultFired(void) { return hs::fault::fired() ? 1 : 0; }
