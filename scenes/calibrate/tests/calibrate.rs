//! The scene's calibration claims, checked on the real MuJoCo scenes with the tools that measure them.

use calibrate::reach::{self, BasePose, ScanOptions, LEFT, RIGHT};
use calibrate::{cameras, grip, hold};

#[test]
fn lift_ball_holds_home_with_only_the_ball_on_the_table() {
    let r = hold::hold(&scenes::scene_path("lift_ball.xml"), 2.0).unwrap();
    assert_eq!((r.nq, r.nv, r.nu), (25, 24, 16), "lift_ball's sizes");
    assert!(
        r.max_joint_dev < 1e-6,
        "an arm joint left home by {} rad",
        r.max_joint_dev
    );
    assert!(
        r.max_finger_dev < 1e-6,
        "a finger left the open position by {} m",
        r.max_finger_dev
    );
    assert_eq!(
        r.contacts.keys().map(String::as_str).collect::<Vec<_>>(),
        ["ball–table"],
        "contacts at rest: {:?}",
        r.contacts
    );
    assert!(
        r.deepest_mm > 0.0 && r.deepest_mm < 1.0,
        "the ball sinks {} mm into the table",
        r.deepest_mm
    );
    assert!(
        r.object_drift_mm < 0.01,
        "the resting ball moved {} mm in the last second",
        r.object_drift_mm
    );
    assert!(r.us_per_step > 0.0);
}

/// The workspace box (x 0…0.5, y ±0.35, z 0.75…1.05): the front and overhead cameras see it whole; the
/// over-shoulder cameras (RLBench's single-arm poses, above the left arm's base) see 97% of its table area
/// and
/// every corner on their own side, and miss three on the far side. The room leaves no pixel without a
/// surface in any view.
#[test]
fn static_cameras_see_the_workspace_box_and_every_pixel_has_depth() {
    let res = cameras::check(&scenes::scene_path("bimanual_panda.xml"), 256).unwrap();
    let fixed: Vec<&str> = res.iter().filter(|c| c.fixed).map(|c| c.name.as_str()).collect();
    assert_eq!(
        fixed,
        ["front", "overhead", "over_shoulder_left", "over_shoulder_right"]
    );
    for c in &res {
        assert_eq!(
            c.no_surface,
            0.0,
            "{}: {:.2}% of the pixels have no surface",
            c.name,
            c.no_surface * 100.0
        );
        match c.name.as_str() {
            "front" | "overhead" => {
                assert_eq!(
                    c.corners_inside, 8,
                    "{}: corners outside: {:?}",
                    c.name, c.outside
                );
                assert!(
                    c.margin_px > 2.0,
                    "{}: a corner is {} px from the edge",
                    c.name,
                    c.margin_px
                );
                assert_eq!(c.area_in_view, 1.0, "{}", c.name);
            }
            "over_shoulder_left" | "over_shoulder_right" => {
                let own_side = if c.name.ends_with("left") { 1.0 } else { -1.0 };
                for (k, m) in &c.outside {
                    assert!(
                        k.y * own_side < 0.0,
                        "{}: the corner {k:?} of its own side is outside by {} px",
                        c.name,
                        -m
                    );
                }
                assert!(
                    c.corners_inside >= 5 && c.area_in_view > 0.95,
                    "{}: {} corners, {:.1}% of the table area in view",
                    c.name,
                    c.corners_inside,
                    c.area_in_view * 100.0
                );
            }
            _ => assert!(!c.fixed),
        }
        assert!(
            c.area_visible <= c.area_in_view && c.area_visible > 0.25,
            "{}: {:.1}% of the table area visible",
            c.name,
            c.area_visible * 100.0
        );
    }
}

/// The ball as each camera sees it at home: its projected centre lands on it wherever it shows, and the
/// left arm hides it from `over_shoulder_left`, which looks down over that arm's shoulder.
#[test]
fn the_ball_shows_where_it_projects_except_behind_the_left_arm() {
    let res = cameras::check(&scenes::scene_path("lift_ball.xml"), 256).unwrap();
    let px = |name: &str| {
        res.iter()
            .find(|c| c.name == name)
            .and_then(|c| c.ball_px)
            .unwrap()
    };
    for c in &res {
        assert_eq!(c.no_surface, 0.0, "{}", c.name);
        if c.name == "over_shoulder_left" {
            assert!(
                c.ball_px.unwrap() * 10 < px("over_shoulder_right"),
                "over_shoulder_left sees {:?} px of the ball",
                c.ball_px
            );
            continue;
        }
        assert!(
            c.ball_px.unwrap() > 1000,
            "{} hardly sees the ball ({:?} px)",
            c.name,
            c.ball_px
        );
        assert_eq!(
            c.ball_centre_hit,
            Some(true),
            "{}: the projected ball centre is not on the ball",
            c.name
        );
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
            let (u, w) = cameras::project(v, &nalgebra::Vector3::new(p[0] as f64, p[1] as f64, p[2] as f64))
                .expect("a rendered point is in front of its camera");
            let (col, row) = ((i % v.width) as f64, (i / v.width) as f64);
            assert!(
                (u - col).abs() < 0.01 && (w - row).abs() < 0.01,
                "{}: pixel ({col}, {row}) projects back to ({u}, {w})",
                v.name
            );
            checked += 1;
        }
        assert!(checked > 50, "{}: only {checked} pixels with a surface", v.name);
    }
}

