//! Helpers shared by the depth crate's integration tests.
#![allow(dead_code)]

use contract::CameraObservation;
use depth::synthetic::tabletop_view;

/// Test seeds: FNV-1a over (seed, camera, model), so every camera, model and seed gets its own stream. (The
/// harness derives real runs' seeds with its own derivation; the crate only needs distinct ones.)
pub fn seeds(seed: u64) -> impl Fn(&str, &str) -> u64 {
    move |camera: &str, model: &str| {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in seed
            .to_le_bytes()
            .iter()
            .chain([0xff].iter())
            .chain(camera.as_bytes())
            .chain([0xff].iter())
            .chain(model.as_bytes())
        {
            h = (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3);
        }
        h
    }
}

/// 256×256 synthetic tabletop views, one per camera name.
pub fn views(cameras: &[&str]) -> Vec<CameraObservation> {
    cameras.iter().map(|c| tabletop_view(c, 256, 256)).collect()
}

pub fn count(m: &[bool]) -> usize {
    m.iter().filter(|&&b| b).count()
}
