//! `cargo run --release -p calibrate -- <reach|cameras|grip|hold>`: redoes one of the scene's calibrations
//! and prints its table (Markdown, as scenes/mjcf/README.md quotes them).

use anyhow::Result;
use calibrate::reach::{self, BasePose, ARM_NAMES};
use calibrate::{cameras, grip, hold, Table};
use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(about = "Redoes the scene's calibration and prints the tables scenes/mjcf/README.md cites")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// IK reachability of PerAct2's demonstration waypoints (seven tasks, over their placements) and of a
    /// pointing-down grid, per arm (the executor's IK and acceptance), with contacts at the solutions.
    Reach {
        /// What-if: the left base at X,Y (metres) turned YAW degrees about z instead of PerAct2's pose.
        #[arg(long, allow_hyphen_values = true)]
        left: Option<BasePose>,
        /// What-if: the right base at X,Y,YAW instead of PerAct2's pose.
        #[arg(long, allow_hyphen_values = true)]
        right: Option<BasePose>,
        /// Also try every waypoint with the arm RLBench does not give it to.
        #[arg(long)]
        both_arms: bool,
        /// Random starts of the search run on each pose the executor's IK misses (0: none).
        #[arg(long, default_value_t = 32)]
        search: usize,
    },
    /// The task box in each static camera (corners, margins, table area in view and visible), the share of
    /// empty pixels and the ball's pixels, at home.
    Cameras {
        /// Scene files in the scenes directory.
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "bimanual_panda.xml,lift_ball.xml"
        )]
        scene: Vec<String>,
        /// Image width and height (the harness's default is 256).
        #[arg(long, default_value_t = 256)]
        size: usize,
    },
    /// Normal force per finger with the right gripper closed (ctrl 0) on fixed blocks 2–6 cm wide, with the
    /// tip on the block's centre and with the pads centred on it.
    Grip {
        /// How long the gripper squeezes before the last 0.2 s are averaged.
        #[arg(long, default_value_t = 1.0)]
        seconds: f64,
    },
    /// Each scene at home held for a while: joint deviation, contacts, object drift, µs per mj_step.
    Hold {
        /// Scene files in the scenes directory (default: all of them).
        #[arg(long, value_delimiter = ',')]
        scene: Vec<String>,
        #[arg(long, default_value_t = 2.0)]
        seconds: f64,
    },
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    println!("mujoco {}", scenes::mujoco_version()?);
    match cli.cmd {
        Cmd::Reach {
            left,
            right,
            both_arms,
            search,
        } => run_reach(
            [left, right],
            &reach::ScanOptions {
                both_arms,
                search_starts: search,
            },
        ),
        Cmd::Cameras { scene, size } => run_cameras(&scene, size),
        Cmd::Grip { seconds } => run_grip(seconds),
        Cmd::Hold { scene, seconds } => run_hold(&scene, seconds),
    }
}