/// The fingers share the tendon servo's force, min(kp × opening, 100 N): 100 N on blocks of 3–6 cm, less on
/// the 2 cm block (the fingers stop at 9.6 mm, short of the 1 cm that saturates the servo). With the pads
/// centred on the block each finger presses half of it; with RLBench's tip on the block's centre (2 mm off
/// the
/// pads' midpoint) finger1 meets the block first and also carries the arm's push as the arm gives way.
#[test]
fn closed_gripper_shares_the_servo_force_between_the_fingers() {
    for centring in [grip::Centring::Pads, grip::Centring::Tip] {
        let res = grip::measure(&scenes::scene_path(grip::SCENE), 1.0, centring).unwrap();
        assert_eq!(
            res.iter().map(|r| r.width_mm.round() as i64).collect::<Vec<_>>(),
            [20, 30, 40, 50, 60]
        );
        for r in &res {
            let [f1, f2] = r.finger_n;
            let servo = r.tendon_n;
            if r.width_mm < 25.0 {
                assert!(
                    (90.0..99.0).contains(&servo),
                    "{}: servo force {servo} N",
                    r.block
                );
            } else {
                assert_eq!(
                    servo,
                    grip::GRIPPER_FORCE_LIMIT,
                    "{}: the servo is not saturated",
                    r.block
                );
            }
            assert!(
                (f1 + f2 - servo).abs() < 0.1,
                "{} ({centring:?}): the fingers press {f1} + {f2} N for a servo force of {servo} N",
                r.block
            );
            match centring {
                grip::Centring::Pads => {
                    assert!(
                        r.pads_off_centre_mm[0].abs() < 0.2,
                        "{}: placed {} mm off centre",
                        r.block,
                        r.pads_off_centre_mm[0]
                    );
                    assert!(
                        (f1 - servo / 2.0).abs() < 0.5 && (f2 - servo / 2.0).abs() < 0.5,
                        "{}: {f1} / {f2} N",
                        r.block
                    );
                }
                grip::Centring::Tip => {
                    assert!(
                        (r.pads_off_centre_mm[0] - 2.0).abs() < 0.2,
                        "{}: placed {} mm off centre",
                        r.block,
                        r.pads_off_centre_mm[0]
                    );
                    assert!(
                        r.pads_off_centre_mm[1].abs() < 0.2,
                        "{}: the arm did not give way ({} mm off at the end)",
                        r.block,
                        r.pads_off_centre_mm[1]
                    );
                    assert!(f1 - f2 > 5.0 && f2 > 25.0, "{}: {f1} / {f2} N", r.block);
                }
            }
            assert!(
                r.spread_n < 0.5,
                "{}: the grip is not steady ({} N)",
                r.block,
                r.spread_n
            );
            assert_eq!(
                (r.non_pad_contacts, r.other_contacts),
                (0, 0),
                "{}: something besides the pads touches",
                r.block
            );
        }
    }
}

