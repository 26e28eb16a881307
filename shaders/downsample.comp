#version 450
#extension GL_GOOGLE_include_directive : require
// One level into the next: every plane averaged over the texel's footprint.
// With `renormalise` (the box filter, docs/baselines.md) the normal
// is made unit again; the other filters average their linear encodings as
// they are. One invocation per output texel.
#include "texel.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer SrcSurface { vec4 src_surface[]; };
layout(std430, set = 0, binding = 1) readonly buffer SrcNormal { vec4 src_normal[]; };
layout(std430, set = 0, binding = 2) readonly buffer SrcTensor { vec4 src_tensor[]; };
layout(std430, set = 0, binding = 3) writeonly buffer DstSurface { vec4 dst_surface[]; };
layout(std430, set = 0, binding = 4) writeonly buffer DstNormal { vec4 dst_normal[]; };
layout(std430, set = 0, binding = 5) writeonly buffer DstTensor { vec4 dst_tensor[]; };

layout(push_constant) uniform Push {
    uint src_width;
    uint src_height;
    uint dst_width;
    uint dst_height;
    uint dst_row0;  // first output row of this band
    uint dst_rows;  // output rows in this band
    uint src_row0;  // first source row bound at src_base
    uint src_base;  // element offset of (0, src_row0) in the bound source ranges
    uint dst_base;  // element offset of (0, dst_row0) in the bound output ranges
    uint renormalise;
} pc;

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint band_row = gl_GlobalInvocationID.y;
    if (x >= pc.dst_width || band_row >= pc.dst_rows) {
        return;
    }
    uint y = pc.dst_row0 + band_row;
    uvec2 fx = footprint(x, pc.src_width, pc.dst_width);
    uvec2 fy = footprint(y, pc.src_height, pc.dst_height);

    vec4 surface = vec4(0.0);
    vec4 normal = vec4(0.0);
    vec4 tensor = vec4(0.0);
    uint row = pc.src_base + (fy.x - pc.src_row0) * pc.src_width;
    if (fx.y - fx.x == 2u && fy.y - fy.x == 2u) {
        // The common 2x2 footprint, unrolled.
        uint a = row + fx.x;
        uint b = a + pc.src_width;
        surface = (src_surface[a] + src_surface[a + 1u]) + (src_surface[b] + src_surface[b + 1u]);
        normal = (src_normal[a] + src_normal[a + 1u]) + (src_normal[b] + src_normal[b + 1u]);
        tensor = (src_tensor[a] + src_tensor[a + 1u]) + (src_tensor[b] + src_tensor[b + 1u]);
    } else {
        // Footprints that take an odd last row or column (up to 3x3).
        for (uint sy = fy.x; sy < fy.y; ++sy, row += pc.src_width) {
            for (uint sx = fx.x; sx < fx.y; ++sx) {
                surface += src_surface[row + sx];
                normal += src_normal[row + sx];
                tensor += src_tensor[row + sx];
            }
        }
    }
    float inv = 1.0 / float((fx.y - fx.x) * (fy.y - fy.x));
    surface *= inv;
    tensor *= inv;
    float height = normal.w * inv;
    vec3 n = normal.xyz * inv;
    if (pc.renormalise != 0u) {
        float len = length(normal.xyz);
        n = len > 1e-12 ? normal.xyz / len : vec3(0.0, 0.0, 1.0);
    }

    uint o = pc.dst_base + band_row * pc.dst_width + x;
    dst_surface[o] = surface;
    dst_normal[o] = vec4(n, height);
    dst_tensor[o] = tensor;
}
