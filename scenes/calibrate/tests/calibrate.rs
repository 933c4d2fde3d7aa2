//! The scene's calibration claims, checked on the real MuJoCo scenes with the tools that measure them.

use calibrate::reach::{self, BasePair, LEFT, RIGHT};
use calibrate::{cameras, grip, hold};

#[test]
fn lift_ball_holds_home_with_only_the_ball_on_the_table() {
    let r = hold::hold(&scenes::scene_path("lift_ball.xml"), 2.0).unwrap();
    assert_eq!((r.nq, r.nv, r.nu), (25, 24, 16), "lift_ball's sizes");
    assert!(r.max_joint_dev < 1e-6, "an arm joint left home by {} rad", r.max_joint_dev);
    assert!(r.max_finger_dev < 1e-6, "a finger left the open position by {} m", r.max_finger_dev);
    assert_eq!(r.contacts.keys().map(String::as_str).collect::<Vec<_>>(), ["ball–table"], "contacts at rest: {:?}", r.contacts);
    assert!(r.deepest_mm > 0.0 && r.deepest_mm < 1.0, "the ball sinks {} mm into the table", r.deepest_mm);
    assert!(r.object_drift_mm < 0.01, "the resting ball moved {} mm in the last second", r.object_drift_mm);
    assert!(r.us_per_step > 0.0);
}

#[test]
fn every_static_camera_sees_the_whole_task_box_and_the_ball() {
    let res = cameras::check(&scenes::scene_path("lift_ball.xml"), 256).unwrap();
    let fixed: Vec<&str> = res.iter().filter(|c| c.fixed).map(|c| c.name.as_str()).collect();
    assert_eq!(fixed, ["front", "overhead", "over_shoulder_left", "over_shoulder_right"]);
    for c in &res {
        if c.fixed {
            assert_eq!(c.corners_inside, 8, "{}: a corner of the task box is outside the image (margin {} px)", c.name, c.margin_px);
            assert!(c.margin_px > 0.0);
        }
        assert!(c.ball_px.unwrap() > 100, "{} hardly sees the ball ({:?} px)", c.name, c.ball_px);
        assert_eq!(c.ball_centre_hit, Some(true), "{}: the projected ball centre is not on the ball", c.name);
        assert!((0.0..=1.0).contains(&c.no_surface));
    }
}

/// `cameras::project` is the exact inverse of the harness's back-projection (`compute_point_cloud`), so the
/// corner check uses the camera model that policies get.
#[test]
fn projection_inverts_the_harness_point_cloud() {
    let mut home = cameras::render_home(&scenes::scene_path("lift_ball.xml"), 64).unwrap();
    for v in &mut home.views {
        v.compute_point_cloud();
        let mut checked = 0;
        for (i, p) in v.point_cloud.iter().enumerate().step_by(7) {
            if p[0].is_nan() {
                continue;
            }
            let (u, w) = cameras::project(v, &nalgebra::Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64)).expect("a rendered point is in front of its camera");
            let (col, row) = ((i % v.width) as f64, (i / v.width) as f64);
            assert!((u - col).abs() < 0.01 && (w - row).abs() < 0.01, "{}: pixel ({col}, {row}) projects back to ({u}, {w})", v.name);
            checked += 1;
        }
        assert!(checked > 50, "{}: only {checked} pixels with a surface", v.name);
    }
}

#[test]
fn closed_gripper_presses_fifty_newtons_per_finger_on_blocks_of_three_to_six_cm() {
    let res = grip::measure(&scenes::scene_path(grip::SCENE), 1.0).unwrap();
    assert_eq!(res.iter().map(|r| r.width_mm.round() as i64).collect::<Vec<_>>(), [20, 30, 40, 50, 60]);
    for r in &res {
        // At 2 cm the servo's 1 cm error is not quite saturated once the pads sink in.
        let lo = if r.width_mm < 25.0 { 45.0 } else { 49.5 };
        for f in r.finger_n {
            assert!((lo..=50.5).contains(&f), "{}: a finger presses with {f} N", r.block);
        }
        assert!(r.spread_n < 0.5, "{}: the grip is not steady ({} N)", r.block, r.spread_n);
        assert_eq!((r.non_pad_contacts, r.other_contacts), (0, 0), "{}: something besides the pads touches", r.block);
    }
}

