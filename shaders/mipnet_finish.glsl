// Body of mipnet_finish.comp (f32 scratch) and mipnet_finish_f16.comp (16-bit
// scratch); ACT is the scratch element type.
// The MIPNet level for a chunk of texels: project(gate(bases) + delta)
// written as the level's normal (keeping the box height) and tensor.
#include "mipnet.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Base { float base[]; };  // 5 features per base
layout(std430, set = 0, binding = 1) readonly buffer Delta { ACT delta[]; };
layout(std430, set = 0, binding = 2) buffer DstNormal { vec4 dst_normal[]; };
layout(std430, set = 0, binding = 3) writeonly buffer DstTensor { vec4 dst_tensor[]; };

layout(push_constant) uniform Push {
    uint first;   // first texel of the chunk in the level
    uint count;   // texels in the chunk
    uint stride;  // scratch row length
    uint bases;   // base filters K
} pc;

#include "mipnet_residual.glsl"

void main() {
    uint t = gl_GlobalInvocationID.x;
    if (t >= pc.count) {
        return;
    }
    vec2 n;
    vec3 s;
    gated_residual(t, n, s);
    uint index = pc.first + t;
    float nz = sqrt(max(1.0 - dot(n, n), 1e-3));
    dst_normal[index] = vec4(normalize(vec3(n, nz)), dst_normal[index].w);
    dst_tensor[index] = vec4(s, 0.0);
}
