//! Reachability of the task poses from the robot bases: the executor's own IK (`robot::solve_arm_ik`, its
//! fixed starts and its acceptance of 2.5 mm and 0.025 rad) over a fixed target set in groups a–e, per arm,
//! for the bases as `bimanual_panda.xml` has them or for alternative base poses (a temporary copy of that
//! file with the two `<p>_link0` bodies moved).

use anyhow::{bail, ensure, Context, Result};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use robot::{half_turn, ControlConfig, Robot};
use scenes::{ObjKind, Sim};
use std::path::{Path, PathBuf};

/// The RLBench task root (every task's root sits on the table top at z 0.752).
pub const TASK_ROOT: [f64; 3] = [0.25, 0.0, 0.752];
/// The target set is repeated at the task root and at the root shifted by ±0.1 m in x and in y (the
/// harness's placement area, `tasks::geometry::PLACEMENT_HALF`).
pub const ROOT_SHIFTS: [[f64; 2]; 5] = [[0.0, 0.0], [0.1, 0.0], [-0.1, 0.0], [0.0, 0.1], [0.0, -0.1]];
/// lift_ball: ball centre relative to the root (RLBench: (−0.025, −0.05)), resting on the table.
const BALL_OFFSET: [f64; 2] = [-0.025, -0.05];
const BALL_RADIUS: f64 = 0.15;
/// dual_push_buttons: the right and left spawn boundaries (task frame: centre y, half extents), shrunk by
/// the button base's half side (0.05 m) so that the grid holds the button centres that can occur.
const BUTTON_BOUNDARY_HALF: [f64; 2] = [0.258 - 0.05, 0.2035 - 0.05];
const BUTTON_BOUNDARY_Y: [f64; 2] = [0.225, -0.2];

/// Arm indices as `robot::Robot::arms` (and `contract::Arm`) order them.
pub const LEFT: usize = 0;
pub const RIGHT: usize = 1;
pub const ARM_NAMES: [&str; 2] = ["L", "R"];

/// Tool orientation whose z (approach) is `approach` and whose y (finger opening) is as near `opening` as
/// orthogonality allows (the experts' `tasks::geometry::tool_orientation`).
pub fn tool_orientation(approach: Vector3<f64>, opening: Vector3<f64>) -> UnitQuaternion<f64> {
    let z = approach.normalize();
    let y = (opening - z * z.dot(&opening)).normalize();
    let x = y.cross(&z);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z])))
}

#[derive(Clone, Debug)]
pub struct ReachTarget {
    pub group: &'static str,
    pub arm: usize,
    pub pos: Vector3<f64>,
    pub rot: UnitQuaternion<f64>,
    /// What the pose is, for the list of unreached targets.
    pub what: String,
}

pub const GROUPS: [&str; 6] = ["a lift_ball", "b pointing down", "b2 push_box demo line", "c lift_tray", "d handover", "e buttons"];

