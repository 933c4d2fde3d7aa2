//! `harness run --record`: real lift_ball episodes recorded to real `.rrd` files, read back with the Rerun
//! 0.36.3 decoder (`record::read`), checked for what they must hold. Only built with `--features rerun`.

use contract::{Action, Arm, CameraObservation, EpisodeInfo, Observation};
use harness::episode::{EpisodeObserver, Worker};
use harness::recording::{EpisodeRecorder, RecordOptions, RecordWhich};
use harness::records::EpisodeRecord;
use record::read::{read, RecordingSummary};
use robot::{KeyposeOutcome, Robot};
use scenes::{ObjKind, Sim, SimState};
use std::path::Path;
use std::process::Command;
use std::sync::{Arc, Mutex};

const CAMERAS: &[&str] = &["front", "wrist_left", "wrist_right"];

fn run_ok(args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .args(args)
        .output()
        .expect("harness runs");
    assert!(
        o.status.success(),
        "harness {args:?} failed:\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn episodes(dir: &Path) -> Vec<serde_json::Value> {
    std::fs::read_to_string(dir.join("episodes.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn files(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn has(s: &RecordingSummary, path: &str, component: &str) {
    let e = s.entity(path).unwrap_or_else(|| {
        panic!(
            "no entity {path}; entities: {:?}",
            s.entities.keys().collect::<Vec<_>>()
        )
    });
    assert!(
        e.components.contains(component),
        "{path} lacks {component}: {:?}",
        e.components
    );
}

/// Runs next to the recorder and keeps what the policy was shown and the simulator's state after the last
/// keypose (the last link poses the recording logs), to hold the recording against.
struct Tee {
    inner: EpisodeRecorder,
    seen: Arc<Mutex<Seen>>,
}

#[derive(Default)]
struct Seen {
    observations: Vec<Observation>,
    last_state: Option<SimState>,
    /// Body ids and names of each arm's links, and its tip site.
    arms: Vec<(Vec<(usize, String)>, usize)>,
}

impl EpisodeObserver for Tee {
    fn wants_views(&self) -> bool {
        self.inner.wants_views()
    }
    fn wants_corrupted_views(&self) -> bool {
        self.inner.wants_corrupted_views()
    }
    fn wants_clean_views(&self) -> bool {
        self.inner.wants_clean_views()
    }
    fn wants_ticks(&self) -> bool {
        self.inner.wants_ticks()
    }
    fn on_start(&mut self, sim: &Sim) -> anyhow::Result<()> {
        let robot = Robot::from_model(&sim.model)?;
        self.seen.lock().unwrap().arms = Arm::BOTH
            .iter()
            .map(|a| {
                let ids = &robot.arms[a.index()];
                (
                    ids.bodies
                        .iter()
                        .map(|&b| (b, sim.model.name(ObjKind::Body, b).to_string()))
                        .collect(),
                    ids.tip_site,
                )
            })
            .collect();
        self.inner.on_start(sim)
    }
    fn on_episode(
        &mut self,
        info: &EpisodeInfo,
        seed: u64,
        stages: &[&'static str],
        state: &SimState,
    ) -> anyhow::Result<()> {
        self.inner.on_episode(info, seed, stages, state)
    }
    fn on_clean_views(&mut self, step: u32, views: &[CameraObservation]) -> anyhow::Result<()> {
        self.inner.on_clean_views(step, views)
    }
    fn on_observation(&mut self, obs: &Observation) -> anyhow::Result<()> {
        self.seen.lock().unwrap().observations.push(obs.clone());
        self.inner.on_observation(obs)
    }
    fn on_tick(&mut self, state: &SimState, success: bool, stage: usize) {
        self.inner.on_tick(state, success, stage)
    }
    fn on_keypose(
        &mut self,
        step: u32,
        action: &Action,
        outcome: &KeyposeOutcome,
        state: &SimState,
    ) -> anyhow::Result<()> {
        self.seen.lock().unwrap().last_state = Some(state.clone());
        self.inner.on_keypose(step, action, outcome, state)
    }
    fn on_end(&mut self, record: &EpisodeRecord) -> anyhow::Result<()> {
        self.inner.on_end(record)
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn a_recorded_lift_ball_episode_holds_every_entity() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rrd");
    let mut config = harness::config::run_config("lift_ball", "oracle").unwrap();
    config.seed = 11;
    config.depth_corruption = harness::corruption::parse_for_run(
        "paper",
        &config.cameras,
        config.render.width,
        config.render.height,
    )
    .unwrap()
    .text;
    config.depth_repair = "nearest".into();
    let opts = RecordOptions {
        dir: dir.clone(),
        which: RecordWhich::All,
    };
    let seen = Arc::new(Mutex::new(Seen::default()));
    let tee = Tee {
        inner: EpisodeRecorder::new(opts, &config),
        seen: seen.clone(),
    };
    let spec = tasks::find("lift_ball").unwrap();
    let mut w = Worker::with_observer(
        spec,
        policy::make_builtin("oracle").unwrap(),
        &config,
        Some(Box::new(tee)),
    )
    .unwrap();
    let ep = w.run_episode(0).unwrap();
    let keyposes = ep.keyposes as usize;
    assert!(
        ep.success,
        "the oracle should lift the ball: {:?}",
        ep.failure_reason
    );
    assert_eq!(
        files(&dir.join("lift_ball")),
        vec!["ep0000.rrd".to_string()],
        "one finished file, no partial left"
    );
    let s = read(&harness::recording::episode_path(&dir, "lift_ball", 0)).unwrap();
    assert_eq!(s.application_id.as_deref(), Some(record::APPLICATION_ID));
    let seen = seen.lock().unwrap();
    assert_eq!(seen.observations.len(), keyposes);
    let obs0 = &seen.observations[0];
    assert_eq!(
        obs0.cameras.iter().map(|c| c.name.as_str()).collect::<Vec<_>>(),
        CAMERAS
    );

    // Cameras: pose, pinhole, RGB and depth once per observation (one per keypose), on both timelines; the
    // corrupted and repaired run also holds the clean and the corrupted depth, the paper preset's masks and
    // the repair's.
    for view in &obs0.cameras {
        let base = record::camera(&view.name);
        has(&s, &base, "Pinhole:image_from_camera");
        has(&s, &base, "Transform3D:translation");
        has(&s, &base, "Transform3D:mat3x3");
        for (sub, component) in [
            ("rgb", "Image:buffer"),
            ("depth", "DepthImage:buffer"),
            ("depth_clean", "DepthImage:buffer"),
            ("depth_corrupted", "DepthImage:buffer"),
            ("masks/hole", "SegmentationImage:buffer"),
            ("masks/repaired", "SegmentationImage:buffer"),
            ("masks/block", "SegmentationImage:buffer"),
        ] {
            let path = format!("{base}/{sub}");
            has(&s, &path, component);
            assert_eq!(
                s.rows(&path, component),
                keyposes,
                "{path}: one frame per keypose"
            );
            let t = &s.entity(&path).unwrap().timelines;
            assert!(
                t.contains(record::STEP) && t.contains(record::SIM_TIME),
                "{path} timelines {t:?}"
            );
            // Every frame has the view's size.
            let sizes = &s.image_sizes[&path];
            assert_eq!(sizes.len(), keyposes, "{path}");
            assert!(
                sizes
                    .iter()
                    .all(|&wh| wh == [view.width as u32, view.height as u32]),
                "{path}: sizes {sizes:?}"
            );
        }
        assert_eq!(s.rows(&base, "Pinhole:image_from_camera"), keyposes);
        // RGB and depth are exactly what the policy was shown at the first keypose (depth: the repaired one,
        // bit for bit); the corrupted depth is that with the repaired pixels invalid, and the clean render
        // has more valid pixels than the corrupted depth (the paper preset removed pixels).
        assert_eq!(s.first_image[&format!("{base}/rgb")], view.rgb, "{base}/rgb");
        let depth: Vec<f32> = s.first_image[&format!("{base}/depth")]
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        assert_eq!(depth.len(), view.width * view.height);
        assert!(
            depth
                .iter()
                .zip(&view.depth)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{base}/depth is not what the policy saw"
        );
        let clean: Vec<f32> = s.first_image[&format!("{base}/depth_clean")]
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let corrupted: Vec<f32> = s.first_image[&format!("{base}/depth_corrupted")]
            .chunks(4)
            .map(|b| f32::from_le_bytes(b.try_into().unwrap()))
            .collect();
        let filled = &view
            .masks
            .iter()
            .find(|m| m.name == "repaired")
            .expect("the repair's mask")
            .pixels;
        assert!(filled.iter().any(|&f| f), "{base}: the repair filled nothing");
        for (i, &z) in corrupted.iter().enumerate() {
            let want = if filled[i] { 0.0 } else { view.depth[i] };
            assert_eq!(
                z.to_bits(),
                want.to_bits(),
                "{base} pixel {i}: corrupted {z}, repaired {} (filled {})",
                view.depth[i],
                filled[i]
            );
        }
        let valid = |d: &[f32]| d.iter().filter(|&&z| z > 0.0).count();
        assert!(
            clean.iter().zip(&corrupted).any(|(a, b)| a != b),
            "{base}: clean and corrupted depth are the same"
        );
        assert!(
            valid(&clean) > valid(&corrupted),
            "{base}: corruption removes pixels"
        );
        assert!(
            valid(&view.depth) > valid(&corrupted),
            "{base}: the repair fills pixels"
        );
        // The pinhole is the observation's intrinsics (principal point +0.5 px: Rerun's pixel centres sit at
        // +0.5, OpenCV's at 0), and the camera's pose the observation's extrinsics, at every keypose (the
        // wrist
        // cameras move).
        for (k, obs) in seen.observations.iter().enumerate() {
            let v = obs.cameras.iter().find(|c| c.name == view.name).unwrap();
            let i = v.intrinsics;
            let pin = s.pinholes[&base][k];
            let want = [
                i[0][0],
                0.0,
                0.0,
                0.0,
                i[1][1],
                0.0,
                i[0][2] + 0.5,
                i[1][2] + 0.5,
                1.0,
            ];
            assert!(
                pin.iter().zip(want).all(|(g, w)| close(*g as f64, w, 1e-3)),
                "{base} step {k}: pinhole {pin:?} vs intrinsics {i:?}"
            );
            let t = s.translations[&base][k];
            assert!(
                (0..3).all(|r| close(t[r] as f64, v.extrinsics[r][3], 1e-5)),
                "{base} step {k}: at {t:?}, observation says {:?}",
                v.extrinsics
            );
        }
    }
    // The fused cloud: one per keypose, coloured.
    has(&s, record::POINTS, "Points3D:positions");
    has(&s, record::POINTS, "Points3D:colors");
    assert_eq!(s.rows(record::POINTS, "Points3D:positions"), keyposes);

    // Both arms: every link, the tool frame, each keypose's target and where the tool got, gripper states.
    let last = seen.last_state.as_ref().unwrap();
    for (a, arm) in ["left", "right"].into_iter().enumerate() {
        let base = record::arm(arm);
        let (links, tip) = &seen.arms[a];
        assert!(links.len() >= 8, "{arm}: links {links:?}");
        for (body, name) in links {
            let path = record::link(arm, name);
            assert!(
                s.rows(&path, "Transform3D:translation") > keyposes,
                "{path} is logged at every control tick"
            );
            // The last pose logged is the simulator's after the last keypose.
            let t = s.translations[&path].last().unwrap();
            assert!(
                (0..3).all(|r| close(t[r] as f64, last.xpos[*body][r], 1e-5)),
                "{path}: recorded {t:?}, simulator {:?}",
                last.xpos[*body]
            );
        }
        has(&s, &format!("{base}/tool"), "TransformAxes3D:axis_length");
        assert!(s.rows(&format!("{base}/tool"), "Transform3D:mat3x3") > keyposes);
        let t = s.translations[&format!("{base}/tool")].last().unwrap();
        assert!(
            (0..3).all(|r| close(t[r] as f64, last.site_xpos[*tip][r], 1e-5)),
            "{arm} tool"
        );
        for sub in ["target", "reached"] {
            assert_eq!(
                s.rows(&format!("{base}/{sub}"), "Transform3D:translation"),
                keyposes,
                "{arm} {sub}"
            );
        }
        // Each keypose's target is the action's position, and `reached` where the tool got.
        for (k, kp) in ep.keypose_log.iter().enumerate() {
            let target = s.translations[&format!("{base}/target")][k];
            let want = kp.action.arm(Arm::BOTH[a]).position;
            assert!(
                (0..3).all(|r| close(target[r] as f64, want[r], 1e-5)),
                "{arm} target {k}: {target:?} vs {want:?}"
            );
        }
        has(&s, &format!("{base}/target_error"), "LineStrips3D:strips");
        let opening = &s.scalars[&record::plot(arm, "gripper_opening")];
        // A gripper closed with nothing between its fingers presses them past 0 by up to a few tenths of a
        // millimetre (the joint limit is a soft constraint).
        assert!(
            opening.iter().all(|&o| (-0.001..=0.09).contains(&o)) && opening.len() > keyposes,
            "{arm} gripper opening {opening:?}"
        );
        assert_eq!(
            s.scalars[&record::plot(arm, "gripper_open_command")].len(),
            keyposes
        );
        assert!(
            s.scalars.contains_key(&record::plot(arm, "position_error")),
            "{arm} position error"
        );
    }
    let command = |arm| s.scalars[&record::plot(arm, "gripper_open_command")].clone();
    assert!(
        command("left").contains(&0.0) || command("right").contains(&0.0),
        "a gripper closes to lift the ball"
    );

    // The success condition over time: false first, true at the end; the stage reached rises to every stage.
    let success = &s.scalars[record::SUCCESS];
    assert_eq!(success.first(), Some(&0.0));
    assert_eq!(success.last(), Some(&1.0));
    let stage = &s.scalars[record::STAGE];
    assert_eq!(stage.first(), Some(&0.0));
    assert_eq!(stage.last(), Some(&(ep.stages as f64)));
    assert!(stage.windows(2).all(|w| w[0] <= w[1]), "stages stay reached");
    assert!(stage.len() > keyposes, "the stage is logged at every tick");
    // Instruction, stages and outcome in the text log.
    let log = &s.texts[record::LOG];
    assert!(log[0].contains(&ep.instruction), "{log:?}");
    assert_eq!(s.texts[record::INSTRUCTION], vec![ep.instruction.clone()]);
    assert!(log.iter().any(|l| l.starts_with("stages: 1 ")), "{log:?}");
    for k in 1..=ep.stages {
        assert!(
            log.iter()
                .any(|l| l.starts_with(&format!("stage {k}/{} reached", ep.stages))),
            "stage {k} in {log:?}"
        );
    }
    assert!(log.last().unwrap().starts_with("success"), "{log:?}");
    assert_eq!(log.iter().filter(|l| l.starts_with("keypose ")).count(), keyposes);
}

/// `harness run` of lift_ball at seed 12 with the front camera, recording `which` episodes to `rec`; `policy`
/// and `max_keyposes` of None keep the defaults (the oracle, 25).
fn run_recorded(
    episodes: u32,
    policy: Option<&str>,
    max_keyposes: Option<u32>,
    out: &Path,
    rec: &Path,
    which: &str,
) {
    let (episodes, max_keyposes) = (episodes.to_string(), max_keyposes.map(|k| k.to_string()));
    let mut args = vec![
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        &episodes,
        "--seed",
        "12",
        "--no-progress",
        "--cameras",
        "front",
    ];
    if let Some(p) = policy {
        args.extend(["--policy", p]);
    }
    if let Some(k) = &max_keyposes {
        args.extend(["--max-keyposes", k]);
    }
    args.extend([
        "--out",
        out.to_str().unwrap(),
        "--record",
        rec.to_str().unwrap(),
        "--record-episodes",
        which,
    ]);
    run_ok(&args);
}

#[test]
fn only_the_chosen_episodes_and_failures_are_kept() {
    let tmp = tempfile::tempdir().unwrap();
    // Failures only: the oracle's successes are written while they run and deleted, noop's failures kept.
    let rec = tmp.path().join("rrd");
    run_recorded(2, None, None, &tmp.path().join("ok"), &rec, "failures");
    assert!(episodes(&tmp.path().join("ok"))
        .iter()
        .all(|e| e["success"].as_bool().unwrap()));
    assert!(
        files(&rec.join("lift_ball")).is_empty(),
        "successes are not kept: {:?}",
        files(&rec.join("lift_ball"))
    );
    run_recorded(
        2,
        Some("noop"),
        Some(2),
        &tmp.path().join("noop"),
        &rec,
        "failures",
    );
    assert_eq!(
        files(&rec.join("lift_ball")),
        vec!["ep0000.rrd".to_string(), "ep0001.rrd".to_string()]
    );
    let s = read(&rec.join("lift_ball/ep0001.rrd")).unwrap();
    assert!(
        s.texts[record::LOG]
            .last()
            .unwrap()
            .contains("failure after 2 keyposes: no success within 2 keyposes"),
        "{:?}",
        s.texts[record::LOG]
    );
    assert_eq!(
        s.scalars[record::SUCCESS].last(),
        Some(&0.0),
        "a failure's success condition ends false"
    );
    assert!(
        s.texts[record::LOG].iter().any(|l| l.starts_with("stage 0/")),
        "the stage reached: {:?}",
        s.texts[record::LOG]
    );
    assert_eq!(
        s.rows(&format!("{}/rgb", record::camera("front")), "Image:buffer"),
        2
    );
    assert!(
        s.entity(&record::camera("wrist_left")).is_none(),
        "only the run's cameras are recorded"
    );
    // An explicit list: only those episodes.
    let chosen = tmp.path().join("chosen");
    run_recorded(3, Some("noop"), Some(1), &tmp.path().join("list"), &chosen, "0,2");
    assert_eq!(
        files(&chosen.join("lift_ball")),
        vec!["ep0000.rrd".to_string(), "ep0002.rrd".to_string()]
    );
}

#[test]
fn a_replayed_episode_is_recorded_from_its_record_alone() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let rec = tmp.path().join("rrd");
    // A run without a recording; the recording is made afterwards, by replaying the record.
    run_ok(&[
        "run",
        "--task",
        "lift_ball",
        "--episodes",
        "1",
        "--seed",
        "3636",
        "--no-progress",
        "--out",
        out.to_str().unwrap(),
    ]);
    let ep = &episodes(&out)[0];
    let keyposes = ep["keyposes"].as_u64().unwrap() as usize;
    let text = run_ok(&[
        "replay",
        out.to_str().unwrap(),
        "--episode",
        "0",
        "--no-frames",
        "--record",
        rec.to_str().unwrap(),
    ]);
    assert!(text.contains("1/1 episodes reproduce their records"), "{text}");
    let s = read(&rec.join("lift_ball/ep0000.rrd")).unwrap();
    let log = &s.texts[record::LOG];
    let ends_as_recorded = if ep["success"].as_bool().unwrap() {
        log.iter()
            .any(|l| l.starts_with("success:") && l.contains(&format!("({keyposes} keyposes)")))
    } else {
        log.iter()
            .any(|l| l.contains(&format!("failure after {keyposes} keyposes")))
    };
    assert!(ends_as_recorded, "the recording ends as the record: {log:?}");
    for camera in CAMERAS {
        assert_eq!(
            s.rows(&format!("{}/rgb", record::camera(camera)), "Image:buffer"),
            keyposes,
            "{camera}: the run's cameras, one frame per keypose"
        );
    }
}
