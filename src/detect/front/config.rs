//! Every tunable of the front detectors, in one struct with its defaults, so a caller (the
//! bench, an evaluation, a test) can switch one detector's behaviour without touching code.

use super::face::FaceConfig;

/// Widths of the nostrils' vertical pull towards the prior's row, above and below it
/// ([`FrontConfig::nostril_pull`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NostrilPull {
    /// Above the prior's row (towards the nose tip), relative to the window's half-width.
    pub above: f64,
    /// Below it (towards the mouth).
    pub below: f64,
}

/// Cost per prior distance off the prior in the outline's left-right pairing
/// ([`FrontConfig::outline_prior_cost`]): one prior distance off costs as much as one face
/// half-width of asymmetry (evidence: docs/tuning.md).
const OUTLINE_PRIOR_COST: f64 = 1.0;

/// Tunables of the front detectors. Lengths are fractions of the face box width (`*_box`
/// in the docs) or of the expected outer-eye-corner distance ("iod", about 90 mm on an adult
/// face); strengths are in the measured quantity's units (grey levels 0..255 or skin-mask
/// fractions 0..1).
#[derive(Clone, Debug, PartialEq)]
pub struct FrontConfig {
    /// Face box and skin model.
    pub face: FaceConfig,
    /// Iris blob scale (box widths): an iris radius is ~6 mm of a ~150 mm cascade box,
    /// 0.04 box widths; the Gaussian's sigma is half of it.
    pub iris_sigma: f64,
    /// Surround-to-centre sigma ratio of the difference of Gaussians (a classical 3:1
    /// centre-surround blob detector).
    pub surround_ratio: f64,
    /// Rows of the box searched for pupils (fractions of its height): eyes of a cascade
    /// box lie at ~40% of its height; brows above 0.2, nostrils below 0.55 are excluded.
    pub eye_rows: (f64, f64),
    /// Columns of the box searched for pupils (fractions of its width).
    pub eye_cols: (f64, f64),
    /// Pupil candidates kept per side, strongest first: a light iris in a shaded socket can
    /// rank low, and thick glasses add up to eight maxima a side along their rims (taken
    /// for bars, [`FrontConfig::bar_elongation`]); the mirror cost rejects wrong pairs.
    pub candidates: usize,
    /// Blob response (grey levels) giving confidence 0.5.
    pub blob_half: f64,
    /// A candidate with another at least this fraction as strong just below it...
    pub stack_ratio: f64,
    /// ...within this horizontal distance (box widths)...
    pub stack_dx: f64,
    /// ...and this vertical range below (box widths; a brow is 0.05-0.15 above its eye)...
    pub stack_dy: (f64, f64),
    /// ...is taken for a brow: its response is multiplied by this.
    pub brow_penalty: f64,
    /// A candidate whose response peak is more elongated than this (Lowe's tr^2 / det of
    /// its Hessian; 4 is round, 12.1 is ten times longer than wide, SIFT's limit) is taken
    /// for a bar: a glasses rim, a brow or a crease (irises measure 4 to 7, rims, brows and
    /// creases 11 to 250).
    pub bar_elongation: f64,
    /// A bar's response is multiplied by this (as a brow's), and it does not make the
    /// candidate above it a brow. A candidate where a frame's bars meet counts as a bar.
    pub bar_penalty: f64,
    /// A candidate counts as a frame's junction, and so as a bar (where a lens rim's
    /// upright side meets the temple or the bridge, or a rim's corner: the bar test passes
    /// these, since bars meeting make a round blob), when it is dark straight up or down
    /// and to one side, at 2.5 and 4 blob sigmas (an iris has sclera to both sides):
    /// darker than this fraction of the way from its centre to the median of its
    /// surroundings; 0 turns the test off. Evidence in docs/tuning.md.
    pub junction_dark: f64,
    /// Response factor of a candidate inside an eye-cascade box.
    pub eye_box_bonus: f64,
    /// Score lost per eye-box width a pupil lies beyond [`FrontConfig::eye_box_free`] from
    /// the centre of the nearest eye-cascade box on its side of the face (none there: no
    /// cost), counted up to [`FrontConfig::eye_box_cap`]: the eye cascade centres its box
    /// on the eye, while a shadow beside the nose lies at the box's edge.
    pub eye_box_cost: f64,
    /// Distance from an eye box's centre that costs nothing, box widths: ~the 90th
    /// percentile of the true pupils' distance (0.11) above.
    pub eye_box_free: f64,
    /// Most distance counted, box widths: a box further off is on something else (a brow,
    /// a nostril), so a pupil away from it loses at most `eye_box_cost` x 0.6.
    pub eye_box_cap: f64,
    /// Response gained by a candidate with whites on both sides: at most 1 + this, half
    /// of it when the whites are `gray_half` grey levels brighter than the skin's mean:
    /// it rescues grey irises in dark faces; much more and brows win.
    pub sclera_bonus: f64,
    /// Where the whites are sought beside an iris centre, box widths: from ~1.25 to ~2.25
    /// iris radii (an iris radius is ~6 mm, 0.04 box widths; the canthi lie ~15 mm, 0.1
    /// box widths, from the centre).
    pub sclera_reach: (f64, f64),
    /// Smallest pupil distance (box widths): real ones are ~0.42 box widths, and adults'
    /// interpupillary distances vary by about +-15% around their mean.
    pub min_pupil_gap: f64,
    /// The pupil distance expected, box widths: OpenCV's frontal cascades frame a face
    /// about 2.4 interpupillary distances wide (~150 mm for ~63 mm).
    pub pupil_gap: f64,
    /// Score lost per box width the pupil distance is off [`FrontConfig::pupil_gap`]: a
    /// natural +-0.05 costs 15%, a shadow beside the nose taken for an eye (0.15 off)
    /// nearly half.
    pub gap_cost: f64,
    /// Score lost per box width of height difference between the pupils: at 2, a head
    /// rolled by 10 degrees (0.07 box widths at the usual spacing) keeps 85% of its score,
    /// while an eye paired with a shadow on the cheek below the other (0.1 to 0.2) loses a
    /// fifth to two fifths; OpenCV's upright frontal cascades rarely find faces rolled
    /// beyond ~15 degrees.
    pub tilt_cost: f64,
    /// Score lost per box width the pupils' midpoint is off the box centre.
    pub centre_cost: f64,
    /// Score lost by a pupil pair whose surroundings are not mirror images of each other:
    /// this times (1 - correlation) / 2, so an uncorrelated pair loses 0.375 and a pair
    /// of an iris and the other eye's corner (correlation below 0) more. A face is nearly
    /// mirror-symmetric; the pair's other costs only weigh its geometry, and on harshly lit
    /// faces an eye's inner corner with a socket shadow beside the nose, or an iris with
    /// the other eye's outer corner, has a plausible geometry and stronger blobs.
    pub mirror_cost: f64,
    /// Half-width and half-height (box widths) of the patches compared for mirror
    /// symmetry: ~18 x 9 mm around each pupil, the eye opening with its corners and lids
    /// (an eye is ~30 mm wide) but not the brow or the nose's side.
    pub mirror_patch: (f64, f64),
    /// Scale (box widths, ~15 mm) of the local mean the patches are divided by before they
    /// are compared: light falls on a face multiplicatively, so a shading gradient across a
    /// patch, which mirroring turns into the opposite gradient, is removed while the eye's
    /// own pattern (dark iris between bright whites, dark lid margins) is kept.
    pub mirror_shading: f64,
    /// Half-step of edge measurements (iod): ~3 mm, the blur of an eyelid margin.
    pub edge_half: f64,
    /// Search range of the canthi and cheilia, as fractions of their prior distance.
    pub corner_range: (f64, f64),
    /// Width of the prior's pull on corners and lids, as a fraction of the prior distance.
    pub corner_spread: f64,
    /// Half-height of the window the eye opening is averaged over (iod).
    pub lid_band: f64,
    /// Skin-mask change giving confidence 0.5.
    pub mask_half: f64,
    /// Distance from the prior (iod) at which confidence falls to exp(-1/2).
    pub tolerance: f64,
    /// Confidence of a point placed by the prior alone.
    pub prior_confidence: f64,
    /// Search range of lids and vermilion borders, as fractions of their prior distance.
    pub lid_range: (f64, f64),
    /// How far above and below its prior a brow point is searched (iod): ~11 mm.
    pub brow_reach: f64,
    /// Width of the prior's pull on brows and stomion, as a fraction of the reach.
    pub brow_spread: f64,
    /// Grey-level change (or depth) giving confidence 0.5.
    pub gray_half: f64,
    /// Nostril blob scale (iod): an opening ~4 mm across seen from the front.
    pub nostril_sigma: f64,
    /// Half-width of the nostril search window (iod): centres lie ~12 mm off the midline.
    pub nostril_reach: f64,
    /// Grid steps per axis of window searches.
    pub grid: usize,
    /// Rows of the nostril window relative to its half-width (negative is up): more room
    /// above than below the prior, since below lies the mouth, whose corners and lip line
    /// are darker blobs still, while above lies only the nose's own shading. Up to a
    /// quarter iod (~22 mm) above: the pupils fix the prior, and a short nose (nose length
    /// -2 SD, ~9 mm) on a face with high-set eyes puts the nostrils that far up.
    pub nostril_vertical: (f64, f64),
    /// Widths of the prior's vertical pull on the nostrils above and below the prior's row,
    /// relative to the window's half-width: gentle above, firm below towards the mouth,
    /// whose lip line is a darker blob than most nostrils.
    pub nostril_pull: NostrilPull,
    /// The columella base (subnasale) below the nostril centres (iod): ~3 mm.
    pub nostril_to_subnasale: f64,
    /// Confidence factor for a point derived from another by the prior.
    pub derived_factor: f64,
    /// Nose-wing search range, as a multiple of the prior nostril-to-alare distance.
    pub wing_range: f64,
    /// Half-width of the band the lip line is averaged over (iod).
    pub lip_band: f64,
    /// How far above and below its prior the stomion is searched (iod).
    pub mouth_reach: f64,
    /// Half-width of the lip line's ridge measure (iod): ~2.5 mm, about a lip's half
    /// height, so the line's neighbours are the lips.
    pub lip_line_half: f64,
    /// Steps taken following the lip line to a corner, per prior half-mouth width.
    pub mouth_steps: u32,
    /// Half-height of the window the lip line is re-centred in at each step (iod).
    pub lip_window: f64,
    /// Samples in that window.
    pub lip_window_samples: u32,
    /// The corner is where the line keeps less than this fraction of its darkness at the
    /// stomion.
    pub corner_darkness: f64,
    /// Weight of darkness against redness in the lip measure.
    pub lip_darkness_weight: f64,
    /// Lip-measure change giving confidence 0.5.
    pub lip_half: f64,
    /// Row offsets (iod) around the zygion's prior row where the widest point is sought.
    /// One row by default: the cheek's contour is nearly vertical there, so "widest" is
    /// decided by noise, ears and the jaw below rather than by the cheekbone; the prior's
    /// row is the better estimate of its height.
    pub zygion_rows: Vec<f64>,
    /// Outline search range, as fractions of the prior distance from the midline.
    pub outline_range: (f64, f64),
    /// The zygion's search range, as fractions of its prior distance from the midline:
    /// adults' face widths at a given eye spacing vary by about +-10% (+-2 SD), and the
    /// range keeps to that on both sides. Outwards, the ears stand out ~20-30% beyond the
    /// face at the cheekbones' rows; inwards, a cheek seen against skin-coloured temples
    /// and ears has only a shading edge at its contour, and the shading on the cheek itself
    /// falls off earlier. Both took the zygion when the range was (0.6, 1.2).
    pub zygion_range: (f64, f64),
    /// How far beyond the search range the backdrop is sampled, as a fraction of the prior
    /// distance: ~15 mm of backdrop beside the face.
    pub backdrop_reach: f64,
    /// Departure from the backdrop (its standard deviations, root-mean-square over Y, Cr,
    /// Cb) at which a pixel is taken for the face; 3 is the usual 3-sigma outlier limit.
    pub backdrop_departure: f64,
    /// Cost of each edge other than the skin mask's (the backdrop's, the jaw's luminance
    /// fall) in the left-right pairing, in face half-widths of asymmetry: the skin edge is
    /// preferred unless the other makes the face at least this much more symmetric or
    /// nearer the prior.
    pub backdrop_cost: f64,
    /// Cost per prior distance that a side's edge lies off the prior in the left-right
    /// pairing, in the same units as the asymmetry: a symmetric pair of shading edges deep
    /// inside the face (the jaw's sides turning away from a frontal light both fall out of
    /// the skin model) loses to the symmetric outline near where the generic face puts it.
    pub outline_prior_cost: f64,
    /// Half-step (iod, ~1 mm) of the luminance measurement of the menton and the jaw's
    /// lower border, where the face is seen against the neck: an occluding contour is
    /// sharp, the shading of the chin turning away from the light is not (at the usual
    /// 3 mm step the chin's shading won on most subjects).
    pub contour_edge_half: f64,
    /// Width of the prior's pull on the outline, as a fraction of the prior distance.
    pub outline_spread: f64,
    /// Smoothing of the skin mask (iod): closes pores, highlights and stubble.
    pub skin_sigma: f64,
    /// Margin of the skin mask around the face box, in box sizes: the outline and chin lie
    /// up to a quarter box outside the cascade's box.
    pub mask_margin: f64,
    /// Template refinement of the canthi, alare and cheilia.
    pub templates: crate::detect::template::TemplateConfig,
    /// How a mouth open over the teeth is recognised.
    pub open_mouth: super::mouth::OpenMouthConfig,
    /// Whether the eye corners, nose, mouth and chin are re-placed jointly by the
    /// regressor learnt from real photos ([`super::regress`]).
    pub regression: super::regress::Regression,
}

