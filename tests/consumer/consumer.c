/* A program outside the project that links an installed wavelight: proves the installed
 * header, library, CMake package and pkg-config file work. Prints the version and a device. */
#include <stdio.h>
#include <string.h>

#include <wavelight.h>

int main(void)
{
    if (wl_version_number() != WL_VERSION_NUMBER) {
        fprintf(stderr, "header %d and library %u disagree\n", WL_VERSION_NUMBER, wl_version_number());
        return 1;
    }
    wl_context ctx = NULL;
    if (wl_context_create(NULL, &ctx) != WL_OK) {
        fprintf(stderr, "consumer: %s\n", wl_last_error_message(NULL));
        return 1;
    }
    wl_device_desc d;
    wl_context_device(ctx, &d);
    printf("consumer: wavelight %s on %s\n", wl_version_string(), d.name);
    wl_context_release(ctx);
    return 0;
}
