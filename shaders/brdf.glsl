// The tensor-form BRDFs, shading and tone map. GLSL twin of
// sdk/src/brdf/{models,shading}.rs: keep the two in step (tests compare them).
#include "tensor.glsl"
#include "ids.glsl"
#include "reflectance.glsl"

const float PI = 3.14159265358979;

vec3 schlick(vec3 f0, float c) {
    float k = pow(1.0 - clamp(c, 0.0, 1.0), 5.0);
    return f0 + (vec3(1.0) - f0) * k;
}

float ggx_d(vec3 s, vec3 h) {
    float q = sigma_inv_quad(s, h.xy) + h.z * h.z;
    return 1.0 / (PI * abs(tensor_det(s)) * q * q);
}

float ggx_lambda(vec3 s, vec3 w) {
    return 0.5 * (-1.0 + sqrt(1.0 + sigma_quad(s, w.xy) / (w.z * w.z)));
}

float beckmann_d(vec3 s, vec3 h) {
    float h2 = h.z * h.z;
    // D -> 0 as h_n -> 0; below this h2^2 underflows (sdk/src/brdf/models.rs).
    if (h2 < 1e-12) {
        return 0.0;
    }
    return exp(-sigma_inv_quad(s, h.xy) / h2) / (PI * abs(tensor_det(s)) * h2 * h2);
}

float beckmann_lambda(vec3 s, vec3 w) {
    float p = sigma_quad(s, w.xy);
    if (p <= 0.0) {
        return 0.0;
    }
    float a = w.z / sqrt(p);
    return a >= 1.6 ? 0.0 : (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
}

// f(l, v), diffuse + specular; l and v unit, in the shading frame (n = +z).
vec3 brdf_eval(uint model, vec3 base, float metallic, vec3 s, vec3 l, vec3 v) {
    float nl = l.z;
    float nv = v.z;
    if (nl <= 0.0 || nv <= 0.0) {
        return vec3(0.0);
    }
    vec3 h = normalize(l + v);
    float lh = dot(l, h);
    vec3 f0 = specular_f0(base, metallic);
    vec3 fresnel = schlick(f0, lh);
    vec3 rho = diffuse_albedo(base, metallic);
    if (model == BRDF_ASHIKHMIN_SHIRLEY) {
        float d = tensor_det(s);
        float norm = sqrt(1.0 / (d * d) + sigma_inv_trace(s) + 1.0) / (8.0 * PI);
        float tangential = 1.0 - h.z * h.z;
        float lobe = tangential > 1e-12 ? pow(h.z, sigma_inv_quad(s, h.xy) / tangential) : 1.0;
        vec3 spec = fresnel * (norm * lobe / (lh * max(nl, nv)));
        float kl = 1.0 - pow(1.0 - 0.5 * nl, 5.0);
        float kv = 1.0 - pow(1.0 - 0.5 * nv, 5.0);
        return rho * (vec3(1.0) - f0) * (28.0 / (23.0 * PI) * kl * kv) + spec;
    }
    float dist;
    float g;
    if (model == BRDF_GGX) {
        dist = ggx_d(s, h);
        g = 1.0 / (1.0 + ggx_lambda(s, l) + ggx_lambda(s, v));
    } else {
        dist = beckmann_d(s, h);
        g = 1.0 / (1.0 + beckmann_lambda(s, l) + beckmann_lambda(s, v));
    }
    return rho / PI + fresnel * (dist * g / (4.0 * nl * nv));
}

// w in the shading frame of unit normal n: t = x made orthogonal to n, b = n x t.
vec3 to_local(vec3 n, vec3 w) {
    vec3 t = vec3(1.0, 0.0, 0.0) - n * n.x;
    float len = length(t);
    t = len > 1e-6 ? t / len : normalize(cross(vec3(0.0, 1.0, 0.0), n));
    vec3 b = cross(n, t);
    return vec3(dot(w, t), dot(w, b), dot(w, n));
}

// Linear radiance towards `view` from a texel at `position` with normal n,
// lit by a point light (xyz position, w intensity) with 1/d^2 falloff.
vec3 shade(uint model, vec3 base, float metallic, vec3 s, vec3 n, vec3 position, vec4 light, vec3 view) {
    vec3 to_light = light.xyz - position;
    float d2 = dot(to_light, to_light);
    vec3 l = to_light * inversesqrt(d2);
    vec3 ll = to_local(n, l);
    vec3 vl = to_local(n, view);
    return brdf_eval(model, base, metallic, s, ll, vl) * (light.w / d2 * max(ll.z, 0.0));
}
