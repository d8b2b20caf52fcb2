//! What shows where no triangle landed: one colour, or an image stretched to the frame and
//! sampled bilinearly, its source rows stretched across the frame once and shared by the
//! sample rows that use them.

use super::band::Band;
use super::round::to_byte;
use super::sample::{lerp2, lerp4, lerp_taps};
use super::{Background, MAX_SUPERSAMPLE};
use crate::render::lighting::mix_into_bytes;

/// An image background's source rows interpolated across the frame's sample columns
/// ([`lerp2`] at each column's taps), the two most recently used, keyed by the row's byte
/// offset. Bilinear filtering mixes two such rows, and with the backdrop at a fraction of
/// the frame's size consecutive sample rows share their source rows: each row is
/// stretched once for all of them, not twice per sample, with the same values.
#[derive(Default)]
pub(super) struct AcrossRows {
    /// The channels of each stretched row one after another (r, g, b of the first column,
    /// then the second's...), flat so that mixing two rows is one loop over plain floats,
    /// which the compiler vectorises.
    pub(super) rows: [(Option<usize>, Vec<f32>); 2],
}

impl AcrossRows {
    /// The stretched source rows at byte offsets `a` and `b` of `raw` (for the sample
    /// columns' taps `columns`), made if not held.
    pub(super) fn get(
        &mut self,
        raw: &[u8],
        columns: &[(usize, usize, f32)],
        a: usize,
        b: usize,
    ) -> (&[f32], &[f32]) {
        for (want, other) in [(a, b), (b, a)] {
            if self.rows.iter().any(|(held, _)| *held == Some(want)) {
                continue;
            }
            // Into the slot that does not hold the other row wanted.
            let slot = usize::from(self.rows[0].0 == Some(other));
            let (held, across) = &mut self.rows[slot];
            across.clear();
            across.extend(
                columns
                    .iter()
                    .flat_map(|&(left, right, ax)| lerp2(raw, want, [left, right], ax)),
            );
            *held = Some(want);
        }
        let slot = |want: usize| usize::from(self.rows[0].0 != Some(want));
        (&self.rows[slot(a)].1, &self.rows[slot(b)].1)
    }
}

impl Band<'_> {
    /// An image background's vertical taps (top and bottom byte offsets, weight) for each
    /// sample row of the band's output row `row`.
    #[inline]
    pub(super) fn background_rows(
        &self,
        row: usize,
    ) -> [(usize, usize, f32); MAX_SUPERSAMPLE as usize] {
        let mut taps = [(0usize, 0usize, 0f32); MAX_SUPERSAMPLE as usize];
        if let Background::Image(img) = &self.settings.background {
            let ss = self.ss as usize;
            let y0 = self.first_row as usize * ss;
            let ky = f64::from(img.height()) / f64::from(self.height);
            let stride = img.width() as usize * 3;
            for (sy, t) in taps.iter_mut().take(ss).enumerate() {
                let y = ((y0 + row * ss + sy) as f64 + 0.5) / f64::from(self.ss) * ky;
                let (a, b, w) = lerp_taps(y, i64::from(img.height()));
                *t = (a * stride, b * stride, w);
            }
        }
        taps
    }

    /// The background's colour at sample column `scol` of a sample row with image taps
    /// `(top, bottom, weight)`.
    #[inline]
    pub(super) fn background(
        &self,
        scol: usize,
        (top, bottom, ay): (usize, usize, f32),
    ) -> [f32; 3] {
        match &self.settings.background {
            Background::Colour(c) => c.map(f32::from),
            Background::Image(img) => {
                let (left, right, ax) = self.background_columns[scol];
                lerp4(img.as_raw(), [top, bottom], [left, right], ax, ay)
            }
        }
    }

    /// The background of the samples of one row from sample column `first` on, written
    /// as bytes into `out` (three per sample), as [`Band::background`] colours them.
    /// An image background's rows come stretched from `across` ([`AcrossRows`]).
    #[inline]
    pub(super) fn background_run(
        &self,
        first: usize,
        (top, bottom, ay): (usize, usize, f32),
        across: &mut AcrossRows,
        out: &mut [u8],
    ) {
        match &self.settings.background {
            Background::Colour(c) => {
                let c = c.map(|x| to_byte(f32::from(x)));
                for px in out.chunks_exact_mut(3) {
                    px.copy_from_slice(&c);
                }
            }
            Background::Image(img) => {
                let (top, bottom) = across.get(img.as_raw(), self.background_columns, top, bottom);
                // Channel by channel, what `mix_rows` does per pixel (the same bytes).
                mix_into_bytes(&top[first * 3..], &bottom[first * 3..], ay, out);
            }
        }
    }
}
