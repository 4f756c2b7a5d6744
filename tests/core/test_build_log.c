/* A kernel that fails to build reports WL_ERROR_KERNEL_BUILD with a message that names the
 * program and the device and carries the device's build log. Links the library's objects to
 * reach the internal builder. */
#include <string.h>

#include "core/wl_internal.h"
#include "wl_test.h"

int main(void)
{
    wl_context ctx = wl_test_context();
    static const char bad[] = "__kernel void broken(__global float *x) { x[0] = undeclared_name; }\n";
    cl_program prog = NULL;
    CHECK_ERR(ctx, wl_build_program(ctx, "broken", bad, strlen(bad), &prog), WL_ERROR_KERNEL_BUILD);
    CHECK(prog == NULL);
    const char *msg = wl_last_error_message(ctx);
    CHECK(strstr(msg, "kernels/broken.cl") != NULL);
    CHECK(strstr(msg, ctx->desc.name) != NULL);
    CHECK(strstr(msg, "undeclared_name") != NULL); /* from the compiler's log, not ours */

    static const char good[] = "__kernel void fine(__global float *x) { x[0] = WL_FACES; }\n";
    CHECK_OK(ctx, wl_build_program(ctx, "fine", good, strlen(good), &prog));
    CHECK(prog != NULL);
    clReleaseProgram(prog);
    wl_context_release(ctx);
    return wl_test_finish("test_build_log");
}
