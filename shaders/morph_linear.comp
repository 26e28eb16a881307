#version 450
// The plain linear blend the morph is compared with
// (sdk/src/morph/pass_cpu.rs linear_blend_cpu): both materials sampled at
// the output texel, every plane mixed at ratio t, normals renormalised.
// Runs in bands of rows with windowed, padded input planes like
// morph_blend.comp.

#extension GL_GOOGLE_include_directive : require
#include "morph.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer ASurface { vec4 a_surface[]; };
layout(std430, set = 0, binding = 1) readonly buffer ANormal { vec4 a_normal[]; };
layout(std430, set = 0, binding = 2) readonly buffer ATensor { vec4 a_tensor[]; };
layout(std430, set = 0, binding = 3) readonly buffer BSurface { vec4 b_surface[]; };
layout(std430, set = 0, binding = 4) readonly buffer BNormal { vec4 b_normal[]; };
layout(std430, set = 0, binding = 5) readonly buffer BTensor { vec4 b_tensor[]; };
layout(std430, set = 0, binding = 6) writeonly buffer OutSurface { vec4 out_surface[]; };
layout(std430, set = 0, binding = 7) writeonly buffer OutNormal { vec4 out_normal[]; };
layout(std430, set = 0, binding = 8) writeonly buffer OutTensor { vec4 out_tensor[]; };

layout(push_constant) uniform Push {
    uint out_w, out_h;
    uint a_w, a_h;
    uint b_w, b_h;
    uint first;
    float t;
    int a_origin; uint a_base, a_rows;
    int b_origin; uint b_base, b_rows;
    uint out_first;
    uint out_base;
} pc;

void main() {
    uint i = pc.first + gl_GlobalInvocationID.x;
    if (i >= pc.out_w * pc.out_h) {
        return;
    }
    vec2 q = vec2((float(i % pc.out_w) + 0.5) / float(pc.out_w), (float(i / pc.out_w) + 0.5) / float(pc.out_h));
    Taps ka = taps(pc.a_w, Window(pc.a_origin, pc.a_base, pc.a_rows), q, pc.a_h);
    Taps kb = taps(pc.b_w, Window(pc.b_origin, pc.b_base, pc.b_rows), q, pc.b_h);
    vec4 s1 = SAMPLE(a_surface, ka), s2 = SAMPLE(b_surface, kb);
    vec4 n1 = SAMPLE(a_normal, ka), n2 = SAMPLE(b_normal, kb);
    vec4 t1 = SAMPLE(a_tensor, ka), t2 = SAMPLE(b_tensor, kb);
    uint o = pc.out_base + (i - pc.out_first);
    out_surface[o] = s1 + pc.t * (s2 - s1);
    vec4 n = n1 + pc.t * (n2 - n1);
    out_normal[o] = vec4(normalize_or_z(n.xyz), n.w);
    out_tensor[o] = vec4((t1 + pc.t * (t2 - t1)).xyz, 0.0);
}
