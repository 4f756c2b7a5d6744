# Scenes: Mitsuba XML loading, meshes, camera rays (test_scene) and BSDF evaluation (test_bsdf).
# test_bsdf compiles lib/scene/bsdf.c itself: it is pure math, and its internals are not exported.
wl_add_test(test_scene SOURCES scene/test_scene.c LABELS scene)
wl_add_test(test_bsdf SOURCES scene/test_bsdf.c ${PROJECT_SOURCE_DIR}/lib/scene/bsdf.c LABELS bsdf)
target_include_directories(test_bsdf PRIVATE ${PROJECT_SOURCE_DIR}/lib ${PROJECT_SOURCE_DIR}/kernels)
