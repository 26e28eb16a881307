/*
 * matmip C example: builds a material in memory (a field of round bumps),
 * generates its MIPNet mips on matmip's own Vulkan device, writes each
 * level's roughness tensor as a PPM image and prints the mean anisotropy
 * strength per level; then checks that misuse returns statuses, not crashes.
 *
 *   cc mipnet_mips.c -I sdk/include -L target/release -lmatmip -o mipnet_mips
 *   ./mipnet_mips OUT_DIR
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "matmip.h"

#define SIZE 256

static int fail(const char *what, enum MatmipStatus status) {
    fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, matmip_last_error_message());
    return 1;
}

static void on_progress(uint32_t done, uint32_t total, void *user) {
    (*(int *)user)++;
    fprintf(stderr, "  tiles %u/%u\n", done, total);
}

/* Writes an 8-bit RGB image as binary PPM. */
static int write_ppm(const char *path, const uint8_t *rgb, uint32_t w, uint32_t h) {
    FILE *f = fopen(path, "wb");
    if (!f) return 1;
    fprintf(f, "P6\n%u %u\n255\n", w, h);
    size_t n = fwrite(rgb, 3, (size_t)w * h, f);
    fclose(f);
    return n == (size_t)w * h ? 0 : 1;
}

int main(int argc, char **argv) {
    const char *out_dir = argc > 1 ? argv[1] : ".";
    printf("matmip %s\n", matmip_version());
    /* The header's version macros must name the library it is linked with. */
    char header_version[32];
    snprintf(header_version, sizeof header_version, "%d.%d.%d", MATMIP_VERSION_MAJOR,
             MATMIP_VERSION_MINOR, MATMIP_VERSION_PATCH);
    if (strcmp(header_version, matmip_version()) != 0) {
        fprintf(stderr, "header %s, library %s\n", header_version, matmip_version());
        return 1;
    }

    /* Normals of round bumps every 16 texels (RGB8, 0.5 n + 0.5, GL), roughness 0.2. */
    uint8_t *normal = malloc(SIZE * SIZE * 3);
    uint8_t *rough = malloc(SIZE * SIZE);
    if (!normal || !rough) return 1;
    for (int y = 0; y < SIZE; y++) {
        for (int x = 0; x < SIZE; x++) {
            double u = (x % 16 + 0.5) / 8.0 - 1.0, v = (y % 16 + 0.5) / 8.0 - 1.0;
            double r2 = u * u + v * v, nx = 0.0, ny = 0.0;
            if (r2 < 1.0) { nx = 0.8 * u; ny = -0.8 * v; }
            double nz = sqrt(fmax(1.0 - nx * nx - ny * ny, 0.0));
            uint8_t *p = normal + 3 * (y * SIZE + x);
            p[0] = (uint8_t)lround((0.5 * nx + 0.5) * 255.0);
            p[1] = (uint8_t)lround((0.5 * ny + 0.5) * 255.0);
            p[2] = (uint8_t)lround((0.5 * nz + 0.5) * 255.0);
            rough[y * SIZE + x] = 51;
        }
    }
    MatmipMaterialDesc desc;
    memset(&desc, 0, sizeof desc);
    desc.width = SIZE;
    desc.height = SIZE;
    desc.normal = (MatmipImage){normal, SIZE * 3, MATMIP_PIXEL_FORMAT_RGB8_UNORM};
    desc.roughness = (MatmipImage){rough, SIZE, MATMIP_PIXEL_FORMAT_R8_UNORM};
    desc.normal_convention = 0;

    MatmipContext *ctx = NULL;
    MatmipMaterial *material = NULL;
    MatmipPyramid *pyramid = NULL;
    enum MatmipStatus s;
    if ((s = matmip_context_create(NULL, &ctx))) return fail("matmip_context_create", s);
    if ((s = matmip_material_create(&desc, &material))) return fail("matmip_material_create", s);
    free(normal);
    free(rough);
    int calls = 0;
    s = matmip_pyramid_generate(ctx, material, MATMIP_FILTER_MIPNET, MATMIP_BRDF_GGX, NULL, on_progress, &calls, &pyramid);
    if (s) return fail("matmip_pyramid_generate", s);
    uint32_t levels = 0;
    if ((s = matmip_pyramid_level_count(pyramid, &levels))) return fail("matmip_pyramid_level_count", s);
    printf("%u levels, %d progress calls\n", levels, calls);
    for (uint32_t k = 1; k < levels; k++) {
        uint32_t w, h;
        if ((s = matmip_pyramid_level_size(pyramid, k, &w, &h))) return fail("matmip_pyramid_level_size", s);
        size_t stride = (size_t)w * 3, bytes = stride * h;
        uint8_t *tensor = malloc(bytes);
        float *aniso = malloc((size_t)w * h * 3 * sizeof(float));
        if (!tensor || !aniso) return 1;
        if ((s = matmip_pyramid_read(pyramid, k, MATMIP_MAP_TENSOR, MATMIP_PIXEL_FORMAT_RGB8_UNORM, tensor, stride, bytes))) return fail("matmip_pyramid_read", s);
        s = matmip_pyramid_read(pyramid, k, MATMIP_MAP_ANISOTROPY, MATMIP_PIXEL_FORMAT_RGB32_FLOAT, aniso, (size_t)w * 3 * sizeof(float), (size_t)w * h * 3 * sizeof(float));
        if (s) return fail("matmip_pyramid_read", s);
        double strength = 0.0;
        for (size_t i = 0; i < (size_t)w * h; i++) strength += aniso[3 * i + 2];
        printf("level %u: %ux%u, mean anisotropy strength %.4f\n", k, w, h, strength / ((double)w * h));
        char path[4096];
        snprintf(path, sizeof path, "%s/tensor_mip%u.ppm", out_dir, k);
        if (write_ppm(path, tensor, w, h)) { fprintf(stderr, "cannot write %s\n", path); return 1; }
        free(tensor);
        free(aniso);
    }

    /* Status paths: a too-small buffer, a destroyed handle, destroying twice. */
    uint8_t small[4];
    s = matmip_pyramid_read(pyramid, 1, MATMIP_MAP_NORMAL, MATMIP_PIXEL_FORMAT_RGB8_UNORM, small, 384, sizeof small);
    if (s != MATMIP_STATUS_BUFFER_TOO_SMALL) return fail("expected BUFFER_TOO_SMALL", s);
    printf("too small a buffer: %s\n", matmip_last_error_message());
    if ((s = matmip_pyramid_destroy(pyramid))) return fail("matmip_pyramid_destroy", s);
    uint32_t count;
    s = matmip_pyramid_level_count(pyramid, &count);
    if (s != MATMIP_STATUS_INVALID_HANDLE) return fail("expected INVALID_HANDLE after destroy", s);
    s = matmip_pyramid_destroy(pyramid);
    if (s != MATMIP_STATUS_INVALID_HANDLE) return fail("expected INVALID_HANDLE on a second destroy", s);
    printf("stale handle: %s\n", matmip_last_error_message());

    if ((s = matmip_material_destroy(material))) return fail("matmip_material_destroy", s);
    if ((s = matmip_context_destroy(ctx))) return fail("matmip_context_destroy", s);
    printf("ok\n");
    return 0;
}