/// The executor's IK from PerAct2's bases reaches PerAct2's demonstration waypoints of the seven tasks by
/// their own arms, with every task at its model pose, except pick_plate's two pre-grasp poses of the right
/// arm (waypoint1, waypoint3), which need the elbow folded to its limit and a wrist the executor's fixed
/// starts do not find; a random-start search solves them, so they are within the arm's reach.
#[test]
fn peract2_demo_waypoints_at_the_model_poses_are_reached_from_peract2_bases() {
    let model = |t: &reach::ReachTarget| t.model_pose && t.own;
    let r = reach::scan(
        &scenes::scene_path("bimanual_panda.xml"),
        &ScanOptions::default(),
        Some(&model),
    )
    .unwrap();
    let [l, rr] = r.bases;
    assert!(
        (l.pos[0] + 0.2425672).abs() < 1e-6
            && (l.pos[1] - 0.0222053).abs() < 1e-6
            && (l.pos[2] - 0.7502148).abs() < 1e-6,
        "{l:?}"
    );
    assert!(
        (rr.pos[0] - 0.7920418).abs() < 1e-6
            && (rr.pos[1] + 0.2436097).abs() < 1e-6
            && (rr.pos[2] - 0.7502148).abs() < 1e-6,
        "{rr:?}"
    );
    assert!(
        (l.yaw_deg - 5.0).abs() < 1e-4 && (rr.yaw_deg.abs() - 180.0).abs() < 1e-4,
        "yaws {} {}",
        l.yaw_deg,
        rr.yaw_deg
    );
    let expected: usize = reach::TASKS.iter().map(|t| t.waypoints.len()).sum();
    assert_eq!(
        r.reached(LEFT).1 + r.reached(RIGHT).1,
        expected,
        "one target per waypoint"
    );
    for m in &r.unreached {
        let t = &m.target;
        assert!(
            t.group == "pick_plate" && t.arm == RIGHT && ["waypoint1", "waypoint3"].contains(&t.waypoint),
            "the executor misses {}: {}",
            t.group,
            t.what
        );
        assert!(
            matches!(m.search, Some(Some(_))),
            "no solution at all for {} {}",
            t.group,
            t.what
        );
    }
    for g in &r.groups {
        assert!(g.max_pos_err_mm < 2.5 && g.max_rot_err_deg < 1.5, "{g:?}");
    }
}

/// `--left/--right` move the bases where asked, and the tool sees the difference: with the right base 0.5 m
/// further back, the right arm no longer reaches lift_ball's waypoints, and the left arm is unaffected.
#[test]
fn moved_bases_are_where_asked_and_change_what_is_reached() {
    let lift_ball = |t: &reach::ReachTarget| t.group == "lift_ball" && t.model_pose;
    let opts = ScanOptions {
        both_arms: false,
        search_starts: 0,
    };
    let left = BasePose {
        x: -0.30,
        y: 0.10,
        yaw_deg: -10.0,
    };
    let right: BasePose = "1.292,-0.2436,180".parse().unwrap();
    let path = reach::scene_with_bases([Some(left), Some(right)]).unwrap();
    let moved = reach::scan(&path, &opts, Some(&lift_ball));
    std::fs::remove_file(&path).unwrap();
    let _ = std::fs::remove_dir(path.parent().unwrap());
    let moved = moved.unwrap();
    let [l, r] = moved.bases;
    assert!(
        (l.pos[0] + 0.30).abs() < 1e-9
            && (l.pos[1] - 0.10).abs() < 1e-9
            && (l.pos[2] - 0.7502148).abs() < 1e-9,
        "{l:?}"
    );
    assert!(
        (r.pos[0] - 1.292).abs() < 1e-9 && (r.pos[1] + 0.2436).abs() < 1e-9,
        "{r:?}"
    );
    assert!(
        (l.yaw_deg + 10.0).abs() < 1e-6 && (r.yaw_deg.abs() - 180.0).abs() < 1e-6,
        "yaws {} {}",
        l.yaw_deg,
        r.yaw_deg
    );
    assert_eq!(
        moved.reached(RIGHT),
        (0, 4),
        "the right arm still reaches lift_ball from 0.5 m further back"
    );
    assert_eq!(moved.reached(LEFT), (4, 4));
    let scene = reach::scan(&scenes::scene_path("bimanual_panda.xml"), &opts, Some(&lift_ball)).unwrap();
    assert_eq!((scene.reached(LEFT), scene.reached(RIGHT)), ((4, 4), (4, 4)));
    assert!("1,2".parse::<BasePose>().is_err());
}

/// Every waypoint is tried by its own arm once per placement, and by the other arm too with `both_arms`.
#[test]
fn the_target_set_follows_the_waypoint_mapping() {
    let own = reach::targets(false);
    let both = reach::targets(true);
    let grid = own.iter().filter(|t| t.group == reach::GRID_GROUP).count();
    assert_eq!(grid, 2 * reach::GRID_X.len() * reach::GRID_Y.len() * 2);
    assert_eq!(both.len() - grid, 2 * (own.len() - grid));
    assert!(own.iter().all(|t| t.own) && both.iter().filter(|t| !t.own).count() == own.len() - grid);
    // Arms from the task files: push_box's 0 and 2, handover_item's 0 and 5 and pick_plate's 1, 3, 4, 5 are
    // the right arm's.
    let arm_of = |task: &str, w: &str| {
        reach::TASKS
            .iter()
            .find(|t| t.task == task)
            .unwrap()
            .waypoints
            .iter()
            .find(|p| p.name == w)
            .unwrap()
            .arm
    };
    assert_eq!(
        [
            arm_of("push_box", "waypoint0"),
            arm_of("push_box", "waypoint1"),
            arm_of("handover_item", "waypoint5"),
            arm_of("handover_item", "waypoint4")
        ],
        [RIGHT, LEFT, RIGHT, LEFT]
    );
    assert_eq!(
        [
            arm_of("pick_plate", "waypoint2"),
            arm_of("pick_plate", "waypoint4")
        ],
        [LEFT, RIGHT]
    );
    // The Z-Y-X reading of `eul=`: lift_tray's right waypoint0 (eul (90, 0, 175.6)) approaches +y, toward the
    // tray.
    let z = reach::from_eul_deg([90.0, 0.0, 175.6]) * nalgebra::Vector3::z();
    assert!(z.y > 0.99, "{z:?}");
}

