//! What a repair method is given.

/// One depth image to repair; all slices are H×W row-major (RGB H×W×3).
#[derive(Clone, Copy, Debug)]
pub struct RepairInput<'a> {
    pub width: usize,
    pub height: usize,
    /// Metric z-depth; values at masked pixels are ignored.
    pub depth: &'a [f32],
    /// H×W×3 RGB (methods that do not use it ignore it; it may be empty for those).
    pub rgb: &'a [u8],
    /// true = fill this pixel.
    pub invalid: &'a [bool],
}

impl RepairInput<'_> {
    /// A pixel the methods may read: not masked and a positive finite depth.
    pub(crate) fn known(&self, i: usize) -> bool {
        !self.invalid[i] && self.depth[i] > 0.0 && self.depth[i].is_finite()
    }
}
