//! The depth-corruption stage on synthetic views (no renderer): mask statistics, determinism and stream
//! independence, the axial-noise formula, material dropout, the range gate and edge models, and validity of
//! every output. What needs real renders (the stereo shadow's geometry, material tags from an MJCF scene,
//! the hook in the episode loop) is tested in the harness.

mod common;

use common::{count, seeds, views};
use contract::CameraObservation;
use depth::corrupt::masks::{draw_blocks, rasterize};
use depth::corrupt::sensor::axial_sigma;
use depth::synthetic::{box_rect, tabletop_view, BOX};
use depth::{corrupt_view, parse_for_run, BlockShape, DepthStage, MaterialTags, Spec, Surface, PRESETS};
use rand::SeedableRng;

const CAMERAS: &[&str] = &[
    "front",
    "wrist_left",
    "wrist_right",
    "overhead",
    "over_shoulder_left",
    "over_shoulder_right",
];

fn spec(s: &str) -> Spec {
    Spec::parse(s, CAMERAS).unwrap()
}

fn corrupted(v: &CameraObservation, s: &Spec, seed: u64, tags: &MaterialTags) -> CameraObservation {
    let mut c = v.clone();
    corrupt_view(&mut c, s.models_for(&v.name), &seeds(seed), tags).unwrap();
    c
}

/// The synthetic view with the left half of its box relabelled geom 2, and tags making geom 1 (the right
/// half) reflective and geom 2 transparent.
fn tagged_view(name: &str) -> (CameraObservation, MaterialTags) {
    let mut v = tabletop_view(name, 256, 256);
    let (bx, _) = box_rect(256, 256);
    let mid = (bx.start + bx.end) / 2;
    for (i, g) in v.segmentation.iter_mut().enumerate() {
        if *g == BOX && i % 256 < mid {
            *g = 2;
        }
    }
    (
        v,
        MaterialTags::from_geom_materials([None, Some("reflective_metal"), Some("transparent_glass")]),
    )
}

#[test]
fn hole_rate_matches_the_requested_rate_within_sampling_error() {
    let views = views(&["front", "wrist_left", "wrist_right"]);
    // 0.05 takes the sparse (geometric-gap) path, 0.4 the per-pixel one.
    for rate in [0.05f64, 0.4] {
        let s = spec(&format!("holes:{rate}"));
        let (mut holes, mut pixels) = (0usize, 0usize);
        for seed in 0..10 {
            for v in &views {
                let c = corrupted(v, &s, seed, &MaterialTags::default());
                let m = c.mask("hole").unwrap();
                holes += count(m);
                pixels += m.len();
                for (i, &hole) in m.iter().enumerate() {
                    assert_eq!(
                        c.depth[i] == 0.0,
                        hole || v.depth[i] == 0.0,
                        "depth is 0 exactly on holes (and where nothing was hit)"
                    );
                }
            }
        }
        let measured = holes as f64 / pixels as f64;
        let sigma = (rate * (1.0 - rate) / pixels as f64).sqrt();
        assert!(
            (measured - rate).abs() < 5.0 * sigma,
            "rate {rate}: measured {measured} over {pixels} px (σ {sigma})"
        );
    }
}

fn blob_is_connected(px: &[(usize, usize)]) -> bool {
    let set: std::collections::HashSet<(usize, usize)> = px.iter().copied().collect();
    let mut seen = std::collections::HashSet::new();
    let mut stack = vec![px[0]];
    while let Some(p) = stack.pop() {
        if !seen.insert(p) {
            continue;
        }
        for (dx, dy) in [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)] {
            let q = ((p.0 as i64 + dx) as usize, (p.1 as i64 + dy) as usize);
            if set.contains(&q) && !seen.contains(&q) {
                stack.push(q);
            }
        }
    }
    seen.len() == set.len()
}

