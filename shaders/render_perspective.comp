#version 450
#extension GL_GOOGLE_include_directive : require
// The perspective scene (CPU reference: sdk/src/eval/perspective.rs): per
// pixel, trilinear sampling of a mip pyramid (mode 0) or the supersampled
// ground truth from level 0 (mode 1, n x n stratified jittered rays).
#include "brdf.glsl"

layout(local_size_x = 64, local_size_y = 1, local_size_z = 1) in;

layout(std430, set = 0, binding = 0) readonly buffer Surface { vec4 surface[]; };
layout(std430, set = 0, binding = 1) readonly buffer Normal { vec4 normal[]; };
layout(std430, set = 0, binding = 2) readonly buffer Tensor { vec4 tensor[]; };
layout(std430, set = 0, binding = 3) readonly buffer Levels { uvec4 levels[]; };  // (first texel, width, height, 0)
layout(std430, set = 0, binding = 4) writeonly buffer Image { vec4 image[]; };

layout(push_constant) uniform Push {
    uint width;
    uint height;
    uint level_count;
    uint mode;
    uint n;
    uint model;
    float cam_x, cam_y, cam_z;
    float fwd_x, fwd_y, fwd_z;
    float right_x, right_y, right_z;
    float up_x, up_y, up_z;
    float tan_half_fov;
    float light_x, light_y, light_z;
    float irradiance;
} pc;

struct Sample {
    vec3 base;
    float metallic;
    vec3 n;
    vec3 s;
};

vec3 camera_position() { return vec3(pc.cam_x, pc.cam_y, pc.cam_z); }

vec3 ray(vec2 p) {
    float aspect = float(pc.width) / float(pc.height);
    float sx = (2.0 * p.x / float(pc.width) - 1.0) * pc.tan_half_fov * aspect;
    float sy = (1.0 - 2.0 * p.y / float(pc.height)) * pc.tan_half_fov;
    return normalize(vec3(pc.fwd_x, pc.fwd_y, pc.fwd_z) + vec3(pc.right_x, pc.right_y, pc.right_z) * sx + vec3(pc.up_x, pc.up_y, pc.up_z) * sy);
}

// Plane hit of the ray through p; w = 0 when the ray misses.
vec3 hit(vec2 p) {
    vec3 d = ray(p);
    if (d.z >= -1e-6) {
        return vec3(0.0);
    }
    vec3 c = camera_position();
    float t = -c.z / d.z;
    return vec3(c.x + t * d.x, c.y + t * d.y, 1.0);
}

int wrap(int i, int n) {
    int r = i % n;
    return r < 0 ? r + n : r;
}

void accumulate(inout float acc[10], uint level, int x, int y, float w) {
    uvec4 l = levels[level];
    uint i = l.x + uint(wrap(y, int(l.z))) * l.y + uint(wrap(x, int(l.y)));
    vec4 s = surface[i];
    vec4 nh = normal[i];
    vec4 t = tensor[i];
    acc[0] += s.x * w; acc[1] += s.y * w; acc[2] += s.z * w; acc[3] += s.w * w;
    acc[4] += nh.x * w; acc[5] += nh.y * w; acc[6] += nh.z * w;
    acc[7] += t.x * w; acc[8] += t.y * w; acc[9] += t.z * w;
}

void bilinear_into(inout float acc[10], uint level, vec2 p, float weight) {
    float scale = float(levels[level].y) / float(levels[0].y);
    vec2 q = p * scale - 0.5;
    vec2 f0 = floor(q);
    vec2 f = q - f0;
    int x0 = int(f0.x);
    int y0 = int(f0.y);
    accumulate(acc, level, x0, y0, weight * (1.0 - f.x) * (1.0 - f.y));
    accumulate(acc, level, x0 + 1, y0, weight * f.x * (1.0 - f.y));
    accumulate(acc, level, x0, y0 + 1, weight * (1.0 - f.x) * f.y);
    accumulate(acc, level, x0 + 1, y0 + 1, weight * f.x * f.y);
}

Sample finish(float acc[10]) {
    Sample s;
    s.base = vec3(acc[0], acc[1], acc[2]);
    s.metallic = acc[3];
    vec3 n = vec3(acc[4], acc[5], acc[6]);
    float len = length(n);
    s.n = len > 0.0 ? n / len : vec3(0.0, 0.0, 1.0);
    s.s = vec3(acc[7], acc[8], acc[9]);
    return s;
}

float[10] zero10() {
    float z[10];
    for (int k = 0; k < 10; ++k) {
        z[k] = 0.0;
    }
    return z;
}

Sample trilinear(vec2 p, float size) {
    float lod = min(log2(max(size, 1.0)), float(pc.level_count - 1u));
    uint k = uint(floor(lod));
    float t = lod - float(k);
    float acc[10] = zero10();
    if (t <= 0.0 || k + 1u >= pc.level_count) {
        bilinear_into(acc, k, p, 1.0);
    } else {
        bilinear_into(acc, k, p, 1.0 - t);
        bilinear_into(acc, k + 1u, p, t);
    }
    return finish(acc);
}

vec3 shade_sample(Sample s, vec2 q) {
    vec3 view = normalize(camera_position() - vec3(q, 0.0));
    vec3 light = vec3(pc.light_x, pc.light_y, pc.light_z);
    vec3 l = to_local(s.n, light);
    vec3 v = to_local(s.n, view);
    return brdf_eval(pc.model, s.base, s.metallic, s.s, l, v) * (pc.irradiance * max(l.z, 0.0));
}

float jitter(uint i, uint s, uint axis) {
    uint x = (i * 0x9e3779b9u) ^ (s * 0x85ebca6bu) ^ (axis * 0xc2b2ae35u);
    x ^= x >> 16;
    x *= 0x7feb352du;
    x ^= x >> 15;
    x *= 0x846ca68bu;
    x ^= x >> 16;
    return float(x >> 8) / 16777216.0;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.width * pc.height) {
        return;
    }
    float x = float(i % pc.width);
    float y = float(i / pc.width);
    vec3 sum = vec3(0.0);
    if (pc.mode == 0u) {
        vec2 c = vec2(x + 0.5, y + 0.5);
        vec3 h = hit(c);
        vec3 hx = hit(c + vec2(1.0, 0.0));
        vec3 hy = hit(c + vec2(0.0, 1.0));
        if (h.z > 0.0 && hx.z > 0.0 && hy.z > 0.0) {
            float size = max(length(hx.xy - h.xy), length(hy.xy - h.xy));
            sum = shade_sample(trilinear(vec2(h.x, -h.y), size), h.xy);
        } else if (h.z > 0.0) {
            sum = shade_sample(trilinear(vec2(h.x, -h.y), 1e30), h.xy);
        }
    } else {
        uint n = pc.n;
        for (uint s = 0u; s < n * n; ++s) {
            vec2 p = vec2(x + (float(s % n) + jitter(i, s, 0u)) / float(n), y + (float(s / n) + jitter(i, s, 1u)) / float(n));
            vec3 h = hit(p);
            if (h.z > 0.0) {
                float acc[10] = zero10();
                bilinear_into(acc, 0u, vec2(h.x, -h.y), 1.0);
                sum += shade_sample(finish(acc), h.xy);
            }
        }
        sum /= float(n * n);
    }
    image[i] = vec4(sum, 1.0);
}
