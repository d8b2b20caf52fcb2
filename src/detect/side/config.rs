//! The side detector's tunables ([`ProfileConfig`]) and how it places the pupil
//! ([`SidePupil`]). Lengths are fractions of the working image's height unless stated, so
//! one configuration serves any photo size; the evidence behind the tuned values is in
//! `docs/tuning.md`.

use super::facing::FacingConfig;

/// Tunables of the side detector. Lengths are fractions of the working image's height
/// unless stated.
#[derive(Clone, Debug, PartialEq)]
pub struct ProfileConfig {
    /// Smallest colour distance (0..441 in RGB) that can separate head from background; the
    /// threshold is otherwise [`Self::border_margin`] backdrop spreads. Six: a few grey
    /// levels per channel, an 8-bit photo's quantisation and compression noise.
    pub min_contrast: f64,
    /// Smallest fraction of the image the silhouette must cover to be a head.
    pub min_area: f64,
    /// Least smoothing of the background-distance image, pixels (anti-aliasing only).
    pub texture_sigma: f64,
    /// Backdrop grain (median colour distance from the smooth model, 0..441) per extra
    /// pixel of smoothing: averages a mottled backdrop out before thresholding.
    pub grain_per_sigma: f64,
    /// Most smoothing, pixels: beyond it the lips' relief is blurred away.
    pub max_texture_sigma: f64,
    /// Shortest foreground run (pixels) that counts as the outline, so specks and hairs
    /// off the head do not.
    pub min_run: usize,
    /// Widest protrusion (rows, as a fraction of the height) taken off the outline as a
    /// thin thing stuck to the head ([`super::despike`]): 1.2%, above a wall's grout line or
    /// a wisp of hair (well under 1%) and far below a lip (3 to 4% of a head-and-shoulders
    /// photo, and a lip's round top loses under a pixel to a window this wide).
    pub spike_rows: f64,
    /// Least height (outward, as a fraction of the height) of a protrusion so removed: 0.8%,
    /// a few pixels, above the lips' bumps over so few rows and the edge's noise.
    pub spike_depth: f64,
    /// Smoothing of the profile curve: ~0.4% of the height, a pixel or two, enough to
    /// remove the staircase of a pixel edge but not the lips.
    pub smooth: f64,
    /// Window above a candidate nose tip over which the curve must fall back (the nose
    /// dorsum to the nasion, ~40 mm of a head filling half the frame).
    pub nose_up: f64,
    /// Window below it (the columella to the subnasale, ~15 mm).
    pub nose_down: f64,
    /// Hysteresis of the bump and hollow walk: ~0.2% of the height, about a millimetre
    /// when the head fills half the frame, below any lip's relief.
    pub hysteresis: f64,
    /// The farthest the glabella is sought above the nasion, in nasion-to-nose-tip heights.
    pub glabella_reach: f64,
    /// The glabella's rise above the nasion, as a fraction of the nasion's depth below the
    /// nose tip, below which the hollow is taken for a dorsal hump (the brow rises ~5-8 mm
    /// over a nasion ~20 mm behind the tip; a hump's rise is ~1-2 mm).
    pub brow_rise: f64,
    /// Hollows tried going up from the nose tip.
    pub nasion_tries: usize,
    /// The farthest the chin features are sought below the nose tip, in nasion-to-nose-tip
    /// heights (the lower face is about 1.3 of them; 2 leaves room).
    pub chin_reach: f64,
    /// Menton, when the chin's lower contour shows no corner (see `menton_corner`): where
    /// the outline's slope under the chin reaches this many pixels across
    /// per pixel down (2, 63 degrees from vertical: past the chin front's rounding, on its
    /// underside).
    pub menton_slope: f64,
    /// Rows below the nose tip, in nasion-to-nose-tip heights, where the chin's front is
    /// sought for the face axis (the pogonion lies ~1.2 below).
    pub chin_window: (f64, f64),
    /// Bump or hollow depth, in hysteresis units, giving confidence 0.5.
    pub depth_half: f64,
    /// Half-width of the window in which a lower-profile extremum must be the most (or
    /// least) anterior, in nasion-to-nose-tip heights: the lips are ~0.15 of it apart, so
    /// 0.06 keeps each lip's bump and the stomion's hollow separate.
    pub extremum_window: f64,
    /// Shallowest extremum (hysteresis units) offered to the lower chain: below half a
    /// hysteresis step it is the outline's pixel staircase.
    pub chain_min_depth: f64,
    /// Spread of a lower point's row about its prior, as a fraction of its prior distance
    /// below the nose tip, plus [`Self::chain_floor`] nasion-to-tip heights: faces'
    /// lower-face to nose proportions vary by ~15%, and the columella's length by a few
    /// millimetres whatever the face's size.
    pub chain_spread: f64,
    /// See [`Self::chain_spread`].
    pub chain_floor: f64,
    /// Range of lower-face scales tried (the lower face's length relative to what the
    /// generic face predicts from the nose): noses differ in length far more than lower
    /// faces, so the nose alone mis-predicts the lips by a third on some faces.
    pub lower_scale: (f64, f64),
    /// Ratio between successive scales tried (5%, well inside [`Self::chain_spread`]).
    pub lower_scale_step: f64,
    /// Spread of the log lower-face scale (log-normal prior): faces' lower-face to nose
    /// proportions vary by a third (a long nose over a short lower face and the reverse).
    pub lower_scale_sigma: f64,
    /// Rows over which the chin's underside is recognised, in nasion-to-nose-tip heights
    /// (see [`Self::underside_drop`]).
    pub underside_window: f64,
    /// How far the outline must recede within [`Self::underside_window`] rows, in
    /// nasion-to-nose-tip heights, to be the chin's underside turning back to the throat:
    /// the chin stands ~30-40 mm ahead of the throat, while no lip stands more than ~10-15
    /// mm ahead of the hollow below it; 0.4 (~20 mm of a ~50 mm nose) lies between.
    pub underside_drop: f64,
    /// Spread of the log lower-face scale about the one the chin's front implies (the
    /// pogonion at the chin's front, within a few millimetres of ~70 below the nose tip).
    pub chin_scale_sigma: f64,
    /// Confidence of a point placed by the prior alone.
    pub prior_confidence: f64,
    /// RMS misfit (model mm) of the midline points against the generic profile at which the
    /// view's confidences are multiplied by exp(-1/2): faces differ from the generic one by
    /// a few millimetres, a wrong chain by centimetres.
    pub shape_tolerance_mm: f64,
    /// Head roll (degrees, the chain's fitted rotation against the generic profile) that a
    /// reading may show without penalty: profile photos are taken upright, with the head
    /// tilted by at most 10 to 15 degrees.
    pub free_roll_deg: f64,
    /// Roll beyond [`ProfileConfig::free_roll_deg`] at which a reading's plausibility is
    /// multiplied by exp(-1/2): a chain turned on its side (a nose read on the forehead
    /// under a manual eye corner) must lose to an upright one.
    pub roll_tolerance_deg: f64,
    /// How far an operator's correction of a lateral point carries to the other lateral
    /// points (the Gaussian's sigma, generic-face millimetres; see `carry`): 20, so an eye's
    /// parts (5 mm from its corner) move with it, a mouth corner 25 mm below an ala by
    /// half as much, and the eye not with the ala (47 mm).
    pub carry_mm: f64,
    /// Pupil search radius around its prior, in nasion-to-nose-tip heights.
    pub eye_reach: f64,
    /// Pupil blob scale, in nasion-to-nose-tip heights (an iris radius ~6 mm of ~50 mm).
    pub iris_sigma: f64,
    /// Blob response (grey levels) giving confidence 0.5.
    pub blob_half: f64,
    /// How the pupil is placed.
    pub pupil: SidePupil,
    /// Where the outline is placed across the edge's blurred step, from the backdrop's
    /// distance (0) to the head's (1): a half, where a blurred step edge was.
    pub edge_level: f64,
    /// How far either side of the edge its two levels are read, in blur sigmas: two, past
    /// nearly all of a Gaussian blur's spread.
    pub edge_reach: f64,
    /// Rows per column the chin's lower contour falls at most, once past the chin's front,
    /// to be running under the jaw (one: within 45 degrees of level); see
    /// [`Self::neck_slope`].
    pub underside_slope: f64,
    /// Rows per column past which the lower contour, once under the jaw, has turned down
    /// the front of the neck (two, steeper than 63 degrees from level, as
    /// [`Self::menton_slope`]): the menton's chord ends there, or it runs down the neck and
    /// its corner falls on the pogonion's own rounding.
    pub neck_slope: f64,
    /// Best reading's score (fit to the generic profile times mean confidence) below which
    /// the photo is segmented again at [`Self::retry_contrast`]: a little above the lowest
    /// right reading, since a needless retry only costs time (the better reading is kept).
    pub retry_below: f64,
    /// The threshold floor of the retry (see [`Self::min_contrast`]): three, a level or two
    /// per channel, just above 8-bit quantisation.
    pub retry_contrast: f64,
    /// Weighed score above which a reading of the backdrop ahead of one facing that stays
    /// below [`Self::retry_below`] is still taken when no segmentation gave a better one,
    /// with a warning: a tenth, above the near-zero scores of chains read along a wall's
    /// texture or a shoulder, below a tightly framed head's weak but right readings (its
    /// whole border is mostly head, so the whole-border segmentation finds nothing).
    pub last_resort_above: f64,
    /// Share of the border that the backdrop learnt ahead of a facing does not explain
    /// above which the photo is also read with that backdrop
    /// ([`Ahead`](super::BackdropBorder::Ahead)), however well the whole border's reading
    /// scored: a tenth, above a head clear of the border (next to none) and below most
    /// heads running off the top or the back.
    pub head_on_border: f64,
    /// The threshold in backdrop spreads (the 90% quantile of the border's smoothed
    /// distances, head pixels touching the border left out): three, well clear of the
    /// backdrop's own variation and still far below a face's contrast on any backdrop.
    pub border_margin: f64,
    /// The threshold in backdrop spreads of the retry (see [`Self::retry_below`]): two, for
    /// a noisy backdrop (its spread, not the floor, sets the threshold) whose colours a skin
    /// tone comes within three spreads of.
    pub retry_margin: f64,
    /// How far the backdrop's colour segment is extended past each end of the border
    /// colours' range, as a fraction of that range: the area inside the border holds
    /// hundreds of times its pixels, so a mottle's extreme patches reach past the border's
    /// range; a head differs from the backdrop across its colour axis or far beyond its ends.
    pub span_margin: f64,
    /// Which side of the head is the face: the profile cascade's evidence.
    pub facing: FacingConfig,
}

