//! Reachability of PerAct2's demonstration waypoints from the robot bases: the executor's own IK
//! (`robot::solve_arm_ik`, its fixed starts and its acceptance of 2.5 mm and 0.025 rad) on the tip frame
//! `<p>_tip`, for the `waypoint<N>` dummies of the seven implemented tasks (their poses as PerAct2's task
//! models hold them, moved as RLBench's placement moves them), plus one generic group (pointing down over
//! the workspace), per arm. Each solution is also checked for contacts (the arm against the table, the room
//! or the other arm at home). The bases are those of `bimanual_panda.xml` (PerAct2's, read, not chosen), or
//! explicit poses for a what-if (a temporary copy of that file with `<p>_link0` moved).

use anyhow::{bail, ensure, Context, Result};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, UnitQuaternion, Vector3};
use robot::{half_turn, ControlConfig, Robot};
use scenes::{ObjKind, Sim};
use std::path::{Path, PathBuf};

/// The RLBench task root as every `bimanual_*.ttm` has it (z is the root's height, 2 mm above the table top).
pub const TASK_ROOT: [f64; 3] = [0.25, 0.0, 0.752];
/// RLBench's `workspace` plane about the task root (half extents x, y): the harness's INFERRED size
/// (`tasks::geometry::WORKSPACE`, from PerAct2's released lift_ball test starts; scenes/mjcf/README.md,
/// "Decoded model facts").
pub const WORKSPACE_HALF: [f64; 2] = [0.31, 0.44];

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
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
        x, y, z,
    ])))
}

/// The world orientation of a decoded CoppeliaSim object, `eul=(roll, pitch, yaw)` in degrees as
/// decoded from RLBench's `.ttm` models (scenes/mjcf/README.md, "Decoded model facts"): Z-Y-X, R = Rz(yaw) ·
/// Ry(pitch) · Rx(roll). (With this order
/// lift_ball's and lift_tray's grasp waypoints approach their objects, e.g. the right arm's lift_tray
/// waypoint0 approaches +y toward the tray; CoppeliaSim's own X-Y-Z order would point them away.)
pub fn from_eul_deg([roll, pitch, yaw]: [f64; 3]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_euler_angles(roll.to_radians(), pitch.to_radians(), yaw.to_radians())
}

/// Where a waypoint's parent object can be, as RLBench places it.
#[derive(Clone, Copy, Debug)]
pub enum Placement {
    /// Never moved (a static workspace, or a waypoint parented to an object that stays).
    Fixed,
    /// `Scene._place_task`: the boundary root uniform in the workspace plane shrunk by the root's model
    /// bounding box (`bbox_min`, `bbox_max`, x and y relative to the frame's origin), then a yaw within
    /// ±`max_yaw_deg` about it. Sampled here at the model pose, the four edge midpoints of that rectangle
    /// (yaw
    /// 0) and the model pose at ±`max_yaw_deg`.
    Workspace {
        bbox_min: [f64; 2],
        bbox_max: [f64; 2],
        max_yaw_deg: f64,
    },
    /// `SpawnBoundary.sample` of an object in a boundary plane (centre relative to the task root, half
    /// extents already shrunk by the object's footprint): a 3×3 grid of the plane at each of `yaws_deg`.
    Boundary {
        centre: [f64; 2],
        half: [f64; 2],
        yaws_deg: &'static [f64],
    },
}

/// A parent of waypoints: its model position relative to the task root (x, y) and how it is placed.
#[derive(Clone, Copy, Debug)]
pub struct Frame {
    pub name: &'static str,
    pub rel: [f64; 2],
    pub placement: Placement,
}

/// One of PerAct2's demonstration waypoints: its arm (RLBench's `waypoint_mapping` in the task's file),
/// its model pose (`rel=` relative to the task root, `eul=`, decoded from
/// `rlbench/task_ttms/bimanual_<task>.ttm`) and
/// the frame it moves with.
#[derive(Clone, Copy, Debug)]
pub struct Waypoint {
    pub name: &'static str,
    pub arm: usize,
    pub rel: [f64; 3],
    pub eul_deg: [f64; 3],
    pub frame: usize,
}

#[derive(Clone, Copy, Debug)]
pub struct TaskWaypoints {
    pub task: &'static str,
    pub frames: &'static [Frame],
    pub waypoints: &'static [Waypoint],
}

const ROOT: &str = "task root";
const fn wp(name: &'static str, arm: usize, rel: [f64; 3], eul_deg: [f64; 3], frame: usize) -> Waypoint {
    Waypoint {
        name,
        arm,
        rel,
        eul_deg,
        frame,
    }
}
const fn root(bbox_min: [f64; 2], bbox_max: [f64; 2], max_yaw_deg: f64) -> Frame {
    Frame {
        name: ROOT,
        rel: [0.0, 0.0],
        placement: Placement::Workspace {
            bbox_min,
            bbox_max,
            max_yaw_deg,
        },
    }
}
const FIXED: Frame = Frame {
    name: "fixed",
    rel: [0.0, 0.0],
    placement: Placement::Fixed,
};

