//! Scoring repairs against the clean depth, and the depth-eval report, on synthetic views; the timing of
//! every model, preset and repair runs on them too.

mod common;

use common::{count, seeds, views};
use depth::repair::{Repair, REPAIR_METHODS};
use depth::score::{cited_rows, DepthEvalReport, Markup, MethodStats, Scorer, HEADER, REGIONS};
use depth::{corrupt_view, MaterialTags, Spec};

const CAMERAS: &[&str] = &["front", "wrist_left"];

/// Pipe tables without escaping.
struct Plain;

impl Markup for Plain {
    fn is_latex(&self) -> bool {
        false
    }
    fn escape(&self, s: &str) -> String {
        s.to_string()
    }
    fn line(&self, cells: &[String]) -> String {
        format!("| {} |\n", cells.join(" | "))
    }
    fn dash(&self) -> &'static str {
        "-"
    }
}

const CITED: &str = r#"{"table4_depth_repair": {"source": "MV-Actor, Table 4", "columns": ["setting", "mae_all", "mae_miss", "mae_obs"], "rows": [["Sensor only", 0.150, 1.146, 0.010], ["+ RGB", 0.014, 0.049, 0.009]]}}"#;

fn methods() -> Vec<Repair> {
    REPAIR_METHODS.iter().map(|n| Repair::parse(n).unwrap()).collect()
}

/// Scores every method on two views of each camera with the `paper` masks.
fn scored(corruption: &str) -> (Scorer, Spec) {
    let spec = Spec::parse(corruption, CAMERAS).unwrap();
    let mut scorer = Scorer::new(
        spec.clone(),
        methods(),
        CAMERAS.iter().map(|c| c.to_string()).collect(),
    );
    for seed in 0..2 {
        for v in views(CAMERAS) {
            scorer
                .add_view(&v, &seeds(seed), &MaterialTags::default())
                .unwrap();
        }
    }
    (scorer, spec)
}

fn pooled(scorer: &Scorer, method: usize) -> MethodStats {
    let mut p = MethodStats::default();
    scorer.stats[method].iter().for_each(|s| p.merge(s));
    p
}

#[test]
fn scores_have_the_structure_of_the_papers_table() {
    let (scorer, spec) = scored("paper");
    let none = pooled(&scorer, 0);
    let [all, miss, obs] = [0, 1, 2].map(|r| none.regions[r].mae().unwrap());
    // Without noise the observed pixels are exact; a missing pixel's error is its whole depth.
    assert_eq!(obs, 0.0);
    let truth = &scorer.truth;
    let mean_depth = truth.iter().map(|t| t.depth_sum).sum::<f64>()
        / truth.iter().map(|t| t.surface_pixels).sum::<u64>() as f64;
    assert!(
        (miss / mean_depth - 1.0).abs() < 0.3,
        "none miss {miss} vs mean depth {mean_depth}"
    );
    assert!(all > 0.0 && all < miss);
    for (mi, m) in methods().iter().enumerate() {
        let p = pooled(&scorer, mi);
        assert_eq!(
            p.regions[2].mae(),
            Some(0.0),
            "{} changed observed pixels",
            m.name()
        );
        assert_eq!(p.views, 4);
        assert_eq!(
            p.regions[0].pixels, none.regions[0].pixels,
            "the same pixels are scored for every method"
        );
        if *m != Repair::None {
            assert!(
                p.regions[1].mae().unwrap() < 0.1 * miss,
                "{}: miss MAE {:?}",
                m.name(),
                p.regions[1].mae()
            );
        }
    }
    assert!(
        pooled(&scorer, 3).regions[1].mae() < pooled(&scorer, 1).regions[1].mae(),
        "rgb beats nearest inside the blocks"
    );
    // The scorer corrupts each view exactly as the stage does with the same seeds.
    let mut expected = std::collections::BTreeMap::new();
    for seed in 0..2 {
        let mut v = views(&["front"]).remove(0);
        corrupt_view(
            &mut v,
            spec.models_for("front"),
            &seeds(seed),
            &MaterialTags::default(),
        )
        .unwrap();
        for m in &v.masks {
            *expected.entry(m.name.clone()).or_insert(0) += count(&m.pixels) as u64;
        }
    }
    assert_eq!(scorer.truth[0].mask_pixels, expected);
    assert_eq!(scorer.truth[0].views, 2);
}

fn report(scorer: Scorer, spec: &Spec) -> DepthEvalReport {
    DepthEvalReport {
        task: "synthetic".into(),
        seed: 0,
        episodes: 1,
        expert_successes: 1,
        image_size: [256, 256],
        corruption: spec.text.clone(),
        corruption_expanded: spec.canonical(),
        cameras: scorer.cameras().to_vec(),
        methods: scorer.method_names(),
        truth: scorer.truth,
        stats: scorer.stats,
        harness_version: "test".into(),
        mujoco_version: "none".into(),
    }
}

