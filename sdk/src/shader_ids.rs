// The numbers the GLSL kernels and Rust agree on, written once (see the
// module's doc in lib.rs). build.rs `include!`s this file, so it holds plain
// Rust without inner attributes or dependencies.

/// Constants of type `$ty`, and `$all` listing each with its name, in order.
macro_rules! shader_constants {
    ($ty:ty, $all:ident { $($(#[doc = $doc:literal])* $name:ident = $value:literal;)* }) => {
        $($(#[doc = $doc])* pub const $name: $ty = $value;)*
        #[allow(dead_code)]
        pub const $all: &[(&str, $ty)] = &[$((stringify!($name), $value)),*];
    };
}

shader_constants! { u32, ALL_SHADER_IDS {
    /// `filter_encode` / `filter_decode`: the box filter.
    FILTER_BOX = 0;
    /// Toksvig (variant below).
    FILTER_TOKSVIG = 1;
    /// LEAN mapping.
    FILTER_LEAN = 2;
    /// SGGX, linear averaging (variant below).
    FILTER_SGGX = 3;
    /// Box with each normal weighted by the texel's albedo.
    FILTER_ALBEDO = 4;
    /// SGGX variants: the matrices as Heitz et al. define them.
    SGGX_LINEAR = 0;
    /// The normal's outer product weighted twice.
    SGGX_WEIGHTED = 1;
    /// Toksvig variants: Filament's roughness prefilter.
    TOKSVIG_FILAMENT = 0;
    /// Godot's.
    TOKSVIG_GODOT = 1;
    /// EA's texturesets.
    TOKSVIG_EA = 2;
    /// The BRDF models of `brdf.glsl`.
    BRDF_GGX = 0;
    BRDF_BECKMANN = 1;
    BRDF_ASHIKHMIN_SHIRLEY = 2;
}}

shader_constants! { f32, ALL_SHADER_FLOATS {
    /// Height of the material plane per unit of height-map value around 0.5
    /// (`material::displacement`): the renderers' geometry and MIPNet's h' input.
    HEIGHT_SCALE = 0.01;
    /// The albedo-weighted filter's least weight of a normal, so that a
    /// footprint of black texels keeps its box normal.
    ALBEDO_WEIGHT_FLOOR = 1e-4;
    /// The BT.709 luminance weights of linear R, G and B.
    LUMA_R = 0.2126;
    LUMA_G = 0.7152;
    LUMA_B = 0.0722;
}}