/// The demonstration waypoints of the seven implemented tasks (markusgrotz/RLBench@8af748c5: poses from
/// `rlbench/task_ttms/bimanual_<task>.ttm` as decoded in scenes/mjcf/README.md, arms from the
/// `waypoint_mapping` of `rlbench/bimanual_tasks/bimanual_<task>.py`, placements from those files and
/// `Scene._place_task`; the bounding boxes are the ones the harness's tasks use, from the same models).
pub const TASKS: [TaskWaypoints; 7] = [
    // push_box: mapping {0, 2} → right, default left; rotation ±10°. 0/1 sit behind the box, 2/3 at the
    // target.
    TaskWaypoints {
        task: "push_box",
        frames: &[root([-0.20, -0.40], [0.18, 0.40], 10.0)],
        waypoints: &[
            wp(
                "waypoint0",
                RIGHT,
                [0.1296, -0.4007, 0.062],
                [-180.0, 0.0, 90.0],
                0,
            ),
            wp(
                "waypoint1",
                LEFT,
                [-0.1454, -0.4007, 0.062],
                [180.0, 0.0, -90.0],
                0,
            ),
            wp(
                "waypoint2",
                RIGHT,
                [0.1421, 0.1825, 0.062],
                [-180.0, 0.0, 90.0],
                0,
            ),
            wp(
                "waypoint3",
                LEFT,
                [-0.1324, 0.1857, 0.062],
                [180.0, 0.0, -90.0],
                0,
            ),
        ],
    },
    // lift_ball: even → right (range(0, 7, 2)), default left; rotation ±22.5°. Approach, squeeze, press,
    // lift.
    TaskWaypoints {
        task: "lift_ball",
        frames: &[root([-0.18, -0.35], [0.13, 0.25], 22.5)],
        waypoints: &[
            wp(
                "waypoint0",
                RIGHT,
                [-0.025, -0.35, 0.048],
                [180.0, 30.0, -81.4],
                0,
            ),
            wp(
                "waypoint2",
                RIGHT,
                [-0.025, -0.19, 0.0481],
                [180.0, 50.0, -81.4],
                0,
            ),
            wp(
                "waypoint4",
                RIGHT,
                [-0.0248, -0.1712, 0.0548],
                [180.0, 50.0, -81.4],
                0,
            ),
            wp(
                "waypoint6",
                RIGHT,
                [-0.025, -0.17, 0.2981],
                [180.0, 30.0, -81.4],
                0,
            ),
            wp("waypoint1", LEFT, [-0.025, 0.25, 0.048], [-180.0, 30.0, 98.6], 0),
            wp("waypoint3", LEFT, [-0.025, 0.09, 0.048], [-180.0, 50.0, 98.6], 0),
            wp(
                "waypoint5",
                LEFT,
                [-0.0252, 0.0712, 0.0548],
                [-180.0, 50.0, 98.6],
                0,
            ),
            wp("waypoint7", LEFT, [-0.025, 0.07, 0.298], [-180.0, 30.0, 98.6], 0),
        ],
    },
    // dual_push_buttons: mapping {0, 2} → right, default left; a static workspace. `init_episode` samples
    // button0 in `push_buttons_boundary_right` and button1 in `_left` (0.516 × 0.4068 at y −0.2 / +0.225,
    // shrunk here by the base's 0.05 half side) and sets waypoint0/1 0.083 above them, pointing down
    // (orientation (π, 0, π)); waypoint2/3 are their children 0.0751 lower (the model's 0.0164 above the
    // root). The model's waypoint1 at y −0.016 is overwritten by that code, so it is taken on its button.
    TaskWaypoints {
        task: "dual_push_buttons",
        frames: &[
            Frame {
                name: "button0",
                rel: [0.0, -0.2],
                placement: Placement::Boundary {
                    centre: [0.0, -0.2],
                    half: [0.208, 0.1534],
                    yaws_deg: &[0.0],
                },
            },
            Frame {
                name: "button1",
                rel: [0.0, 0.0],
                placement: Placement::Boundary {
                    centre: [0.0, 0.225],
                    half: [0.208, 0.1534],
                    yaws_deg: &[0.0],
                },
            },
        ],
        waypoints: &[
            wp("waypoint0", RIGHT, [0.0, -0.2, 0.0915], [-180.0, 0.0, -180.0], 0),
            wp("waypoint2", RIGHT, [0.0, -0.2, 0.0164], [-180.0, 0.0, -180.0], 0),
            wp("waypoint1", LEFT, [0.0, 0.0, 0.0915], [-180.0, 0.0, -180.0], 1),
            wp("waypoint3", LEFT, [0.0, 0.0, 0.0164], [-180.0, 0.0, -180.0], 1),
        ],
    },
    // pick_plate: mapping {0, 2, 6} → left, default right; no rotation. Waypoints stop at 5 (RLBench stops at
    // the first missing `waypoint<N>`; the model's `waypoint6aa` is not one). L presses the rim, R grasps it.
    TaskWaypoints {
        task: "pick_plate",
        frames: &[root([-0.19, -0.38], [0.13, 0.13], 0.0)],
        waypoints: &[
            wp(
                "waypoint0",
                LEFT,
                [-0.0956, -0.2986, 0.0416],
                [-180.0, -3.2, -176.5],
                0,
            ),
            wp(
                "waypoint2",
                LEFT,
                [-0.0956, -0.2986, 0.0046],
                [-180.0, -3.2, -176.5],
                0,
            ),
            wp(
                "waypoint1",
                RIGHT,
                [0.1304, -0.3046, 0.2446],
                [126.8, 0.0, -86.5],
                0,
            ),
            wp(
                "waypoint3",
                RIGHT,
                [0.0881, -0.3104, 0.2084],
                [126.8, 0.0, -86.5],
                0,
            ),
            wp(
                "waypoint4",
                RIGHT,
                [0.0296, -0.3122, 0.0124],
                [106.8, 0.0, -86.5],
                0,
            ),
            wp(
                "waypoint5",
                RIGHT,
                [0.1036, -0.1842, 0.4004],
                [86.8, 0.0, -86.5],
                0,
            ),
        ],
    },
    // handover_item: mapping {0, 5} → right, default left; a static workspace. waypoint1/2 are children of
    // item0, which `init_episode` samples in `handover_item_boundary` (0.4644 × 0.3051 at (0, 0.225), shrunk
    // by
    // the cube's half diagonal 0.028) with a random yaw (here −45, 0, 45, 90°: a parallel grasp repeats after
    // 180°); the others hang from `handover_item_boundary0`, which never moves.
    TaskWaypoints {
        task: "handover_item",
        frames: &[
            FIXED,
            Frame {
                name: "item0",
                rel: [-0.0252, 0.2501],
                placement: Placement::Boundary {
                    centre: [0.0, 0.225],
                    half: [0.204, 0.1243],
                    yaws_deg: &[-45.0, 0.0, 45.0, 90.0],
                },
            },
        ],
        waypoints: &[
            wp(
                "waypoint0",
                RIGHT,
                [-0.0251, -0.1951, 0.4205],
                [0.1, 75.0, 90.1],
                0,
            ),
            wp(
                "waypoint5",
                RIGHT,
                [-0.0251, -0.0261, 0.4658],
                [0.1, 75.0, 90.1],
                0,
            ),
            wp(
                "waypoint1",
                LEFT,
                [-0.0252, 0.2501, 0.1768],
                [-180.0, 0.0, -90.0],
                1,
            ),
            wp(
                "waypoint2",
                LEFT,
                [-0.0252, 0.2501, 0.0128],
                [-180.0, 0.0, -90.0],
                1,
            ),
            wp(
                "waypoint3",
                LEFT,
                [-0.025, 0.1715, 0.4736],
                [-75.0, 0.0, 180.0],
                0,
            ),
            wp(
                "waypoint4",
                LEFT,
                [-0.0251, -0.0381, 0.4625],
                [-105.0, 0.0, 180.0],
                0,
            ),
            wp(
                "waypoint6",
                LEFT,
                [-0.025, 0.0826, 0.4949],
                [-105.0, 0.0, 180.0],
                0,
            ),
        ],
    },
    // lift_tray: even → right (range(0, 7, 2)), default left; rotation ±22.5°. Approach, pinch, lift.
    TaskWaypoints {
        task: "lift_tray",
        frames: &[root([-0.11, -0.20], [0.11, 0.30], 22.5)],
        waypoints: &[
            wp(
                "waypoint0",
                RIGHT,
                [-0.0026, -0.1946, 0.1075],
                [90.0, 0.0, 175.6],
                0,
            ),
            wp(
                "waypoint2",
                RIGHT,
                [-0.0026, -0.1046, 0.1075],
                [90.0, 0.0, 175.6],
                0,
            ),
            wp(
                "waypoint4",
                RIGHT,
                [-0.0025, -0.1046, 0.498],
                [90.0, 0.0, 175.6],
                0,
            ),
            wp("waypoint1", LEFT, [0.0034, 0.3004, 0.1095], [90.0, 0.0, -5.4], 0),
            wp("waypoint3", LEFT, [0.0054, 0.2214, 0.1095], [90.0, 0.0, -5.4], 0),
            wp("waypoint5", LEFT, [0.0054, 0.2214, 0.498], [90.0, 0.0, -5.4], 0),
        ],
    },
    // handover_item_easy: mapping {0, 5} → right, default left. The boundary root is the plane
    // `handover_item_boundary` (0.4644 × 0.3051, centre (0, 0.25)), placed in the workspace with ±22.5°;
    // waypoint1/2/3 are children of the item on it, the others of `handover_item_boundary0`, which stays.
    TaskWaypoints {
        task: "handover_item_easy",
        frames: &[
            FIXED,
            Frame {
                name: "item plane",
                rel: [0.0, 0.25],
                placement: Placement::Workspace {
                    bbox_min: [-0.2322, -0.15255],
                    bbox_max: [0.2322, 0.15255],
                    max_yaw_deg: 22.5,
                },
            },
        ],
        waypoints: &[
            wp(
                "waypoint0",
                RIGHT,
                [-0.0251, -0.1951, 0.3135],
                [140.7, 90.0, -129.3],
                0,
            ),
            wp(
                "waypoint5",
                RIGHT,
                [-0.0251, -0.0451, 0.3135],
                [140.7, 90.0, -129.3],
                0,
            ),
            wp(
                "waypoint1",
                LEFT,
                [-0.0002, 0.2242, 0.1879],
                [-180.0, 0.0, -90.0],
                1,
            ),
            wp(
                "waypoint2",
                LEFT,
                [-0.0002, 0.2241, 0.0469],
                [-180.0, 0.0, -90.0],
                1,
            ),
            wp(
                "waypoint3",
                LEFT,
                [-0.0002, 0.2242, 0.3379],
                [-180.0, 0.0, -90.0],
                1,
            ),
            wp(
                "waypoint4",
                LEFT,
                [-0.0251, -0.0326, 0.3135],
                [-90.0, 0.0, 180.0],
                0,
            ),
            wp(
                "waypoint6",
                LEFT,
                [-0.0251, 0.0924, 0.3135],
                [-90.0, 0.0, 180.0],
                0,
            ),
        ],
    },
];

