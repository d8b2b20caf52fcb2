//! The generic face's anatomy: anthropometric proportions, the frontal (x, y) positions of
//! the half-face landmarks and feature curves, and the analytic surface that lifts a point
//! of the parameter domain to 3D.
//!
//! Proportions are adult means (the average of Farkas' male and female means, *Anthropometry
//! of the Head and Face*, 2nd ed., 1994, North American Caucasian young adults), rounded to
//! 0.1 mm; where Farkas gives no figure the value is a design choice and says so.
//!
//! The surface is parametrised by `(phi, y)`: a horizontal cross-section at height `y` is a
//! flattened ellipse, `x = A(y) sin(phi)`, `z = Zb(y) - C(y) (1 - cos phi)^p`, so `phi = 90°`
//! is the frontal silhouette and `phi > 90°` wraps back towards the ears (which a heightfield
//! z(x, y) could not do). On top of it, smooth bumps and grooves in frontal coordinates
//! (x, y) add brow, nose, alae, lips, chin and cheekbones along +z, fading out before the
//! silhouette, so every feature keeps the frontal (x, y) position its landmark was given and
//! the front half remains a heightfield (all its triangles face +z). Around each eye the
//! surface blends into a lid shell concentric with the eyeball, so the eyeball sphere sits
//! just behind the lid margins.
//!
//! The control-point tables of the profiles (widths, depths, the nose's and lips' relief)
//! and the bumps' amplitudes and radii are design values, shaped on renders until the face
//! read as a face; the landmark positions they must honour come from the constants.

use crate::geometry::ModelPoint;

// ----- Farkas (1994) adult means, average of the male and female means, mm -----

/// Intercanthal width en-en (Farkas 1994: 33.3 male, 31.8 female).
pub const EN_EN: f64 = 32.6;
/// Biocular width ex-ex (Farkas 1994: 91.2 male, 87.8 female).
pub const EX_EX: f64 = 89.5;
/// Eye fissure height ps-pi (Farkas 1994: about 10.8 for both sexes).
pub const PS_PI: f64 = 10.8;
/// Nose width al-al (Farkas 1994: 34.9 male, 31.4 female).
pub const AL_AL: f64 = 33.2;
/// Mouth width ch-ch (Farkas 1994: 53.3 male, 50.2 female).
pub const CH_CH: f64 = 51.8;
/// Nose height n-sn (Farkas 1994: 54.8 male, 50.6 female).
pub const N_SN: f64 = 52.7;
/// Upper face height n-sto (Farkas 1994: 76.0 male, 70.4 female).
pub const N_STO: f64 = 73.2;
/// Lower face height sn-gn (Farkas 1994: 72.6 male, 63.9 female). Not used for the layout:
/// the model's menton doubles as gnathion and is placed by n-gn, which gives sn-me about
/// 66 mm, within Farkas' female-to-male range.
pub const SN_GN: f64 = 68.3;
/// Morphological face height n-gn (Farkas 1994: 121.3 male, 112.0 female).
pub const N_GN: f64 = 116.7;
/// Bizygomatic width zy-zy (Farkas 1994: 139.1 male, 130.9 female).
pub const ZY_ZY: f64 = 135.0;
/// Bigonial width go-go (Farkas 1994: about 104 male, 92 female).
pub const GO_GO: f64 = 98.0;
/// Nasal tip protrusion sn-prn (Farkas 1994: 21.0 male, 19.0 female; direct distance).
pub const SN_PRN: f64 = 20.0;
/// Upper-lip vermilion height ls-sto (Farkas 1994: 8.9 male, 8.4 female).
pub const LS_STO: f64 = 8.6;
/// Lower-lip vermilion height sto-li (Farkas 1994: 9.7 male, 9.2 female).
pub const STO_LI: f64 = 9.5;
/// Forehead height tr-n to the hairline (Farkas 1994: about 62 male, 58 female).
pub const TR_N: f64 = 60.0;

// ----- The vertical layout, derived from the figures above (y up, mm) -----

