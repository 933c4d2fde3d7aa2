//! `harness sweep`: success against depth corruption × repair. Every cell of the grid (one corruption spec,
//! one repair method) is a normal run directory per task, `DIR/<cell>/<task>/`, run and resumed by the
//! runner like any `harness run`; so a sweep killed midway and restarted runs each missing episode once and
//! keeps the rest. Afterwards the cells' summaries become `DIR/robustness.{md,csv,json}` (success rate with
//! its Wilson 95% interval and the mean depth error of what the policy saw, per task and cell) and the plot
//! `DIR/robustness.{png,svg}` (success against severity, one line per repair, one panel per task and one of
//! the mean over tasks).

use crate::corruption;
use crate::records::{wilson95, DirLock, RunConfig};
use crate::runner::{run, PolicyFactory, RunRequest};
// The report's types are a data module of their own, which the plot (`sweep_plot`) reads without this one.
pub use crate::sweep_report::{CellResult, MeanResult, SweepReport};
use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use tasks::TaskSpec;

/// The corruption axis of a sweep: its specs in order, each with its severity (the x of the plot).
#[derive(Clone, Debug, PartialEq)]
pub struct Ladder {
    /// What the severity measures, e.g. "hole rate"; the plot's x axis.
    pub axis: String,
    /// (severity, spec), in increasing severity.
    pub levels: Vec<(f64, String)>,
}

/// The `--severity` ladders: name, axis and default levels; the spec of a level is the depth crate's
/// (`depth::level_spec`, which the spec token `paper:N` expands through too), so a cell can be run alone by
/// its level's name (`run --depth-corruption paper:4`).
const LADDERS: &[(&str, &str, &[f64])] = &[
    (
        "holes",
        "hole rate (share of pixels dropped)",
        &[0.0, 0.1, 0.2, 0.3],
    ),
    ("blocks", "missing blocks (28–60 px)", &[0.0, 4.0, 8.0, 12.0]),
    (
        "paper",
        "× the paper preset (holes 0.01, 5 blocks)",
        &[0.0, 1.0, 2.0, 3.0],
    ),
];

/// A number without float noise (0.1 + 0.2 prints as 0.3).
fn fmt_num(x: f64) -> String {
    let s = format!("{:.6}", x);
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

impl Ladder {
    /// `--severity holes|blocks|paper`, or with levels of one's own: `holes:0,0.05,0.1` (hole rates),
    /// `blocks:0,2,6` (block counts), `paper:0,0.5,1,2` (multiples of the paper preset).
    pub fn severity(text: &str) -> Result<Ladder> {
        let (name, levels) = match text.split_once(':') {
            Some((n, l)) => (n.trim(), Some(l)),
            None => (text.trim(), None),
        };
        let Some(&(_, axis, default)) = LADDERS.iter().find(|(n, _, _)| *n == name) else {
            bail!(
                "unknown --severity `{name}` (valid: {}; levels of your own as e.g. holes:0,0.05,0.1)",
                LADDERS.iter().map(|l| l.0).collect::<Vec<_>>().join(", ")
            );
        };
        let levels: Vec<f64> = match levels {
            None => default.to_vec(),
            Some(l) => l
                .split(',')
                .map(|x| {
                    x.trim()
                        .parse::<f64>()
                        .map_err(|_| anyhow::anyhow!("--severity {text}: `{x}` is not a number"))
                })
                .collect::<Result<_>>()?,
        };
        for w in levels.windows(2) {
            if w[1] <= w[0] {
                bail!("--severity {text}: levels must increase");
            }
        }
        let levels = levels
            .into_iter()
            .map(|x| {
                depth::level_spec(name, x)
                    .map(|s| (x, s))
                    .map_err(|e| anyhow::anyhow!("--severity {text}: {e:#}"))
            })
            .collect::<Result<_>>()?;
        Ok(Ladder {
            axis: axis.into(),
            levels,
        })
    }

    /// Explicit specs (`split_specs`); a spec's severity is its index in the list.
    pub fn specs(specs: &[String]) -> Ladder {
        Ladder {
            axis: "corruption (spec index)".into(),
            levels: specs
                .iter()
                .enumerate()
                .map(|(i, s)| (i as f64, s.clone()))
                .collect(),
        }
    }
}

/// The specs of `--depth-corruption` values: each value is a list of specs separated by commas, and a spec
/// of several terms (which has commas of its own) is written in braces: `none,paper,{holes:0.1,blocks:4}`.
pub fn split_specs(values: &[String]) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for v in values {
        let (mut depth, mut cur) = (0usize, String::new());
        for c in v.chars() {
            match c {
                '{' if depth == 0 => depth = 1,
                '}' if depth == 1 => depth = 0,
                '{' | '}' => bail!("--depth-corruption `{v}`: unbalanced or nested braces"),
                ',' if depth == 0 => out.push(std::mem::take(&mut cur)),
                c => cur.push(c),
            }
        }
        if depth != 0 {
            bail!("--depth-corruption `{v}`: a `{{` is not closed");
        }
        out.push(cur);
    }
    let out: Vec<String> = out.into_iter().map(|s| s.trim().to_string()).collect();
    if let Some(i) = out.iter().position(|s| s.is_empty()) {
        bail!("--depth-corruption: spec {} of the list is empty", i + 1);
    }
    Ok(out)
}

