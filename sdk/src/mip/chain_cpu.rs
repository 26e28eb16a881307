//! CPU reference of the mip chain (rayon over rows): encode level 0, average
//! the planes over each footprint, decode every level.

use rayon::prelude::*;

use super::encoding::{decode_in_place, encode, Texel};
use super::planes::{pack_into, texels, unpack_plane, PLANES};
use super::{footprint, Filter};
use crate::material::{is_last_level, next_level_size, Material};

/// Three planes of `width * height` texels.
pub type Planes = [Vec<[f32; 4]>; 3];

/// The next level of `src` (`width x height`): the footprint mean of every
/// plane; with `renormalise` (the box filter), plane 1's xyz is made unit.
pub fn downsample_cpu(src: &Planes, width: u32, height: u32, renormalise: bool) -> Planes {
    downsample_rows(width, height, renormalise, |y, out| {
        out.extend(texel_run(src, row(y, width)));
    })
}

/// The texels of `planes` in `run`, each with its three planes.
fn texel_run(planes: &Planes, run: std::ops::Range<usize>) -> impl Iterator<Item = Texel> + '_ {
    let [p0, p1, p2] = planes.each_ref().map(|p| &p[run.clone()]);
    p0.iter().zip(p1).zip(p2).map(|((a, b), c)| [*a, *b, *c])
}

/// The texel indices of row `y` of a level `width` texels wide.
fn row(y: u32, width: u32) -> std::ops::Range<usize> {
    let (y, width) = (y as usize, width as usize);
    y * width..(y + 1) * width
}

/// The next level of a `width x height` level whose row y `source(y, out)`
/// appends to `out`, as [`downsample_cpu`]. A level need not exist as
/// planes to be averaged, so a filter's encoded level 0 never has to: only
/// the rows under one output row at a time do.
fn downsample_rows(
    width: u32,
    height: u32,
    renormalise: bool,
    source: impl Fn(u32, &mut Vec<Texel>) + Sync,
) -> Planes {
    let (w, h) = next_level_size(width, height);
    let n = w as usize * h as usize;
    let mut out: Planes = [vec![[0.0; 4]; n], vec![[0.0; 4]; n], vec![[0.0; 4]; n]];
    let [o0, o1, o2] = &mut out;
    let rows = o0
        .par_chunks_mut(w as usize)
        .zip(o1.par_chunks_mut(w as usize))
        .zip(o2.par_chunks_mut(w as usize));
    rows.enumerate()
        .for_each_init(Vec::new, |src, (y, ((r0, r1), r2))| {
            let (y0, y1) = footprint(y as u32, height, h);
            src.clear();
            for sy in y0..y1 {
                source(sy, src);
            }
            for x in 0..w {
                let (x0, x1) = footprint(x, width, w);
                let mut t = [[0.0f32; 4]; 3];
                for sy in 0..y1 - y0 {
                    for sx in x0..x1 {
                        let s = src[(sy * width + sx) as usize];
                        for p in 0..3 {
                            for k in 0..4 {
                                t[p][k] += s[p][k];
                            }
                        }
                    }
                }
                let inv = 1.0 / ((x1 - x0) * (y1 - y0)) as f32;
                t = t.map(|v| v.map(|c| c * inv));
                if renormalise {
                    let nn = t[1];
                    let len = (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]).sqrt();
                    t[1] = if len > 1e-12 {
                        [nn[0] / len, nn[1] / len, nn[2] / len, nn[3]]
                    } else {
                        [0.0, 0.0, 1.0, nn[3]]
                    };
                }
                let x = x as usize;
                (r0[x], r1[x], r2[x]) = (t[0], t[1], t[2]);
            }
        });
    out
}

/// Texels one thread takes at a time in [`map_texels`].
const RUN: usize = 1024;

/// Applies `f` to every texel in place, to runs of [`RUN`] texels.
fn map_texels(planes: &mut Planes, f: impl Fn(&mut [Texel]) + Sync) {
    let [p0, p1, p2] = planes;
    p0.par_chunks_mut(RUN)
        .zip(p1.par_chunks_mut(RUN))
        .zip(p2.par_chunks_mut(RUN))
        .for_each_init(Vec::new, |texels, ((a, b), c)| {
            texels.clear();
            texels.extend(a.iter().zip(&*b).zip(&*c).map(|((a, b), c)| [*a, *b, *c]));
            f(texels);
            for (t, ((a, b), c)) in texels
                .iter()
                .zip(a.iter_mut().zip(b.iter_mut()).zip(c.iter_mut()))
            {
                [*a, *b, *c] = *t;
            }
        });
}

/// The three-plane layout of a material (see shaders/texel.glsl).
pub fn to_planes(m: &Material) -> Planes {
    let n = m.texels();
    let (mut s, mut nn, mut t) = (vec![[0.0; 4]; n], vec![[0.0; 4]; n], vec![[0.0; 4]; n]);
    pack_into(m, &mut s, &mut nn, &mut t);
    [s, nn, t]
}