/// Height of the nasion; the origin is chosen so the face spans roughly +-90 mm.
pub const Y_NASION: f64 = 35.0;
/// Subnasale: n-sn below the nasion (n and sn lie at nearly the same depth).
pub const Y_SUBNASALE: f64 = Y_NASION - N_SN;
/// Stomion: n-sto below the nasion.
pub const Y_STOMION: f64 = Y_NASION - N_STO;
/// Labrale superius: ls-sto above the stomion.
pub const Y_LABRALE_SUPERIUS: f64 = Y_STOMION + LS_STO;
/// Labrale inferius: sto-li below the stomion.
pub const Y_LABRALE_INFERIUS: f64 = Y_STOMION - STO_LI;
/// Menton (standing in for gnathion): n-gn below the nasion.
pub const Y_MENTON: f64 = Y_NASION - N_GN;
/// Pronasale height: design value, about 9 mm above subnasale (the columella's rise).
pub const Y_PRONASALE: f64 = Y_SUBNASALE + 9.0;
/// Pogonion height: design value, 12 mm above the menton.
pub const Y_POGONION: f64 = Y_MENTON + 12.0;
/// Glabella height: design value, 12 mm above the nasion.
pub const Y_GLABELLA: f64 = Y_NASION + 12.0;
/// Top of the mask at the midline: the hairline, tr-n above the nasion.
pub const Y_TOP: f64 = Y_NASION + TR_N;
/// Endocanthion height: design value, 3 mm below the nasion.
pub const Y_ENDOCANTHION: f64 = Y_NASION - 3.0;
/// Exocanthion height: design value, 2 mm above the endocanthion (a positive canthal tilt
/// of about 4 degrees).
pub const Y_EXOCANTHION: f64 = Y_ENDOCANTHION + 2.0;
/// Zygion height: design value, 15 mm below the nasion (the zygomatic arch at the orbit's
/// floor).
pub const Y_ZYGION: f64 = Y_NASION - 15.0;
/// Gonion height: design value, 14 mm below the stomion (the jaw angle).
pub const Y_GONION: f64 = Y_STOMION - 14.0;
/// Alare height: design value, 5 mm above subnasale.
pub const Y_ALARE: f64 = Y_SUBNASALE + 5.0;
/// Cheilion height: design value, 0.5 mm above the stomion.
pub const Y_CHEILION: f64 = Y_STOMION + 0.5;

/// Upper-lid arch above the canthal line at mid-fissure; with the lower arch it makes ps-pi.
pub const UPPER_LID_ARCH: f64 = PS_PI * 0.6;
/// Lower-lid arch below the canthal line at mid-fissure.
pub const LOWER_LID_ARCH: f64 = PS_PI * 0.4;

/// Brow points (x, y): design values placing the brow about 12-20 mm above the fissure.
pub const BROW_INNER: [f64; 2] = [12.5, Y_NASION + 10.0];
/// Highest point of the brow's upper edge, above the outer third of the eye.
pub const BROW_PEAK: [f64; 2] = [35.0, Y_NASION + 18.0];
/// Outer end of the brow, a little beyond the exocanthion.
pub const BROW_OUTER: [f64; 2] = [51.0, Y_NASION + 11.0];

/// Midline depth of the nasion (z); the other depths are relative to it. The value places
/// the back edge of the mask near z = 0.
pub const Z_NASION: f64 = 88.5;
/// How far the eyeball's front pole (the pupil) lies behind the nasion: design value (the
/// corneal apex sits roughly 8-12 mm behind the nasal root in profile).
pub const EYE_POLE_BEHIND_NASION: f64 = 8.0;
/// Radius of the eyeball sphere. Larger than an anatomical eyeball (about 12 mm) on purpose:
/// the sphere is a render proxy whose frontal silhouette must cover the whole fissure
/// (en-ex / 2 = 14.5 mm from the pupil) and whose cap must sit just behind both canthi.
pub const EYE_RADIUS: f64 = 18.0;
/// Half-axes of the ala's lobe (x, y), mm: design values giving a nose wing about 11 mm
/// wide and 10 mm tall, whose outer edge is the alare.
pub const ALA_RADII: (f64, f64) = (5.5, 5.0);
/// Gap between the eyeball and the lid shell: the lid margins' thickness in front of it.
pub const LID_GAP: f64 = 1.2;