/// A cell's directory name: the spec and the repair, with characters other than letters, digits, `.` and
/// `-` replaced by `_`, e.g. `holes_0.1__nearest`.
/// A repair from a weights file (`learned:PATH`) is named by its slug too (no `/` in a directory name).
pub fn cell_name(spec: &str, repair: &str) -> String {
    let slug = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '.' || c == '-' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    format!("{}__{}", slug(spec), slug(repair))
}

pub struct SweepRequest {
    pub tasks: Vec<&'static TaskSpec>,
    /// The configuration every cell starts from (policy, seed, cameras, rendering, grasp); task, corruption
    /// and repair are set per cell.
    pub base: RunConfig,
    pub make_policy: PolicyFactory,
    pub servers: usize,
    pub ladder: Ladder,
    pub repairs: Vec<String>,
    pub episodes: u64,
    pub workers: usize,
    pub out: PathBuf,
    pub progress: bool,
    /// The rows' label before the depth part (policy, grasp mode).
    pub label: String,
    pub extra: serde_json::Value,
    /// Workers as processes (`RunRequest::processes`).
    pub processes: Option<crate::worker_process::Spawner>,
}

/// Checks every spec and repair, then runs (or resumes) each cell and task, then writes the report.
pub fn run_sweep(req: SweepRequest) -> Result<SweepReport> {
    if req.ladder.levels.is_empty() || req.repairs.is_empty() {
        bail!("a sweep needs at least one --depth-corruption spec (or --severity) and one --depth-repair method");
    }
    let (w, h) = (req.base.render.width, req.base.render.height);
    let mut specs = Vec::new();
    for (sev, s) in &req.ladder.levels {
        let spec = corruption::parse_for_run(s, &req.base.cameras, w, h)?;
        specs.push((*sev, spec.text.clone()));
    }
    let repairs = req
        .repairs
        .iter()
        .map(|r| corruption::repair_for_run(r).map(|r| r.name().to_string()))
        .collect::<Result<Vec<_>>>()?;
    let mut names = std::collections::BTreeSet::new();
    for (_, s) in &specs {
        for r in &repairs {
            if !names.insert(cell_name(s, r)) {
                bail!("the sweep names cell {} twice (a spec or repair given twice, or two specs that differ only in punctuation)", cell_name(s, r));
            }
        }
    }
    std::fs::create_dir_all(&req.out).with_context(|| format!("cannot create {}", req.out.display()))?;
    // One sweep into a directory at a time (each cell's run directory has its own lock too).
    let _lock = DirLock::acquire(&req.out)?;
    let mut cells = Vec::new();
    for (sev, spec) in &specs {
        for repair in &repairs {
            let name = cell_name(spec, repair);
            for t in &req.tasks {
                let mut config = req.base.clone();
                config.task = t.name.to_string();
                config.depth_corruption = spec.clone();
                config.depth_repair = repair.clone();
                let label = match corruption::depth_label(spec, repair) {
                    Some(d) => format!("{}, {d}", req.label),
                    None => req.label.clone(),
                };
                let dir = req.out.join(&name).join(t.name);
                if req.progress {
                    eprintln!("sweep: cell {name} ({}), {}", req.ladder.axis_value(*sev), t.name);
                }
                let mut extra = req.extra.clone();
                if let Some(o) = extra.as_object_mut() {
                    o.insert("sweep_cell".into(), name.clone().into());
                    o.insert("severity".into(), (*sev).into());
                }
                let res = run(RunRequest {
                    spec: t,
                    config,
                    make_policy: req.make_policy.clone(),
                    episodes: req.episodes,
                    workers: req.workers,
                    out: dir.clone(),
                    lock: None,
                    servers: req.servers,
                    progress: req.progress,
                    label,
                    extra,
                    observe: None,
                    processes: req.processes.clone(),
                })
                .with_context(|| format!("sweep cell {name}, task {}", t.name))?;
                let s = &res.summary;
                let e = s.depth_error.unwrap_or_default();
                cells.push(CellResult {
                    task: t.name.to_string(),
                    task_abbr: t.abbr.to_string(),
                    cell: name.clone(),
                    depth_corruption: spec.clone(),
                    severity: *sev,
                    depth_repair: repair.clone(),
                    episodes: s.episodes,
                    successes: s.successes,
                    success_rate: s.success_rate,
                    wilson95: wilson95(s.successes, s.episodes),
                    mae_all_m: e.all.mae(),
                    mae_miss_m: e.miss.mae(),
                    mae_obs_m: e.obs.mae(),
                    missing_share: e.missing_share(),
                    views: e.views,
                    dir: dir.display().to_string(),
                });
            }
        }
    }
    let report = SweepReport {
        policy: req.base.policy.clone(),
        label: req.label.clone(),
        seed: req.base.seed,
        episodes: req.episodes,
        severity_axis: req.ladder.axis.clone(),
        depth_corruptions: specs.clone(),
        depth_repairs: repairs.clone(),
        mean_over_tasks: means(&cells, &specs, &repairs),
        cells,
    };
    write_report(&report, &req.out)?;
    Ok(report)
}