/// The two arms were emitted from one template (its generator was not kept): the left arm's section is the
/// right arm's with the prefix (names, materials, the wrist camera's suffix and RLBench's `Panda_RightArm`
/// in two comments), the base pose and the collision bits changed, and so is every tendon, equality and
/// actuator line. The collision bits make the arms collide with each other and the world, not themselves.
#[test]
fn the_two_arms_are_one_template() {
    let xml = std::fs::read_to_string(scenes::scene_path("bimanual_panda.xml")).unwrap();
    let section = |from: &str, to: &str| {
        let start = xml.find(from).unwrap_or_else(|| panic!("no `{from}`"));
        let start = start + xml[start..].find('\n').unwrap();
        let end = start
            + xml[start..]
                .find(to)
                .unwrap_or_else(|| panic!("no `{to}` after `{from}`"));
        xml[start..end].to_string()
    };
    let right = section("===================== RIGHT ARM", "<!-- =====");
    let left = section("===================== LEFT ARM", "</worldbody>");
    // Blank out the base pose (the first pos and quat attributes of each section: the link0 tag).
    let unplace = |s: &str| {
        let mut s = s.to_string();
        for attr in [" pos=\"", " quat=\""] {
            let p = s.find(attr).unwrap() + attr.len();
            let e = p + s[p..].find('"').unwrap();
            s = format!("{}BASE{}", &s[..p], &s[e..]);
        }
        s
    };
    // The collision bits: (contype, conaffinity) of each arm's geoms.
    const LEFT_BITS: (u32, u32) = (2, 5);
    const RIGHT_BITS: (u32, u32) = (4, 3);
    const WORLD_BITS: (u32, u32) = (1, 1);
    let bits = |(t, a): (u32, u32)| format!(" contype=\"{t}\" conaffinity=\"{a}\"");
    let collides = |a: (u32, u32), b: (u32, u32)| (a.0 & b.1) != 0 || (b.0 & a.1) != 0;
    assert!(
        collides(LEFT_BITS, RIGHT_BITS)
            && collides(LEFT_BITS, WORLD_BITS)
            && collides(RIGHT_BITS, WORLD_BITS)
    );
    assert!(!collides(LEFT_BITS, LEFT_BITS) && !collides(RIGHT_BITS, RIGHT_BITS));
    let (nr, nl) = (
        right.matches(&bits(RIGHT_BITS)).count(),
        left.matches(&bits(LEFT_BITS)).count(),
    );
    assert!(
        nr >= 20 && nr == nl,
        "{nr} right and {nl} left geoms with the arm's collision bits"
    );
    let normalise = |s: &str, b: (u32, u32)| s.replace(&bits(b), " contype=\"ARM\" conaffinity=\"ARM\"");
    for (s, b) in [(&right, RIGHT_BITS), (&left, LEFT_BITS)] {
        let n = normalise(s, b);
        let count = |pat: &str| n.matches(pat).count();
        assert_eq!(
            count(" contype=\"ARM\"") + count(" contype=\"0\""),
            count(" contype=\""),
            "other collision bits in an arm section"
        );
    }
    assert!(
        right.matches("right_").count() > 40 && !right.to_lowercase().contains("left"),
        "the right arm's section is not what the test expects"
    );
    assert!(
        !left.to_lowercase().contains("right"),
        "the left arm's section names the right arm"
    );
    assert_eq!(
        unplace(
            &normalise(&right, RIGHT_BITS)
                .replace("right_", "left_")
                .replace("wrist_right", "wrist_left")
                .replace("Panda_RightArm", "Panda_LeftArm")
        )
        .trim(),
        unplace(&normalise(&left, LEFT_BITS)).trim(),
        "the arm sections differ beyond prefix, base pose and collision bits"
    );
    let after = &xml[xml.find("</worldbody>").unwrap()..];
    let lines = after.lines().filter(|l| l.contains("right_")).count();
    assert!(
        lines >= 10,
        "only {lines} tendon, equality and actuator lines of the right arm"
    );
    for line in after.lines().filter(|l| l.contains("right_")) {
        let mirrored = line.replace("right_", "left_");
        assert!(
            after.lines().any(|l| l == mirrored),
            "no left counterpart of `{}`",
            line.trim()
        );
    }
}