/// The generic group: the tip pointing down 0.06 m above the table top (0.750) on a 5×5 grid of the area
/// where the tasks' objects lie, x 0.0…0.5, y −0.35…0.35, fingers opening along world x and along world y.
pub const GRID_GROUP: &str = "grid: pointing down";
pub const GRID_X: [f64; 5] = [0.0, 0.125, 0.25, 0.375, 0.5];
pub const GRID_Y: [f64; 5] = [-0.35, -0.175, 0.0, 0.175, 0.35];
pub const GRID_Z: f64 = 0.750 + 0.06;

/// A placement of a frame: its origin in the world (x, y) and its yaw (rad) about world z, with a label.
#[derive(Clone, Debug)]
pub struct Placed {
    pub origin: [f64; 2],
    pub yaw: f64,
    pub label: String,
    /// The frame as the task's model has it (a boundary's centre at yaw 0 for sampled objects).
    pub model_pose: bool,
}

/// The placements `reach` samples for a frame (see `Placement`).
pub fn placements(frame: &Frame) -> Vec<Placed> {
    let model = [TASK_ROOT[0] + frame.rel[0], TASK_ROOT[1] + frame.rel[1]];
    let at = |origin: [f64; 2], yaw_deg: f64, label: String| Placed {
        origin,
        yaw: yaw_deg.to_radians(),
        label,
        model_pose: false,
    };
    let model_pose = |p: Placed| Placed {
        model_pose: true,
        ..p
    };
    match frame.placement {
        Placement::Fixed => vec![model_pose(at(model, 0.0, "fixed".into()))],
        Placement::Workspace {
            bbox_min,
            bbox_max,
            max_yaw_deg,
        } => {
            let lo = [
                TASK_ROOT[0] - WORKSPACE_HALF[0] - bbox_min[0],
                TASK_ROOT[1] - WORKSPACE_HALF[1] - bbox_min[1],
            ];
            let hi = [
                TASK_ROOT[0] + WORKSPACE_HALF[0] - bbox_max[0],
                TASK_ROOT[1] + WORKSPACE_HALF[1] - bbox_max[1],
            ];
            let mid = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
            let mut v = vec![model_pose(at(
                model,
                0.0,
                format!("{} at its model pose", frame.name),
            ))];
            for p in [[lo[0], mid[1]], [hi[0], mid[1]], [mid[0], lo[1]], [mid[0], hi[1]]] {
                v.push(at(
                    p,
                    0.0,
                    format!("{} at ({:.3}, {:+.3})", frame.name, p[0], p[1]),
                ));
            }
            if max_yaw_deg > 0.0 {
                for s in [-1.0, 1.0] {
                    v.push(at(
                        model,
                        s * max_yaw_deg,
                        format!("{} at its model pose, yaw {:+.1}°", frame.name, s * max_yaw_deg),
                    ));
                }
            }
            v
        }
        Placement::Boundary {
            centre,
            half,
            yaws_deg,
        } => {
            let mut v = Vec::new();
            for dx in [-1.0, 0.0, 1.0] {
                for dy in [-1.0, 0.0, 1.0] {
                    let p = [
                        TASK_ROOT[0] + centre[0] + dx * half[0],
                        TASK_ROOT[1] + centre[1] + dy * half[1],
                    ];
                    for &y in yaws_deg {
                        let placed = at(
                            p,
                            y,
                            format!("{} at ({:.3}, {:+.3}), yaw {y:+.0}°", frame.name, p[0], p[1]),
                        );
                        v.push(if dx == 0.0 && dy == 0.0 && y == 0.0 {
                            model_pose(placed)
                        } else {
                            placed
                        });
                    }
                }
            }
            v
        }
    }
}

