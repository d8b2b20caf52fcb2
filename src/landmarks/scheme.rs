//! The facefit-22 landmark scheme (`docs/landmarks.md`): 9 midline points and 13 lateral
//! points per side, 35 ids in all. Ids are the strings used in files (`pronasale`,
//! `left.exocanthion`, ...); sides are always the subject's.
//!
//! An id is a small enum rather than a string so that a typo is a compile error and a map
//! keyed by ids iterates in the scheme's fixed order.

use crate::geometry::{Facing, Side, View};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

/// The 9 points on the face's midline, from brow to chin.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Midline {
    /// Most prominent midline point between the eyebrows.
    Glabella,
    /// Deepest point of the nasal bridge.
    Nasion,
    /// Nose tip.
    Pronasale,
    /// Where the septum meets the upper lip.
    Subnasale,
    /// Upper-lip midpoint on the vermilion border.
    LabraleSuperius,
    /// Midpoint of the line where the lips meet.
    Stomion,
    /// Lower-lip midpoint on the vermilion border.
    LabraleInferius,
    /// Most anterior point of the chin.
    Pogonion,
    /// Lowest point of the chin.
    Menton,
}

impl Midline {
    /// All midline points, brow to chin.
    pub const ALL: [Midline; 9] = [
        Midline::Glabella,
        Midline::Nasion,
        Midline::Pronasale,
        Midline::Subnasale,
        Midline::LabraleSuperius,
        Midline::Stomion,
        Midline::LabraleInferius,
        Midline::Pogonion,
        Midline::Menton,
    ];

    /// The id used in files.
    pub fn name(self) -> &'static str {
        match self {
            Midline::Glabella => "glabella",
            Midline::Nasion => "nasion",
            Midline::Pronasale => "pronasale",
            Midline::Subnasale => "subnasale",
            Midline::LabraleSuperius => "labrale_superius",
            Midline::Stomion => "stomion",
            Midline::LabraleInferius => "labrale_inferius",
            Midline::Pogonion => "pogonion",
            Midline::Menton => "menton",
        }
    }
}

/// The 13 points that exist once per side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Lateral {
    /// Inner eye corner.
    Endocanthion,
    /// Outer eye corner.
    Exocanthion,
    /// Highest point of the upper eyelid margin.
    PalpebraleSuperius,
    /// Lowest point of the lower eyelid margin.
    PalpebraleInferius,
    /// Centre of the pupil.
    Pupil,
    /// Inner end of the eyebrow.
    BrowInner,
    /// Highest point of the eyebrow's upper edge.
    BrowPeak,
    /// Outer end of the eyebrow.
    BrowOuter,
    /// Most lateral point of the nose wing.
    Alare,
    /// Mouth corner.
    Cheilion,
    /// Most lateral point of the face outline at the cheekbones.
    Zygion,
    /// Jaw angle on the face outline.
    Gonion,
    /// Face outline halfway between gonion and menton.
    JawMid,
}

impl Lateral {
    /// All lateral points, eyes first.
    pub const ALL: [Lateral; 13] = [
        Lateral::Endocanthion,
        Lateral::Exocanthion,
        Lateral::PalpebraleSuperius,
        Lateral::PalpebraleInferius,
        Lateral::Pupil,
        Lateral::BrowInner,
        Lateral::BrowPeak,
        Lateral::BrowOuter,
        Lateral::Alare,
        Lateral::Cheilion,
        Lateral::Zygion,
        Lateral::Gonion,
        Lateral::JawMid,
    ];

    /// The name after the side prefix in files.
    pub fn name(self) -> &'static str {
        match self {
            Lateral::Endocanthion => "endocanthion",
            Lateral::Exocanthion => "exocanthion",
            Lateral::PalpebraleSuperius => "palpebrale_superius",
            Lateral::PalpebraleInferius => "palpebrale_inferius",
            Lateral::Pupil => "pupil",
            Lateral::BrowInner => "brow_inner",
            Lateral::BrowPeak => "brow_peak",
            Lateral::BrowOuter => "brow_outer",
            Lateral::Alare => "alare",
            Lateral::Cheilion => "cheilion",
            Lateral::Zygion => "zygion",
            Lateral::Gonion => "gonion",
            Lateral::JawMid => "jaw_mid",
        }
    }
}

/// One of the 35 landmark ids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum LandmarkId {
    /// A point on the midline.
    Midline(Midline),
    /// A point on one side of the face.
    Lateral(Side, Lateral),
}

/// Number of ids in the full scheme: 9 midline + 2 x 13 lateral.
pub const LANDMARK_COUNT: usize = 35;