#[test]
fn blocks_have_the_requested_count_and_sizes() {
    for shape in [BlockShape::Rect, BlockShape::Blob, BlockShape::Mixed] {
        for seed in 0..50 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let (count_req, size) = (6, [20usize, 48]);
            let blocks = draw_blocks(256, 256, count_req, size, shape, &mut rng);
            assert_eq!(blocks.len(), count_req);
            let mask = rasterize(256, 256, &blocks);
            for b in &blocks {
                assert!(
                    b.x0 + b.width <= 256 && b.y0 + b.height <= 256,
                    "block leaves the image: {b:?}"
                );
                assert!(
                    (size[0]..=size[1]).contains(&b.width) && (size[0]..=size[1]).contains(&b.height),
                    "{b:?}"
                );
                if shape != BlockShape::Mixed {
                    assert_eq!(b.shape, shape);
                }
                // The region's pixels: all inside its box, all in the mask; a rectangle fills its box, a blob
                // spans at least half of its box each way and covers at least a quarter of it.
                let px: Vec<(usize, usize)> = (b.y0..b.y0 + b.height)
                    .flat_map(|y| (b.x0..b.x0 + b.width).map(move |x| (x, y)))
                    .filter(|&(x, y)| b.contains(x, y))
                    .collect();
                assert!(px.iter().all(|&(x, y)| mask[y * 256 + x]));
                let (xs, ys) = (px.iter().map(|p| p.0), px.iter().map(|p| p.1));
                let span_x = xs.clone().max().unwrap() - xs.min().unwrap() + 1;
                let span_y = ys.clone().max().unwrap() - ys.min().unwrap() + 1;
                if b.shape == BlockShape::Rect {
                    assert_eq!(px.len(), b.width * b.height);
                } else {
                    assert!(
                        2 * span_x >= b.width && 2 * span_y >= b.height && 4 * px.len() >= b.width * b.height,
                        "{b:?}: {span_x}×{span_y}, {} px",
                        px.len()
                    );
                    assert!(blob_is_connected(&px), "{b:?} is not contiguous");
                }
            }
            // The mask is exactly the union of the regions.
            assert_eq!(
                count(&mask),
                (0..256 * 256)
                    .filter(|&i| blocks.iter().any(|b| b.contains(i % 256, i / 256)))
                    .count()
            );
        }
    }
    // Through the spec: the block mask is what the model's own stream, seeded by seeds(camera, "blocks"),
    // draws.
    let v = tabletop_view("front", 256, 256);
    let c = corrupted(
        &v,
        &spec("blocks:3x(30-40px):shape=rect"),
        9,
        &MaterialTags::default(),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seeds(9)("front", "blocks"));
    let expected = rasterize(
        256,
        256,
        &draw_blocks(256, 256, 3, [30, 40], BlockShape::Rect, &mut rng),
    );
    assert!(c.mask("block").unwrap() == expected.as_slice());
    let n = count(&expected);
    assert!((900..=3 * 1600).contains(&n), "{n} px");
}

#[test]
fn the_same_seeds_give_the_same_corruption_and_other_seeds_another() {
    let (v, tags) = tagged_view("front");
    let s = spec("d435,paper");
    let a = corrupted(&v, &s, 3, &tags);
    let b = corrupted(&v, &s, 3, &tags);
    assert!(a.masks == b.masks);
    assert!(a
        .depth
        .iter()
        .zip(&b.depth)
        .all(|(x, y)| x.to_bits() == y.to_bits()));
    let names: Vec<&str> = a.masks.iter().map(|m| m.name.as_str()).collect();
    assert_eq!(
        names,
        ["range", "material", "shadow", "edge", "flying", "hole", "block"]
    );
    for other in [4, 5, 6] {
        let c = corrupted(&v, &s, other, &tags);
        assert!(c.mask("hole") != a.mask("hole") && c.mask("block") != a.mask("block"));
    }
    // Another camera's view with the same run seeds: other masks (the seeds take the camera).
    let (w, _) = tagged_view("wrist_left");
    let c = corrupted(&w, &spec("paper"), 3, &tags);
    assert!(c.mask("hole") != a.mask("hole") && c.mask("block") != a.mask("block"));
    // Adding a model does not change the draws of the others (each has its own stream).
    let holes_only = corrupted(&v, &spec("holes:0.01"), 3, &tags);
    assert!(holes_only.mask("hole") == a.mask("hole"));
    // The stage applies each camera's section with the same streams as corrupt_view, and leaves the point
    // cloud to the caller.
    let stage = DepthStage::new(spec("realsense"), tags.clone());
    let mut both = vec![v.clone(), w.clone()];
    stage.apply(&mut both, &seeds(3)).unwrap();
    for (applied, view) in both.iter().zip([&v, &w]) {
        let direct = corrupted(view, &stage.spec, 3, &tags);
        assert!(
            applied.masks == direct.masks
                && applied
                    .depth
                    .iter()
                    .zip(&direct.depth)
                    .all(|(x, y)| x.to_bits() == y.to_bits()),
            "{}",
            view.name
        );
        assert!(
            applied
                .point_cloud
                .iter()
                .zip(&view.point_cloud)
                .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits)),
            "{}: apply back-projected",
            view.name
        );
    }
    assert_eq!(
        both[1].mask("range").map(count),
        Some(count(
            &v.depth
                .iter()
                .map(|&z| !(0.07..=1.0).contains(&z))
                .collect::<Vec<_>>()
        )),
        "wrist cameras get the D405 range"
    );
}

