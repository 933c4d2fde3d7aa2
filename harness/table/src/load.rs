//! Measured cells, read back typed from the runner's `summary.json` files.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{anyhow, ensure, Context, Result};

use super::layout::Layout;
use records::{RunAllSummary, Summary};

/// One measured success rate: one policy (row) on one task (column).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredCell {
    /// Row name: the summary's `label`, else its `policy`.
    pub method: String,
    /// The policy that was run (`oracle` and `noop` make reference rows).
    pub policy: String,
    /// Task abbreviation, e.g. "LB" (full names are accepted by [`super::Table::build`]).
    pub task: String,
    /// 100 × success rate.
    pub success_pct: f64,
    pub episodes: u64,
    /// The summary.json this cell came from (for error messages and the CSV).
    pub source: PathBuf,
    /// The run's seed (the summary's `config.seed`); None when the summary does not record it. Cells of one
    /// row and task with different seeds are averaged (`crate::seeds`).
    pub seed: Option<u64>,
    /// The summary's `config` (the run's config.json and its episode and worker counts), which the seeds of
    /// one cell must agree on but for the seed.
    pub config: serde_json::Value,
}

/// Reads measured cells from result directories (each holding `summary.json`)
/// or from summary files given directly: a single-task [`Summary`] or the
/// combined [`RunAllSummary`] of `harness run --task all` (told apart by its
/// `tasks` key). The row name is the first non-empty of the task summary's
/// `label`, the combined summary's `label`, then the same two `policy`s.
/// Unknown keys are ignored, so the runner can add fields. Errors on unknown
/// tasks, inconsistent counts, and a task given twice for one row unless the
/// runs differ in the seed alone (then [`super::Table::build`] averages them).
pub fn load_measured(layout: &Layout, paths: &[PathBuf]) -> Result<Vec<MeasuredCell>> {
    let mut cells = Vec::new();
    for p in paths {
        let file = if p.is_dir() {
            p.join("summary.json")
        } else {
            p.clone()
        };
        let text = fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let parse = || -> Result<RunAllSummary> {
            // Only the presence of `tasks` is looked at untyped, to pick the type;
            // a single-task summary becomes a combined one of one task, with no
            // label or policy of its own.
            let v: serde_json::Value = serde_json::from_str(&text)?;
            Ok(if v.get("tasks").is_some() {
                serde_json::from_value(v)?
            } else {
                RunAllSummary {
                    policy: String::new(),
                    label: String::new(),
                    tasks: vec![serde_json::from_value(v)?],
                }
            })
        };
        let all = parse().with_context(|| format!("parsing {}", file.display()))?;
        for s in &all.tasks {
            cells.push(cell(layout, s, &all, &file)?);
        }
    }
    super::resolve(layout, &cells)?;
    Ok(cells)
}

fn cell(layout: &Layout, s: &Summary, parent: &RunAllSummary, file: &Path) -> Result<MeasuredCell> {
    let abbr = layout
        .task_abbr(&s.task)
        .ok_or_else(|| unknown_task(layout, file, &s.task))?;
    ensure!(
        s.task_abbr.is_empty() || s.task_abbr == abbr,
        "{}: task {} is {abbr}, not {}",
        file.display(),
        s.task,
        s.task_abbr
    );
    let first = |names: [&String; 2]| names.into_iter().find(|n| !n.is_empty()).cloned();
    let policy = first([&s.policy, &parent.policy]);
    // A label is a display-name override, so any label beats any policy name.
    let method = first([&s.label, &parent.label])
        .or_else(|| policy.clone())
        .ok_or_else(|| anyhow!("{}: {}: no label or policy", file.display(), s.task))?;
    let n = s.episodes;
    ensure!(n > 0, "{}: {}: no episodes", file.display(), s.task);
    ensure!(
        s.successes <= n && (s.success_rate - s.successes as f64 / n as f64).abs() < 1e-9,
        "{}: {}: {} successes of {n} episodes do not give success_rate {}",
        file.display(),
        s.task,
        s.successes,
        s.success_rate
    );
    Ok(MeasuredCell {
        method,
        policy: policy.unwrap_or_default(),
        task: abbr.to_string(),
        success_pct: 100.0 * s.successes as f64 / n as f64,
        episodes: n,
        source: file.to_path_buf(),
        seed: s.config.get("seed").and_then(serde_json::Value::as_u64),
        config: s.config.clone(),
    })
}

pub(crate) fn unknown_task(layout: &Layout, file: &Path, name: &str) -> anyhow::Error {
    anyhow!(
        "{}: unknown task '{name}'; valid names: {}",
        file.display(),
        layout.valid_names()
    )
}
