/* The triple product B = sum_ijk C_ijk L_i V_j R_k (lib/triple_product/product.c and
 * kernels/triple_product/triple.cl): the linear walk against the dense sum over every non-zero
 * tripling coefficient and against the texel integral sum_t L V R of the inverse transforms; the
 * measure (dw folded into the BRDF factor); the walk's operation count for doubling term counts;
 * and the float kernel against the double walk on PoCL, with its error bound. */
#include <float.h>

#include "triple_test.h"

static wl_context ctx;

/* sum over the list of non-zero C of every distinct order of its triple. */
static double dense_triple_sum(unsigned n, const double *l, const double *v, const double *r)
{
    size_t total = wl_tripling_enumerate(n, NULL, 0);
    wl_triple_entry *e = malloc(total * sizeof *e);
    wl_tripling_enumerate(n, e, total);
    double b = 0.0;
    for (size_t a = 0; a < total; a++) {
        uint32_t i = e[a].i, j = e[a].j, k = e[a].k;
        double s;
        if (i == j && j == k) s = l[i] * v[i] * r[i];
        else if (i == j) s = l[i] * v[i] * r[k] + l[i] * v[k] * r[i] + l[k] * v[i] * r[i];
        else if (j == k) s = l[j] * v[j] * r[i] + l[j] * v[i] * r[j] + l[i] * v[j] * r[j];
        else
            s = l[i] * (v[j] * r[k] + v[k] * r[j]) + l[j] * (v[i] * r[k] + v[k] * r[i]) +
                l[k] * (v[i] * r[j] + v[j] * r[i]);
        b += e[a].c * s;
    }
    free(e);
    return b;
}

/* sum over texels of the three inverse transforms' product. */
static double texel_integral(unsigned n, const double *l, const double *v, const double *r)
{
    size_t len = (size_t)6 * n * n;
    double *x[3];
    const double *src[3] = {l, v, r};
    for (int f = 0; f < 3; f++) {
        x[f] = malloc(len * sizeof *x[f]);
        memcpy(x[f], src[f], len * sizeof *x[f]);
        tt_inverse(n, x[f]);
    }
    double b = 0.0;
    for (size_t t = 0; t < len; t++) b += x[0][t] * x[1][t] * x[2][t];
    for (int f = 0; f < 3; f++) free(x[f]);
    return b;
}

static void check_against_dense(unsigned long long *rng)
{
    double worst = 0.0;
    for (unsigned n = 4; n <= 16; n *= 2) {
        size_t len = (size_t)6 * n * n;
        const size_t sizes[] = {1, 5, len / 10, len / 3, len};
        for (unsigned trial = 0; trial < 5 * 4; trial++) {
            tt_sparse s[3];
            for (int f = 0; f < 3; f++)
                tt_sparse_random(n, sizes[(trial + 2 * f) % 5], 0, rng, &s[f]);
            wl_triple_sparse w[3] = {tt_view(&s[0]), tt_view(&s[1]), tt_view(&s[2])};
            wl_triple_stats st;
            double b = wl_triple_product_ref(n, &w[0], &w[1], &w[2], &st);
            double d = dense_triple_sum(n, s[0].dense, s[1].dense, s[2].dense);
            double p = texel_integral(n, s[0].dense, s[1].dense, s[2].dense);
            double scale = st.abs_sum > 0 ? st.abs_sum : 1.0;
            double e = fmax(fabs(b - d), fabs(b - p)) / scale;
            if (e > worst) worst = e;
            if (!(e <= 1e-12))
                fprintf(stderr, "n = %u terms %zu %zu %zu: walk %.17g dense %.17g texels %.17g\n",
                        n, s[0].count, s[1].count, s[2].count, b, d, p);
            CHECK(e <= 1e-12);
            CHECK(st.terms == s[0].count + s[1].count + s[2].count);
            for (int f = 0; f < 3; f++) tt_sparse_free(&s[f]);
        }
    }
    printf("walk against dense C sum and texel integral, n = 4, 8, 16: worst %.3g of sum |terms|\n",
           worst);
}

/* The visibility weights W = Haar(L R) of wl_triple_weights_ref against the test's own transform
 * of the texel product, and B = V . W against the walk, at n = 4, 8, 16. */
