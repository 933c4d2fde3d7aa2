//! `harness table --staged`: staged scores in the layout of the MV-Actor paper's Table 2
//! (`tab:real_world_results`): one row per method, the average and one column per task, each cell
//! S = 100 × the mean over episodes of the episode's cumulative staged score r ∈ [0, 1] (two-stage tasks
//! 0.5 per stage, three-stage 0.33 / 0.66 / 1.0), then what each task's stages are. The paper's Table 2 is
//! of real-robot tasks this harness does not simulate, so its rows are cited in a table of their own.

use std::collections::BTreeMap;
use std::fs;
use std::path::PathBuf;

use anyhow::{anyhow, Context, Result};
use records::{RunAllSummary, Summary};
use serde::Deserialize;

use super::layout::{Layout, DATA};
use super::seeds::{check_same_run_but_seed, mean, sample_std, seed_averages, SeedValue};

/// One measured staged score: one row (label) on one task.
#[derive(Debug, Clone)]
pub struct StagedCell {
    pub method: String,
    pub task: String,
    pub score_pct: f64,
    pub episodes: u64,
    pub stage_names: Vec<String>,
    /// The run's seed and config (as in `MeasuredCell`): cells of one row and task that differ only in the
    /// seed are averaged, mean ± sample standard deviation (n − 1).
    pub seed: Option<u64>,
    pub config: serde_json::Value,
    pub source: PathBuf,
}

/// Reads the staged scores of run summaries (directories or summary.json files; single-task or `--task all`).
pub fn load_staged(layout: &Layout, paths: &[PathBuf]) -> Result<Vec<StagedCell>> {
    let mut cells = Vec::new();
    for p in paths {
        let file = if p.is_dir() {
            p.join("summary.json")
        } else {
            p.clone()
        };
        let text = fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
        let all: RunAllSummary = if v.get("tasks").is_some() {
            serde_json::from_value(v)?
        } else {
            RunAllSummary {
                policy: String::new(),
                label: String::new(),
                tasks: vec![serde_json::from_value::<Summary>(v)?],
            }
        };
        for s in &all.tasks {
            let abbr = layout
                .task_abbr(&s.task)
                .ok_or_else(|| anyhow!("{}: unknown task {}", file.display(), s.task))?
                .to_string();
            let method = [&s.label, &all.label, &s.policy, &all.policy]
                .into_iter()
                .find(|n| !n.is_empty())
                .cloned()
                .unwrap_or_default();
            let seed = s.config.get("seed").and_then(serde_json::Value::as_u64);
            let c = StagedCell {
                method,
                task: abbr,
                score_pct: 100.0 * s.mean_staged_score,
                episodes: s.episodes,
                stage_names: s.stage_names.clone(),
                seed,
                config: s.config.clone(),
                source: file.clone(),
            };
            for prev in cells
                .iter()
                .filter(|p: &&StagedCell| p.method == c.method && p.task == c.task)
            {
                check_same_run_but_seed(
                    &c.method,
                    &c.task,
                    (prev.seed, &prev.config, &prev.source),
                    (c.seed, &c.config, &c.source),
                )?;
            }
            cells.push(c);
        }
    }
    Ok(cells)
}

#[derive(Deserialize)]
struct Table2File {
    table2_real_robot: Table2,
}
#[derive(Deserialize)]
struct Table2 {
    caption: String,
    tasks: Vec<String>,
    rows: Vec<Table2Row>,
    staging: BTreeMap<String, Vec<(String, f64)>>,
}
#[derive(Deserialize)]
struct Table2Row {
    method: String,
    avg: f64,
    per_task: Vec<f64>,
}

