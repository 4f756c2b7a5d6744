/* Prepended to every program: shared definitions. OpenCL C 1.2, no extensions. */
#define WL_FACES 6