static void check_weights(unsigned long long *rng)
{
    double worst_w = 0.0, worst_b = 0.0;
    for (unsigned n = 4; n <= 16; n *= 2) {
        size_t len = (size_t)6 * n * n;
        const size_t sizes[] = {1, 5, len / 10, len / 3, len};
        double *w = malloc(len * sizeof *w), *x = malloc(len * sizeof *x),
               *y = malloc(len * sizeof *y);
        for (unsigned trial = 0; trial < 10; trial++) {
            tt_sparse s[3];
            for (int f = 0; f < 3; f++) tt_sparse_random(n, sizes[(trial + 2 * f) % 5], 0, rng, &s[f]);
            wl_triple_sparse wl = tt_view(&s[0]), wv = tt_view(&s[1]), wr = tt_view(&s[2]);
            wl_triple_weights_ref(n, &wl, &wr, w, NULL);
            memcpy(x, s[0].dense, len * sizeof *x);
            memcpy(y, s[2].dense, len * sizeof *y);
            tt_inverse(n, x);
            tt_inverse(n, y);
            double scale = 0.0;
            for (size_t t = 0; t < len; t++) {
                x[t] *= y[t];
                scale = fmax(scale, fabs(x[t]));
            }
            tt_forward(n, x);
            double e = 0.0;
            for (size_t t = 0; t < len; t++) e = fmax(e, fabs(w[t] - x[t]));
            e /= scale > 0 ? scale : 1.0;
            worst_w = fmax(worst_w, e);
            CHECK(e <= 1e-12);
            wl_triple_stats st;
            double b = wl_triple_product_ref(n, &wl, &wv, &wr, &st), bw = 0.0;
            for (size_t a = 0; a < len; a++) bw += s[1].dense[a] * w[a];
            double eb = fabs(b - bw) / (st.abs_sum > 0 ? st.abs_sum : 1.0);
            worst_b = fmax(worst_b, eb);
            CHECK(eb <= 1e-12);
            for (int f = 0; f < 3; f++) tt_sparse_free(&s[f]);
        }
        free(w);
        free(x);
        free(y);
    }
    printf("weights W = Haar(L R): worst %.3g of max |L R|; V . W against the walk: %.3g of sum "
           "|terms|\n", worst_w, worst_b);
}

/* dw is folded into the BRDF factor: rho~_t = f Omega_t. Unit radiance, full visibility and
 * f = 1 integrate to 4 pi; the upper hemisphere's visibility (the +Y face and the top halves of
 * the side faces) to 2 pi; a white diffuse receiver facing +Y (f cos / pi) to ~1. */
static void check_measure(void)
{
    const unsigned n = 16;
    size_t len = (size_t)6 * n * n;
    double *l = malloc(len * sizeof *l), *v = malloc(len * sizeof *v), *r = malloc(len * sizeof *r),
           *hemi = malloc(len * sizeof *hemi), *cosr = malloc(len * sizeof *cosr);
    size_t t = 0;
    for (unsigned f = 0; f < 6; f++)
        for (unsigned j = 0; j < n; j++)
            for (unsigned i = 0; i < n; i++, t++) {
                double d[3];
                wl_cube_texel_dir(n, f, i, j, 0.5, 0.5, d);
                double len3 = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
                l[t] = 1.0;
                v[t] = 1.0;
                r[t] = 1.0;
                hemi[t] = d[1] > 0 ? 1.0 : 0.0;
                cosr[t] = d[1] > 0 ? d[1] / len3 / 3.14159265358979323846 : 0.0;
            }
    wl_triple_fold_solid_angle(n, r);
    wl_triple_fold_solid_angle(n, cosr);
    double exact_cos = 0.0;
    for (t = 0; t < len; t++) exact_cos += cosr[t] * v[t];
    tt_forward(n, l);
    tt_forward(n, v);
    tt_forward(n, r);
    tt_forward(n, hemi);
    tt_forward(n, cosr);
    tt_sparse sl, sv, sr, sh, sc;
    tt_sparse_from_dense(n, l, &sl);
    tt_sparse_from_dense(n, v, &sv);
    tt_sparse_from_dense(n, r, &sr);
    tt_sparse_from_dense(n, hemi, &sh);
    tt_sparse_from_dense(n, cosr, &sc);
    wl_triple_sparse wl = tt_view(&sl), wv = tt_view(&sv), wr = tt_view(&sr), wh = tt_view(&sh),
                     wc = tt_view(&sc);
    const double pi = 3.14159265358979323846;
    double full = wl_triple_product_ref(n, &wl, &wv, &wr, NULL);
    double half = wl_triple_product_ref(n, &wl, &wh, &wr, NULL);
    double diffuse = wl_triple_product_ref(n, &wl, &wv, &wc, NULL);
    printf("measure: 4 pi %+.3g, 2 pi %+.3g (relative); diffuse white %.6f (texel sum %.6f)\n",
           full / (4 * pi) - 1, half / (2 * pi) - 1, diffuse, exact_cos);
    CHECK(fabs(full / (4 * pi) - 1) <= 1e-12);
    CHECK(fabs(half / (2 * pi) - 1) <= 1e-12);
    CHECK(fabs(diffuse - exact_cos) <= 1e-12 * exact_cos);
    CHECK(fabs(diffuse - 1.0) <= 5e-3); /* the midpoint rule's cosine at n = 16 */
    tt_sparse_free(&sl);
    tt_sparse_free(&sv);
    tt_sparse_free(&sr);
    tt_sparse_free(&sh);
    tt_sparse_free(&sc);
}

