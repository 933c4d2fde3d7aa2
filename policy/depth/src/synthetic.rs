//! An analytic tabletop view for tests and benchmarks without a renderer: a pinhole camera at the world
//! origin looking along +z at a tilted table plane (so 1/z is affine in the pixel coordinates, as for any
//! plane), a box face standing in front of it, and nothing at all (depth 0, segmentation −1) in the top rows.

use contract::CameraObservation;
use std::ops::Range;

/// Segmentation ids of the synthetic view.
pub const TABLE: i32 = 0;
pub const BOX: i32 = 1;
/// Depth of the box face, metres.
pub const BOX_DEPTH: f32 = 0.45;
/// Colours: table, box, background.
pub const TABLE_RGB: [u8; 3] = [150, 120, 80];
pub const BOX_RGB: [u8; 3] = [40, 90, 200];
pub const SKY_RGB: [u8; 3] = [200, 200, 220];

/// The box's columns and rows in a `width`×`height` view.
pub fn box_rect(width: usize, height: usize) -> (Range<usize>, Range<usize>) {
    (5 * width / 16..9 * width / 16, 3 * height / 8..5 * height / 8)
}

/// Rows that see nothing (the top eighth).
pub fn sky_rows(height: usize) -> Range<usize> {
    0..height / 8
}

/// The table's depth at pixel (u, v): 1/z runs affinely from 1/1.5 m⁻¹ at the top-left to about 1/0.86 m⁻¹
/// at the bottom-right, whatever the image size.
pub fn table_depth(u: usize, v: usize, width: usize, height: usize) -> f32 {
    let inv = 1.0 / 1.5 + 0.4 * v as f64 / height as f64 + 0.1 * u as f64 / width as f64;
    (1.0 / inv) as f32
}

/// The view, named `name`, with its point cloud computed.
pub fn tabletop_view(name: &str, width: usize, height: usize) -> CameraObservation {
    let n = width * height;
    let (bx, by) = box_rect(width, height);
    let sky = sky_rows(height);
    let (mut depth, mut rgb, mut segmentation) = (vec![0f32; n], vec![0u8; 3 * n], vec![-1i32; n]);
    for v in 0..height {
        for u in 0..width {
            let i = v * width + u;
            let (z, c, g) = if bx.contains(&u) && by.contains(&v) {
                (BOX_DEPTH, BOX_RGB, BOX)
            } else if sky.contains(&v) {
                (0.0, SKY_RGB, -1)
            } else {
                (table_depth(u, v, width, height), TABLE_RGB, TABLE)
            };
            depth[i] = z;
            rgb[3 * i..3 * i + 3].copy_from_slice(&c);
            segmentation[i] = g;
        }
    }
    let f = width as f64;
    let mut view = CameraObservation {
        name: name.to_string(),
        width,
        height,
        rgb,
        depth,
        segmentation,
        intrinsics: [
            [f, 0.0, (width as f64 - 1.0) / 2.0],
            [0.0, f, (height as f64 - 1.0) / 2.0],
            [0.0, 0.0, 1.0],
        ],
        extrinsics: [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 0.0],
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
        ],
        point_cloud: Vec::new(),
        masks: Vec::new(),
    };
    view.compute_point_cloud();
    view
}