impl Ladder {
    fn axis_value(&self, sev: f64) -> String {
        format!("{} {}", self.axis, fmt_num(sev))
    }
}

fn means(cells: &[CellResult], specs: &[(f64, String)], repairs: &[String]) -> Vec<MeanResult> {
    let mut out = Vec::new();
    for (sev, spec) in specs {
        for r in repairs {
            let of: Vec<&CellResult> = cells
                .iter()
                .filter(|c| &c.depth_corruption == spec && &c.depth_repair == r)
                .collect();
            if of.is_empty() {
                continue;
            }
            let n = of.len() as f64;
            let maes: Vec<f64> = of.iter().filter_map(|c| c.mae_all_m).collect();
            out.push(MeanResult {
                depth_corruption: spec.clone(),
                severity: *sev,
                depth_repair: r.clone(),
                tasks: of.len(),
                mean_success_rate: of.iter().map(|c| c.success_rate).sum::<f64>() / n,
                mean_mae_all_m: (maes.len() == of.len()).then(|| maes.iter().sum::<f64>() / n),
            });
        }
    }
    out
}

fn mm(x: Option<f64>) -> String {
    x.map(|v| format!("{:.1}", 1000.0 * v))
        .unwrap_or_else(|| "-".into())
}

fn pct(x: Option<f64>) -> String {
    x.map(|v| format!("{:.1}", 100.0 * v))
        .unwrap_or_else(|| "-".into())
}