#[derive(Clone, Debug)]
pub struct ReachTarget {
    /// The task (or the generic group's name).
    pub group: &'static str,
    /// The arm that tries it.
    pub arm: usize,
    /// Whether `arm` is the one RLBench gives this waypoint to (always true for the generic group).
    pub own: bool,
    /// The waypoint's frame is at its model pose (`Placed::model_pose`); false for the generic group.
    pub model_pose: bool,
    /// The waypoint's name (empty for the generic group).
    pub waypoint: &'static str,
    pub pos: Vector3<f64>,
    pub rot: UnitQuaternion<f64>,
    /// What the pose is, for the list of unreached targets.
    pub what: String,
}

/// A waypoint's world pose with its frame placed at `p`.
pub fn waypoint_pose(w: &Waypoint, frame: &Frame, p: &Placed) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), p.yaw);
    let offset = Vector3::new(w.rel[0] - frame.rel[0], w.rel[1] - frame.rel[1], w.rel[2]);
    let pos = Vector3::new(p.origin[0], p.origin[1], TASK_ROOT[2]) + turn * offset;
    (pos, turn * from_eul_deg(w.eul_deg))
}

/// The target set: every task's waypoints at every placement of their frame, tried by their own arm (and by
/// the other arm as well when `both_arms`), then the generic grid for both arms.
pub fn targets(both_arms: bool) -> Vec<ReachTarget> {
    let mut t = Vec::new();
    for task in &TASKS {
        for w in task.waypoints {
            let frame = &task.frames[w.frame];
            for p in placements(frame) {
                let (pos, rot) = waypoint_pose(w, frame, &p);
                for arm in [LEFT, RIGHT] {
                    if arm == w.arm || both_arms {
                        t.push(ReachTarget {
                            group: task.task,
                            arm,
                            own: arm == w.arm,
                            model_pose: p.model_pose,
                            waypoint: w.name,
                            pos,
                            rot,
                            what: format!("{} ({}'s), {}", w.name, ARM_NAMES[w.arm], p.label),
                        });
                    }
                }
            }
        }
    }
    for arm in [LEFT, RIGHT] {
        for x in GRID_X {
            for y in GRID_Y {
                for (name, opening) in [("x", Vector3::x()), ("y", Vector3::y())] {
                    let rot = tool_orientation(-Vector3::z(), opening);
                    let what = format!("({x:.3}, {y:+.3}), fingers along {name}");
                    t.push(ReachTarget {
                        group: GRID_GROUP,
                        arm,
                        own: true,
                        model_pose: false,
                        waypoint: "",
                        pos: Vector3::new(x, y, GRID_Z),
                        rot,
                        what,
                    });
                }
            }
        }
    }
    t
}