/// Half-width of the zone where the face follows the lid shell: just beyond the canthi
/// (14.5 mm from the pupil).
const LID_PULL_HALF_WIDTH: f64 = 15.0;
/// Half-height of that zone: just beyond the upper lid's arch.
const LID_PULL_HALF_HEIGHT: f64 = 7.5;

/// Largest parameter angle: the mask wraps 5 degrees past the frontal silhouette, towards
/// the ears.
pub const PHI_MAX: f64 = 95.0 * std::f64::consts::PI / 180.0;
/// Exponent `p` of the cross-section's depth term: above 1 it flattens the front of the
/// face (ex then lies about 20 mm behind the nasion, not 25 as with an ellipse).
const CROSS_SECTION_POWER: f64 = 1.5;
/// How far the hairline drops from the midline to the mask's side edge.
const HAIRLINE_DROP: f64 = 14.0;
/// Height of the mask's bottom corner behind the jaw angle (the ramus's back edge rises
/// from gonion towards the ear lobe): design value.
const Y_BACK_BOTTOM: f64 = Y_GONION + 22.0;

/// Which eyelid a margin point belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lid {
    /// The upper eyelid margin.
    Upper,
    /// The lower eyelid margin.
    Lower,
}

/// A monotone piecewise-cubic (Fritsch-Carlson) interpolant: it never overshoots its data,
/// so a profile's maxima stay where the data puts them.
#[derive(Clone, Debug)]
pub struct Pchip {
    xs: Vec<f64>,
    ys: Vec<f64>,
    slopes: Vec<f64>,
}

impl Pchip {
    /// The interpolant through `(x, y)` pairs with strictly increasing x.
    pub fn new(points: &[(f64, f64)]) -> Pchip {
        let xs: Vec<f64> = points.iter().map(|p| p.0).collect();
        let ys: Vec<f64> = points.iter().map(|p| p.1).collect();
        let n = xs.len();
        let secant: Vec<f64> = (0..n - 1)
            .map(|i| (ys[i + 1] - ys[i]) / (xs[i + 1] - xs[i]))
            .collect();
        let mut slopes = vec![0.0; n];
        slopes[0] = secant[0];
        slopes[n - 1] = secant[n - 2];
        for i in 1..n - 1 {
            let (a, b) = (secant[i - 1], secant[i]);
            slopes[i] = if a * b <= 0.0 {
                0.0
            } else {
                let (h0, h1) = (xs[i] - xs[i - 1], xs[i + 1] - xs[i]);
                let (w1, w2) = (2.0 * h1 + h0, h1 + 2.0 * h0);
                (w1 + w2) / (w1 / a + w2 / b)
            };
        }
        Pchip { xs, ys, slopes }
    }

    /// The value at `x`, held constant beyond the data's ends.
    pub fn at(&self, x: f64) -> f64 {
        let n = self.xs.len();
        if x <= self.xs[0] {
            return self.ys[0];
        }
        if x >= self.xs[n - 1] {
            return self.ys[n - 1];
        }
        let i = self.xs.partition_point(|&v| v <= x) - 1;
        let h = self.xs[i + 1] - self.xs[i];
        let t = (x - self.xs[i]) / h;
        let (t2, t3) = (t * t, t * t * t);
        (2.0 * t3 - 3.0 * t2 + 1.0) * self.ys[i]
            + (t3 - 2.0 * t2 + t) * h * self.slopes[i]
            + (-2.0 * t3 + 3.0 * t2) * self.ys[i + 1]
            + (t3 - t2) * h * self.slopes[i + 1]
    }
}

/// 0 below `a`, 1 above `b`, C1 smooth in between.
fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    crate::numeric::smoothstep((x - a) / (b - a))
}