#[test]
fn axial_noise_has_the_standard_deviation_of_the_d4xx_formula() {
    let v = tabletop_view("front", 256, 256);
    let fx = v.intrinsics[0][0] as f32;
    // Two depths: the table's near band (0.86–1 m) and the box face (0.45 m).
    for (lo, hi) in [(0.8f32, 1.0f32), (0.44, 0.46)] {
        let (mut sq, mut pred_sq, mut n) = (0f64, 0f64, 0usize);
        for seed in 0..8 {
            let c = corrupted(&v, &spec("axial:d435"), seed, &MaterialTags::default());
            for i in 0..v.depth.len() {
                let z = v.depth[i];
                if (lo..hi).contains(&z) {
                    let e = (c.depth[i] - z) as f64;
                    sq += e * e;
                    pred_sq += (axial_sigma(z, 0.08, fx, 0.05) as f64).powi(2);
                    n += 1;
                }
            }
        }
        assert!(n > 20_000, "only {n} pixels in [{lo}, {hi}) m");
        let (measured, predicted) = ((sq / n as f64).sqrt(), (pred_sq / n as f64).sqrt());
        // The formula at the band's middle, as a sanity check of the constants: z²·s/(f·B).
        let mid = (lo + hi) as f64 / 2.0;
        let nominal = mid * mid * 0.08 / (fx as f64 * 0.05);
        assert!(
            (predicted / nominal - 1.0).abs() < 0.15,
            "{predicted} vs {nominal}"
        );
        assert!(
            (measured / predicted - 1.0).abs() < 0.05,
            "in [{lo}, {hi}) m: σ measured {measured:.6} m, formula {predicted:.6} m ({n} px)"
        );
    }
}

#[test]
fn material_dropout_removes_exactly_the_tagged_geoms_pixels() {
    let (v, tags) = tagged_view("front");
    assert_eq!(tags.geoms(Surface::Reflective), vec![1]);
    assert_eq!(tags.geoms(Surface::Transparent), vec![2]);
    let on = |i: usize, g: i32| v.segmentation[i] == g;
    for (text, drops_reflective, drops_transparent) in [
        ("material", true, true),
        ("material:reflective=0:transparent=1", false, true),
        ("material:reflective=1:transparent=0", true, false),
    ] {
        let c = corrupted(&v, &spec(text), 5, &tags);
        let m = c.mask("material").unwrap();
        for (i, &dropped) in m.iter().enumerate() {
            let expected = (drops_reflective && on(i, 1)) || (drops_transparent && on(i, 2));
            assert_eq!(dropped, expected, "{text}: pixel {i}");
            if expected {
                assert_eq!(c.depth[i], 0.0);
                assert!(c.point_cloud[i][0].is_nan());
            } else {
                assert_eq!(
                    c.depth[i].to_bits(),
                    v.depth[i].to_bits(),
                    "an untagged pixel changed"
                );
            }
        }
    }
    // A rate between 0 and 1 drops about that share of the tagged pixels.
    let c = corrupted(&v, &spec("material:reflective=0.5:transparent=0"), 5, &tags);
    let (dropped, tagged) = (
        count(c.mask("material").unwrap()),
        (0..v.depth.len()).filter(|&i| on(i, 1)).count(),
    );
    assert!(
        (dropped as f64 / tagged as f64 - 0.5).abs() < 0.05,
        "{dropped} of {tagged}"
    );
    // Without segmentation the model cannot run.
    let mut blind = v.clone();
    blind.segmentation.clear();
    assert!(
        corrupt_view(&mut blind, spec("material").models_for("front"), &seeds(0), &tags)
            .unwrap_err()
            .to_string()
            .contains("needs segmentation")
    );
}

#[test]
fn no_corruption_ever_produces_negative_nan_or_infinite_depth() {
    let mut texts: Vec<String> = PRESETS.iter().map(|(n, _)| n.to_string()).collect();
    texts.extend(
        [
            "axial:s=50:b=0.001",
            "quant:step=20:b=0.001",
            "quant:step=0.001:b=10",
            "edge:0.001:drop=0.1:fly=0.9:width=3",
            "range:0.5-0.6,shadow:b=0.5,axial:d405,quant:step=5:b=0.01",
            "holes:1,blocks:8x(256px)",
            "range:d405,axial:s=10:b=0.002,quant:d405,paper",
        ]
        .map(String::from),
    );
    let views: Vec<(CameraObservation, MaterialTags)> = CAMERAS.iter().map(|c| tagged_view(c)).collect();
    for text in &texts {
        let s = spec(text);
        for seed in 0..3 {
            for (v, tags) in &views {
                let c = corrupted(v, &s, seed, tags);
                for (i, &z) in c.depth.iter().enumerate() {
                    assert!(
                        z.is_finite() && z >= 0.0,
                        "{text} on {}: depth {z} at {i}",
                        v.name
                    );
                    let p = c.point_cloud[i];
                    assert_eq!(z == 0.0, p[0].is_nan(), "{text}: point/depth validity disagree");
                    assert!(z == 0.0 || p != [0.0; 3], "{text}: a point at the camera origin");
                }
                if let Some(fly) = c.mask("flying") {
                    assert!((0..fly.len()).filter(|&i| fly[i]).all(|i| c.depth[i] > 0.0));
                }
            }
        }
    }
}