impl Default for FrontConfig {
    fn default() -> Self {
        Self {
            face: FaceConfig::default(),
            iris_sigma: 0.02,
            surround_ratio: 3.0,
            eye_rows: (0.2, 0.55),
            eye_cols: (0.1, 0.9),
            candidates: 16,
            blob_half: 8.0,
            stack_ratio: 0.3,
            stack_dx: 0.15,
            stack_dy: (0.04, 0.16),
            brow_penalty: 0.4,
            bar_elongation: 10.0,
            bar_penalty: 0.4,
            junction_dark: 0.35,
            eye_box_bonus: 1.5,
            eye_box_cost: 1.0,
            eye_box_free: 0.1,
            eye_box_cap: 0.7,
            sclera_bonus: 2.0,
            sclera_reach: (0.05, 0.09),
            min_pupil_gap: 0.3,
            pupil_gap: 0.42,
            gap_cost: 3.0,
            tilt_cost: 2.0,
            centre_cost: 2.0,
            mirror_cost: 0.5,
            mirror_patch: (0.12, 0.06),
            mirror_shading: 0.1,
            edge_half: 0.03,
            corner_range: (0.5, 1.5),
            corner_spread: 0.35,
            lid_band: 0.02,
            mask_half: 0.3,
            tolerance: 0.15,
            prior_confidence: 0.2,
            lid_range: (0.4, 2.0),
            brow_reach: 0.12,
            brow_spread: 0.6,
            gray_half: 15.0,
            nostril_sigma: 0.025,
            nostril_reach: 0.25,
            grid: 16,
            nostril_vertical: (-1.0, 0.3),
            nostril_pull: NostrilPull {
                above: 0.6,
                below: 0.3,
            },
            nostril_to_subnasale: 0.03,
            derived_factor: 0.8,
            wing_range: 1.8,
            lip_band: 0.03,
            mouth_reach: 0.12,
            lip_line_half: 0.025,
            mouth_steps: 24,
            lip_window: 0.03,
            lip_window_samples: 8,
            corner_darkness: 0.35,
            lip_darkness_weight: 0.3,
            lip_half: 6.0,
            zygion_rows: vec![0.0],
            outline_range: (0.6, 1.4),
            zygion_range: (0.9, 1.1),
            backdrop_reach: 0.2,
            backdrop_departure: 3.0,
            backdrop_cost: 0.05,
            outline_prior_cost: OUTLINE_PRIOR_COST,
            contour_edge_half: 0.01,
            outline_spread: 0.25,
            skin_sigma: 0.02,
            mask_margin: 0.3,
            templates: crate::detect::template::TemplateConfig::default(),
            open_mouth: super::mouth::OpenMouthConfig::default(),
            regression: super::regress::Regression::default(),
        }
    }
}
