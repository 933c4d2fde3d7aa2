//! `cargo run --release -p calibrate -- <reach|cameras|grip|hold>`: redoes one of the scene's calibrations
//! and prints its table (Markdown, as scenes/mjcf/README.md quotes them).

use anyhow::Result;
use calibrate::reach::{self, BasePair, ARM_NAMES};
use calibrate::{cameras, grip, hold, Table};
use clap::{Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser)]
#[command(about = "Redoes the scene's calibration and prints the tables scenes/mjcf/README.md cites")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// IK reachability of the target groups a–e per arm (the executor's IK and acceptance).
    Reach {
        /// Alternative mirrored base poses instead of the scene's: `X,Y,YAW;…` puts the right base at (X, −|Y|)
        /// and the left at (X, +|Y|), both turned YAW degrees inward (toward y = 0).
        #[arg(long, allow_hyphen_values = true, conflicts_with = "scan")]
        bases: Option<String>,
        /// Scan the grid of mirrored base poses the scene's bases were chosen from (x −0.35…−0.05 by 0.05,
        /// |y| 0.12…0.38, inward yaw 0/15/30°) and print only the ranking.
        #[arg(long)]
        scan: bool,
    },
    /// The task box's corners through each static camera, and the share of empty pixels at home.
    Cameras {
        /// Scene file in the scenes directory.
        #[arg(long, default_value = "lift_ball.xml")]
        scene: String,
        /// Image width and height (the harness's default is 256).
        #[arg(long, default_value_t = 256)]
        size: usize,
    },
    /// Normal force per finger with the right gripper closed (ctrl 0) on fixed blocks 2–6 cm wide.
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
        Cmd::Reach { bases, scan } => run_reach(bases, scan),
        Cmd::Cameras { scene, size } => run_cameras(&scene, size),
        Cmd::Grip { seconds } => run_grip(seconds),
        Cmd::Hold { scene, seconds } => run_hold(&scene, seconds),
    }
}

fn run_reach(bases: Option<String>, scan: bool) -> Result<()> {
    let pairs: Option<Vec<BasePair>> = if scan {
        Some(
            reach::SCAN_X
                .iter()
                .flat_map(|&x| reach::SCAN_Y.iter().flat_map(move |&y| reach::SCAN_YAW_DEG.iter().map(move |&inward_yaw_deg| BasePair { x, y, inward_yaw_deg })))
                .collect(),
        )
    } else {
        bases.map(|list| list.split(';').filter(|s| !s.trim().is_empty()).map(str::parse).collect::<Result<_>>()).transpose()?
    };
    let runs: Vec<(String, PathBuf, bool)> = match &pairs {
        None => vec![("as in bimanual_panda.xml".into(), scenes::scene_path("bimanual_panda.xml"), false)],
        Some(pairs) => pairs
            .iter()
            .map(|b| -> Result<_> { Ok((format!("({:.2}, ±{:.2}), yaw {}° in", b.x, b.y, b.inward_yaw_deg), reach::scene_with_bases(b)?, true)) })
            .collect::<Result<_>>()?,
    };
    let mut summary: Vec<(reach::ReachReport, String)> = Vec::new();
    for (label, path, temporary) in &runs {
        let t = std::time::Instant::now();
        let r = reach::scan(path, None);
        if *temporary {
            let _ = std::fs::remove_file(path);
        }
        let r = r?;
        if !scan {
            print_reach(&r);
            println!("({:.1} s)", t.elapsed().as_secs_f64());
        }
        summary.push((r, label.clone()));
    }
    if let Some(dir) = runs.iter().find(|s| s.2).and_then(|s| s.1.parent()) {
        let _ = std::fs::remove_dir(dir);
    }
    if runs.len() > 1 {
        // Best first: most targets reached by both arms, then the larger worst margin.
        let total = |r: &reach::ReachReport| r.reached(0).0 + r.reached(1).0;
        let margin = |r: &reach::ReachReport| r.min_margin(0).min(r.min_margin(1));
        summary.sort_by(|a, b| total(&b.0).cmp(&total(&a.0)).then(margin(&b.0).total_cmp(&margin(&a.0))));
        let mut t = Table::new(&["bases", "L reached", "R reached", "L min margin (rad)", "R min margin (rad)", "unreached per group (L / R)"]);
        for (r, label) in &summary {
            let reached = |a: usize| {
                let (n, of) = r.reached(a);
                format!("{n}/{of}")
            };
            let misses = |a: usize| {
                let v: Vec<String> =
                    r.groups.iter().filter(|g| g.arm == a && g.reached < g.total).map(|g| format!("{}×{}", g.group.split(' ').next().unwrap_or(""), g.total - g.reached)).collect();
                if v.is_empty() {
                    "–".to_string()
                } else {
                    v.join(" ")
                }
            };
            t.row(vec![label.clone(), reached(0), reached(1), format!("{:.2}", r.min_margin(0)), format!("{:.2}", r.min_margin(1)), format!("{} / {}", misses(0), misses(1))]);
        }
        println!();
        print!("{t}");
    }
    Ok(())
}