/// A Gaussian bump of height `amp` centred at (cx, cy) with radii (rx, ry).
fn bump(x: f64, y: f64, cx: f64, cy: f64, rx: f64, ry: f64, amp: f64) -> f64 {
    let (u, v) = ((x - cx) / rx, (y - cy) / ry);
    amp * (-(u * u + v * v)).exp()
}

/// The analytic generic face.
#[derive(Clone, Debug)]
pub struct Anatomy {
    /// Half-width of the frontal silhouette by height, A(y); largest at the zygion.
    half_width: Pchip,
    /// Depth from the front of a cross-section back to its widest point, C(y).
    depth: Pchip,
    /// Midline depth of the base surface (before nose, lips, chin, brows), Zb(y).
    midline: Pchip,
    /// Height of the nasal dorsum above the base at the midline, by y.
    nose_height: Pchip,
    /// Half-width of the nose's cross-section, by y.
    nose_width: Pchip,
    /// Lip relief above the base at the midline, by (warped) y.
    lip_profile: Pchip,
    /// Eyeball centre (left eye) and radius.
    pub eye_centre: ModelPoint,
}

impl Default for Anatomy {
    fn default() -> Self {
        Anatomy::new()
    }
}

/// A(y): the frontal silhouette's half-width, widest at the zygion.
fn half_width_profile() -> Pchip {
    let (zy, go) = (ZY_ZY / 2.0, GO_GO / 2.0);
    Pchip::new(&[
        (Y_MENTON - 10.0, 30.0),
        (Y_MENTON, 33.0),
        (Y_GONION, go),
        (Y_STOMION, 53.0),
        (Y_SUBNASALE, 60.0),
        (Y_ZYGION, zy),
        (Y_NASION + 10.0, 63.5),
        (Y_NASION + 35.0, 62.5),
        (Y_TOP + 10.0, 58.0),
    ])
}

/// C(y): depth from the front of a cross-section back to its widest point.
fn depth_profile() -> Pchip {
    Pchip::new(&[
        (Y_MENTON - 10.0, 72.0),
        (Y_GONION, 82.0),
        (Y_ZYGION, 88.0),
        (Y_TOP + 10.0, 92.0),
    ])
}

/// Zb(y): the base surface's midline depth.
fn midline_profile() -> Pchip {
    let zn = Z_NASION;
    Pchip::new(&[
        (Y_MENTON - 12.0, zn - 28.0),
        (Y_MENTON, zn - 14.0),
        (Y_POGONION, zn - 4.0),
        (Y_LABRALE_INFERIUS - 9.0, zn - 6.0),
        (Y_STOMION, zn - 1.5),
        (Y_SUBNASALE, zn - 0.5),
        (Y_NASION, zn),
        (Y_GLABELLA, zn + 2.0),
        (Y_NASION + 30.0, zn + 0.5),
        (Y_TOP, zn - 12.0),
        (Y_TOP + 10.0, zn - 17.0),
    ])
}

/// Height of the nasal dorsum above the base at the midline, by y.
fn nose_height_profile() -> Pchip {
    // The dorsum rises from the nasion to the tip, the columella drops back to the lip.
    let tip = Z_NASION - 0.5 + (SN_PRN * SN_PRN - 9.0f64.powi(2)).sqrt() + 2.5;
    let zn = Z_NASION;
    let tip_height = tip - zn;
    Pchip::new(&[
        (Y_SUBNASALE - 3.0, 0.0),
        (Y_SUBNASALE, 2.5),
        (Y_SUBNASALE + 3.0, 9.0),
        (Y_PRONASALE - 2.5, tip_height - 1.5),
        (Y_PRONASALE, tip_height),
        (Y_PRONASALE + 5.0, tip_height - 2.0),
        (Y_NASION - 25.0, 12.5),
        (Y_NASION - 10.0, 4.0),
        (Y_NASION, 0.6),
        (Y_NASION + 6.0, 0.0),
    ])
}

