//! Deferred shading: a visible sample's colour from its triangle's material and normals at
//! its perspective-correct weights. One sample a pixel, rows go in runs of samples of one
//! triangle, gathered once per run and interpolated eight samples at a time in SIMD lanes;
//! the general path shades sample by sample with the same operations.

use super::background::AcrossRows;
use super::band::Band;
use super::depth::HitId;
use super::round::to_byte;
use super::sample::bilinear;
use super::setup::Setup;
use super::{Material, Shading};
use crate::render::lighting::{bytes, light_sample, LitSamples, LANES};
use image::RgbImage;
use wide::f32x8;

/// A triangle's surface as its shading needs it, gathered from its mesh once for a run of
/// samples that show it ([`Band::triangle_shading`]), in single precision as the shading
/// is.
pub(super) struct TriangleShading<'a> {
    pub(super) setup: &'a Setup,
    pub(super) base: BaseColour<'a>,
    /// The three vertices' normals; `None` for an unlit mesh.
    pub(super) normals: Option<[[f32; 3]; 3]>,
}

/// A triangle's material at its three vertices.
#[derive(Clone, Copy)]
pub(super) enum BaseColour<'a> {
    Flat([f32; 3]),
    Vertex([[f32; 3]; 3]),
    Textured {
        texture: &'a RgbImage,
        /// The vertices' uvs in texels (u times the texture's width, v its height), so
        /// that a sample's texel position is the weighted sum, no scaling per sample.
        texels: [[f32; 2]; 3],
    },
}

impl BaseColour<'_> {
    /// The material's colour at perspective-correct weights `l`.
    #[inline(always)]
    fn at(&self, l: [f32; 3]) -> [f32; 3] {
        match *self {
            BaseColour::Flat(c) => c,
            BaseColour::Vertex(cs) => vertex_colour(&cs, l),
            BaseColour::Textured { texture, texels } => texture_colour(texture, &texels, l),
        }
    }
}

/// The vertex colours `cs` mixed by weights `l`.
#[inline(always)]
pub(super) fn vertex_colour(cs: &[[f32; 3]; 3], l: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|k| l[0] * cs[0][k] + l[1] * cs[1][k] + l[2] * cs[2][k])
}

/// `texture` sampled bilinearly at the texel position the weights `l` give the vertices'
/// texel positions `texels`.
#[inline(always)]
pub(super) fn texture_colour(texture: &RgbImage, texels: &[[f32; 2]; 3], l: [f32; 3]) -> [f32; 3] {
    let x = l[0] * texels[0][0] + l[1] * texels[1][0] + l[2] * texels[2][0];
    let y = l[0] * texels[0][1] + l[1] * texels[1][1] + l[2] * texels[2][1];
    bilinear(texture, x, y)
}

/// [`interpolate_normal`] of eight samples' weights `l`, lane by lane.
#[inline(always)]
pub(super) fn interpolate_normal_lanes(ns: &[[f32; 3]; 3], l: &[f32x8; 3]) -> [f32x8; 3] {
    let axis = |k: usize| {
        f32x8::splat(ns[0][k]) * l[0]
            + f32x8::splat(ns[1][k]) * l[1]
            + f32x8::splat(ns[2][k]) * l[2]
    };
    [axis(0), axis(1), axis(2)]
}

/// [`vertex_colour`] of eight samples' weights `l`, lane by lane.
#[inline(always)]
pub(super) fn vertex_colour_lanes(cs: &[[f32; 3]; 3], l: &[f32x8; 3]) -> [f32x8; 3] {
    let channel = |k: usize| {
        l[0] * f32x8::splat(cs[0][k])
            + l[1] * f32x8::splat(cs[1][k])
            + l[2] * f32x8::splat(cs[2][k])
    };
    [channel(0), channel(1), channel(2)]
}

/// [`texture_colour`] of the first `count` of eight samples' weights `l` (the texel
/// positions lane by lane, the bilinear lookups one by one; later lanes are black).
#[inline(always)]
pub(super) fn texture_colour_lanes(
    texture: &RgbImage,
    texels: &[[f32; 2]; 3],
    l: &[f32x8; 3],
    count: usize,
) -> [f32x8; 3] {
    let at = |k: usize| {
        (l[0] * f32x8::splat(texels[0][k])
            + l[1] * f32x8::splat(texels[1][k])
            + l[2] * f32x8::splat(texels[2][k]))
        .to_array()
    };
    let (x, y) = (at(0), at(1));
    let mut c = [[0f32; LANES]; 3];
    for j in 0..count.min(LANES) {
        let [r, g, b] = bilinear(texture, x[j], y[j]);
        c[0][j] = r;
        c[1][j] = g;
        c[2][j] = b;
    }
    [f32x8::new(c[0]), f32x8::new(c[1]), f32x8::new(c[2])]
}

