//! The scene's calibration as runnable tools: the numbers that `scenes/mjcf/README.md` gives for the reach of
//! PerAct2's demonstration waypoints from PerAct2's bases (`reach`), the static cameras (`cameras`), the grip
//! force (`grip`) and the physics at rest (`hold`) are measured here, on the MJCF files as they stand,
//! through
//! the same bridge and IK the harness uses.
//! `main.rs` prints each result as a table; the tests check that the scene still meets its claims.
pub mod cameras;
pub mod grip;
pub mod hold;
pub mod reach;

use anyhow::Result;
use robot::Robot;
use scenes::{ObjKind, Sim};
use std::fmt;

/// Puts both arms at home (joints, fingers open, ctrl) as the harness does at reset, then mj_forward.
pub fn home(sim: &mut Sim, robot: &Robot) -> Result<()> {
    let mut q = sim.qpos()?;
    let mut u = sim.ctrl()?;
    robot.set_home(&mut q, &mut u);
    sim.set_qpos(&q)?;
    sim.set_ctrl(&u)?;
    sim.forward()
}

/// A geom's name, or its body's name with the geom id when the geom is unnamed.
pub fn geom_label(sim: &Sim, geom: usize) -> String {
    let m = &sim.model;
    match m.name(ObjKind::Geom, geom) {
        "" => format!("{}#{geom}", m.name(ObjKind::Body, m.geom_bodyid[geom])),
        n => n.to_string(),
    }
}

/// A Markdown table with padded columns, so that a command's output can be pasted into the README.
pub struct Table {
    pub headers: Vec<String>,
    pub rows: Vec<Vec<String>>,
}

impl Table {
    pub fn new(headers: &[&str]) -> Table {
        Table {
            headers: headers.iter().map(|h| h.to_string()).collect(),
            rows: Vec::new(),
        }
    }
    pub fn row(&mut self, cells: Vec<String>) {
        self.rows.push(cells);
    }
}

impl fmt::Display for Table {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let cols = self.headers.len();
        let width = |c: usize| {
            self.rows
                .iter()
                .map(|r| r.get(c).map_or(0, |s| s.chars().count()))
                .chain([self.headers[c].chars().count(), 3])
                .max()
                .unwrap_or(3)
        };
        let widths: Vec<usize> = (0..cols).map(width).collect();
        let line = |f: &mut fmt::Formatter<'_>, cells: &[String]| -> fmt::Result {
            for (c, w) in widths.iter().enumerate() {
                write!(f, "| {:<w$} ", cells.get(c).map_or("", |s| s.as_str()))?;
            }
            writeln!(f, "|")
        };
        line(f, &self.headers)?;
        line(f, &widths.iter().map(|w| "-".repeat(*w)).collect::<Vec<_>>())?;
        for r in &self.rows {
            line(f, r)?;
        }
        Ok(())
    }
}