#[test]
fn range_gate_and_edges_act_where_they_should() {
    for v in views(&["front", "wrist_left"]) {
        let c = corrupted(&v, &spec("range:0.5-1.2"), 0, &MaterialTags::default());
        let m = c.mask("range").unwrap();
        assert!(count(m) > 1000 && count(m) < m.len() / 2);
        for (&gated, &z) in m.iter().zip(&v.depth) {
            assert_eq!(gated, !(0.5..=1.2).contains(&z), "{}: pixel at {z} m", v.name);
        }
        let c = corrupted(
            &v,
            &spec("edge:0.05:rel=0:drop=0.5:fly=0.5"),
            0,
            &MaterialTags::default(),
        );
        let (drop, fly) = (c.mask("edge").unwrap(), c.mask("flying").unwrap());
        assert!(count(drop) > 0 && count(fly) > 0, "{}: no edge pixels", v.name);
        let (w, h) = (v.width, v.height);
        for i in 0..drop.len() {
            let (x, y) = (i % w, i / w);
            let nb: Vec<f32> = [
                (x > 0).then(|| i - 1),
                (x + 1 < w).then(|| i + 1),
                (y > 0).then(|| i - w),
                (i + w < drop.len()).then(|| i + w),
            ]
            .into_iter()
            .flatten()
            .map(|j| v.depth[j])
            .collect();
            let on_edge = nb.iter().any(|&zj| zj > 0.0 && (zj - v.depth[i]).abs() > 0.05);
            if drop[i] || fly[i] {
                assert!(
                    on_edge && !(drop[i] && fly[i]),
                    "{}: pixel {i} is not at a discontinuity",
                    v.name
                );
            }
            if fly[i] {
                let (near, far) = (y.saturating_sub(1)..=(y + 1).min(h - 1))
                    .flat_map(|yy| (x.saturating_sub(1)..=(x + 1).min(w - 1)).map(move |xx| yy * w + xx))
                    .map(|j| v.depth[j])
                    .filter(|&z| z > 0.0)
                    .fold((f32::INFINITY, 0f32), |(a, b), z| (a.min(z), b.max(z)));
                assert!(
                    c.depth[i] >= near - 1e-6 && c.depth[i] <= far + 1e-6,
                    "flying pixel outside [{near}, {far}]"
                );
            }
        }
        // A wider band reaches further from the discontinuity, never less far.
        let wide = corrupted(
            &v,
            &spec("edge:0.05:rel=0:width=3:drop=1"),
            0,
            &MaterialTags::default(),
        );
        let narrow = corrupted(
            &v,
            &spec("edge:0.05:rel=0:width=1:drop=1"),
            0,
            &MaterialTags::default(),
        );
        let (wm, nm) = (wide.mask("edge").unwrap(), narrow.mask("edge").unwrap());
        assert!(nm.iter().zip(wm).all(|(&n, &w)| !n || w) && count(wm) > 2 * count(nm));
    }
}

#[test]
fn a_spec_for_a_run_checks_cameras_and_image_size() {
    let err = |text: &str, cams: &[&str], size: usize| {
        let cams: Vec<String> = cams.iter().map(|c| c.to_string()).collect();
        format!(
            "{:#}",
            parse_for_run(text, CAMERAS, &cams, size, size).unwrap_err()
        )
    };
    assert!(err("blocks:2x(100-300px)", &["front"], 256)
        .contains("bad --depth-corruption `blocks:2x(100-300px)`: token `blocks:2x(100-300px):shape=mixed`: a block of up to 300 px does not fit a 256×256 image"));
    assert!(err("paper", &["front", "left_eye"], 256).contains("unknown camera `left_eye`"));
    assert!(err("wrist=d405", &["front"], 256)
        .contains("camera pattern `wrist` in `wrist=d405` matches no camera"));
    assert!(
        parse_for_run("realsense", CAMERAS, &["front".to_string()], 256, 256)
            .unwrap()
            .models_for("wrist_left")
            .len()
            == 6
    );
}
