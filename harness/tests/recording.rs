//! `harness run --record`: real lift_ball episodes recorded to real `.rrd` files, read back with the Rerun
//! 0.36.3 decoder (`record::read`), checked for what they must hold. Only built with `--features rerun`.

use harness::episode::{FirstObservation, Worker};
use harness::records::RunConfig;
use record::read::{read, RecordingSummary};
use std::path::Path;
use std::process::Command;

const CAMERAS: &[&str] = &["front", "wrist_left", "wrist_right"];

fn run_ok(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_harness")).args(args).output().expect("harness runs");
    assert!(o.status.success(), "harness {args:?} failed:\n{}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn episodes(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl")).unwrap().lines().map(|l| serde_json::from_str(l).unwrap()).collect()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).map(|d| d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect()).unwrap_or_default();
    v.sort();
    v
}

fn has(s: &RecordingSummary, path: &str, component: &str) {
    let e = s.entity(path).unwrap_or_else(|| panic!("no entity {path}; entities: {:?}", s.entities.keys().collect::<Vec<_>>()));
    assert!(e.components.contains(component), "{path} lacks {component}: {:?}", e.components);
}

#[test]
fn a_recorded_lift_ball_episode_holds_every_entity() {
    let tmp = tempfile::tempdir().unwrap();
    let (out, rec) = (tmp.path().join("run"), tmp.path().join("rrd"));
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--seed",
        "11",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
        "--depth-corruption",
        "paper",
        "--record",
        rec.to_str().unwrap(),
        "--record-repair",
        "nearest",
    ]);
    let ep = &episodes(&out)[0];
    let keyposes = ep["keyposes"].as_u64().unwrap() as usize;
    assert!(ep["success"].as_bool().unwrap(), "the oracle should lift the ball: {ep}");
    assert_eq!(files(&rec.join("lift_ball")), vec!["ep0000.rrd".to_string()], "one finished file, no partial left");
    let s = read(&rec.join("lift_ball/ep0000.rrd")).unwrap();
    assert_eq!(s.application_id.as_deref(), Some(record::APPLICATION_ID));

    // Cameras: pose, pinhole, RGB and depth once per observation (one per keypose), on both timelines; the
    // corrupted run also holds the clean and repaired depth and the paper preset's masks.
    for cam in CAMERAS {
        let base = record::camera(cam);
        has(&s, &base, "Pinhole:image_from_camera");
        has(&s, &base, "Transform3D:translation");
        for (sub, component) in [
            ("rgb", "Image:buffer"),
            ("depth", "DepthImage:buffer"),
            ("depth_clean", "DepthImage:buffer"),
            ("depth_repaired", "DepthImage:buffer"),
            ("masks/hole", "SegmentationImage:buffer"),
            ("masks/block", "SegmentationImage:buffer"),
        ] {
            let path = format!("{base}/{sub}");
            has(&s, &path, component);
            assert_eq!(s.rows(&path, component), keyposes, "{path}: one frame per keypose");
            let t = &s.entity(&path).unwrap().timelines;
            assert!(t.contains(record::STEP) && t.contains(record::SIM_TIME), "{path} timelines {t:?}");
        }
        assert_eq!(s.rows(&base, "Pinhole:image_from_camera"), keyposes);
    }
    has(&s, record::POINTS, "Points3D:positions");
    assert_eq!(s.rows(record::POINTS, "Points3D:positions"), keyposes);

    // Both arms: every link, the tool frame, each keypose's target and where the tool got, gripper states.
    for arm in ["left", "right"] {
        let base = record::arm(arm);
        let links: Vec<&String> = s.entities.keys().filter(|k| k.starts_with(&format!("{base}/links/"))).collect();
        assert!(links.len() >= 8, "{arm}: links {links:?}");
        for l in &links {
            assert!(s.rows(l, "Transform3D:translation") > keyposes, "{l} is logged at every control tick");
        }
        has(&s, &format!("{base}/tool"), "TransformAxes3D:axis_length");
        assert!(s.rows(&format!("{base}/tool"), "Transform3D:mat3x3") > keyposes);
        for sub in ["target", "reached"] {
            assert_eq!(s.rows(&format!("{base}/{sub}"), "Transform3D:translation"), keyposes, "{arm} {sub}");
        }
        has(&s, &format!("{base}/target_error"), "LineStrips3D:strips");
        let opening = &s.scalars[&record::plot(arm, "gripper_opening")];
        assert!(opening.iter().all(|&o| (0.0..=0.09).contains(&o)) && opening.len() > keyposes, "{arm} gripper opening {opening:?}");
        assert_eq!(s.scalars[&record::plot(arm, "gripper_open_command")].len(), keyposes);
    }
    // The right arm lifts the ball: its gripper closes at some keypose.
    let opening = |arm| s.scalars[&record::plot(arm, "gripper_open_command")].clone();
    assert!(opening("left").contains(&0.0) || opening("right").contains(&0.0), "a gripper closes to lift the ball");

    // The success condition over time: false first, true at the end.
    let success = &s.scalars[record::SUCCESS];
    assert_eq!(success.first(), Some(&0.0));
    assert_eq!(success.last(), Some(&1.0));
    // Instruction and outcome in the text log.
    let log = &s.texts[record::LOG];
    let instruction = ep["instruction"].as_str().unwrap();
    assert!(log[0].contains(instruction), "{log:?}");
    assert_eq!(s.texts[record::INSTRUCTION], vec![instruction.to_string()]);
    assert!(log.last().unwrap().starts_with("success"), "{log:?}");
    assert_eq!(log.iter().filter(|l| l.starts_with("keypose ")).count(), keyposes);

    // A camera's pinhole is the observation's intrinsics (principal point +0.5 px: Rerun's pixel centres sit
    // at +0.5, OpenCV's at 0), and its pose translation the observation's camera position.
    let mut config = RunConfig::new("lift_ball", "noop").unwrap();
    config.max_keyposes = 1;
    let first = FirstObservation::default();
    let mut w = Worker::with_observer(tasks::find("lift_ball").unwrap(), policy::make_builtin("noop").unwrap(), &config, Some(Box::new(first.clone()))).unwrap();
    w.run_episode(0).unwrap();
    let obs = first.0.lock().unwrap().take().unwrap();
    for view in &obs.cameras {
        let k = view.intrinsics;
        let pin = s.pinholes[&record::camera(&view.name)][0];
        let want = [k[0][0], 0.0, 0.0, 0.0, k[1][1], 0.0, k[0][2] + 0.5, k[1][2] + 0.5, 1.0];
        for (got, want) in pin.iter().zip(want) {
            assert!((*got as f64 - want).abs() < 1e-3, "{}: pinhole {pin:?} vs intrinsics {k:?}", view.name);
        }
        if view.name == "front" {
            // The front camera is fixed: its pose is the same in every episode.
            let t = s.translations[&record::camera("front")][0];
            for i in 0..3 {
                assert!((t[i] as f64 - view.extrinsics[i][3]).abs() < 1e-5, "front camera at {t:?}, observation says {:?}", view.extrinsics);
            }
        }
    }
}

