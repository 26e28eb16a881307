#version 450
// Morph pass 2 (sdk/src/morph/pass_cpu.rs morph_cpu): the coarse normal of
// the blended height (wrapping Sobel, factor interpolated at the texel's
// ratio) with the blended detail put back by reoriented normal mapping.
// The detail plane has one padding row above and below (copies of the last
// and the first row); a band binds its rows with the one above and below.

#extension GL_GOOGLE_include_directive : require
#include "morph.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Detail { vec4 detail[]; };   // xyz detail, w height
layout(std430, set = 0, binding = 1) readonly buffer Tensor { vec4 tensor[]; };   // w: the texel's ratio
layout(std430, set = 0, binding = 2) writeonly buffer Normal { vec4 normal_out[]; };

layout(push_constant) uniform Push {
    uint w, h;
    uint first;      // first texel of this dispatch
    float factor_a, factor_b;
    uint band_first; // first texel of the band
    uint detail_base, out_base; // element of the band's first row (detail: of the row above it)
} pc;

// Height at column x (wrapping) and row y - 1, y or y + 1 of the texel's row y0.
float height_at(int x, int dy, uint local_row) {
    uint i = uint((x + int(pc.w)) % int(pc.w));
    return detail[pc.detail_base + uint(int(local_row) + 1 + dy) * pc.w + i].w;
}

void main() {
    uint i = pc.first + gl_GlobalInvocationID.x;
    if (i >= pc.w * pc.h) {
        return;
    }
    int x = int(i % pc.w);
    uint r = (i - pc.band_first) / pc.w;
    float right = height_at(x + 1, -1, r) + 2.0 * height_at(x + 1, 0, r) + height_at(x + 1, 1, r);
    float left = height_at(x - 1, -1, r) + 2.0 * height_at(x - 1, 0, r) + height_at(x - 1, 1, r);
    float below = height_at(x - 1, 1, r) + 2.0 * height_at(x, 1, r) + height_at(x + 1, 1, r);
    float above = height_at(x - 1, -1, r) + 2.0 * height_at(x, -1, r) + height_at(x + 1, -1, r);
    vec2 g = vec2((right - left) / 8.0 * float(pc.w), (above - below) / 8.0 * float(pc.h));
    uint o = pc.out_base + (i - pc.band_first);
    float t = tensor[o].w;
    float k = pc.factor_a + t * (pc.factor_b - pc.factor_a);
    vec3 coarse = normalize(vec3(-k * g.x, -k * g.y, 1.0));
    vec3 d = detail[pc.detail_base + (r + 1u) * pc.w + uint(x)].xyz;
    normal_out[o] = vec4(normalize_or_z(rotate_from_z(coarse, d)), 0.0);
}
