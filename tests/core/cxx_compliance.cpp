// Proves the public header is usable from C++ (extern "C", no C-only constructs).
#include "wavelight.h"

int main() { return wl_version_number() == WL_VERSION_NUMBER ? 0 : 1; }