/// A base pose: link0's x, y (metres, world) and yaw about z (degrees); z stays as in the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BasePose {
    pub x: f64,
    pub y: f64,
    pub yaw_deg: f64,
}

impl std::str::FromStr for BasePose {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<BasePose> {
        let v: Vec<f64> = s
            .split(',')
            .map(|p| {
                p.trim()
                    .parse::<f64>()
                    .with_context(|| format!("`{p}` in base pose `{s}` is not a number"))
            })
            .collect::<Result<_>>()?;
        let [x, y, yaw_deg] = v[..] else {
            bail!("a base pose is X,Y,YAW (metres, metres, degrees about z), got `{s}`")
        };
        Ok(BasePose { x, y, yaw_deg })
    }
}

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
    pub own: bool,
    pub reached: usize,
    pub total: usize,
    /// Smallest distance of any joint to its limit over the solutions (rad), and which joint at what angle.
    pub min_margin: f64,
    pub margin_joint: Option<(usize, f64)>,
    pub max_pos_err_mm: f64,
    pub max_rot_err_deg: f64,
    /// Reached targets whose solution (the other arm at home, fingers open) has the arm touching something:
    /// the table, the room or the other arm. The IK does not avoid collisions; RLBench's planner would.
    pub in_contact: usize,
    /// What the arm touches in those solutions (geom labels, deduplicated).
    pub touched: Vec<String>,
    /// Unreached targets for which the random-start search (`search_ik`) found a solution: misses of the
    /// executor's IK, not of the arm.
    pub search_solved: usize,
}