impl LandmarkId {
    /// Every id in the scheme's fixed order: midline, then left, then right.
    pub fn all() -> impl Iterator<Item = LandmarkId> {
        Midline::ALL
            .into_iter()
            .map(LandmarkId::Midline)
            .chain(
                Lateral::ALL
                    .into_iter()
                    .map(|l| LandmarkId::Lateral(Side::Left, l)),
            )
            .chain(
                Lateral::ALL
                    .into_iter()
                    .map(|l| LandmarkId::Lateral(Side::Right, l)),
            )
    }

    /// The 22 ids of the paper's half face: midline plus the subject's left.
    pub fn half_face() -> impl Iterator<Item = LandmarkId> {
        LandmarkId::all().filter(|id| id.side() != Some(Side::Right))
    }

    /// Parses a file id such as `pronasale` or `left.cheilion`.
    pub fn parse(s: &str) -> Option<LandmarkId> {
        if let Some(m) = Midline::ALL.into_iter().find(|m| m.name() == s) {
            return Some(LandmarkId::Midline(m));
        }
        let (prefix, rest) = s.split_once('.')?;
        let side = Side::ALL.into_iter().find(|side| side.name() == prefix)?;
        let lateral = Lateral::ALL.into_iter().find(|l| l.name() == rest)?;
        Some(LandmarkId::Lateral(side, lateral))
    }

    /// The side, or `None` on the midline.
    pub fn side(self) -> Option<Side> {
        match self {
            LandmarkId::Midline(_) => None,
            LandmarkId::Lateral(side, _) => Some(side),
        }
    }

    /// The same point on the other side (a midline point is its own mirror).
    pub fn mirrored(self) -> LandmarkId {
        match self {
            LandmarkId::Midline(_) => self,
            LandmarkId::Lateral(side, l) => LandmarkId::Lateral(side.opposite(), l),
        }
    }

    /// Dense index in `0..LANDMARK_COUNT`, in the order of [`LandmarkId::all`].
    pub fn index(self) -> usize {
        match self {
            LandmarkId::Midline(m) => m as usize,
            LandmarkId::Lateral(Side::Left, l) => Midline::ALL.len() + l as usize,
            LandmarkId::Lateral(Side::Right, l) => {
                Midline::ALL.len() + Lateral::ALL.len() + l as usize
            }
        }
    }
}

impl fmt::Display for LandmarkId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LandmarkId::Midline(m) => f.write_str(m.name()),
            LandmarkId::Lateral(side, l) => write!(f, "{}.{}", side.name(), l.name()),
        }
    }
}

impl Serialize for LandmarkId {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for LandmarkId {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let s = String::deserialize(d)?;
        LandmarkId::parse(&s)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown landmark id '{s}'")))
    }
}

/// Which points a photo shows: the front all 35; the side the midline and the lateral
/// points of the side facing the camera, except the endocanthion (behind the nasal bridge)
/// and the zygion (not on the silhouette), as `docs/landmarks.md` says.
pub fn visible_in(view: View, facing: Facing, id: LandmarkId) -> bool {
    match (view, id) {
        (View::Front, _) => true,
        (View::Side, LandmarkId::Midline(_)) => true,
        (View::Side, LandmarkId::Lateral(side, l)) => {
            let near = match facing {
                Facing::Left => Side::Left,
                Facing::Right => Side::Right,
            };
            side == near && !matches!(l, Lateral::Endocanthion | Lateral::Zygion)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scheme_has_35_distinct_ids_with_dense_indices() {
        let ids: Vec<_> = LandmarkId::all().collect();
        assert_eq!(ids.len(), LANDMARK_COUNT);
        for (i, id) in ids.iter().enumerate() {
            assert_eq!(id.index(), i, "{id}");
        }
        assert_eq!(LandmarkId::half_face().count(), 22);
    }

    #[test]
    fn every_id_parses_back_from_its_name() {
        for id in LandmarkId::all() {
            assert_eq!(LandmarkId::parse(&id.to_string()), Some(id));
        }
        assert_eq!(LandmarkId::parse("left.nose"), None);
        assert_eq!(LandmarkId::parse("middle.pupil"), None);
        assert_eq!(LandmarkId::parse("Pronasale"), None);
    }

    #[test]
    fn mirroring_swaps_sides_and_keeps_the_midline() {
        let l = LandmarkId::parse("left.cheilion").unwrap();
        assert_eq!(l.mirrored().to_string(), "right.cheilion");
        let m = LandmarkId::Midline(Midline::Stomion);
        assert_eq!(m.mirrored(), m);
    }
}
