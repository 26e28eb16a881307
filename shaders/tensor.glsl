// Roughness tensor S = [[a, c], [c, b]] (alpha units) and the quadratic
// forms of Sigma = S^2 the BRDFs use, computed through S as sums of
// squares. GLSL twin of sdk/src/brdf/tensor.rs.

float tensor_det(vec3 s) {
    return s.x * s.y - s.z * s.z;
}

// w^T Sigma w = |S w|^2
float sigma_quad(vec3 s, vec2 w) {
    vec2 sw = vec2(s.x * w.x + s.z * w.y, s.z * w.x + s.y * w.y);
    return dot(sw, sw);
}

// w^T Sigma^-1 w = |adj(S) w|^2 / det(S)^2
float sigma_inv_quad(vec3 s, vec2 w) {
    vec2 aw = vec2(s.y * w.x - s.z * w.y, -s.z * w.x + s.x * w.y);
    float d = tensor_det(s);
    return dot(aw, aw) / (d * d);
}

// tr Sigma^-1
float sigma_inv_trace(vec3 s) {
    float d = tensor_det(s);
    return (s.x * s.x + s.y * s.y + 2.0 * s.z * s.z) / (d * d);
}

const float ALPHA_EPS = 0.045 * 0.045;

// S with S^2 = [[xx, xy], [xy, yy]] (symmetric positive semi-definite).
vec3 sqrt_sigma(float xx, float yy, float xy) {
    float d = sqrt(max(xx * yy - xy * xy, 0.0));
    float t = sqrt(max(xx + yy + 2.0 * d, 1e-30));
    return vec3((xx + d) / t, (yy + d) / t, xy / t);
}

// Projection onto the valid set: a, b in [eps, 1], then |c| bounded.
vec3 project_tensor(vec3 s) {
    float a = clamp(s.x, ALPHA_EPS, 1.0);
    float b = clamp(s.y, ALPHA_EPS, 1.0);
    float c2max = max(min((1.0 - a) * (1.0 - b), (a - ALPHA_EPS) * (b - ALPHA_EPS)), 0.0);
    float cmax = sqrt(c2max);
    return vec3(a, b, clamp(s.z, -cmax, cmax));
}

// Sigma = S^2 as (xx, yy, xy).
vec3 sigma_parts(vec3 s) {
    return vec3(s.x * s.x + s.z * s.z, s.y * s.y + s.z * s.z, (s.x + s.y) * s.z);
}

// Tangent frame of unit n: t = x made orthogonal to n, b = n x t.
void tangent_frame(vec3 n, out vec3 t, out vec3 b) {
    vec3 x = vec3(1.0 - n.x * n.x, -n.x * n.y, -n.x * n.z);
    float len = length(x);
    t = len > 1e-12 ? x / len : vec3(0.0, 0.0, 1.0);
    b = cross(n, t);
}