/// A target the executor's IK does not reach, and what the random-start search made of it.
#[derive(Clone, Debug)]
pub struct Miss {
    pub target: ReachTarget,
    /// None: not searched (`search_starts` 0); Some(None): no solution from any start; Some(Some(q)): solved.
    pub search: Option<Option<[f64; 7]>>,
}

/// A reached target whose solution has the arm touching something.
#[derive(Clone, Debug)]
pub struct Touch {
    pub target: ReachTarget,
    /// What is touched ("table", "left arm", …) and the arm's geoms that touch it (labels, deduplicated).
    pub touched: Vec<String>,
    pub parts: Vec<String>,
    /// The deepest penetration (mm).
    pub deepest_mm: f64,
}

/// What `scan` runs.
#[derive(Clone, Copy, Debug)]
pub struct ScanOptions {
    /// Also try every waypoint with the arm RLBench does not give it to.
    pub both_arms: bool,
    /// Random starts of `search_ik` for each target the executor misses (0: no search).
    pub search_starts: usize,
}

impl Default for ScanOptions {
    fn default() -> ScanOptions {
        ScanOptions {
            both_arms: false,
            search_starts: 32,
        }
    }
}

#[derive(Clone, Debug)]
pub struct ReachReport {
    /// [left, right]
    pub bases: [Base; 2],
    pub groups: Vec<GroupResult>,
    pub unreached: Vec<Miss>,
    /// Reached targets whose solution touches something.
    pub contacts: Vec<Touch>,
}

impl ReachReport {
    /// Targets reached and tried by `arm`, its own targets only (RLBench's waypoint mapping, and the grid).
    pub fn reached(&self, arm: usize) -> (usize, usize) {
        self.groups
            .iter()
            .filter(|g| g.arm == arm && g.own)
            .fold((0, 0), |(r, t), g| (r + g.reached, t + g.total))
    }
    pub fn group(&self, group: &str, arm: usize, own: bool) -> Option<&GroupResult> {
        self.groups
            .iter()
            .find(|g| g.group == group && g.arm == arm && g.own == own)
    }
}

/// The model's bases.
pub fn bases(sim: &Sim, robot: &Robot) -> Result<[Base; 2]> {
    let state = sim.state()?;
    Ok([LEFT, RIGHT].map(|a| {
        let body = sim
            .model
            .id(ObjKind::Body, &format!("{}link0", robot.arms[a].prefix))
            .expect("the robot resolved, so its base exists");
        let [w, x, y, z] = state.xquat[body];
        let yaw = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z))
            .euler_angles()
            .2;
        Base {
            pos: state.xpos[body],
            yaw_deg: yaw.to_degrees(),
        }
    }))
}

