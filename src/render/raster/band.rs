//! One band of output rows: its depth pass over the triangles binned to it, then the
//! deferred shading of each sample's final surface and the box average of each pixel.
//! Bands own disjoint slices of the image, so the result does not depend on scheduling.

use super::background::AcrossRows;
use super::depth::{DepthTarget, HitId};
use super::setup::Prepared;
use super::RenderSettings;
use super::Resolve;
use crate::render::lighting::{LitSamples, ResolvedLights};

/// One band of output rows and what it needs.
pub(super) struct Band<'a> {
    pub(super) first_row: u32,
    pub(super) rows: u32,
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) ss: u32,
    pub(super) settings: &'a RenderSettings,
    pub(super) lights: &'a ResolvedLights,
    pub(super) prepared: &'a [Prepared<'a>],
    /// Per sample column, an image background's two byte offsets and weight.
    pub(super) background_columns: &'a [(usize, usize, f32)],
    /// How the visible samples are shaded (runs apply only at one sample a pixel).
    pub(super) resolve: Resolve,
}

/// A band's depth and hit per sample, kept between the bands one job renders.
#[derive(Default)]
pub(super) struct SampleBuffers {
    pub(super) zbuf: Vec<f64>,
    pub(super) ids: Vec<HitId>,
    /// The image background's rows last stretched across the frame.
    pub(super) across: AcrossRows,
    /// The lit samples of the row being shaded (one sample a pixel).
    pub(super) lit: LitSamples,
}

impl Band<'_> {
    /// Renders the band: the depth pass of the triangles in `bin`, then the shading of
    /// what won, into the band's rows of the frame (`color_out`, `depth_out`).
    pub(super) fn run(
        &self,
        bin: &[(u32, u32)],
        color_out: &mut [u8],
        depth_out: &mut [f64],
        buffers: &mut SampleBuffers,
    ) {
        let ss = self.ss as usize;
        let sw = self.width as usize * ss;
        let sh = self.rows as usize * ss;
        let y0 = self.first_row as usize * ss;
        let SampleBuffers {
            zbuf,
            ids,
            across,
            lit,
        } = buffers;
        // Only the depths are reset: a sample's id is read only where a triangle won its
        // depth test in this band (a finite depth), so stale ids from the job's previous
        // band are never seen, and a band's reset costs half the memory traffic.
        if ids.len() < sw * sh {
            ids.resize(sw * sh, [0, 0]);
        }
        if ss == 1 && self.resolve == Resolve::ByRuns {
            // One sample a pixel (the synthetic photos): the samples' depths are the
            // frame's, so the depth pass writes them in place (no band buffer to copy).
            depth_out.fill(f64::INFINITY);
            let mut target = DepthTarget {
                ids,
                zbuf: depth_out,
                sw,
                sh,
                y0,
            };
            for &(mi, ti) in bin {
                self.raster_triangle(mi, ti, &mut target);
            }
            self.resolve_by_runs(depth_out, ids, across, lit, color_out);
            return;
        }
        zbuf.clear();
        zbuf.resize(sw * sh, f64::INFINITY);
        let mut target = DepthTarget {
            ids,
            zbuf,
            sw,
            sh,
            y0,
        };
        for &(mi, ti) in bin {
            self.raster_triangle(mi, ti, &mut target);
        }
        self.resolve_by_sample(zbuf, ids, color_out, depth_out);
    }
}