#[test]
fn only_the_chosen_episodes_and_failures_are_kept() {
    let tmp = tempfile::tempdir().unwrap();
    // Failures only: the oracle's successes are written while they run and deleted, noop's failures kept.
    let rec = tmp.path().join("rrd");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--seed",
        "12",
        "--no-progress",
        "--out",
        tmp.path().join("ok").to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
        "--record-episodes",
        "failures",
        "--cameras",
        "front",
    ]);
    assert!(episodes(&tmp.path().join("ok")).iter().all(|e| e["success"].as_bool().unwrap()));
    assert!(files(&rec.join("lift_ball")).is_empty(), "successes are not kept: {:?}", files(&rec.join("lift_ball")));
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "2",
        "--seed",
        "12",
        "--policy",
        "noop",
        "--max-keyposes",
        "2",
        "--no-progress",
        "--out",
        tmp.path().join("noop").to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
        "--record-episodes",
        "failures",
        "--cameras",
        "front",
    ]);
    assert_eq!(files(&rec.join("lift_ball")), vec!["ep0000.rrd".to_string(), "ep0001.rrd".to_string()]);
    let s = read(&rec.join("lift_ball/ep0001.rrd")).unwrap();
    assert!(s.texts[record::LOG].last().unwrap().contains("failure after 2 keyposes: no success within 2 keyposes"), "{:?}", s.texts[record::LOG]);
    assert_eq!(s.rows(&format!("{}/rgb", record::camera("front")), "Image:buffer"), 2);
    assert!(s.entity(&record::camera("wrist_left")).is_none(), "only the run's cameras are recorded");
    // An explicit list: only those episodes.
    let chosen = tmp.path().join("chosen");
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "3",
        "--seed",
        "12",
        "--policy",
        "noop",
        "--max-keyposes",
        "1",
        "--no-progress",
        "--out",
        tmp.path().join("list").to_str().unwrap(),
        "--record",
        chosen.to_str().unwrap(),
        "--record-episodes",
        "0,2",
        "--cameras",
        "front",
    ]);
    assert_eq!(files(&chosen.join("lift_ball")), vec!["ep0000.rrd".to_string(), "ep0002.rrd".to_string()]);
}