#[test]
fn handover_poses_are_reachable_and_moved_bases_are_where_asked() {
    let handover = |t: &reach::ReachTarget| t.group == "d handover";
    let r = reach::scan(&scenes::scene_path("bimanual_panda.xml"), Some(&handover)).unwrap();
    assert_eq!(r.reached(LEFT), (6, 6));
    assert_eq!(r.reached(RIGHT), (6, 6));
    for g in &r.groups {
        assert!(g.max_pos_err_mm < 2.5 && g.max_rot_err_deg < 1.5, "{g:?}");
    }
    let bases: BasePair = "-0.30,0.25,15".parse().unwrap();
    let path = reach::scene_with_bases(&bases).unwrap();
    let moved = reach::scan(&path, Some(&handover)).unwrap();
    std::fs::remove_file(&path).unwrap();
    let _ = std::fs::remove_dir(path.parent().unwrap());
    let [l, rr] = moved.bases;
    assert!((l.pos[0] + 0.30).abs() < 1e-9 && (l.pos[1] - 0.25).abs() < 1e-9 && (l.pos[2] - 0.752).abs() < 1e-9, "{l:?}");
    assert!((rr.pos[0] + 0.30).abs() < 1e-9 && (rr.pos[1] + 0.25).abs() < 1e-9, "{rr:?}");
    assert!((l.yaw_deg + 15.0).abs() < 1e-6 && (rr.yaw_deg - 15.0).abs() < 1e-6, "yaws {} {}", l.yaw_deg, rr.yaw_deg);
}

/// The two arms were emitted from one template (its generator was not kept): the left arm's section is the
/// right arm's with the prefix (names and materials, and the wrist camera's suffix) and the base position
/// changed, and so is every tendon, equality and actuator line.
#[test]
fn the_two_arms_are_one_template() {
    let xml = std::fs::read_to_string(scenes::scene_path("bimanual_panda.xml")).unwrap();
    let section = |from: &str, to: &str| {
        let start = xml.find(from).unwrap_or_else(|| panic!("no `{from}`"));
        let start = start + xml[start..].find('\n').unwrap();
        let end = start + xml[start..].find(to).unwrap_or_else(|| panic!("no `{to}` after `{from}`"));
        xml[start..end].to_string()
    };
    let right = section("===================== RIGHT ARM", "<!-- =====");
    let left = section("===================== LEFT ARM", "</worldbody>");
    // Blank out the base position (the first pos attribute of each section).
    let unplace = |s: &str| {
        let p = s.find(" pos=\"").unwrap() + 6;
        let e = p + s[p..].find('"').unwrap();
        format!("{}BASE{}", &s[..p], &s[e..])
    };
    assert!(right.matches("right_").count() > 40 && !right.contains("left_"), "the right arm's section is not what the test expects");
    assert_eq!(
        unplace(&right.replace("right_", "left_").replace("wrist_right", "wrist_left")).trim(),
        unplace(&left).trim(),
        "the arm sections differ beyond prefix and base position"
    );
    let after = &xml[xml.find("</worldbody>").unwrap()..];
    let lines = after.lines().filter(|l| l.contains("right_")).count();
    assert!(lines >= 10, "only {lines} tendon, equality and actuator lines of the right arm");
    for line in after.lines().filter(|l| l.contains("right_")) {
        let mirrored = line.replace("right_", "left_");
        assert!(after.lines().any(|l| l == mirrored), "no left counterpart of `{}`", line.trim());
    }
}