fn print_reach(r: &reach::ReachReport) {
    println!();
    for (a, b) in r.bases.iter().enumerate() {
        println!("{} base at ({:.3}, {:+.3}, {:.3}), yaw {:+.1}°", ARM_NAMES[a], b.pos[0], b.pos[1], b.pos[2], b.yaw_deg);
    }
    let mut table = Table::new(&["group", "arm", "reached", "min joint margin (rad)", "tightest joint", "max pos err (mm)", "max rot err (°)"]);
    for g in &r.groups {
        table.row(vec![
            g.group.into(),
            ARM_NAMES[g.arm].into(),
            format!("{}/{}", g.reached, g.total),
            if g.reached > 0 { format!("{:.2}", g.min_margin) } else { "–".into() },
            g.margin_joint.map_or("–".into(), |(j, v)| reach::joint_label(j, v)),
            format!("{:.2}", g.max_pos_err_mm),
            format!("{:.2}", g.max_rot_err_deg),
        ]);
    }
    print!("{table}");
    if r.unreached.is_empty() {
        println!("every target reached");
    }
    for t in &r.unreached {
        println!("unreached: {} {}: tcp ({:.3}, {:+.3}, {:.3}), {}", ARM_NAMES[t.arm], t.group, t.pos.x, t.pos.y, t.pos.z, t.what);
    }
}

fn run_cameras(scene: &str, size: usize) -> Result<()> {
    let res = cameras::check(&scenes::scene_path(scene), size)?;
    println!(
        "{scene} at home, {size}×{size}; box x [{}, {}], y [{}, {}], z [{}, {}]",
        cameras::BOX_MIN[0],
        cameras::BOX_MAX[0],
        cameras::BOX_MIN[1],
        cameras::BOX_MAX[1],
        cameras::BOX_MIN[2],
        cameras::BOX_MAX[2]
    );
    let mut t = Table::new(&["camera", "fixed", "box corners inside", "min margin (px)", "no surface (depth 0)", "ball px", "ball centre pixel shows ball"]);
    for c in &res {
        t.row(vec![
            c.name.clone(),
            if c.fixed { "yes" } else { "no (hand)" }.into(),
            if c.fixed { format!("{}/8", c.corners_inside) } else { "–".into() },
            if c.fixed { format!("{:.1}", c.margin_px) } else { "–".into() },
            format!("{:.1}%", c.no_surface * 100.0),
            c.ball_px.map_or("–".into(), |n| n.to_string()),
            c.ball_centre_hit.map_or("–".into(), |h| if h { "yes" } else { "no" }.into()),
        ]);
    }
    print!("{t}");
    Ok(())
}

fn run_grip(seconds: f64) -> Result<()> {
    let res = grip::measure(&scenes::scene_path(grip::SCENE), seconds)?;
    println!("{}: right gripper ctrl 0 for {seconds} s, normal forces (mj_contactForce) averaged over the last 0.2 s", grip::SCENE);
    let mut t = Table::new(&["block", "width (mm)", "finger1 (N)", "finger2 (N)", "sum (N)", "spread (N)", "finger openings (mm)", "non-pad contacts", "other contacts"]);
    for r in &res {
        t.row(vec![
            r.block.clone(),
            format!("{:.0}", r.width_mm),
            format!("{:.2}", r.finger_n[0]),
            format!("{:.2}", r.finger_n[1]),
            format!("{:.2}", r.finger_n[0] + r.finger_n[1]),
            format!("{:.3}", r.spread_n),
            format!("{:.2} / {:.2}", r.opening_mm[0], r.opening_mm[1]),
            r.non_pad_contacts.to_string(),
            r.other_contacts.to_string(),
        ]);
    }
    print!("{t}");
    Ok(())
}

fn run_hold(names: &[String], seconds: f64) -> Result<()> {
    let files = if names.is_empty() { hold::all_scenes()? } else { names.iter().map(|n| scenes::scene_path(n)).collect() };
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
            r.contacts.iter().map(|(k, n)| if *n > 1 { format!("{k} ×{n}") } else { k.clone() }).collect::<Vec<_>>().join(", ")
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