/* The walk's work (nodes + terms + stack pops) for K = 256 .. 16384 terms of each function at
 * n = 512 (random positions, so few terms share a square): doubling K doubles it, and it never
 * exceeds 3 per term. (At small n the terms crowd the same squares and the work grows slower
 * than K; it cannot grow faster: at most 3 operations per term.) */
static void check_operation_count(unsigned long long *rng)
{
    const unsigned n = 512;
    double prev = 0.0;
    printf("terms per function, walk operations (nodes + terms + pops), ratio to the previous\n");
    for (size_t k = 256; k <= 16384; k *= 2) {
        tt_sparse s[3];
        double ops = 0.0;
        for (unsigned rep = 0; rep < 4; rep++) {
            for (int f = 0; f < 3; f++) tt_sparse_random(n, k, 0, rng, &s[f]);
            wl_triple_sparse w[3] = {tt_view(&s[0]), tt_view(&s[1]), tt_view(&s[2])};
            wl_triple_stats st;
            wl_triple_product_ref(n, &w[0], &w[1], &w[2], &st);
            double o = (double)(st.nodes + st.terms + st.pops);
            CHECK(o <= 3.0 * (double)st.terms);
            CHECK(st.nodes <= st.terms && st.pops <= st.nodes);
            ops += o / 4;
            for (int f = 0; f < 3; f++) tt_sparse_free(&s[f]);
        }
        printf("%6zu %10.0f %6.3f\n", k, ops, prev > 0 ? ops / prev : 0.0);
        if (prev > 0) CHECK(ops / prev >= 1.9 && ops / prev <= 2.1);
        prev = ops;
    }
}