/// The staged-score table of the measured rows (Markdown), the stages of each task, then the paper's own
/// Table 2 (cited, real-robot tasks).
pub fn staged_markdown(layout: &Layout, cells: &[StagedCell]) -> Result<String> {
    let mut out = String::new();
    let tasks: Vec<&str> = layout
        .tasks()
        .iter()
        .map(|t| t.abbr.as_str())
        .filter(|a| cells.iter().any(|c| c.task == *a))
        .collect();
    let mut methods: Vec<&str> = Vec::new();
    for c in cells {
        if !methods.contains(&c.method.as_str()) {
            methods.push(&c.method);
        }
    }
    out.push_str(
        "Staged scores (%), MV-Actor Table 2 layout: S = 100 × mean over episodes of the staged score (0.5 per stage of a two-stage task; 0.33, 0.66, 1.0 for three stages).\n\n",
    );
    out.push_str(&format!("| Method | Avg. | {} |\n", tasks.join(" | ")));
    out.push_str(&format!(
        "|---|---:|{}\n",
        tasks.iter().map(|_| "---:|").collect::<String>()
    ));
    let pm = |v: f64, sd: Option<f64>| sd.map_or(format!("{v:.1}"), |sd| format!("{v:.1} ± {sd:.1}"));
    let mut seeded = false;
    for m in &methods {
        // Per task, the runs of this row (several: seeds, averaged).
        let runs: Vec<Vec<SeedValue>> = tasks
            .iter()
            .map(|t| {
                cells
                    .iter()
                    .filter(|c| c.method == *m && c.task == *t)
                    .map(|c| SeedValue {
                        seed: c.seed,
                        pct: c.score_pct,
                        episodes: c.episodes,
                        source: c.source.clone(),
                    })
                    .collect()
            })
            .collect();
        seeded |= runs.iter().any(|r| r.len() > 1);
        let pcts = |r: &[SeedValue]| r.iter().map(|v| v.pct).collect::<Vec<_>>();
        let vals: Vec<Option<f64>> = runs
            .iter()
            .map(|r| (!r.is_empty()).then(|| mean(&pcts(r))))
            .collect();
        let have: Vec<f64> = vals.iter().flatten().copied().collect();
        let reported: Vec<&[SeedValue]> = runs
            .iter()
            .filter(|r| !r.is_empty())
            .map(|r| r.as_slice())
            .collect();
        let avg_sd =
            seed_averages(&reported).and_then(|a| sample_std(&a.iter().map(|(_, v)| *v).collect::<Vec<_>>()));
        let avg = if have.is_empty() {
            "-".to_string()
        } else {
            pm(mean(&have), avg_sd)
        };
        let avg = if have.len() < tasks.len() {
            format!("{avg} ({}/{})", have.len(), tasks.len())
        } else {
            avg
        };
        let shown: Vec<String> = runs
            .iter()
            .zip(&vals)
            .map(|(r, v)| v.map_or("-".into(), |v| pm(v, sample_std(&pcts(r)))))
            .collect();
        out.push_str(&format!(
            "| {} | {avg} | {} |\n",
            m.replace('|', "\\|"),
            shown.join(" | ")
        ));
    }
    if seeded {
        out.push_str("\na ± b: mean ± sample standard deviation (n − 1) of the per-seed staged scores of runs that differ only in the seed; Avg.'s ± is over seeds of the per-seed averages (only when every task has the same seeds).\n");
    }
    out.push_str("\nStages (score when reached):\n\n");
    for t in &tasks {
        let names = cells
            .iter()
            .find(|c| c.task == *t && !c.stage_names.is_empty())
            .map(|c| c.stage_names.clone())
            .unwrap_or_default();
        let n = names.len();
        let staged: Vec<String> = names
            .iter()
            .enumerate()
            .map(|(k, s)| format!("{s} ({:.2})", types::stage_score(k + 1, n)))
            .collect();
        out.push_str(&format!(
            "- {t}: {}\n",
            if staged.is_empty() {
                "(not recorded)".into()
            } else {
                staged.join(" → ")
            }
        ));
    }
    let paper: Table2 = serde_json::from_str::<Table2File>(DATA)?.table2_real_robot;
    out.push_str(&format!(
        "\nCited: {} (real-robot tasks, not simulated here)\n\n",
        paper.caption
    ));
    out.push_str(&format!("| Method | Avg. | {} |\n", paper.tasks.join(" | ")));
    out.push_str(&format!(
        "|---|---:|{}\n",
        paper.tasks.iter().map(|_| "---:|").collect::<String>()
    ));
    for r in &paper.rows {
        out.push_str(&format!(
            "| {} | {:.1} | {} |\n",
            r.method,
            r.avg,
            r.per_task
                .iter()
                .map(|v| format!("{v:.1}"))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
    }
    for t in &paper.tasks {
        if let Some(st) = paper.staging.get(t) {
            out.push_str(&format!(
                "- {t}: {}\n",
                st.iter()
                    .map(|(s, v)| format!("{s} ({v:.2})"))
                    .collect::<Vec<_>>()
                    .join(" → ")
            ));
        }
    }
    Ok(out)
}
