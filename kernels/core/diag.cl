/* Diagnostics: the STREAM triad that measures the device's memory bandwidth. */

__kernel void wl_triad(__global float4 *a, __global const float4 *b, __global const float4 *c,
                       const float s, const uint n4)
{
    uint i = get_global_id(0);
    if (i < n4) a[i] = b[i] + s * c[i];
}