/* A device set: vertices in groups sharing a slice, random visibility lengths. */
static void check_device(unsigned n, size_t vertices, size_t slices, size_t light_terms,
                         size_t slice_terms, size_t vis_max, unsigned long long *rng)
{
    tt_sparse light, *slice = calloc(slices, sizeof *slice), *vis = calloc(vertices, sizeof *vis);
    tt_sparse_random(n, light_terms, 1, rng, &light);
    cl_uint *soff = malloc((slices + 1) * sizeof *soff), *voff = malloc((vertices + 1) * sizeof *voff),
            *vslice = malloc(vertices * sizeof *vslice);
    size_t st_total = 0, vt_total = 0;
    for (size_t s = 0; s < slices; s++) {
        tt_sparse_random(n, 1 + (size_t)(wl_test_rand(rng) * slice_terms), 1, rng, &slice[s]);
        soff[s] = (cl_uint)st_total;
        st_total += slice[s].count;
    }
    soff[slices] = (cl_uint)st_total;
    for (size_t v = 0; v < vertices; v++) {
        size_t terms = v % 97 == 0 ? 0 : (size_t)(wl_test_rand(rng) * vis_max);
        tt_sparse_random(n, terms, 1, rng, &vis[v]);
        voff[v] = (cl_uint)vt_total;
        vt_total += vis[v].count;
        vslice[v] = (cl_uint)(v * slices / vertices); /* consecutive groups */
    }
    voff[vertices] = (cl_uint)vt_total;
    cl_uint *sk = malloc((st_total + 1) * sizeof *sk), *vk = malloc((vt_total + 1) * sizeof *vk),
            *lk = malloc((light.count + 1) * sizeof *lk);
    cl_float *sv = malloc((st_total + 1) * sizeof *sv), *vv = malloc((vt_total + 1) * sizeof *vv),
             *lv = malloc((light.count + 1) * sizeof *lv);
    for (size_t s = 0; s < slices; s++)
        for (size_t a = 0; a < slice[s].count; a++) {
            sk[soff[s] + a] = slice[s].key[a];
            sv[soff[s] + a] = (float)slice[s].value[a];
        }
    for (size_t v = 0; v < vertices; v++)
        for (size_t a = 0; a < vis[v].count; a++) {
            vk[voff[v] + a] = vis[v].key[a];
            vv[voff[v] + a] = (float)vis[v].value[a];
        }
    for (size_t a = 0; a < light.count; a++) {
        lk[a] = light.key[a];
        lv[a] = (float)light.value[a];
    }
    wl_triple_device_args a = {0};
    a.n = n;
    a.vertices = vertices;
    a.slices = slices;
    a.light_count = light.count;
    struct { cl_mem *m; const void *src; size_t bytes; } up[] = {
        {&a.light_key, lk, light.count * 4}, {&a.light_value, lv, light.count * 4},
        {&a.slice_offset, soff, (slices + 1) * 4}, {&a.slice_key, sk, st_total * 4},
        {&a.slice_value, sv, st_total * 4}, {&a.vis_offset, voff, (vertices + 1) * 4},
        {&a.vis_key, vk, vt_total * 4}, {&a.vis_value, vv, vt_total * 4},
        {&a.vertex_slice, vslice, vertices * 4}};
    for (size_t u = 0; u < sizeof up / sizeof up[0]; u++) {
        if (up[u].bytes == 0) continue;
        CHECK_OK(ctx, wl_mem_alloc(ctx, up[u].bytes, up[u].m));
        CHECK_OK(ctx, wl_mem_write(ctx, *up[u].m, 0, up[u].bytes, up[u].src));
    }
    CHECK_OK(ctx, wl_mem_alloc(ctx, vertices * sizeof(float), &a.out));
    CHECK_OK(ctx, wl_triple_product_mem(ctx, &a));
    float *out = malloc(vertices * sizeof *out);
    CHECK_OK(ctx, wl_mem_read(ctx, a.out, 0, vertices * sizeof *out, out));
    double worst = 0.0, worst_bound = 0.0;
    size_t bad = 0;
    for (size_t v = 0; v < vertices; v++) {
        wl_triple_sparse wl = tt_view(&light), wv = tt_view(&vis[v]), wr = tt_view(&slice[vslice[v]]);
        wl_triple_stats st;
        double b = wl_triple_product_ref(n, &wl, &wv, &wr, &st);
        /* float: each node's terms round within ~10 u of their absolute sum, the parent sums
         * within (2 log2 n + 4) u, and the running sum of the nodes within nodes u. */
        double u = ldexp(1.0, -24);
        double bound = ((double)st.nodes + 2.0 * log2((double)n) + 16.0) * u * st.abs_sum;
        double e = fabs((double)out[v] - b);
        if (st.abs_sum > 0 && e / st.abs_sum > worst) worst = e / st.abs_sum;
        if (bound > 0 && e / bound > worst_bound) worst_bound = e / bound;
        if (!(e <= bound)) {
            if (bad < 5)
                fprintf(stderr, "vertex %zu: device %.9g, reference %.9g, bound %.3g\n", v,
                        out[v], b, bound);
            bad++;
        }
    }
    printf("device, n = %u, %zu vertices in %zu groups: worst error %.3g of sum |terms|, %.3g of "
           "the bound\n", n, vertices, slices, worst, worst_bound);
    CHECK(bad == 0);

    /* The dot form: W per slice in double, rounded once to float, against the double V . W of the
     * rounded W; the float sum of |V| products is within (|V| + 2) u of sum |V_j W_j|. */
    size_t per = (size_t)6 * n * n;
    float *wf = malloc(slices * per * sizeof *wf);
    double *wd = malloc(per * sizeof *wd);
    for (size_t s = 0; s < slices; s++) {
        wl_triple_sparse wl = tt_view(&light), wr = tt_view(&slice[s]);
        wl_triple_weights_ref(n, &wl, &wr, wd, NULL);
        for (size_t j = 0; j < per; j++) wf[s * per + j] = (float)wd[j];
    }
    cl_mem wmem;
    CHECK_OK(ctx, wl_mem_alloc(ctx, slices * per * sizeof *wf, &wmem));
    CHECK_OK(ctx, wl_mem_write(ctx, wmem, 0, slices * per * sizeof *wf, wf));
    CHECK_OK(ctx, wl_triple_dot_mem(ctx, &a, wmem));
    CHECK_OK(ctx, wl_mem_read(ctx, a.out, 0, vertices * sizeof *out, out));
    double worst_dot = 0.0, worst_w = 0.0;
    bad = 0;
    for (size_t v = 0; v < vertices; v++) {
        double b = 0.0, abs_sum = 0.0;
        const float *w = wf + vslice[v] * per;
        for (size_t t = 0; t < vis[v].count; t++) {
            double x = (double)(float)vis[v].value[t] *
                       w[wl_triple_key_index(n, vis[v].key[t])];
            b += x;
            abs_sum += fabs(x);
        }
        double e = fabs((double)out[v] - b);
        double bound = ((double)vis[v].count + 2.0) * ldexp(1.0, -24) * abs_sum;
        if (!(e <= bound)) bad++;
        if (abs_sum > 0) worst_dot = fmax(worst_dot, e / abs_sum);
        /* against the walk: the difference is W's rounding to float */
        wl_triple_sparse wl = tt_view(&light), wv = tt_view(&vis[v]), wr = tt_view(&slice[vslice[v]]);
        wl_triple_stats st;
        double bw = wl_triple_product_ref(n, &wl, &wv, &wr, &st);
        double ew = fabs((double)out[v] - bw);
        if (st.abs_sum > 0) worst_w = fmax(worst_w, ew / st.abs_sum);
        /* sum |V_j W_j| <= the walk's sum |terms|, so W's rounding adds at most u of it */
        if (!(ew <= ((double)vis[v].count + 3.0) * ldexp(1.0, -24) * st.abs_sum)) bad++;
    }
    printf("device dot form: worst error %.3g of sum |V W| (bound (|V| + 2) u); %.3g of the walk's "
           "sum |terms| against the double walk\n", worst_dot, worst_w);
    CHECK(bad == 0);
    /* The same with indices instead of keys: bit for bit (the same products in the same order). */
    {
        cl_uint *vi = malloc((vt_total + 1) * sizeof *vi);
        for (size_t t = 0; t < vt_total; t++) vi[t] = wl_triple_key_index(n, vk[t]);
        cl_mem imem;
        CHECK_OK(ctx, wl_mem_alloc(ctx, (vt_total ? vt_total : 1) * sizeof *vi, &imem));
        if (vt_total) CHECK_OK(ctx, wl_mem_write(ctx, imem, 0, vt_total * sizeof *vi, vi));
        wl_triple_device_args ai = a;
        ai.vis_key = imem;
        ai.vis_indexed = 1;
        float *out2 = malloc(vertices * sizeof *out2);
        CHECK_OK(ctx, wl_triple_dot_mem(ctx, &ai, wmem));
        CHECK_OK(ctx, wl_mem_read(ctx, a.out, 0, vertices * sizeof *out2, out2));
        CHECK(memcmp(out, out2, vertices * sizeof *out) == 0);
        wl_mem_free(imem);
        free(vi);
        free(out2);
    }
    wl_mem_free(wmem);
    free(wf);
    free(wd);
    for (size_t u2 = 0; u2 < sizeof up / sizeof up[0]; u2++) wl_mem_free(*up[u2].m);
    wl_mem_free(a.out);
    tt_sparse_free(&light);
    for (size_t s = 0; s < slices; s++) tt_sparse_free(&slice[s]);
    for (size_t v = 0; v < vertices; v++) tt_sparse_free(&vis[v]);
    free(slice); free(vis); free(soff); free(voff); free(vslice);
    free(sk); free(vk); free(lk); free(sv); free(vv); free(lv); free(out);
}