/// Runs the targets (all of `targets(opts.both_arms)`, or those `only` keeps) on the robot of `xml`.
pub fn scan(
    xml: &Path,
    opts: &ScanOptions,
    only: Option<&dyn Fn(&ReachTarget) -> bool>,
) -> Result<ReachReport> {
    let mut sim = Sim::load(xml, None)?;
    let robot = Robot::from_model(&sim.model)?;
    crate::home(&mut sim, &robot)?;
    let bases = bases(&sim, &robot)?;
    let home_q = sim.qpos()?;
    // A grasp counts as reachable when either of its half turns is: the experts command whichever the arm
    // reaches (the executor itself reaches only the commanded one by default).
    let cfg = ControlConfig {
        half_turn_symmetric: true,
        ..ControlConfig::default()
    };
    let all: Vec<ReachTarget> = targets(opts.both_arms)
        .into_iter()
        .filter(|t| only.is_none_or(|f| f(t)))
        .collect();
    let mut groups: Vec<GroupResult> = Vec::new();
    let mut unreached = Vec::new();
    let mut touching = Vec::new();
    for t in &all {
        let i = match groups
            .iter()
            .position(|g| g.group == t.group && g.arm == t.arm && g.own == t.own)
        {
            Some(i) => i,
            None => {
                groups.push(GroupResult {
                    group: t.group,
                    arm: t.arm,
                    own: t.own,
                    reached: 0,
                    total: 0,
                    min_margin: f64::INFINITY,
                    margin_joint: None,
                    max_pos_err_mm: 0.0,
                    max_rot_err_deg: 0.0,
                    in_contact: 0,
                    touched: Vec::new(),
                    search_solved: 0,
                });
                groups.len() - 1
            }
        };
        let ids = &robot.arms[t.arm];
        groups[i].total += 1;
        let Some(sol) = robot::solve_arm_ik(&sim, &robot, t.arm, &home_q, t.pos, &t.rot, &cfg)? else {
            let search = if opts.search_starts > 0 {
                Some(search_ik(&sim, &robot, &home_q, t, &cfg, opts.search_starts)?)
            } else {
                None
            };
            if matches!(search, Some(Some(_))) {
                groups[i].search_solved += 1;
            }
            unreached.push(Miss {
                target: t.clone(),
                search,
            });
            continue;
        };
        let g = &mut groups[i];
        g.reached += 1;
        let mut q = home_q.clone();
        for (j, v) in sol.iter().enumerate() {
            q[ids.qpos_adr[j]] = *v;
        }
        let k = sim.site_kinematics(&q, &[ids.tip_site])?.remove(0);
        g.max_pos_err_mm = g.max_pos_err_mm.max((t.pos - k.pos).norm() * 1e3);
        let got = UnitQuaternion::from_matrix(&k.rot);
        g.max_rot_err_deg = g.max_rot_err_deg.max(
            got.angle_to(&t.rot)
                .min(got.angle_to(&half_turn(&t.rot)))
                .to_degrees(),
        );
        for (j, v) in sol.iter().enumerate() {
            let [lo, hi] = ids.joint_range[j];
            let m = (v - lo).min(hi - v);
            if m < g.min_margin {
                g.min_margin = m;
                g.margin_joint = Some((j, *v));
            }
        }
        // Contacts of the arm in the solution's configuration.
        sim.set_qpos(&q)?;
        sim.forward()?;
        let contacts = sim.state()?.contacts;
        let mine = |geom: usize| ids.bodies.contains(&sim.model.geom_bodyid[geom]);
        let arm_contacts: Vec<(usize, usize, f64)> = contacts
            .iter()
            .filter_map(|c| match (mine(c.geom1), mine(c.geom2)) {
                (true, false) => Some((c.geom1, c.geom2, c.dist)),
                (false, true) => Some((c.geom2, c.geom1, c.dist)),
                _ => None,
            })
            .collect();
        let mut touched: Vec<String> = arm_contacts
            .iter()
            .map(|&(_, other, _)| touched_label(&sim, &robot, other))
            .collect();
        touched.sort();
        touched.dedup();
        let mut parts: Vec<String> = arm_contacts
            .iter()
            .map(|&(own, _, _)| crate::geom_label(&sim, own))
            .collect();
        parts.sort();
        parts.dedup();
        let deepest_mm = arm_contacts.iter().map(|c| -c.2 * 1e3).fold(0.0, f64::max);
        if !touched.is_empty() {
            g.in_contact += 1;
            for l in &touched {
                if !g.touched.contains(l) {
                    g.touched.push(l.clone());
                }
            }
            touching.push(Touch {
                target: t.clone(),
                touched,
                parts,
                deepest_mm,
            });
        }
    }
    sim.set_qpos(&home_q)?;
    sim.forward()?;
    // Tasks in TASKS order then the grid; own targets first; left before right.
    let order = |g: &GroupResult| {
        (
            TASKS
                .iter()
                .position(|t| t.task == g.group)
                .unwrap_or(TASKS.len()),
            !g.own,
            g.arm,
        )
    };
    groups.sort_by_key(order);
    Ok(ReachReport {
        bases,
        groups,
        unreached,
        contacts: touching,
    })
}

/// A touched geom's label: "left arm" / "right arm" for robot geoms, else the geom's name.
fn touched_label(sim: &Sim, robot: &Robot, geom: usize) -> String {
    let body = sim.model.geom_bodyid[geom];
    for (a, name) in [(LEFT, "left arm"), (RIGHT, "right arm")] {
        if robot.arms[a].bodies.contains(&body)
            || sim.model.name(ObjKind::Body, body) == format!("{}link0", robot.arms[a].prefix)
        {
            return name.into();
        }
    }
    crate::geom_label(sim, geom)
}

/// Random starts for `search_ik`: a fixed sequence (SplitMix64 from a fixed seed), uniform in the joint
/// ranges, so that the search is deterministic.
fn random_starts(ranges: &[[f64; 2]; 7], n: usize) -> Vec<[f64; 7]> {
    let mut state: u64 = 0x5eed_1234_abcd_0001;
    let mut next = || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| std::array::from_fn(|j| ranges[j][0] + (ranges[j][1] - ranges[j][0]) * next()))
        .collect()
}

