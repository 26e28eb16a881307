#version 450
#extension GL_GOOGLE_include_directive : require
// Encodes level-0 texels into a filter's linear planes
// (CPU reference: sdk/src/mip/encoding.rs, `encode`).
#include "filter_planes.glsl"

// The albedo-weighted filter's weight of a texel's normal: what it reflects,
// diffuse plus F0, in luminance, floored so that a black footprint keeps its
// box normal (CPU: `albedo_weight` in sdk/src/mip/encoding.rs).
float albedo_weight(vec3 base, float metallic) {
    return max(luminance(diffuse_albedo(base, metallic) + specular_f0(base, metallic)), ALBEDO_WEIGHT_FLOOR);
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    i += pc.base;
    vec4 nh = normal[i];
    vec3 s = tensor[i].xyz;
    vec3 sig = sigma_parts(s);
    if (pc.filter_id == FILTER_ALBEDO) {
        vec4 c = surface[i];
        normal[i] = vec4(albedo_weight(c.rgb, c.a) * nh.xyz, nh.w);
    } else if (pc.filter_id == FILTER_LEAN) {
        float nz = max(nh.z, 1e-3);
        float x = -nh.x / nz;
        float y = -nh.y / nz;
        normal[i] = vec4(x, y, x * x + 0.5 * sig.x, y * y + 0.5 * sig.y);
        tensor[i] = vec4(x * y + 0.5 * sig.z, nh.w, 0.0, 0.0);
    } else if (pc.filter_id == FILTER_SGGX) {
        vec3 n = nh.xyz;
        vec3 t;
        vec3 b;
        tangent_frame(n, t, b);
        // S = [t b] Sigma [t b]^T + w n n^T
        float w = pc.variant == SGGX_WEIGHTED ? 2.0 : 1.0;
        mat3 m = sig.x * outerProduct(t, t) + sig.y * outerProduct(b, b) + sig.z * (outerProduct(t, b) + outerProduct(b, t)) + w * outerProduct(n, n);
        normal[i] = vec4(m[0][0], m[1][1], m[2][2], nh.w);
        tensor[i] = vec4(m[1][0], m[2][0], m[2][1], 0.0);
    }
}