/// Half-width of the nose's cross-section, by y.
fn nose_width_profile() -> Pchip {
    Pchip::new(&[
        (Y_SUBNASALE - 3.0, 3.5),
        (Y_SUBNASALE + 2.0, 4.5),
        (Y_PRONASALE, 8.0),
        (Y_PRONASALE + 8.0, 7.5),
        (Y_NASION - 12.0, 6.5),
        (Y_NASION, 7.5),
        (Y_NASION + 6.0, 10.0),
    ])
}

/// Lip relief above the base at the midline, by (warped) y.
fn lip_profile() -> Pchip {
    // Labrale superius and inferius are the lips' most anterior points; the stomion
    // sits in the groove between them.
    Pchip::new(&[
        (Y_LABRALE_INFERIUS - 13.0, 0.0),
        (Y_LABRALE_INFERIUS - 8.0, -2.5),
        (Y_LABRALE_INFERIUS - 3.0, 2.5),
        (Y_LABRALE_INFERIUS, 5.4),
        (Y_STOMION - 5.0, 5.0),
        (Y_STOMION - 1.2, 3.2),
        (Y_STOMION, 2.0),
        (Y_STOMION + 1.2, 3.6),
        (Y_STOMION + 4.5, 5.6),
        (Y_LABRALE_SUPERIUS, 6.2),
        (Y_LABRALE_SUPERIUS + 1.5, 4.6),
        (Y_SUBNASALE - 4.0, 1.8),
        (Y_SUBNASALE, 0.0),
    ])
}

/// The left eyeball's centre: behind the pupil, its front pole [`EYE_POLE_BEHIND_NASION`]
/// behind the nasion.
fn eye_centre() -> ModelPoint {
    let pupil = pupil_xy();
    ModelPoint::new(
        pupil[0],
        pupil[1],
        Z_NASION - EYE_POLE_BEHIND_NASION - EYE_RADIUS,
    )
}

impl Anatomy {
    /// The generic face with the proportions of this module's constants.
    pub fn new() -> Anatomy {
        Anatomy {
            half_width: half_width_profile(),
            depth: depth_profile(),
            midline: midline_profile(),
            nose_height: nose_height_profile(),
            nose_width: nose_width_profile(),
            lip_profile: lip_profile(),
            eye_centre: eye_centre(),
        }
    }

    /// The silhouette's half-width at height `y`.
    pub fn half_width(&self, y: f64) -> f64 {
        self.half_width.at(y)
    }

    /// How fast the base cross-section at height `y` moves with phi, |dP/dphi| (mm per
    /// radian, features ignored): the metric that makes the domain's s an arc length.
    pub fn base_speed(&self, phi: f64, y: f64) -> f64 {
        let dx = self.half_width(y) * phi.cos();
        let one_minus_cos = (1.0 - phi.cos()).max(0.0);
        let dz = self.depth.at(y)
            * CROSS_SECTION_POWER
            * one_minus_cos.powf(CROSS_SECTION_POWER - 1.0)
            * phi.sin();
        dx.hypot(dz)
    }

    /// The parameter angle of a frontal point (x, y) on the front half (x <= A(y)).
    pub fn phi_of(&self, x: f64, y: f64) -> f64 {
        (x / self.half_width(y)).clamp(-1.0, 1.0).asin()
    }

    /// The frontal x of the base surface at (phi, y), continued past the silhouette as
    /// `A (2 - sin phi)` so that features keyed on x fade smoothly (C1) behind it.
    fn feature_x(&self, phi: f64, y: f64) -> f64 {
        let a = self.half_width(y);
        if phi <= std::f64::consts::FRAC_PI_2 {
            a * phi.sin()
        } else {
            a * (2.0 - phi.sin())
        }
    }

    /// The surface point at parameter (phi, y).
    pub fn point(&self, phi: f64, y: f64) -> ModelPoint {
        let a = self.half_width(y);
        let x = a * phi.sin();
        let base =
            self.midline.at(y) - self.depth.at(y) * (1.0 - phi.cos()).powf(CROSS_SECTION_POWER);
        // Features fade out before the silhouette so the sides stay the smooth base.
        let fade = 1.0 - smoothstep(70f64.to_radians(), 88f64.to_radians(), phi);
        let xf = self.feature_x(phi, y);
        let mut z = base + fade * self.relief(xf, y);
        z = self.with_eyelids(xf, y, z);
        ModelPoint::new(x, y, z)
    }