fn run_reach(bases: [Option<BasePose>; 2], opts: &reach::ScanOptions) -> Result<()> {
    let t = std::time::Instant::now();
    let moved = bases.iter().any(Option::is_some);
    let path = if moved {
        reach::scene_with_bases(bases)?
    } else {
        scenes::scene_path("bimanual_panda.xml")
    };
    let r = reach::scan(&path, opts, None);
    if moved {
        let _ = std::fs::remove_file(&path);
        let _ = path.parent().map(std::fs::remove_dir);
    }
    let r = r?;
    println!();
    for (a, b) in r.bases.iter().enumerate() {
        println!(
            "{} base (link0) at ({:.4}, {:+.4}, {:.4}), yaw {:+.1}°",
            ARM_NAMES[a], b.pos[0], b.pos[1], b.pos[2], b.yaw_deg
        );
    }
    let mut table = Table::new(&[
        "group",
        "arm",
        "whose",
        "reached",
        "missed but solvable",
        "min joint margin (rad)",
        "tightest joint",
        "max pos err (mm)",
        "max rot err (°)",
        "solutions in contact",
    ]);
    for g in &r.groups {
        let contact = if g.in_contact == 0 {
            "0".to_string()
        } else {
            format!("{} ({})", g.in_contact, g.touched.join(", "))
        };
        table.row(vec![
            g.group.into(),
            ARM_NAMES[g.arm].into(),
            if g.own { "own" } else { "other's" }.into(),
            format!("{}/{}", g.reached, g.total),
            if opts.search_starts > 0 {
                g.search_solved.to_string()
            } else {
                "–".into()
            },
            if g.reached > 0 {
                format!("{:.2}", g.min_margin)
            } else {
                "–".into()
            },
            g.margin_joint
                .map_or("–".into(), |(j, v)| reach::joint_label(j, v)),
            format!("{:.2}", g.max_pos_err_mm),
            format!("{:.2}", g.max_rot_err_deg),
            contact,
        ]);
    }
    print!("{table}");
    for a in [reach::LEFT, reach::RIGHT] {
        let (n, of) = r.reached(a);
        println!("{}: {n}/{of} of its own targets reached", ARM_NAMES[a]);
    }
    for m in &r.unreached {
        let u = &m.target;
        let search = match &m.search {
            None => String::new(),
            Some(None) => format!("; no solution from {} random starts", opts.search_starts),
            Some(Some(q)) => format!(
                "; solvable: [{}]",
                q.iter()
                    .map(|v| format!("{v:+.2}"))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        println!(
            "unreached: {} {} {}: tip ({:.3}, {:+.3}, {:.3}), {}{search}",
            ARM_NAMES[u.arm],
            if u.own { "own" } else { "other's" },
            u.group,
            u.pos.x,
            u.pos.y,
            u.pos.z,
            u.what
        );
    }
    for c in &r.contacts {
        let t = &c.target;
        println!(
            "in contact: {} {} {}: tip ({:.3}, {:+.3}, {:.3}), {}: {} touch {}, {:.1} mm deep",
            ARM_NAMES[t.arm],
            if t.own { "own" } else { "other's" },
            t.group,
            t.pos.x,
            t.pos.y,
            t.pos.z,
            t.what,
            c.parts.join(", "),
            c.touched.join(", "),
            c.deepest_mm
        );
    }
    println!("({:.1} s)", t.elapsed().as_secs_f64());
    Ok(())
}

fn run_cameras(scenes: &[String], size: usize) -> Result<()> {
    for scene in scenes {
        let res = cameras::check(&scenes::scene_path(scene), size)?;
        println!();
        println!(
            "{scene} at home, {size}×{size}; box x [{}, {}], y [{}, {}], z [{}, {}]",
            cameras::BOX_MIN[0],
            cameras::BOX_MAX[0],
            cameras::BOX_MIN[1],
            cameras::BOX_MAX[1],
            cameras::BOX_MIN[2],
            cameras::BOX_MAX[2]
        );
        let mut t = Table::new(&[
            "camera",
            "fixed",
            "box corners inside",
            "min margin (px)",
            "tightest corner",
            "table area in view",
            "table area visible",
            "no surface (depth 0)",
            "ball px",
            "ball centre pixel shows ball",
        ]);
        for c in &res {
            let k = &c.tightest_corner;
            t.row(vec![
                c.name.clone(),
                if c.fixed { "yes" } else { "no (hand)" }.into(),
                if c.fixed {
                    format!("{}/8", c.corners_inside)
                } else {
                    "–".into()
                },
                if c.fixed {
                    format!("{:.1}", c.margin_px)
                } else {
                    "–".into()
                },
                if c.fixed {
                    format!("({:.2}, {:+.2}, {:.2})", k.x, k.y, k.z)
                } else {
                    "–".into()
                },
                format!("{:.1}%", c.area_in_view * 100.0),
                format!("{:.1}%", c.area_visible * 100.0),
                format!("{:.1}%", c.no_surface * 100.0),
                c.ball_px.map_or("–".into(), |n| n.to_string()),
                c.ball_centre_hit
                    .map_or("–".into(), |h| if h { "yes" } else { "no" }.into()),
            ]);
        }
        print!("{t}");
        for c in res.iter().filter(|c| c.fixed && !c.outside.is_empty()) {
            let v: Vec<String> = c
                .outside
                .iter()
                .map(|(k, m)| format!("({:.2}, {:+.2}, {:.2}) by {:.1} px", k.x, k.y, k.z, -m))
                .collect();
            println!("{}: corners outside the image: {}", c.name, v.join(", "));
        }
    }
    Ok(())
}

fn run_grip(seconds: f64) -> Result<()> {
    println!("{}: right gripper ctrl 0 for {seconds} s, normal forces (mj_contactForce) averaged over the last 0.2 s", grip::SCENE);
    let mut t = Table::new(&[
        "centred",
        "block",
        "width (mm)",
        "pads off centre, placed → end (mm)",
        "finger1 (N)",
        "finger2 (N)",
        "sum (N)",
        "servo force (N)",
        "arm's push f1 − f2 (N)",
        "spread (N)",
        "finger openings (mm)",
        "non-pad contacts",
        "other contacts",
    ]);
    for centring in [grip::Centring::Tip, grip::Centring::Pads] {
        for r in grip::measure(&scenes::scene_path(grip::SCENE), seconds, centring)? {
            t.row(vec![
                centring.name().into(),
                r.block.clone(),
                format!("{:.0}", r.width_mm),
                format!(
                    "{:+.2} → {:+.2}",
                    r.pads_off_centre_mm[0], r.pads_off_centre_mm[1]
                ),
                format!("{:.2}", r.finger_n[0]),
                format!("{:.2}", r.finger_n[1]),
                format!("{:.2}", r.finger_n[0] + r.finger_n[1]),
                format!("{:.2}", r.tendon_n),
                format!("{:+.2}", r.finger_n[0] - r.finger_n[1]),
                format!("{:.3}", r.spread_n),
                format!("{:.2} / {:.2}", r.opening_mm[0], r.opening_mm[1]),
                r.non_pad_contacts.to_string(),
                r.other_contacts.to_string(),
            ]);
        }
    }
    print!("{t}");
    Ok(())
}

fn run_hold(names: &[String], seconds: f64) -> Result<()> {
    let files = if names.is_empty() {
        hold::all_scenes()?
    } else {
        names.iter().map(|n| scenes::scene_path(n)).collect()
    };
    println!("arms at home (ctrl = home, grippers open) for {seconds} s; timing: median of 5 × 500 steps after the hold, one thread");
    let mut t = Table::new(&[
        "scene",
        "nq",
        "nv",
        "nu",
        "max joint dev (rad)",
        "max finger dev (m)",
        "deepest contact (mm)",
        "object drift, 2nd half (mm)",
        "µs per mj_step",
        "contacts at the end",
    ]);
    for f in &files {
        let r = hold::hold(f, seconds)?;
        let contacts = if r.contacts.is_empty() {
            "none".into()
        } else {
            r.contacts
                .iter()
                .map(|(k, n)| if *n > 1 { format!("{k} ×{n}") } else { k.clone() })
                .collect::<Vec<_>>()
                .join(", ")
        };
        t.row(vec![
            r.scene,
            r.nq.to_string(),
            r.nv.to_string(),
            r.nu.to_string(),
            format!("{:.1e}", r.max_joint_dev),
            format!("{:.1e}", r.max_finger_dev),
            format!("{:.2}", r.deepest_mm),
            format!("{:.1e}", r.object_drift_mm),
            format!("{:.0}", r.us_per_step),
            contacts,
        ]);
    }
    print!("{t}");
    Ok(())
}