/// The target set, groups a–e, for both arms (see scenes/mjcf/README.md, "Base poses and reachability").
pub fn targets() -> Vec<ReachTarget> {
    let mut t = Vec::new();
    let down = -Vector3::z();
    let mut push = |group: &'static str, arm: usize, pos: Vector3<f64>, rot: UnitQuaternion<f64>, what: String| t.push(ReachTarget { group, arm, pos, rot, what });
    // Side of the workspace: the right arm works −y, the left +y.
    let side = |arm: usize| if arm == RIGHT { -1.0 } else { 1.0 };
    for shift in ROOT_SHIFTS {
        let root = Vector3::new(TASK_ROOT[0] + shift[0], TASK_ROOT[1] + shift[1], TASK_ROOT[2]);
        let tag = format!("root shift ({:+.1}, {:+.1})", shift[0], shift[1]);
        for arm in [LEFT, RIGHT] {
            let s = side(arm);
            // (a) lift_ball: the tcp on the ball's side surface at the centre's height, approaching along ∓y,
            // pitched down 0/30/45° (fingers opening in the vertical plane), and the same lifted 0.15 m.
            let centre = root + Vector3::new(BALL_OFFSET[0], BALL_OFFSET[1], BALL_RADIUS);
            for pitch_deg in [0.0f64, 30.0, 45.0] {
                let p = pitch_deg.to_radians();
                let approach = Vector3::new(0.0, -s * p.cos(), -p.sin());
                for lift in [0.0, 0.15] {
                    let pos = centre + Vector3::new(0.0, s * BALL_RADIUS, lift);
                    push(GROUPS[0], arm, pos, tool_orientation(approach, Vector3::z()), format!("{tag}, pitch {pitch_deg}°, lift {lift}"));
                }
            }
            // (b) pointing down 0.06 above the table on a 3×3 grid of the arm's half (and a little beyond).
            let ys = if arm == RIGHT { [-0.4, -0.1, 0.2] } else { [-0.2, 0.1, 0.4] };
            for dx in [-0.15, 0.025, 0.2] {
                for dy in ys {
                    push(GROUPS[1], arm, root + Vector3::new(dx, dy, 0.06), tool_orientation(down, Vector3::x()), format!("{tag}, grid ({dx:+.3}, {dy:+.1})"));
                }
            }
            // (b2) push_box as PerAct2 demonstrates it: R at task x +0.13, L at −0.15, along the push line.
            let x = if arm == RIGHT { 0.13 } else { -0.15 };
            for dy in [-0.40, -0.11, 0.18] {
                push(GROUPS[2], arm, root + Vector3::new(x, dy, 0.06), tool_orientation(down, Vector3::x()), format!("{tag}, push line y {dy:+.2}"));
            }
            // (c) lift_tray: the tray's ends approached along ∓y at the tray's height and 0.5 m up, fingers
            // closing vertically on the rim.
            for z in [0.11, 0.50] {
                let pos = root + Vector3::new(0.0, s * 0.15, z);
                push(GROUPS[3], arm, pos, tool_orientation(Vector3::new(0.0, -s, 0.0), Vector3::z()), format!("{tag}, z {z:+.2}"));
            }
        }
    }
    // (d) handover in the air between the arms (not moved with the root): L approaches −y, R +y, with either
    // finger axis the expert may choose (horizontal x or vertical).
    for arm in [LEFT, RIGHT] {
        let s = side(arm);
        for x in [0.15, 0.25, 0.35] {
            for (name, opening) in [("x", Vector3::x()), ("z", Vector3::z())] {
                let rot = tool_orientation(Vector3::new(0.0, -s, 0.0), opening);
                push(GROUPS[4], arm, Vector3::new(x, -0.04, 1.21), rot, format!("({x}, -0.04, 1.21), fingers along {name}"));
            }
        }
    }
    // (e) dual_push_buttons (a static workspace): button centres on a 3×3 grid of each arm's spawn boundary,
    // tcp 0.035 and 0.11 above the table, pointing down.
    for arm in [LEFT, RIGHT] {
        let cy = BUTTON_BOUNDARY_Y[arm];
        for dx in [-1.0, 0.0, 1.0] {
            for dy in [-1.0, 0.0, 1.0] {
                for z in [0.035, 0.11] {
                    let pos = Vector3::new(TASK_ROOT[0] + dx * BUTTON_BOUNDARY_HALF[0], cy + dy * BUTTON_BOUNDARY_HALF[1], TASK_ROOT[2] + z);
                    push(GROUPS[5], arm, pos, tool_orientation(down, Vector3::x()), format!("button at ({:.3}, {:+.3}), z {z}", pos.x, pos.y));
                }
            }
        }
    }
    t
}

/// An alternative pair of base poses, mirrored about y = 0: the right base at (x, −|y|), the left at
/// (x, +|y|), both turned `inward_yaw_deg` toward the centre line (right +yaw, left −yaw); z as in the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasePair {
    pub x: f64,
    pub y: f64,
    pub inward_yaw_deg: f64,
}