    /// The surface point above a frontal position (x, y) with 0 <= x <= A(y).
    pub fn point_xy(&self, x: f64, y: f64) -> ModelPoint {
        self.point(self.phi_of(x, y), y)
    }

    /// The relief added to the base along +z at a frontal position (x >= 0 or the
    /// continued x behind the silhouette).
    fn relief(&self, x: f64, y: f64) -> f64 {
        self.brow(x, y) + self.nose(x, y) + self.lips(x, y) + self.chin_and_cheeks(x, y)
    }

    /// Brow ridge: a ridge along the supraorbital margin, strongest above the inner eye,
    /// and the glabella between the brows.
    fn brow(&self, x: f64, y: f64) -> f64 {
        let ridge_y = Pchip::new(&[
            (0.0, Y_GLABELLA - 1.0),
            (BROW_INNER[0], BROW_INNER[1] + 1.0),
            (BROW_PEAK[0], BROW_PEAK[1] - 4.0),
            (BROW_OUTER[0] + 6.0, BROW_OUTER[1] - 2.0),
        ])
        .at(x);
        let amp = Pchip::new(&[(0.0, 1.8), (18.0, 3.2), (42.0, 2.2), (60.0, 0.0)]).at(x);
        let v = (y - ridge_y) / 6.5;
        amp * (-v * v).exp()
    }

    /// Nasal dorsum, tip, alae with their crease, and the nostril dimples.
    fn nose(&self, x: f64, y: f64) -> f64 {
        let h = self.nose_height.at(y);
        let w = self.nose_width.at(y);
        let t = (x / w).abs();
        let dorsum = h * (-(t.powf(2.4))).exp();
        // The ala: a lobe whose outer edge is the alare, ringed by the alar crease.
        let (rx, ry) = ALA_RADII;
        let (acx, acy) = (AL_AL / 2.0 - rx, Y_ALARE);
        let (u, v) = ((x - acx) / rx, (y - acy) / ry);
        let r = (u * u + v * v).sqrt();
        let lobe = 6.0 * (-(r * r * 1.2)).exp();
        let crease = -1.8 * (-((r - 1.0) / 0.22).powi(2)).exp();
        // The nostril: a dimple under the tip, between columella and ala.
        let nostril = bump(x, y, 6.0, Y_SUBNASALE + 2.5, 2.8, 1.6, -2.5);
        dorsum + lobe + crease + nostril
    }

    /// Lips: the midline lip profile warped along the lip curves and faded towards the
    /// mouth corners; the philtrum's columns and groove.
    fn lips(&self, x: f64, y: f64) -> f64 {
        let xc = CH_CH / 2.0;
        // Warp y so the upper border, the lip line and the lower border follow their curves.
        let (ub, line, lb) = (upper_border_y(x), lip_line_y(x), lower_border_y(x));
        let warped = if y >= ub {
            Y_LABRALE_SUPERIUS + (y - ub)
        } else if y >= line {
            Y_STOMION + (y - line) / (ub - line).max(0.5) * LS_STO
        } else if y >= lb {
            Y_STOMION - (line - y) / (line - lb).max(0.5) * STO_LI
        } else {
            Y_LABRALE_INFERIUS - (lb - y)
        };
        // The relief fades towards the mouth corners and a little beyond.
        let lateral = 1.0 - smoothstep(0.3 * xc, xc + 2.0, x.abs());
        let relief = self.lip_profile.at(warped) * lateral;
        let column = bump(x.abs(), y, 5.0, Y_SUBNASALE - 6.0, 1.8, 5.0, 0.9);
        let groove = bump(x, y, 0.0, Y_SUBNASALE - 6.0, 1.8, 5.0, -0.5);
        relief + column + groove
    }

