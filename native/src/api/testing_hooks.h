// Hooks for the project's own tests, exported from the shared library beside the C API but not part
// of it (hairshadow.h does not declare them). A test binary that links the static layers as well has
// its own copy of core/fault_injection.h's state; these reach the library's.
#pragma once

#include "hairshadow.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Makes the next fault point of `pass` (a pass name of BuildStats) fail once, as a failed
 * allocation there would; nullptr disarms. */
HS_API void hsTestingArmFault(const char* pass);
/* 1 when the armed point has failed since hsTestingArmFault, else 0. */
HS_API int hsTestingFaultFired(void);

#ifdef __cplusplus
}
#endif