impl std::str::FromStr for BasePair {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<BasePair> {
        let v: Vec<f64> = s.split(',').map(|p| p.trim().parse::<f64>().with_context(|| format!("`{p}` in base pose `{s}` is not a number"))).collect::<Result<_>>()?;
        let [x, y, inward_yaw_deg] = v[..] else { bail!("a base pose is X,Y,YAW (metres, metres, degrees), got `{s}`") };
        Ok(BasePair { x, y: y.abs(), inward_yaw_deg })
    }
}

/// The grid `reach --scan` covers (mirrored pairs).
pub const SCAN_X: [f64; 7] = [-0.35, -0.30, -0.25, -0.20, -0.15, -0.10, -0.05];
pub const SCAN_Y: [f64; 6] = [0.12, 0.15, 0.20, 0.25, 0.30, 0.38];
pub const SCAN_YAW_DEG: [f64; 3] = [0.0, 15.0, 30.0];

/// A base as the loaded model has it (from `<p>_link0`).
#[derive(Clone, Copy, Debug)]
pub struct Base {
    pub pos: [f64; 3],
    pub yaw_deg: f64,
}

#[derive(Clone, Debug)]
pub struct GroupResult {
    pub group: &'static str,
    pub arm: usize,
    pub reached: usize,
    pub total: usize,
    /// Smallest distance of any joint to its limit over the solutions (rad), and which joint at what angle.
    pub min_margin: f64,
    pub margin_joint: Option<(usize, f64)>,
    pub max_pos_err_mm: f64,
    pub max_rot_err_deg: f64,
}

#[derive(Clone, Debug)]
pub struct ReachReport {
    /// [left, right]
    pub bases: [Base; 2],
    pub groups: Vec<GroupResult>,
    pub unreached: Vec<ReachTarget>,
}

impl ReachReport {
    pub fn reached(&self, arm: usize) -> (usize, usize) {
        self.groups.iter().filter(|g| g.arm == arm).fold((0, 0), |(r, t), g| (r + g.reached, t + g.total))
    }
    pub fn min_margin(&self, arm: usize) -> f64 {
        self.groups.iter().filter(|g| g.arm == arm && g.reached > 0).map(|g| g.min_margin).fold(f64::INFINITY, f64::min)
    }
}

/// Runs the target set (or the targets of `only`) on the robot of `xml`.
pub fn scan(xml: &Path, only: Option<&dyn Fn(&ReachTarget) -> bool>) -> Result<ReachReport> {
    let mut sim = Sim::load(xml, None)?;
    let robot = Robot::from_model(&sim.model)?;
    crate::home(&mut sim, &robot)?;
    let state = sim.state()?;
    let bases = [LEFT, RIGHT].map(|a| {
        let body = sim.model.id(ObjKind::Body, &format!("{}link0", robot.arms[a].prefix)).expect("the robot resolved, so its base exists");
        let [w, x, y, z] = state.xquat[body];
        let yaw = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z)).euler_angles().2;
        Base { pos: state.xpos[body], yaw_deg: yaw.to_degrees() }
    });
    let home_q = state.qpos.clone();
    let cfg = ControlConfig::default();
    let all = targets();
    let mut groups = Vec::new();
    let mut unreached = Vec::new();
    for group in GROUPS {
        for arm in [LEFT, RIGHT] {
            let mut g = GroupResult { group, arm, reached: 0, total: 0, min_margin: f64::INFINITY, margin_joint: None, max_pos_err_mm: 0.0, max_rot_err_deg: 0.0 };
            let ids = &robot.arms[arm];
            for t in all.iter().filter(|t| t.group == group && t.arm == arm && only.is_none_or(|f| f(t))) {
                g.total += 1;
                let Some(sol) = robot::solve_arm_ik(&sim, &robot, arm, &home_q, t.pos, &t.rot, &cfg)? else {
                    unreached.push(t.clone());
                    continue;
                };
                g.reached += 1;
                let mut q = home_q.clone();
                for (j, v) in sol.iter().enumerate() {
                    q[ids.qpos_adr[j]] = *v;
                }
                let k = sim.site_kinematics(&q, &[ids.tip_site])?.remove(0);
                g.max_pos_err_mm = g.max_pos_err_mm.max((t.pos - k.pos).norm() * 1e3);
                let got = UnitQuaternion::from_matrix(&k.rot);
                g.max_rot_err_deg = g.max_rot_err_deg.max(got.angle_to(&t.rot).min(got.angle_to(&half_turn(&t.rot))).to_degrees());
                for (j, v) in sol.iter().enumerate() {
                    let [lo, hi] = ids.joint_range[j];
                    let m = (v - lo).min(hi - v);
                    if m < g.min_margin {
                        g.min_margin = m;
                        g.margin_joint = Some((j, *v));
                    }
                }
            }
            if g.total > 0 {
                groups.push(g);
            }
        }
    }
    Ok(ReachReport { bases, groups, unreached })
}

