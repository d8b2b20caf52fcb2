//! Every tunable of the face search: cascade files and where to look for them, search
//! sizes and steps, eye confirmation, and the skin model's limits.

use std::path::PathBuf;

/// Tunables of face finding.
#[derive(Clone, Debug, PartialEq)]
pub struct FaceConfig {
    /// The folders searched for OpenCV's cascade files, in order.
    pub cascade_dirs: Vec<PathBuf>,
    /// Cascade files tried in order until one finds a face: Haar `alt2` (the most precise
    /// of OpenCV's frontal cascades), Haar `default` (more tolerant), LBP `improved`.
    pub cascades: Vec<String>,
    /// A fast cascade whose boxes seed the first cascade's portrait-sized search (`None`:
    /// that search runs on the whole photo). OpenCV's original LBP frontal cascade frames
    /// a face as Haar `alt2` does at about a quarter of its cost. Each seed is searched
    /// again by the first cascade around itself
    /// ([`FaceConfig::refine_width`]), so the box kept is that cascade's own; unless
    /// exactly one refined seed is left and the eyes confirm it, the first cascade
    /// searches the whole photo, as without a seed.
    pub seed_cascade: Option<String>,
    /// Scale step of the cascade's image pyramid; OpenCV's documented default 1.1.
    pub scale_factor: f64,
    /// Scale step of the first, whole-photo face search: coarser, since every box it
    /// finds is searched again at [`FaceConfig::scale_factor`] around itself
    /// ([`FaceConfig::refine_width`]); 1.2 needs about half the pyramid's levels.
    pub coarse_scale_factor: f64,
    /// Neighbouring detections needed to accept a face; OpenCV's default 3.
    pub min_neighbors: i32,
    /// Smallest face, as a fraction of the image's shorter side: a portrait's face fills
    /// far more; 10% still accepts a group photo's largest face.
    pub min_face_fraction: f64,
    /// Smallest face of the first, cheaper search, as a fraction of the image's shorter
    /// side: the photos facefit takes are portraits whose face spans 30-60% of the frame,
    /// and the search costs as the inverse square of this. Only when no face this large is
    /// found is the search repeated down to [`FaceConfig::min_face_fraction`]; so beside a
    /// face this large, smaller ones are not counted.
    pub portrait_face_fraction: f64,
    /// When the portrait-sized search found no confirmed face but at least this many of
    /// its cascades put their first box on the same face, that face is taken without
    /// searching for smaller ones (0: always search them). Independent detectors agreeing
    /// on one portrait-sized face is as much as the smaller-face passes could add; they
    /// exist for a false box on the backdrop beside a smaller real face. On real photos
    /// the eye cascade confirms few faces, and those passes cost most of their time.
    pub agreeing_cascades: usize,
    /// The eye cascade (OpenCV's, trained with and without glasses).
    pub eye_cascade: String,
    /// Scale step of the eye cascade's pyramid: coarser than the faces'
    /// [`FaceConfig::scale_factor`], since an eye box only confirms a face and ranks the
    /// pupil candidates, whose positions come from the blobs themselves. Its cost is
    /// about a quarter of a front's, and falls with the number of scales.
    pub eye_scale_factor: f64,
    /// Smallest eye box, as a fraction of the face box width: the cascade's box around an
    /// eye is ~0.3 of it (~0.2 the eye itself).
    pub min_eye_fraction: f64,
    /// Face width (pixels) the eye cascade works at: the smallest eye box searched
    /// ([`FaceConfig::min_eye_fraction`], 0.2) is then the cascade's own 20 px window, the
    /// size it was trained at, and the usual boxes (~0.3 of the face) 1.5 windows. Its
    /// cost grows with the square of this.
    pub eye_face_width: f64,
    /// The smallest face each face cascade accepts is searched at this many of the
    /// cascade's training windows wide (alt2's window is 20 px): 1.25 leaves a quarter
    /// window of detail above the size it was trained at.
    pub min_face_windows: f64,
    /// Width (pixels) every face the coarse search found is searched again at, on a crop
    /// of the working copy around it (never enlarged): ~100 px resolves the box to ~1% of
    /// the face.
    pub refine_width: f64,
    /// Skin: the Mahalanobis distance (in the face's own colour statistics) below which a
    /// pixel counts as skin; 3 keeps ~97% of a Gaussian's mass in 3D.
    pub skin_distance: f64,
    /// Skin: how many times its own standard deviation luminance may vary, since light
    /// falls off across a face far more than its chroma changes.
    pub skin_luma_slack: f64,
}

impl Default for FaceConfig {
    fn default() -> Self {
        Self {
            cascade_dirs: vec![
                PathBuf::from("/usr/share/opencv4/haarcascades"),
                PathBuf::from("/usr/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/local/share/opencv4/haarcascades"),
                PathBuf::from("/usr/local/share/opencv4/lbpcascades"),
                PathBuf::from("/usr/share/opencv/haarcascades"),
                PathBuf::from("/usr/share/opencv/lbpcascades"),
            ],
            cascades: vec![
                "haarcascade_frontalface_alt2.xml".into(),
                "haarcascade_frontalface_default.xml".into(),
                "lbpcascade_frontalface_improved.xml".into(),
            ],
            seed_cascade: Some("lbpcascade_frontalface.xml".into()),
            agreeing_cascades: 2,
            eye_cascade: "haarcascade_eye_tree_eyeglasses.xml".into(),
            eye_scale_factor: 1.15,
            min_eye_fraction: 0.2,
            eye_face_width: 100.0,
            min_face_windows: 1.25,
            refine_width: 100.0,
            scale_factor: 1.1,
            coarse_scale_factor: 1.2,
            min_neighbors: 3,
            min_face_fraction: 0.1,
            portrait_face_fraction: 0.2,
            skin_distance: 3.0,
            skin_luma_slack: 2.5,
        }
    }
}
