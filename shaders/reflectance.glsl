// What a texel reflects (metallic workflow), shared by the BRDFs and the
// albedo-weighted filter (CPU: sdk/src/brdf/models.rs).

#include "ids.glsl"

// Luminance of linear RGB (BT.709 weights).
float luminance(vec3 c) {
    return dot(c, vec3(LUMA_R, LUMA_G, LUMA_B));
}

// Diffuse albedo rho_d = (1 - m) base.
vec3 diffuse_albedo(vec3 base, float metallic) {
    return base * (1.0 - metallic);
}

// Specular reflectance at normal incidence F0 = 0.04 (1 - m) + m base.
vec3 specular_f0(vec3 base, float metallic) {
    return vec3(0.04 * (1.0 - metallic)) + base * metallic;
}
