#version 450
// Morph pass 2 (sdk/src/morph/pass_cpu.rs morph_cpu): the coarse normal of
// the blended height (wrapping Sobel, factor interpolated at the texel's
// ratio) with the blended detail put back by reoriented normal mapping.

#extension GL_GOOGLE_include_directive : require
#include "morph.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Detail { vec4 detail[]; };   // xyz detail, w height
layout(std430, set = 0, binding = 1) readonly buffer Tensor { vec4 tensor[]; };   // w: the texel's ratio
layout(std430, set = 0, binding = 2) writeonly buffer Normal { vec4 normal_out[]; };

layout(push_constant) uniform Push {
    uint w, h;
    uint first;
    float factor_a, factor_b;
} pc;

float height_at(int x, int y) {
    uint i = uint((x + int(pc.w)) % int(pc.w)), j = uint((y + int(pc.h)) % int(pc.h));
    return detail[j * pc.w + i].w;
}

void main() {
    uint i = pc.first + gl_GlobalInvocationID.x;
    if (i >= pc.w * pc.h) {
        return;
    }
    int x = int(i % pc.w), y = int(i / pc.w);
    float right = height_at(x + 1, y - 1) + 2.0 * height_at(x + 1, y) + height_at(x + 1, y + 1);
    float left = height_at(x - 1, y - 1) + 2.0 * height_at(x - 1, y) + height_at(x - 1, y + 1);
    float below = height_at(x - 1, y + 1) + 2.0 * height_at(x, y + 1) + height_at(x + 1, y + 1);
    float above = height_at(x - 1, y - 1) + 2.0 * height_at(x, y - 1) + height_at(x + 1, y - 1);
    vec2 g = vec2((right - left) / 8.0 * float(pc.w), (above - below) / 8.0 * float(pc.h));
    float t = tensor[i].w;
    float k = pc.factor_a + t * (pc.factor_b - pc.factor_a);
    vec3 coarse = normalize(vec3(-k * g.x, -k * g.y, 1.0));
    normal_out[i] = vec4(normalize_or_z(rotate_from_z(coarse, detail[i].xyz)), 0.0);
}