/* Hostile tables: random keys in any order (faces and depths out of range included), offsets out
 * of order and past the lists, slices out of range. Both kernels must finish and read only inside
 * the buffers (the ASan build and PoCL's bounds are the witnesses); a vertex whose slice is out
 * of range reads an empty slice and gets exactly 0, since every term has a factor of rho. */
static void check_device_garbage(unsigned long long *rng)
{
    const size_t vertices = 200, slices = 4, terms = 500;
    cl_uint keys[500], offs[201], vslice[200];
    cl_float vals[500];
    for (size_t a = 0; a < terms; a++) {
        keys[a] = (cl_uint)(wl_test_rand(rng) * 4294967296.0);
        if (a % 7 == 0) keys[a] = 0xffffffffu;
        if (a % 11 == 0) keys[a] = 0xfffffffcu;
        vals[a] = (float)(wl_test_rand(rng) - 0.5);
    }
    for (size_t a = 0; a <= vertices; a++) offs[a] = (cl_uint)(wl_test_rand(rng) * 700);
    for (size_t a = 0; a < vertices; a++)
        vslice[a] = a % 5 == 0 ? 1000u + (cl_uint)a : (cl_uint)(wl_test_rand(rng) * slices);
    wl_triple_device_args g = {0};
    g.n = 16;
    g.vertices = vertices;
    g.slices = slices;
    g.light_count = 300;
    cl_mem *bufs[] = {&g.light_key, &g.light_value, &g.slice_offset, &g.slice_key, &g.slice_value,
                      &g.vis_offset, &g.vis_key, &g.vis_value, &g.vertex_slice};
    const void *src[] = {keys, vals, offs, keys, vals, offs, keys, vals, vslice};
    size_t bytes[] = {300 * 4, 300 * 4, (slices + 1) * 4, terms * 4, terms * 4,
                      (vertices + 1) * 4, terms * 4, terms * 4, vertices * 4};
    for (int u = 0; u < 9; u++) {
        CHECK_OK(ctx, wl_mem_alloc(ctx, bytes[u], bufs[u]));
        CHECK_OK(ctx, wl_mem_write(ctx, *bufs[u], 0, bytes[u], src[u]));
    }
    CHECK_OK(ctx, wl_mem_alloc(ctx, vertices * sizeof(float), &g.out));
    CHECK_OK(ctx, wl_triple_product_mem(ctx, &g));
    float out[200];
    CHECK_OK(ctx, wl_mem_read(ctx, g.out, 0, sizeof out, out));
    for (size_t a = 0; a < vertices; a += 5) CHECK(out[a] == 0.0f);
    /* The dot form on the same tables, with keys and as indices (most past the cube). */
    size_t per = (size_t)6 * 16 * 16;
    float *w = malloc(slices * per * sizeof *w);
    for (size_t a = 0; a < slices * per; a++) w[a] = (float)(wl_test_rand(rng) - 0.5);
    cl_mem wmem;
    CHECK_OK(ctx, wl_mem_alloc(ctx, slices * per * sizeof *w, &wmem));
    CHECK_OK(ctx, wl_mem_write(ctx, wmem, 0, slices * per * sizeof *w, w));
    for (int indexed = 0; indexed < 2; indexed++) {
        g.vis_indexed = indexed;
        CHECK_OK(ctx, wl_triple_dot_mem(ctx, &g, wmem));
        CHECK_OK(ctx, wl_mem_read(ctx, g.out, 0, sizeof out, out));
        for (size_t a = 0; a < vertices; a += 5) CHECK(out[a] == 0.0f);
    }
    CHECK_ERR(ctx, wl_triple_dot_mem(ctx, &g, g.out), WL_ERROR_INVALID_ARGUMENT); /* W too small */
    wl_mem_free(wmem);
    free(w);
    for (int u = 0; u < 9; u++) wl_mem_free(*bufs[u]);
    wl_mem_free(g.out);
}