/// The vertex normals `ns` mixed by weights `l` (not normalised).
#[inline(always)]
pub(super) fn interpolate_normal(ns: &[[f32; 3]; 3], l: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|k| ns[0][k] * l[0] + ns[1][k] * l[1] + ns[2][k] * l[2])
}

/// A run of samples of one row, from sample column `first` to `end` (exclusive), on the
/// sample row whose centre is at `py`.
#[derive(Clone, Copy)]
pub(super) struct RowRun {
    first: usize,
    end: usize,
    py: f64,
}

impl Band<'_> {
    /// The deferred shading of a one-sample-a-pixel band whose depth pass left `zbuf`
    /// (the frame's depths) and `ids`: no averaging to do. Each row is walked in runs of
    /// samples showing the same triangle (or the background), so what a triangle's
    /// shading needs is gathered once per run rather than once per sample; the lit
    /// samples are then lit together ([`LitSamples`]). The arithmetic per sample is the
    /// general path's.
    pub(super) fn resolve_by_runs(
        &self,
        zbuf: &[f64],
        ids: &[HitId],
        across: &mut AcrossRows,
        lit: &mut LitSamples,
        color_out: &mut [u8],
    ) {
        let sw = self.width as usize;
        for row in 0..self.rows as usize {
            let (zrow, idrow) = (&zbuf[row * sw..][..sw], &ids[row * sw..][..sw]);
            let py = (self.first_row as usize + row) as f64 + 0.5;
            let out = &mut color_out[row * sw * 3..][..sw * 3];
            let taps = self.background_rows(row)[0];
            lit.start_row(sw);
            let mut col = 0;
            while col < sw {
                let start = col;
                if zrow[col] == f64::INFINITY {
                    while col < sw && zrow[col] == f64::INFINITY {
                        col += 1;
                    }
                    self.background_run(start, taps, across, &mut out[start * 3..col * 3]);
                } else {
                    let id = idrow[col];
                    while col < sw && zrow[col] != f64::INFINITY && idrow[col] == id {
                        col += 1;
                    }
                    self.gather_run(
                        id,
                        RowRun {
                            first: start,
                            end: col,
                            py,
                        },
                        out,
                        lit,
                    );
                }
            }
            lit.light_into(self.lights, out);
        }
    }

    /// The deferred shading of a band whose depth pass left `zbuf` and `ids` (at any
    /// number of samples a pixel), sample by sample: the general path.
    #[inline]
    pub(super) fn resolve_by_sample(
        &self,
        zbuf: &[f64],
        ids: &[HitId],
        color_out: &mut [u8],
        depth_out: &mut [f64],
    ) {
        // Deferred shading: only the sample's final surface is shaded, once, and the
        // background only where no surface landed (a photo's head covers half the frame);
        // then the box average of each pixel's samples.
        let ss = self.ss as usize;
        let sw = self.width as usize * ss;
        let y0 = self.first_row as usize * ss;
        let n = (ss * ss) as f32;
        let width = self.width as usize;
        for row in 0..self.rows as usize {
            let background_rows = self.background_rows(row);
            for col in 0..width {
                let mut sum = [0f32; 3];
                let mut near = f64::INFINITY;
                for (sy, &bg_row) in background_rows.iter().take(ss).enumerate() {
                    let srow = row * ss + sy;
                    for sx in 0..ss {
                        let scol = col * ss + sx;
                        let i = srow * sw + scol;
                        // Infinity is the reset depth: no triangle won this sample.
                        let c = if zbuf[i] == f64::INFINITY {
                            self.background(scol, bg_row)
                        } else {
                            let [mi, ti] = ids[i];
                            let py = (y0 + srow) as f64 + 0.5;
                            self.shade_sample(mi, ti, scol as f64 + 0.5, py)
                        };
                        for k in 0..3 {
                            sum[k] += c[k];
                        }
                        near = near.min(zbuf[i]);
                    }
                }
                let o = row * width + col;
                for k in 0..3 {
                    color_out[o * 3 + k] = to_byte(sum[k] / n);
                }
                depth_out[o] = near;
            }
        }
    }

    /// The samples of `run` that all show triangle `id`: a lit triangle's go into `lit` with
    /// their normal and colour, an unlit one's are written as bytes into the row's `out`.
    pub(super) fn gather_run(
        &self,
        [mi, ti]: HitId,
        run: RowRun,
        out: &mut [u8],
        lit: &mut LitSamples,
    ) {
        let RowRun { first, end, .. } = run;
        let Some(t) = self.triangle_shading(mi, ti) else {
            out[first * 3..end * 3].fill(0);
            return;
        };
        // The material is matched once per run, not per sample: each arm is its own loop.
        match t.base {
            BaseColour::Flat(c) => {
                let c = c.map(f32x8::splat);
                self.gather_run_with(&t, run, out, lit, |_, _| c)
            }
            BaseColour::Vertex(cs) => {
                self.gather_run_with(&t, run, out, lit, |l, _| vertex_colour_lanes(&cs, l))
            }
            BaseColour::Textured { texture, texels } => {
                self.gather_run_with(&t, run, out, lit, |l, count| {
                    texture_colour_lanes(texture, &texels, l, count)
                })
            }
        }
    }

    /// [`Band::gather_run`] with the material's colour at the weights `l` of eight
    /// samples (the first `count` of them real) given by `base`. The screen weights are
    /// exact at the run's first sample and stepped along it (three additions a sample
    /// instead of three edge functions, drifting by ~1e-13 of a weight over a row, far
    /// below what the f32 shading resolves); the rest is done eight samples at a time, each
    /// lane going through the per-sample path's operations.
    #[inline(always)]
    pub(super) fn gather_run_with(
        &self,
        t: &TriangleShading,
        RowRun { first, end, py }: RowRun,
        out: &mut [u8],
        lit: &mut LitSamples,
        base: impl Fn(&[f32x8; 3], usize) -> [f32x8; 3],
    ) {
        let s = t.setup;
        let mut b = s.barycentrics(first as f64 + 0.5, py);
        let flip = if s.front_facing { 1.0 } else { -1.0 };
        let mut col = first;
        while col < end {
            let count = LANES.min(end - col);
            let mut w = [[0f32; LANES]; 3];
            // Lane `j` of each of the three weights' arrays.
            #[allow(clippy::needless_range_loop)]
            for j in 0..count {
                let l = s.perspective(b);
                b = [b[0] + s.step[0], b[1] + s.step[1], b[2] + s.step[2]];
                w[0][j] = l[0] as f32;
                w[1][j] = l[1] as f32;
                w[2][j] = l[2] as f32;
            }
            let l = [f32x8::new(w[0]), f32x8::new(w[1]), f32x8::new(w[2])];
            let c = base(&l, count);
            match &t.normals {
                Some(ns) => {
                    lit.push_lanes(col * 3, count, interpolate_normal_lanes(ns, &l), c, flip)
                }
                None => {
                    let (r, g, b) = (bytes(c[0]), bytes(c[1]), bytes(c[2]));
                    for (j, px) in out[col * 3..(col + count) * 3]
                        .chunks_exact_mut(3)
                        .enumerate()
                    {
                        px.copy_from_slice(&[r[j], g[j], b[j]]);
                    }
                }
            }
            col += count;
        }
    }

    /// The shaded colour of triangle `ti` of mesh `mi` at sample (px, py).
    #[inline]
    pub(super) fn shade_sample(&self, mi: u32, ti: u32, px: f64, py: f64) -> [f32; 3] {
        match self.triangle_shading(mi, ti) {
            Some(t) => self.shade(&t, px, py),
            None => [0.0; 3],
        }
    }

    /// What shading triangle `ti` of mesh `mi` needs, gathered from its mesh; `None` for a
    /// triangle that was not drawn.
    #[inline(always)]
    pub(super) fn triangle_shading(&self, mi: u32, ti: u32) -> Option<TriangleShading<'_>> {
        let p = self.prepared.get(mi as usize)?;
        let s = p.setups.get(ti as usize)?.as_ref()?;
        let idx = p.mesh.triangles.get(ti as usize)?.map(|i| i as usize);
        let base = match p.mesh.material {
            Material::Flat(c) => BaseColour::Flat(c.map(f32::from)),
            Material::VertexColours(cs) => BaseColour::Vertex(idx.map(|i| cs[i].map(f32::from))),
            Material::Textured { texture, uvs } => {
                let (w, h) = (f64::from(texture.width()), f64::from(texture.height()));
                BaseColour::Textured {
                    texture,
                    texels: idx.map(|i| [(uvs[i][0] * w) as f32, (uvs[i][1] * h) as f32]),
                }
            }
        };
        let normals = match p.mesh.shading {
            Shading::Lit => Some(idx.map(|i| {
                let n = &p.normals[i];
                [n.x as f32, n.y as f32, n.z as f32]
            })),
            Shading::Unlit => None,
        };
        Some(TriangleShading {
            setup: s,
            base,
            normals,
        })
    }

    /// The shaded colour of triangle `t` at sample (px, py).
    #[inline(always)]
    pub(super) fn shade(&self, t: &TriangleShading, px: f64, py: f64) -> [f32; 3] {
        let s = t.setup;
        let l = s.perspective(s.barycentrics(px, py)).map(|w| w as f32);
        self.lit(t, l, t.base.at(l))
    }

    /// Colour `base` of triangle `t` at weights `l`, lit if its mesh is.
    #[inline(always)]
    pub(super) fn lit(&self, t: &TriangleShading, l: [f32; 3], base: [f32; 3]) -> [f32; 3] {
        let Some(ns) = &t.normals else {
            return base;
        };
        // Two-sided lighting: the inside of the open mask is lit as seen.
        let flip = if t.setup.front_facing { 1.0 } else { -1.0 };
        light_sample(self.lights, interpolate_normal(ns, l), flip, base)
    }
}