/// Sets attribute `attr` of the start tag `tag` (which must have it) to `value`.
fn set_attr(tag: &str, attr: &str, value: &str) -> Result<String> {
    let key = format!(" {attr}=\"");
    let start = tag.find(&key).with_context(|| format!("`{tag}` has no {attr}"))? + key.len();
    let end = start + tag[start..].find('"').context("unterminated attribute")?;
    Ok(format!("{}{value}{}", &tag[..start], &tag[end..]))
}

/// Text of `bimanual_panda.xml` with both bases moved to `bases`.
pub fn with_bases(xml: &str, bases: &BasePair) -> Result<String> {
    let mut out = xml.to_string();
    for (prefix, sign) in [("right_", -1.0), ("left_", 1.0)] {
        let open = format!("<body name=\"{prefix}link0\"");
        ensure!(out.matches(&open).count() == 1, "expected exactly one `{open}` in the robot scene");
        let start = out.find(&open).unwrap();
        let end = start + out[start..].find('>').context("unterminated body tag")?;
        let tag = &out[start..end];
        let pos_start = tag.find(" pos=\"").context("the base has no pos")? + 6;
        let old_pos: Vec<f64> = tag[pos_start..pos_start + tag[pos_start..].find('"').unwrap()].split_whitespace().map(|v| v.parse().unwrap_or(f64::NAN)).collect();
        ensure!(old_pos.len() == 3 && old_pos.iter().all(|v| v.is_finite()), "cannot read the base pos in `{tag}`");
        // Inward: the right arm (at −y) turns toward +y, i.e. by a positive yaw.
        let half = -sign * bases.inward_yaw_deg.to_radians() / 2.0;
        let tag = set_attr(tag, "pos", &format!("{} {} {}", bases.x, sign * bases.y, old_pos[2]))?;
        let tag = set_attr(&tag, "quat", &format!("{:.9} 0 0 {:.9}", half.cos(), half.sin()))?;
        out.replace_range(start..end, &tag);
    }
    Ok(out)
}

/// Writes the robot scene with moved bases into a temporary directory (the file includes nothing, so it
/// loads from anywhere) and returns its path.
pub fn scene_with_bases(bases: &BasePair) -> Result<PathBuf> {
    let src = scenes::scene_path("bimanual_panda.xml");
    let xml = std::fs::read_to_string(&src).with_context(|| format!("reading {}", src.display()))?;
    let dir = std::env::temp_dir().join(format!("calibrate-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let path = dir.join(format!("bimanual_panda_x{}_y{}_yaw{}.xml", bases.x, bases.y, bases.inward_yaw_deg));
    std::fs::write(&path, with_bases(&xml, bases)?)?;
    Ok(path)
}

/// The joint name of index `j` (0-based) for tables.
pub fn joint_label(j: usize, angle: f64) -> String {
    format!("j{} at {angle:+.2}", j + 1)
}