static void check_device_errors(void)
{
    wl_triple_device_args a = {0};
    a.n = 12;
    a.vertices = 1;
    CHECK_ERR(ctx, wl_triple_product_mem(ctx, &a), WL_ERROR_INVALID_ARGUMENT);
    a.n = 8;
    CHECK_ERR(ctx, wl_triple_product_mem(ctx, &a), WL_ERROR_INVALID_ARGUMENT); /* no slice */
    a.slices = 1;
    CHECK_ERR(ctx, wl_triple_product_mem(ctx, &a), WL_ERROR_INVALID_ARGUMENT); /* NULL buffers */
    CHECK_ERR(ctx, wl_triple_product_mem(ctx, NULL), WL_ERROR_INVALID_ARGUMENT);
    CHECK_ERR(NULL, wl_triple_product_mem(NULL, &a), WL_ERROR_INVALID_ARGUMENT);
    a.vertices = 0;
    CHECK_OK(ctx, wl_triple_product_mem(ctx, &a)); /* nothing to do */
}

int main(void)
{
    ctx = wl_test_context();
    unsigned long long rng = 0x5eed7e1eULL;
    check_against_dense(&rng);
    check_weights(&rng);
    check_measure();
    check_operation_count(&rng);
    check_device(8, 300, 3, 384, 384, 384, &rng); /* dense lists: every node, every case */
    check_device(32, 2000, 8, 100, 100, 600, &rng);
    check_device(64, 500, 5, 100, 300, 2000, &rng);
    check_device_garbage(&rng);
    check_device_errors();
    wl_context_release(ctx);
    return wl_test_finish("test_triple_product");
}