    /// The chin's mentalis prominence, the labiomental fold, the cheekbones' malar
    /// eminence, a soft nasolabial fold and the temples' hollow.
    fn chin_and_cheeks(&self, x: f64, y: f64) -> f64 {
        let chin = bump(x, y, 0.0, Y_POGONION, 17.0, 10.0, 4.5);
        let malar = bump(x, y, 44.0, Y_ZYGION - 4.0, 15.0, 11.0, 4.0);
        let temple = bump(x, y, 58.0, Y_NASION + 18.0, 9.0, 12.0, -2.5);
        // The fold runs from above the ala to beside the mouth corner.
        let t = ((y - (Y_ALARE + 2.0)) / (Y_CHEILION - 4.0 - (Y_ALARE + 2.0))).clamp(0.0, 1.0);
        let fx = AL_AL / 2.0 + 3.0 + t * (CH_CH / 2.0 + 5.0 - AL_AL / 2.0 - 3.0);
        let on = smoothstep(Y_CHEILION - 8.0, Y_CHEILION - 2.0, y)
            * (1.0 - smoothstep(Y_ALARE, Y_ALARE + 5.0, y));
        let fold = -1.2 * on * (-((x - fx) / 2.5).powi(2)).exp();
        chin + malar + temple + fold
    }

    /// Blends the face into a lid shell concentric with the eyeball near the eye, so the
    /// lid margins sit `LID_GAP` in front of the sphere, and never lets the face dip behind
    /// that shell, so the eyeball cannot poke through the lids.
    fn with_eyelids(&self, x: f64, y: f64, z: f64) -> f64 {
        let c = self.eye_centre;
        let (dx, dy) = (x - c.x(), y - c.y());
        let shell_r = EYE_RADIUS + LID_GAP;
        let d2 = dx * dx + dy * dy;
        if d2 >= shell_r * shell_r {
            return z;
        }
        let shell = c.z() + (shell_r * shell_r - d2).sqrt();
        // The pull towards the shell covers the fissure (to the canthi) and falls off
        // faster vertically, where the lids rise into the brow and the cheek.
        let q = ((dx / LID_PULL_HALF_WIDTH).powi(2) + (dy / LID_PULL_HALF_HEIGHT).powi(2)).sqrt();
        let w = 1.0 - smoothstep(1.0, 1.7, q);
        (z + w * (shell - z)).max(shell)
    }

    /// Top edge of the mask: the hairline, dropping towards the temples.
    pub fn top_y(phi: f64) -> f64 {
        let t = phi / PHI_MAX;
        Y_TOP - HAIRLINE_DROP * t * t
    }

    /// Bottom edge of the mask: the jaw line from the menton round to the gonion (at the
    /// silhouette, phi = 90°), then the ramus's back edge rising towards the ear.
    pub fn bottom_y(phi: f64) -> f64 {
        let half = std::f64::consts::FRAC_PI_2;
        if phi <= half {
            Y_MENTON + (Y_GONION - Y_MENTON) * (1.0 - phi.cos())
        } else {
            Y_GONION + (Y_BACK_BOTTOM - Y_GONION) * (phi - half) / (PHI_MAX - half)
        }
    }
}

/// The pupil's frontal position: mid-fissure, halfway between the lid margins.
pub fn pupil_xy() -> [f64; 2] {
    let x = (EN_EN + EX_EX) / 4.0;
    let y = (Y_ENDOCANTHION + Y_EXOCANTHION) / 2.0 + (UPPER_LID_ARCH - LOWER_LID_ARCH) / 2.0;
    [x, y]
}

