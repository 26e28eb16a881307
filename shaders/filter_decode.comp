#version 450
#extension GL_GOOGLE_include_directive : require
// Decodes averaged filter planes into (color, normal, height, tensor)
// (CPU reference: sdk/src/mip/encoding.rs, `decode`).
#include "filter_planes.glsl"

vec3 toksvig_widen(vec3 s, float r) {
    if (r >= 1.0 - 1e-7) {
        return s;
    }
    r = max(r, 1e-4);
    float kappa = (3.0 * r - r * r * r) / (1.0 - r * r);
    if (pc.variant == TOKSVIG_GODOT) {
        float add = min(0.75 / kappa, 0.16);
        return vec3(s.x + add, s.y + add, s.z);
    }
    float add = pc.variant == TOKSVIG_FILAMENT ? 2.0 / kappa : 1.0 / kappa;
    vec3 sig = sigma_parts(s);
    return sqrt_sigma(sig.x + add, sig.y + add, sig.z);
}

vec3 unit_or_up(vec3 v) {
    float len = length(v);
    return len > 1e-12 ? v / len : vec3(0.0, 0.0, 1.0);
}

// Eigenvector of the largest eigenvalue of symmetric m (cyclic Jacobi).
vec3 top_eigenvector(mat3 m) {
    float a[3][3];
    float v[3][3];
    for (int r = 0; r < 3; ++r) {
        for (int c = 0; c < 3; ++c) {
            a[r][c] = m[c][r];
            v[r][c] = r == c ? 1.0 : 0.0;
        }
    }
    for (int sweep = 0; sweep < 8; ++sweep) {
        // Diagonal already: the remaining sweeps would not rotate.
        if (abs(a[0][1]) < 1e-12 && abs(a[0][2]) < 1e-12 && abs(a[1][2]) < 1e-12) {
            break;
        }
        for (int pair = 0; pair < 3; ++pair) {
            int p = pair == 2 ? 1 : 0;
            int q = pair == 0 ? 1 : 2;
            if (abs(a[p][q]) < 1e-12) {
                continue;
            }
            float theta = 0.5 * (a[q][q] - a[p][p]) / a[p][q];
            float t = theta == 0.0 ? 1.0 : sign(theta) / (abs(theta) + sqrt(theta * theta + 1.0));
            float c = 1.0 / sqrt(t * t + 1.0);
            float s = t * c;
            for (int k = 0; k < 3; ++k) {
                float akp = a[k][p];
                float akq = a[k][q];
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for (int k = 0; k < 3; ++k) {
                float apk = a[p][k];
                float aqk = a[q][k];
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for (int k = 0; k < 3; ++k) {
                float vp = v[k][p];
                float vq = v[k][q];
                v[k][p] = c * vp - s * vq;
                v[k][q] = s * vp + c * vq;
            }
        }
    }
    int best = 0;
    for (int i = 1; i < 3; ++i) {
        if (a[i][i] > a[best][best]) {
            best = i;
        }
    }
    vec3 e = vec3(v[0][best], v[1][best], v[2][best]);
    return e.z < 0.0 ? -e : e;
}

void main() {
    uint i = gl_GlobalInvocationID.x;
    if (i >= pc.count) {
        return;
    }
    i += pc.base;
    vec4 p1 = normal[i];
    vec4 p2 = tensor[i];
    if (pc.filter_id == FILTER_TOKSVIG) {
        float r = min(length(p1.xyz), 1.0);
        normal[i] = vec4(unit_or_up(p1.xyz), p1.w);
        tensor[i] = vec4(project_tensor(toksvig_widen(p2.xyz, r)), 0.0);
    } else if (pc.filter_id == FILTER_ALBEDO) {
        normal[i] = vec4(unit_or_up(p1.xyz), p1.w);
    } else if (pc.filter_id == FILTER_LEAN) {
        float x = p1.x;
        float y = p1.y;
        float cxx = max(p1.z - x * x, 0.0);
        float cyy = max(p1.w - y * y, 0.0);
        float cxy = p2.x - x * y;
        normal[i] = vec4(unit_or_up(vec3(-x, -y, 1.0)), p2.y);
        tensor[i] = vec4(project_tensor(sqrt_sigma(2.0 * cxx, 2.0 * cyy, 2.0 * cxy)), 0.0);
    } else if (pc.filter_id == FILTER_SGGX) {
        mat3 m = mat3(vec3(p1.x, p2.x, p2.y), vec3(p2.x, p1.y, p2.z), vec3(p2.y, p2.z, p1.z));
        vec3 n = top_eigenvector(m);
        vec3 t;
        vec3 b;
        tangent_frame(n, t, b);
        float tt = max(dot(t, m * t), 0.0);
        float bb = max(dot(b, m * b), 0.0);
        float tb = dot(t, m * b);
        normal[i] = vec4(n, p1.w);
        tensor[i] = vec4(project_tensor(sqrt_sigma(tt, bb, tb)), 0.0);
    }
}