fn to_material(width: u32, height: u32, planes: &Planes) -> Material {
    let mut m = Material {
        width,
        height,
        base_color: vec![],
        normal: vec![],
        roughness: vec![],
        metallic: vec![],
        height_map: vec![],
        occlusion: vec![],
    };
    for (p, plane) in PLANES.into_iter().enumerate() {
        unpack_plane(&mut m, plane, &planes[p]);
    }
    m
}

/// One level of a filter's chain as the planes it averages: the filter's
/// linear encoding of the texels (box: the texels themselves). The next
/// level is the footprint mean of these planes, so this is all the coarser
/// levels need: a band of a map hands it on to the levels it cannot reach.
#[derive(Clone, Debug)]
pub struct EncodedLevel {
    pub filter: Filter,
    pub width: u32,
    pub height: u32,
    pub planes: Planes,
}

impl EncodedLevel {
    /// Level 0 of `filter`'s chain of `m`.
    pub fn of(filter: Filter, m: &Material) -> Self {
        let mut planes = to_planes(m);
        if filter != Filter::Box {
            map_texels(&mut planes, |ts| {
                ts.iter_mut().for_each(|t| *t = encode(filter, *t))
            });
        }
        EncodedLevel {
            filter,
            width: m.width,
            height: m.height,
            planes,
        }
    }

    /// Level 1 of `filter`'s chain of `m`: the texels are encoded as they
    /// are averaged, so level 0's encoding is never stored.
    pub fn level1(filter: Filter, m: &Material) -> Self {
        let (width, height) = next_level_size(m.width, m.height);
        EncodedLevel {
            filter,
            width,
            height,
            planes: downsample_rows(m.width, m.height, filter == Filter::Box, |y, out| {
                let first = out.len();
                out.extend(row(y, m.width).map(|i| texels(m, i)));
                if filter != Filter::Box {
                    out[first..]
                        .iter_mut()
                        .for_each(|t| *t = encode(filter, *t));
                }
            }),
        }
    }

    /// Level `k` of `filter`'s chain of `m`.
    pub fn at_level(filter: Filter, m: &Material, k: usize) -> Self {
        if k == 0 {
            return Self::of(filter, m);
        }
        (1..k).fold(Self::level1(filter, m), |level, _| level.next())
    }

    /// The next level (box renormalises its mean normals).
    pub fn next(&self) -> Self {
        let (width, height) = next_level_size(self.width, self.height);
        EncodedLevel {
            filter: self.filter,
            width,
            height,
            planes: downsample_cpu(
                &self.planes,
                self.width,
                self.height,
                self.filter == Filter::Box,
            ),
        }
    }

    /// The level's texels, decoded.
    pub fn decode(&self) -> Material {
        if self.filter == Filter::Box {
            return to_material(self.width, self.height, &self.planes);
        }
        to_material(self.width, self.height, &self.decoded_planes())
    }

    /// The level's texels, decoded, in the three-plane layout.
    pub fn decoded_planes(&self) -> Planes {
        let mut decoded = self.planes.clone();
        if self.filter != Filter::Box {
            map_texels(&mut decoded, |ts| decode_in_place(self.filter, ts));
        }
        decoded
    }

    /// The levels after this one down to 1x1, decoded.
    pub fn coarser_levels(&self) -> Vec<Material> {
        self.next_if_any()
            .map(Self::and_coarser)
            .unwrap_or_default()
    }

    /// This level and the coarser ones down to 1x1, decoded.
    fn and_coarser(self) -> Vec<Material> {
        let mut levels = vec![];
        let mut level = Some(self);
        while let Some(l) = level {
            levels.push(l.decode());
            level = l.next_if_any();
        }
        levels
    }

    fn next_if_any(&self) -> Option<Self> {
        (!is_last_level(self.width, self.height)).then(|| self.next())
    }

    /// The level of a map cut into bands of full rows, from the same level
    /// of each band, top band first.
    pub fn stack(bands: Vec<EncodedLevel>) -> Option<Self> {
        let mut bands = bands.into_iter();
        let mut whole = bands.next()?;
        for band in bands {
            whole.height += band.height;
            for (plane, rows) in whole.planes.iter_mut().zip(band.planes) {
                plane.extend(rows);
            }
        }
        Some(whole)
    }
}

/// The whole chain of `level0` by `filter`, down to 1x1, level 0 included.
pub fn pyramid_cpu(filter: Filter, level0: &Material) -> Vec<Material> {
    chain_cpu(filter, level0.clone())
}

/// The whole chain of `level0` by `filter`, down to 1x1, with `level0`
/// itself as level 0: a caller done with its material saves a copy of the
/// largest level.
pub fn chain_cpu(filter: Filter, level0: Material) -> Vec<Material> {
    let coarser = if is_last_level(level0.width, level0.height) {
        vec![]
    } else {
        EncodedLevel::level1(filter, &level0).and_coarser()
    };
    std::iter::once(level0).chain(coarser).collect()
}