/// Whether a target pose has any IK solution (for its arm) within the joint limits, looked for harder than
/// the executor does:
/// plain damped least squares (no pull toward home) from `starts` random configurations, each with the
/// orientation as given and half-turned, 100 iterations each, accepted with the executor's tolerance.
/// Tells a pose out of the arm's reach from one the executor's fixed starts miss.
pub fn search_ik(
    sim: &Sim,
    robot: &Robot,
    home_q: &[f64],
    t: &ReachTarget,
    cfg: &ControlConfig,
    starts: usize,
) -> Result<Option<[f64; 7]>> {
    let (pos, rot) = (t.pos, &t.rot);
    let ids = &robot.arms[t.arm];
    let nv = sim.model.nv;
    for start in random_starts(&ids.joint_range, starts) {
        for target in [*rot, half_turn(rot)] {
            let goal = *target.to_rotation_matrix().matrix();
            let mut q = home_q.to_vec();
            for (j, v) in start.iter().enumerate() {
                q[ids.qpos_adr[j]] = *v;
            }
            for _ in 0..100 {
                let k = sim.site_kinematics(&q, &[ids.tip_site])?.remove(0);
                let ep = pos - k.pos;
                let er = Rotation3::from_matrix_unchecked(goal * k.rot.transpose()).scaled_axis();
                if ep.norm() < cfg.reach_tol_m * 0.5 && er.norm() < cfg.reach_tol_rad * 0.5 {
                    return Ok(Some(ids.joints(&q)));
                }
                let mut jac = SMatrix::<f64, 6, 7>::zeros();
                for (c, &dof) in ids.dof_adr.iter().enumerate() {
                    for r in 0..3 {
                        jac[(r, c)] = k.jacp[r * nv + dof];
                        jac[(r + 3, c)] = k.jacr[r * nv + dof];
                    }
                }
                let mut e = SVector::<f64, 6>::zeros();
                e.fixed_rows_mut::<3>(0).copy_from(&ep);
                e.fixed_rows_mut::<3>(3).copy_from(&er);
                let Some(inv) =
                    (jac * jac.transpose() + SMatrix::<f64, 6, 6>::identity() * 1e-4).try_inverse()
                else {
                    break;
                };
                let mut dq = jac.transpose() * inv * e;
                if dq.norm() > 0.5 {
                    dq *= 0.5 / dq.norm();
                }
                for j in 0..7 {
                    let [lo, hi] = ids.joint_range[j];
                    let a = ids.qpos_adr[j];
                    q[a] = (q[a] + dq[j]).clamp(lo + 1e-3, hi - 1e-3);
                }
            }
        }
    }
    Ok(None)
}

/// Sets attribute `attr` of the start tag `tag` (which must have it) to `value`.
fn set_attr(tag: &str, attr: &str, value: &str) -> Result<String> {
    let key = format!(" {attr}=\"");
    let start = tag.find(&key).with_context(|| format!("`{tag}` has no {attr}"))? + key.len();
    let end = start + tag[start..].find('"').context("unterminated attribute")?;
    Ok(format!("{}{value}{}", &tag[..start], &tag[end..]))
}

/// Text of `bimanual_panda.xml` with the given bases moved (`[left, right]`; None keeps a base).
pub fn with_bases(xml: &str, bases: [Option<BasePose>; 2]) -> Result<String> {
    let mut out = xml.to_string();
    for (prefix, pose) in [("left_", bases[LEFT]), ("right_", bases[RIGHT])] {
        let Some(b) = pose else { continue };
        let open = format!("<body name=\"{prefix}link0\"");
        ensure!(
            out.matches(&open).count() == 1,
            "expected exactly one `{open}` in the robot scene"
        );
        let start = out.find(&open).unwrap();
        let end = start + out[start..].find('>').context("unterminated body tag")?;
        let tag = &out[start..end];
        let pos_start = tag.find(" pos=\"").context("the base has no pos")? + 6;
        let old_pos: Vec<f64> = tag[pos_start..pos_start + tag[pos_start..].find('"').unwrap()]
            .split_whitespace()
            .map(|v| v.parse().unwrap_or(f64::NAN))
            .collect();
        ensure!(
            old_pos.len() == 3 && old_pos.iter().all(|v| v.is_finite()),
            "cannot read the base pos in `{tag}`"
        );
        let half = b.yaw_deg.to_radians() / 2.0;
        let tag = set_attr(tag, "pos", &format!("{} {} {}", b.x, b.y, old_pos[2]))?;
        let tag = set_attr(&tag, "quat", &format!("{:.9} 0 0 {:.9}", half.cos(), half.sin()))?;
        out.replace_range(start..end, &tag);
    }
    Ok(out)
}

/// Writes the robot scene with moved bases into a temporary directory (the file includes nothing, so it
/// loads from anywhere) and returns its path; the caller removes it.
pub fn scene_with_bases(bases: [Option<BasePose>; 2]) -> Result<PathBuf> {
    let src = scenes::scene_path("bimanual_panda.xml");
    let xml = std::fs::read_to_string(&src).with_context(|| format!("reading {}", src.display()))?;
    let dir = std::env::temp_dir().join(format!("calibrate-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let label =
        |b: Option<BasePose>| b.map_or("scene".to_string(), |b| format!("{}_{}_{}", b.x, b.y, b.yaw_deg));
    let path = dir.join(format!(
        "bimanual_panda_L{}_R{}.xml",
        label(bases[LEFT]),
        label(bases[RIGHT])
    ));
    std::fs::write(&path, with_bases(&xml, bases)?)?;
    Ok(path)
}

/// The joint name of index `j` (0-based) for tables.
pub fn joint_label(j: usize, angle: f64) -> String {
    format!("j{} at {angle:+.2}", j + 1)
}
