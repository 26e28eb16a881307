// Shared maths of the morph pass (sdk/src/morph/pass_cpu.rs is the CPU
// reference of every function here).

// Samples per color LUT (sdk/src/morph/color.rs LUT_SIZE).
const uint LUT_SIZE = 16385u;

// The four texels and weights of a bilinear sample at p in [0, 1]^2 of a
// w x h plane, wrapping. Columns wrap by index; rows come from a bound
// window of `rows` rows whose first is unwrapped row `origin` (the plane is
// stored with wrapped copies of its rows above and below) and whose first
// texel is element `base` of the binding.
struct Taps {
    uint i00, i10, i01, i11;
    vec2 t;
};

struct Window {
    int origin;
    uint base;
    uint rows;
};

uint wrap_index(float x, uint n) {
    int i = int(x) % int(n);
    return uint(i < 0 ? i + int(n) : i);
}

uint window_row(Window win, float y) {
    return uint(clamp(int(y) - win.origin, 0, int(win.rows) - 1));
}

Taps taps(uint w, Window win, vec2 p, uint h) {
    float u = p.x * float(w) - 0.5;
    float v = p.y * float(h) - 0.5;
    float x0 = floor(u);
    float y0 = floor(v);
    uint xa = wrap_index(x0, w), xb = wrap_index(x0 + 1.0, w);
    uint ya = win.base + window_row(win, y0) * w, yb = win.base + window_row(win, y0 + 1.0) * w;
    return Taps(ya + xa, ya + xb, yb + xa, yb + xb, vec2(u - x0, v - y0));
}

// The same sample of a whole, unpadded plane, its rows wrapping by index.
Taps taps_wrap(uint w, uint h, vec2 p) {
    float u = p.x * float(w) - 0.5;
    float v = p.y * float(h) - 0.5;
    float x0 = floor(u);
    float y0 = floor(v);
    uint xa = wrap_index(x0, w), xb = wrap_index(x0 + 1.0, w);
    uint ya = wrap_index(y0, h) * w, yb = wrap_index(y0 + 1.0, h) * w;
    return Taps(ya + xa, ya + xb, yb + xa, yb + xb, vec2(u - x0, v - y0));
}

vec4 bilerp(Taps k, vec4 a, vec4 b, vec4 c, vec4 d) {
    vec4 top = a + k.t.x * (b - a);
    vec4 bottom = c + k.t.x * (d - c);
    return top + k.t.y * (bottom - top);
}

#define SAMPLE(buf, k) bilerp(k, buf[k.i00], buf[k.i10], buf[k.i01], buf[k.i11])

// R v, R the rotation that takes +z to the unit vector n.
vec3 rotate_from_z(vec3 n, vec3 v) {
    float s = 1.0 / (1.0 + n.z);
    float xx = n.x * n.x * s, xy = n.x * n.y * s, yy = n.y * n.y * s;
    return vec3((1.0 - xx) * v.x - xy * v.y + n.x * v.z, -xy * v.x + (1.0 - yy) * v.y + n.y * v.z, -n.x * v.x - n.y * v.y + n.z * v.z);
}

vec3 normalize_or_z(vec3 v) {
    float l = length(v);
    return l > 0.0 && !isinf(l) ? v / l : vec3(0.0, 0.0, 1.0);
}
