// The texel layout shared by every mip kernel: three vec4 planes per level.
//   surface: (base color r, g, b in linear space, metallic)
//   normal:  (n.x, n.y, n.z unit, GL convention; height)
//   tensor:  (a, b, c, unused): roughness tensor S = [[a, c], [c, b]], alpha units
// Buffers are bound per band of rows; *_base is the element offset of the
// band's first texel inside the bound range.

// Footprint of output column/row `i` in a level of `src` texels whose next
// level has `dst` texels (dst = max(1, src / 2)): [2i, 2i + 2), and the last
// one also takes the odd remainder, so no source texel is dropped.
uvec2 footprint(uint i, uint src, uint dst) {
    uint first = 2u * i;
    uint end = (i + 1u == dst) ? src : first + 2u;
    return uvec2(min(first, src - 1u), end);
}