/// The Markdown report: per task a grid of success (rows: corruption, columns: repair), then every cell.
pub fn to_markdown(r: &SweepReport) -> String {
    let mut s = format!("# Robustness to depth corruption: {}\n\n{} episodes per task and cell, seed {}; severity axis: {}.\n\n", r.label, r.episodes, r.seed, r.severity_axis);
    let tasks: Vec<&str> = unique(r.cells.iter().map(|c| c.task.as_str()));
    let mut grid = |title: &str, rate: &dyn Fn(&str, &str) -> Option<String>| {
        s.push_str(&format!(
            "## {title}: success % (Wilson 95%)\n\n| severity | corruption | {} |\n|---:|:---|{}\n",
            r.depth_repairs.join(" | "),
            "---:|".repeat(r.depth_repairs.len())
        ));
        for (sev, spec) in &r.depth_corruptions {
            let row: Vec<String> = r
                .depth_repairs
                .iter()
                .map(|rep| rate(spec, rep).unwrap_or_else(|| "-".into()))
                .collect();
            s.push_str(&format!(
                "| {} | `{spec}` | {} |\n",
                fmt_num(*sev),
                row.join(" | ")
            ));
        }
        s.push('\n');
    };
    for t in &tasks {
        grid(t, &|spec, rep| {
            r.cells
                .iter()
                .find(|c| c.task == *t && c.depth_corruption == spec && c.depth_repair == rep)
                .map(|c| {
                    format!(
                        "{:.1} [{:.1}, {:.1}]",
                        100.0 * c.success_rate,
                        100.0 * c.wilson95[0],
                        100.0 * c.wilson95[1]
                    )
                })
        });
    }
    if tasks.len() > 1 {
        grid(&format!("mean over {} tasks", tasks.len()), &|spec, rep| {
            r.mean_over_tasks
                .iter()
                .find(|m| m.depth_corruption == spec && m.depth_repair == rep)
                .map(|m| format!("{:.1}", 100.0 * m.mean_success_rate))
        });
    }
    s.push_str("## Every cell\n\nMAE: mean absolute error of the depth the policy saw against the clean render, mm, over the pixels with a true surface (all), those the corruption removed (miss: what a repair fills) and those it kept (obs).\n\n");
    s.push_str("| task | corruption | severity | repair | successes | success % | Wilson 95% | MAE all (mm) | MAE miss (mm) | MAE obs (mm) | missing % | views |\n|:---|:---|---:|:---|---:|---:|:---|---:|---:|---:|---:|---:|\n");
    for c in &r.cells {
        s.push_str(&format!(
            "| {} | `{}` | {} | {} | {}/{} | {:.1} | [{:.1}, {:.1}] | {} | {} | {} | {} | {} |\n",
            c.task_abbr,
            c.depth_corruption,
            fmt_num(c.severity),
            c.depth_repair,
            c.successes,
            c.episodes,
            100.0 * c.success_rate,
            100.0 * c.wilson95[0],
            100.0 * c.wilson95[1],
            mm(c.mae_all_m),
            mm(c.mae_miss_m),
            mm(c.mae_obs_m),
            pct(c.missing_share),
            c.views
        ));
    }
    s
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn to_csv(r: &SweepReport) -> String {
    let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
    let mut s = String::from(
        "task,task_abbr,cell,depth_corruption,severity,depth_repair,episodes,successes,success_rate,wilson_lo,wilson_hi,mae_all_m,mae_miss_m,mae_obs_m,missing_share,views\n",
    );
    for c in &r.cells {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{:.6},{:.6},{:.6},{},{},{},{},{}\n",
            c.task,
            c.task_abbr,
            csv_field(&c.cell),
            csv_field(&c.depth_corruption),
            fmt_num(c.severity),
            c.depth_repair,
            c.episodes,
            c.successes,
            c.success_rate,
            c.wilson95[0],
            c.wilson95[1],
            opt(c.mae_all_m),
            opt(c.mae_miss_m),
            opt(c.mae_obs_m),
            opt(c.missing_share),
            c.views
        ));
    }
    s
}

fn unique<'a>(it: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let mut v: Vec<&str> = Vec::new();
    for x in it {
        if !v.contains(&x) {
            v.push(x);
        }
    }
    v
}

/// Writes robustness.{md,csv,json,svg,png} into `dir`.
pub fn write_report(r: &SweepReport, dir: &Path) -> Result<()> {
    std::fs::write(dir.join("robustness.md"), to_markdown(r))?;
    std::fs::write(dir.join("robustness.csv"), to_csv(r))?;
    std::fs::write(dir.join("robustness.json"), serde_json::to_string_pretty(r)?)?;
    crate::sweep_plot::write_plots(r, dir)?;
    Ok(())
}
