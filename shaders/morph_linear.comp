#version 450
// The plain linear blend the morph is compared with
// (sdk/src/morph/pass_cpu.rs linear_blend_cpu): both materials sampled at
// the output texel, every plane mixed at ratio t, normals renormalised.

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
} pc;

void main() {
    uint i = pc.first + gl_GlobalInvocationID.x;
    if (i >= pc.out_w * pc.out_h) {
        return;
    }
    vec2 q = vec2((float(i % pc.out_w) + 0.5) / float(pc.out_w), (float(i / pc.out_w) + 0.5) / float(pc.out_h));
    Taps ka = taps_wrap(pc.a_w, pc.a_h, q);
    Taps kb = taps_wrap(pc.b_w, pc.b_h, q);
    vec4 s1 = SAMPLE(a_surface, ka), s2 = SAMPLE(b_surface, kb);
    vec4 n1 = SAMPLE(a_normal, ka), n2 = SAMPLE(b_normal, kb);
    vec4 t1 = SAMPLE(a_tensor, ka), t2 = SAMPLE(b_tensor, kb);
    out_surface[i] = s1 + pc.t * (s2 - s1);
    vec4 n = n1 + pc.t * (n2 - n1);
    out_normal[i] = vec4(normalize_or_z(n.xyz), n.w);
    out_tensor[i] = vec4((t1 + pc.t * (t2 - t1)).xyz, 0.0);
}
