/* Proves the public header compiles alone as strict C11 (built with -std=c11 -pedantic -Werror). */
#include "wavelight.h"

int wl_c_compliance_dummy(void);
int wl_c_compliance_dummy(void) { return WL_OK; }