impl Default for ProfileConfig {
    fn default() -> Self {
        Self {
            min_contrast: 6.0,
            min_area: 0.02,
            min_run: 3,
            texture_sigma: 0.7,
            grain_per_sigma: 4.0,
            max_texture_sigma: 4.0,
            spike_rows: 0.012,
            spike_depth: 0.008,
            smooth: 0.004,
            nose_up: 0.08,
            nose_down: 0.03,
            hysteresis: 0.002,
            glabella_reach: 0.6,
            brow_rise: 0.15,
            nasion_tries: 3,
            chin_reach: 2.0,
            menton_slope: 2.0,
            chin_window: (0.7, 2.0),
            depth_half: 2.0,
            extremum_window: 0.06,
            chain_min_depth: 0.5,
            chain_spread: 0.15,
            chain_floor: 0.06,
            lower_scale: (0.5, 2.0),
            lower_scale_step: 1.05,
            lower_scale_sigma: 0.35,
            underside_window: 0.4,
            underside_drop: 0.4,
            chin_scale_sigma: 0.15,
            prior_confidence: 0.2,
            shape_tolerance_mm: 6.0,
            free_roll_deg: 20.0,
            roll_tolerance_deg: 10.0,
            carry_mm: 20.0,
            eye_reach: 0.25,
            iris_sigma: 0.03,
            blob_half: 8.0,
            pupil: SidePupil::Prior,
            span_margin: 0.1,
            retry_below: 0.35,
            retry_contrast: 3.0,
            last_resort_above: 0.1,
            head_on_border: 0.1,
            border_margin: 3.0,
            retry_margin: 2.0,
            underside_slope: 1.0,
            neck_slope: 2.0,
            edge_level: 0.5,
            edge_reach: 2.0,
            facing: FacingConfig::default(),
        }
    }
}

/// How the side view's pupil is placed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SidePupil {
    /// Where the generic face fitted through the midline points puts it. In profile the
    /// iris is a sliver behind the cornea, and the darkest blob near the prior is most
    /// often the upper lid's lash line ~5 mm above.
    Prior,
    /// The darkest blob near the prior (difference of Gaussians).
    DarkBlob,
}
