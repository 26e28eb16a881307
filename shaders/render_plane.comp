#version 450
#extension GL_GOOGLE_include_directive : require
// Linear radiance of every texel of a level on the material plane, for one
// light-view pair (CPU reference: sdk/src/eval/render_cpu.rs).
#include "brdf.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Surface { vec4 surface[]; };
layout(std430, set = 0, binding = 1) readonly buffer Normal { vec4 normal[]; };
layout(std430, set = 0, binding = 2) readonly buffer Tensor { vec4 tensor[]; };
layout(std430, set = 0, binding = 3) readonly buffer Coords { float coords[]; };  // x of each column, then y of each row
layout(std430, set = 0, binding = 4) writeonly buffer Radiance { vec4 radiance[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    uint model;
    uint row0;      // first row of this band
    uint rows;      // rows in this band
    uint in_base;   // element offset of (0, row0) in the bound level planes
    uint out_base;  // element offset of (0, row0) in the bound output
    float light_x;
    float light_y;
    float light_z;
    float intensity;
    float view_x;
    float view_y;
    float view_z;
} pc;

void main() {
    uint x = gl_GlobalInvocationID.x;
    uint r = gl_GlobalInvocationID.y;
    if (x >= pc.width || r >= pc.rows) {
        return;
    }
    uint y = pc.row0 + r;
    uint i = pc.in_base + r * pc.width + x;
    vec4 s = surface[i];
    vec4 nh = normal[i];
    vec3 position = vec3(coords[x], coords[pc.width + y], HEIGHT_SCALE * (nh.w - 0.5));
    vec4 light = vec4(pc.light_x, pc.light_y, pc.light_z, pc.intensity);
    vec3 view = vec3(pc.view_x, pc.view_y, pc.view_z);
    vec3 l = shade(pc.model, s.rgb, s.a, tensor[i].xyz, nh.xyz, position, light, view);
    radiance[pc.out_base + r * pc.width + x] = vec4(l, 1.0);
}