/// The lid margin at fissure fraction `t` in [0, 1] (0 at the endocanthion).
pub fn lid_margin(lid: Lid, t: f64) -> [f64; 2] {
    let (x0, x1) = (EN_EN / 2.0, EX_EX / 2.0);
    let x = x0 + t * (x1 - x0);
    let base = Y_ENDOCANTHION + t * (Y_EXOCANTHION - Y_ENDOCANTHION);
    // The upper lid peaks a little medially of centre, the lower dips a little laterally
    // (the almond shape); the powers keep both corners sharp.
    let s = |skew: f64| (std::f64::consts::PI * t.powf(skew)).sin().max(0.0);
    match lid {
        Lid::Upper => [x, base + UPPER_LID_ARCH * s(0.9).powf(0.8)],
        Lid::Lower => [x, base - LOWER_LID_ARCH * s(1.15).powf(0.9)],
    }
}

/// The fissure fraction of the extreme (highest upper / lowest lower) lid point, found by
/// fine sampling, so palpebrale superius / inferius are exactly the extreme vertices.
pub fn lid_extreme(lid: Lid) -> f64 {
    const STEPS: usize = 20_000;
    let key = |t: f64| match lid {
        Lid::Upper => lid_margin(lid, t)[1],
        Lid::Lower => -lid_margin(lid, t)[1],
    };
    let mut best = 0.5;
    for i in 1..STEPS {
        let t = i as f64 / STEPS as f64;
        if key(t) > key(best) {
            best = t;
        }
    }
    best
}

/// The upper vermilion border at x: Cupid's bow, peaking over the philtral columns and
/// dipping to labrale superius at the midline, down to the cheilion.
pub fn upper_border_y(x: f64) -> f64 {
    let xc = CH_CH / 2.0;
    let x = x.abs().min(xc);
    let peak_x = 5.0;
    if x <= peak_x {
        let t = x / peak_x;
        Y_LABRALE_SUPERIUS + 1.2 * (t * (2.0 - t))
    } else {
        let t = (x - peak_x) / (xc - peak_x);
        let top = Y_LABRALE_SUPERIUS + 1.2;
        top + (Y_CHEILION - top) * t.powf(1.6)
    }
}

/// The lip line (where the lips meet) at x, from the stomion to the cheilion.
pub fn lip_line_y(x: f64) -> f64 {
    let t = (x.abs() / (CH_CH / 2.0)).min(1.0);
    Y_STOMION + (Y_CHEILION - Y_STOMION) * t * t
}

/// The lower vermilion border at x, from labrale inferius round to the cheilion.
pub fn lower_border_y(x: f64) -> f64 {
    let t = (x.abs() / (CH_CH / 2.0)).min(1.0);
    Y_LABRALE_INFERIUS + (Y_CHEILION - Y_LABRALE_INFERIUS) * t.powf(2.2)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_monotone_interpolant_passes_its_data_and_does_not_overshoot() {
        let p = Pchip::new(&[(0.0, 0.0), (1.0, 2.0), (2.0, 2.0), (3.0, 0.0)]);
        assert!((p.at(1.0) - 2.0).abs() < 1e-12);
        for i in 0..=300 {
            let v = p.at(i as f64 / 100.0);
            assert!((-1e-12..=2.0 + 1e-12).contains(&v), "{v}");
        }
    }

    #[test]
    fn the_silhouette_is_widest_at_the_zygion() {
        let a = Anatomy::new();
        let at_zy = a.half_width(Y_ZYGION);
        assert!((at_zy - ZY_ZY / 2.0).abs() < 1e-12);
        for i in 0..400 {
            let y = Y_MENTON + i as f64 * 0.5;
            assert!(a.half_width(y) <= at_zy + 1e-12, "{y}");
        }
    }

    #[test]
    fn the_lid_margins_meet_at_the_canthi_and_enclose_the_pupil() {
        for lid in [Lid::Upper, Lid::Lower] {
            assert!((lid_margin(lid, 0.0)[1] - Y_ENDOCANTHION).abs() < 1e-9);
            assert!((lid_margin(lid, 1.0)[1] - Y_EXOCANTHION).abs() < 1e-9);
        }
        let p = pupil_xy();
        let up = lid_margin(Lid::Upper, 0.5)[1];
        let low = lid_margin(Lid::Lower, 0.5)[1];
        assert!(low < p[1] && p[1] < up, "{low} {} {up}", p[1]);
    }
}
