/* placeholder: being written */
#include "wl_internal.h"
void wl_haar_release_scratch(wl_context ctx) { (void)ctx; }