#[test]
fn the_report_lists_every_method_and_camera_then_the_cited_rows() {
    let (scorer, spec) = scored("paper,axial:d405");
    let rep = report(scorer, &spec);
    let cited = cited_rows(CITED).unwrap();
    assert_eq!(cited.rows.len(), 2);
    assert_eq!(cited.rows[0].mae, [0.150, 1.146, 0.010]);
    let md = rep.render(&Plain, &cited);
    assert!(md.contains("| Method | Camera | MAE all (m) | MAE miss (m) | MAE obs (m) | RMSE all (m) | AbsRel all | ≤5 mm (%) | ≤10 mm (%) | ≤20 mm (%) | CPU ms/view |"), "{md}");
    assert!(!md.contains("Δobs"));
    assert!(
        md.contains("| Sensor only (MV-Actor, cited) | - | 0.150 | 1.146 | 0.010 | - | - | - | - | - | - |"),
        "{md}"
    );
    assert!(md.contains("Cited rows: MV-Actor, Table 4."));
    let rows: Vec<&str> = md
        .lines()
        .filter(|l| l.starts_with("| ") && !l.starts_with("| Method"))
        .collect();
    assert_eq!(rows.len(), REPAIR_METHODS.len() * (1 + CAMERAS.len()) + 2);
    assert!(
        rows.iter().all(|r| r.matches(" | ").count() == HEADER.len() - 1),
        "every row has every column"
    );
    assert!(rows[0].starts_with("| none | pooled |") && rows[1].starts_with("|  | front |"));
    // With noise the observed pixels carry the sensor's error, the same for every method.
    let obs: Vec<f64> = (0..REPAIR_METHODS.len())
        .map(|m| rep.pooled(m).regions[2].mae().unwrap())
        .collect();
    assert!(obs[0] > 0.0 && obs.iter().all(|&o| o == obs[0]), "{obs:?}");
    let csv = rep.to_csv(&cited, |f| {
        if f.contains(',') {
            format!("\"{f}\"")
        } else {
            f.to_string()
        }
    });
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "method,camera,region,pixels,mae_m,rmse_m,absrel,within_5mm_pct,within_10mm_pct,within_20mm_pct,ms_per_view,source");
    assert_eq!(
        lines.len(),
        1 + REPAIR_METHODS.len() * (1 + CAMERAS.len()) * REGIONS.len() + 2 * 3
    );
    assert!(lines.iter().any(|l| l.starts_with("rgb,pooled,miss,")));
    assert!(lines.contains(&"Sensor only,,miss,,1.146,,,,,,,\"MV-Actor, Table 4\""));
    let json = serde_json::to_value(&rep).unwrap();
    assert!(json["stats"][0][0]["regions"][0]["sum_abs"].as_f64().unwrap() > 0.0);
    assert!(json["stats"][0][0].get("obs_change_sum").is_none());
}

#[test]
fn every_model_preset_and_method_can_be_timed_without_a_renderer() {
    let mut views = views(CAMERAS);
    let tags = MaterialTags::from_geom_materials([None, Some("reflective_metal")]);
    views.iter_mut().for_each(|v| assert!(!v.segmentation.is_empty()));
    let input = Spec::parse("paper", CAMERAS).unwrap();
    let all = ["front", "wrist_left", "wrist_right"];
    let repairs: Vec<Repair> = REPAIR_METHODS.iter().map(|m| Repair::parse(m).unwrap()).collect();
    let bench = depth::bench::run_depth_bench(
        &views,
        &tags,
        &all,
        1,
        &input,
        &repairs,
        &|rep, view, camera, model| seeds(rep * 1000 + view)(camera, model),
    )
    .unwrap();
    let kinds: Vec<&str> = bench.rows.iter().map(|r| r.kind).collect();
    assert_eq!(
        kinds.len(),
        depth::bench::BENCH_MODELS.len() + depth::bench::BENCH_PRESETS.len() + REPAIR_METHODS.len()
    );
    assert!(kinds.contains(&"model") && kinds.contains(&"preset") && kinds.contains(&"repair"));
    // Every model, preset and method is timed once, under its own name.
    let names: Vec<&str> = bench.rows.iter().map(|r| r.name.as_str()).collect();
    for m in REPAIR_METHODS {
        assert_eq!(names.iter().filter(|n| **n == *m).count(), 1, "{m}: {names:?}");
    }
    let mut unique = names.clone();
    unique.sort_unstable();
    unique.dedup();
    assert_eq!(unique.len(), names.len(), "{names:?}");
    assert_eq!((bench.views, bench.width, bench.height), (2, 256, 256));
}
