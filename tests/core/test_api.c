/* The C API contract: versions, result names, context creation and its errors, device
 * buffers and their bounds, and that failures leave a message instead of crashing. */
#include <string.h>

#include "wl_test.h"

static void test_version(void)
{
    CHECK(wl_version_number() == WL_VERSION_NUMBER);
    char expect[32];
    snprintf(expect, sizeof expect, "%d.%d.%d", WL_VERSION_MAJOR, WL_VERSION_MINOR, WL_VERSION_PATCH);
    CHECK(strcmp(wl_version_string(), expect) == 0);
}

static void test_result_names(void)
{
    CHECK(strcmp(wl_result_name(WL_OK), "WL_OK") == 0);
    CHECK(strcmp(wl_result_name(WL_ERROR_IO), "WL_ERROR_IO") == 0);
    CHECK(strcmp(wl_result_name(12345), "WL_ERROR_UNKNOWN") == 0);
    for (wl_result r = 0; r <= WL_ERROR_UNSUPPORTED; r++) CHECK(strcmp(wl_result_name(r), "WL_ERROR_UNKNOWN") != 0);
}

static void test_bad_selector(void)
{
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = "no-such-device-xyz";
    wl_context ctx = (wl_context)1;
    CHECK_ERR(NULL, wl_context_create(&opts, &ctx), WL_ERROR_NO_DEVICE);
    CHECK(ctx == NULL);
    CHECK(wl_last_error(NULL) == WL_ERROR_NO_DEVICE);
    CHECK(strstr(wl_last_error_message(NULL), "no-such-device-xyz") != NULL);
    CHECK(strstr(wl_last_error_message(NULL), "0:") != NULL); /* lists the devices */
    opts.device = "999";
    CHECK_ERR(NULL, wl_context_create(&opts, &ctx), WL_ERROR_NO_DEVICE);
    CHECK_ERR(NULL, wl_context_create(NULL, NULL), WL_ERROR_INVALID_ARGUMENT);
    wl_clear_error(NULL);
    CHECK(wl_last_error(NULL) == WL_OK && wl_last_error_message(NULL)[0] == 0);
}

static void test_selector_by_index_and_name(void)
{
    wl_device_desc devs[8];
    size_t count = 0;
    CHECK_OK(NULL, wl_enumerate_devices(devs, 8, &count));
    CHECK(count >= 1);
    wl_context_options opts = WL_CONTEXT_OPTIONS_DEFAULT;
    opts.device = "0";
    wl_context ctx = NULL;
    CHECK_OK(NULL, wl_context_create(&opts, &ctx));
    wl_device_desc d;
    CHECK_OK(ctx, wl_context_device(ctx, &d));
    CHECK(strcmp(d.name, devs[0].name) == 0);
    wl_context_release(ctx);
    /* A case-changed piece of the name selects the same device. */
    char piece[8] = {0};
    for (int i = 0; i < 4 && devs[0].name[i]; i++)
        piece[i] = (char)((devs[0].name[i] >= 'a' && devs[0].name[i] <= 'z') ? devs[0].name[i] - 32 : devs[0].name[i]);
    opts.device = piece;
    CHECK_OK(NULL, wl_context_create(&opts, &ctx));
    wl_context_release(ctx);
}

static void test_buffers(void)
{
    wl_context ctx = wl_test_context();
    wl_buffer b = NULL;
    CHECK_OK(ctx, wl_buffer_create(ctx, 1024, &b));
    CHECK(wl_buffer_size(b) == 1024);
    float src[256], dst[256];
    for (int i = 0; i < 256; i++) src[i] = (float)i * 0.5f;
    CHECK_OK(ctx, wl_buffer_write(b, 0, sizeof src, src));
    CHECK_OK(ctx, wl_buffer_read(b, 0, sizeof dst, dst));
    CHECK(memcmp(src, dst, sizeof src) == 0);
    CHECK_ERR(ctx, wl_buffer_read(b, 1000, 100, dst), WL_ERROR_INVALID_ARGUMENT);
    CHECK(strstr(wl_last_error_message(ctx), "outside") != NULL);
    CHECK_ERR(ctx, wl_buffer_write(b, 0, 8, NULL), WL_ERROR_INVALID_ARGUMENT);
    /* The buffer keeps the context alive after the caller releases it. */
    wl_context_release(ctx);
    CHECK_OK(NULL, wl_buffer_read(b, 0, 16, dst));
    wl_buffer_release(b);
    wl_buffer_release(NULL);
    wl_context_release(NULL);
}

static void test_huge_buffer_fails_cleanly(void)
{
    wl_context ctx = wl_test_context();
    wl_buffer b = (wl_buffer)1;
    CHECK_ERR(ctx, wl_buffer_create(ctx, (size_t)1 << 62, &b), WL_ERROR_OUT_OF_MEMORY);
    CHECK(b == NULL);
    wl_context_release(ctx);
}

static void test_bandwidth(void)
{
    wl_context ctx = wl_test_context();
    double gbps = 0;
    CHECK_OK(ctx, wl_measure_bandwidth(ctx, 1 << 20, 3, &gbps));
    CHECK(gbps > 0.01 && gbps < 1e5);
    CHECK_ERR(ctx, wl_measure_bandwidth(ctx, 1 << 20, 0, &gbps), WL_ERROR_INVALID_ARGUMENT);
    wl_context_release(ctx);
}

int main(void)
{
    test_version();
    test_result_names();
    test_bad_selector();
    test_selector_by_index_and_name();
    test_buffers();
    test_huge_buffer_fails_cleanly();
    test_bandwidth();
    return wl_test_finish("test_api");
}
