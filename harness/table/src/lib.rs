//! Engine of `harness table DIR...`: the PerAct2 success-rate table in the layout
//! of the MV-Actor paper's Table 1 (`tab:main_results`), as Markdown, LaTeX
//! (booktabs) and CSV.
//!
//! The table holds the baseline rows the paper cites (embedded at compile time
//! from `harness/table/data/mv_actor_tables.json`, so the binary never depends on the
//! reference material being present), then one row per learned policy measured
//! by this harness, then the reference rows of the built-in policies, all read
//! from `summary.json` files written by the runner ([`load_measured`]).
//!
//! Design choices, and why:
//! * Columns come from data ([`Layout`]): the paper's tasks, their order and its
//!   two halves from the data file; a task registered in `tasks::REGISTRY` that
//!   the paper lacks gets a column in a group of its own after the halves. Such
//!   a column is shown and ranked but is not part of Avg., which stays the
//!   paper's average over its 13 tasks, so that averages remain comparable.
//! * Every average is recomputed from the cells shown, never taken from the
//!   data file: the paper's 3DFA row prints Avg. 85.1 while its 13 cells average
//!   86.6, so trusting a printed average would silently propagate the error.
//!   A cited average that disagrees with its cells is kept visible (`86.6†` plus
//!   a note naming both numbers) instead of being corrected quietly.
//! * Values are handled as integer tenths of a percent, the precision the table
//!   prints. Averages, ranking and display then all use the same numbers, so a
//!   reader can check every average and every mark by hand from the table, and
//!   ties are exact rather than subject to float noise.
//! * An average over fewer than the paper's 13 tasks is printed as
//!   `25.6 (5/13)` and is not ranked: a mean over easier subsets is not
//!   comparable with a full mean.
//! * Best/second-best are computed per column over the ranked rows (cited and
//!   measured learned policies) with reported entries; all rows sharing the
//!   best value are best, and second best is the next distinct value. On the
//!   cited rows this reproduces every mark the paper prints.
//! * Reference rows (`contract::REFERENCE_POLICIES`: the built-in `oracle`,
//!   which reads true simulator state, `perception` and `noop`, which bound what
//!   a policy can score, and the committed `learned` baseline) are not methods,
//!   so they go last under a rule and category of their own and are never marked.
//! * Several run directories of one row and task that differ only in the seed
//!   make one cell: the mean of the per-seed success rates ± their sample
//!   standard deviation (n − 1, as papers report), e.g. `62.5 ± 17.7`. Avg. is
//!   the mean over tasks of those means; its ± is the sample standard deviation
//!   over seeds of the per-seed averages over tasks, given only when every task
//!   of the row has the same seeds. Runs that differ in anything else (their
//!   config but the seed and worker count), or the same seed twice, are refused
//!   ([`seeds`]). A cell of one directory shows no ±.
//! * The formats are rendered from one cell model ([`Row`] with its marks)
//!   so they cannot drift apart. Markdown marks best as `**x**` and second as
//!   `<u>x</u>` (the paper underlines; `_x_` would render as italics, which is
//!   not what the paper means, while GitHub renders `<u>`). LaTeX uses
//!   `\textbf{x}` / `\underline{x}`. CSV carries no marks (it is for machines).

mod layout;
mod load;
mod render;
pub mod seeds;
mod staged;

use std::collections::BTreeMap;

use anyhow::{bail, Context, Result};

pub use layout::DATA;
use layout::{fmt_tenths, paper, pct_tenths, to_tenths};
pub use layout::{Layout, TaskColumn, AVG};
pub use load::{load_measured, MeasuredCell};
pub use render::{csv_field, Format};
pub use seeds::{sample_std, SeedValue, SEED_FREE_FIELDS};
pub use staged::{load_staged, staged_markdown, StagedCell};

/// Category given to rows of learned policies measured by this harness.
pub const MEASURED_CATEGORY: &str = "Measured (this harness)";

/// Category of the reference rows (built-in policies), which go last.
pub const REFERENCE_CATEGORY: &str = "Reference (not ranked)";

/// Marker on a cited average that disagrees with the mean of its cells.
pub const DAGGER: &str = "†";

/// Policies whose rows are references, not methods (`contract::REFERENCE_POLICIES`): the built-in ones
/// (`oracle` reads true simulator state: an upper bound; `noop`: the floor) and the committed `learned`
/// baseline.
pub fn is_reference_policy(policy: &str) -> bool {
    contract::REFERENCE_POLICIES.contains(&policy)
}

/// Best / second-best mark of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    Plain,
    Best,
    Second,
}

/// Where a row comes from, which decides whether it is ranked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RowKind {
    /// Cited from the paper: ranked.
    Cited,
    /// A learned policy measured by this harness: ranked with the paper's methods.
    Measured,
    /// A built-in reference policy measured by this harness: shown, never ranked.
    Reference,
}

/// One table row: the intermediate model all three formats render from.
#[derive(Debug, Clone)]
pub struct Row {
    pub method: String,
    pub category: String,
    pub kind: RowKind,
    /// Where the numbers come from: the paper for cited rows, summary paths for measured rows.
    pub source: String,
    /// The average printed in the paper (cited rows only).
    pub avg_cited: Option<f64>,
    /// Episode counts per task of the layout, summed over the cell's seeds (measured rows only).
    pub episodes: Vec<Option<u64>>,
    /// The runs of each task of the layout, sorted by seed (measured rows only; one for a single directory).
    seeds: Vec<Vec<SeedValue>>,
    /// Per-task cells in tenths of a percent, per task of the layout; `None` = unreported.
    tenths: Vec<Option<i64>>,
    /// Marks per column (0 = Avg.).
    marks: Vec<Mark>,
    /// The paper's tasks come first in `tenths`; only they enter the average.
    paper_tasks: usize,
}

impl Row {
    fn new(layout: &Layout, method: &str, category: &str, kind: RowKind, source: String) -> Row {
        let n = layout.tasks().len();
        Row {
            method: method.to_string(),
            category: category.to_string(),
            kind,
            source,
            avg_cited: None,
            episodes: vec![None; n],
            seeds: vec![Vec::new(); n],
            tenths: vec![None; n],
            marks: vec![Mark::Plain; n + 1],
            paper_tasks: layout.paper_tasks(),
        }
    }

    /// Number of the paper's tasks with a reported cell (what Avg. is over).
    pub fn reported(&self) -> usize {
        self.tenths[..self.paper_tasks].iter().flatten().count()
    }

    /// True when every one of the paper's tasks is reported.
    pub fn is_full(&self) -> bool {
        self.reported() == self.paper_tasks
    }

    /// Mean of the reported paper-task cells in tenths, rounded half up with
    /// integer arithmetic so that e.g. 68.25 never becomes 68.2 through float error.
    fn avg_tenths(&self) -> Option<i64> {
        let n = self.reported() as i64;
        let sum: i64 = self.tenths[..self.paper_tasks].iter().flatten().sum();
        (n > 0).then(|| (2 * sum + n) / (2 * n))
    }

    fn value_tenths(&self, col: usize) -> Option<i64> {
        if col == 0 {
            self.avg_tenths()
        } else {
            self.tenths[col - 1]
        }
    }

    /// Value of a column as shown (0 = recomputed average).
    pub fn value(&self, col: usize) -> Option<f64> {
        self.value_tenths(col).map(|t| t as f64 / 10.0)
    }

    /// Recomputed average over the reported cells, rounded to 0.1.
    pub fn avg(&self) -> Option<f64> {
        self.value(0)
    }

    /// The runs averaged in a task column (col ≥ 1), sorted by seed: empty for cited cells.
    pub fn seeds(&self, col: usize) -> &[SeedValue] {
        col.checked_sub(1)
            .and_then(|t| self.seeds.get(t))
            .map_or(&[], |v| v.as_slice())
    }

    /// The ± of a column: for a task (col ≥ 1) the sample standard deviation (n − 1) of its per-seed rates,
    /// for Avg. (col 0) that of the per-seed averages ([`Row::seed_averages`]). None for a single run.
    pub fn std(&self, col: usize) -> Option<f64> {
        if col == 0 {
            self.seed_averages()
                .and_then(|a| sample_std(&a.iter().map(|(_, v)| *v).collect::<Vec<_>>()))
        } else {
            sample_std(&self.seeds(col).iter().map(|v| v.pct).collect::<Vec<_>>())
        }
    }

    /// Per seed, the mean of its rates over the reported paper tasks, when every one of them has the same
    /// two or more seeds (what Avg.'s ± is computed from); None otherwise.
    pub fn seed_averages(&self) -> Option<Vec<(u64, f64)>> {
        let cells: Vec<&[SeedValue]> = self.seeds[..self.paper_tasks]
            .iter()
            .filter(|v| !v.is_empty())
            .map(|v| v.as_slice())
            .collect();
        if cells.len() != self.reported() {
            return None;
        }
        seeds::seed_averages(&cells)
    }

    /// True when some task of the row averages several seeds.
    pub fn has_seeds(&self) -> bool {
        self.seeds.iter().any(|v| v.len() > 1)
    }

    pub fn mark(&self, col: usize) -> Mark {
        self.marks[col]
    }

    /// True when the paper's printed average differs from the mean of the cells
    /// by more than rounding (i.e. they differ at 0.1 precision).
    pub fn avg_disagrees(&self) -> bool {
        match (self.avg_cited, self.avg_tenths()) {
            (Some(cited), Some(avg)) => to_tenths(cited) != avg,
            _ => false,
        }
    }
}

/// The whole table: cited rows in the paper's order, measured learned
/// policies, then reference rows.
#[derive(Debug, Clone)]
pub struct Table {
    layout: Layout,
    rows: Vec<Row>,
}

/// Checks measured cells (known task, valid percentage, several cells of one
/// row and task only from runs that differ in the seed alone) and returns each
/// cell's task index. Shared by [`load_measured`], which wants to fail early,
/// and [`Table::build`], which may get cells from elsewhere.
fn resolve(layout: &Layout, cells: &[MeasuredCell]) -> Result<Vec<usize>> {
    let mut seen: BTreeMap<(&str, usize), Vec<&MeasuredCell>> = BTreeMap::new();
    let mut out = Vec::with_capacity(cells.len());
    for c in cells {
        let t = layout
            .task_index(&c.task)
            .ok_or_else(|| load::unknown_task(layout, &c.source, &c.task))?;
        pct_tenths(c.success_pct)
            .with_context(|| format!("{}: {} on {}", c.source.display(), c.method, c.task))?;
        let earlier = seen.entry((c.method.as_str(), t)).or_default();
        let task = &layout.tasks()[t];
        for prev in earlier.iter() {
            seeds::check_same_run_but_seed(
                &c.method,
                &format!("{} ({})", task.abbr, task.name),
                (prev.seed, &prev.config, prev.source.as_path()),
                (c.seed, &c.config, c.source.as_path()),
            )?;
        }
        earlier.push(c);
        out.push(t);
    }
    Ok(out)
}

impl Table {
    /// Cited rows, then one row per distinct measured `method` (in order of
    /// first appearance): learned policies, then reference rows (ordered as
    /// `contract::REFERENCE_POLICIES`: oracle, noop, perception, learned). Several cells of one row and
    /// task are seeds of one run, averaged. Errors on unknown tasks, invalid
    /// rates, a task given twice for one row by runs that differ in more than
    /// the seed (or by the same seed), or a row mixing a reference policy with a
    /// learned one.
    pub fn build(layout: &Layout, measured: &[MeasuredCell]) -> Result<Table> {
        let tasks = resolve(layout, measured)?;
        let p = paper();
        let mut rows: Vec<Row> = p
            .rows
            .iter()
            .map(|c| {
                let mut row = Row::new(layout, &c.method, &c.category, RowKind::Cited, p.source.clone());
                row.avg_cited = Some(c.avg_cited);
                for (abbr, &t) in &c.cells {
                    let i = layout
                        .task_index(abbr)
                        .expect("the layout holds the paper's tasks");
                    row.tenths[i] = Some(t);
                }
                row
            })
            .collect();
        // Measured rows with the first cell that made each (for error messages and ordering).
        let mut measured_rows: Vec<(Row, &MeasuredCell)> = Vec::new();
        for (c, &t) in measured.iter().zip(&tasks) {
            let kind = if is_reference_policy(&c.policy) {
                RowKind::Reference
            } else {
                RowKind::Measured
            };
            let i = match measured_rows.iter().position(|(r, _)| r.method == c.method) {
                Some(i) => i,
                None => {
                    let category = match kind {
                        RowKind::Reference => REFERENCE_CATEGORY,
                        _ => MEASURED_CATEGORY,
                    };
                    measured_rows.push((Row::new(layout, &c.method, category, kind, String::new()), c));
                    measured_rows.len() - 1
                }
            };
            let (row, first) = &mut measured_rows[i];
            if row.kind != kind {
                bail!(
                    "row '{}' mixes a reference policy with a learned one ({} in {}, {} in {}); give them different labels",
                    c.method,
                    first.policy,
                    first.source.display(),
                    c.policy,
                    c.source.display()
                );
            }
            let at = row.seeds[t].partition_point(|v| v.seed < c.seed);
            row.seeds[t].insert(
                at,
                SeedValue {
                    seed: c.seed,
                    pct: c.success_pct,
                    episodes: c.episodes,
                    source: c.source.clone(),
                },
            );
            let pcts: Vec<f64> = row.seeds[t].iter().map(|v| v.pct).collect();
            row.tenths[t] = Some(to_tenths(seeds::mean(&pcts)));
            row.episodes[t] = Some(row.seeds[t].iter().map(|v| v.episodes).sum());
            let src = c.source.display().to_string();
            if !row.source.split("; ").any(|s| s == src) {
                if !row.source.is_empty() {
                    row.source.push_str("; ");
                }
                row.source.push_str(&src);
            }
        }
        // Stable: learned rows keep their order, then reference rows by reference policy.
        let reference = |p: &str| contract::REFERENCE_POLICIES.iter().position(|b| *b == p);
        measured_rows.sort_by_key(|(r, c)| (r.kind == RowKind::Reference, reference(&c.policy)));
        rows.extend(measured_rows.into_iter().map(|(r, _)| r));
        rank(&mut rows);
        Ok(Table {
            layout: layout.clone(),
            rows,
        })
    }

    /// The paper's cited rows alone, in the paper's columns.
    pub fn cited_only() -> Table {
        Table::build(&Layout::paper(), &[]).expect("cited rows are valid")
    }

    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// First row with this method name.
    pub fn row(&self, method: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.method == method)
    }

    /// Notes printed under the Markdown/LaTeX tables (and available to the CLI
    /// for CSV): one per cited average disagreeing with its cells, one listing
    /// the averages over fewer than the paper's tasks, one naming the columns
    /// the paper lacks, and one explaining the reference rows.
    pub fn notes(&self) -> Vec<String> {
        let mut notes: Vec<String> = self
            .rows
            .iter()
            .filter(|r| r.avg_disagrees())
            .map(|r| {
                format!(
                    "{DAGGER} {}: the paper prints Avg. {}; its {} cells average {}.",
                    r.method,
                    fmt_tenths(to_tenths(r.avg_cited.unwrap_or_default())),
                    r.reported(),
                    fmt_tenths(r.avg_tenths().unwrap_or_default())
                )
            })
            .collect();
        let n = self.layout.paper_tasks();
        let partial: Vec<String> = self
            .rows
            .iter()
            .filter(|r| r.reported() > 0 && !r.is_full())
            .map(|r| format!("{} {}/{n}", r.method, r.reported()))
            .collect();
        if !partial.is_empty() {
            notes.push(format!(
                "Avg. over fewer than {n} tasks (mean of the reported cells only; not ranked): {}.",
                partial.join(", ")
            ));
        }
        let extra: Vec<String> = self
            .layout
            .extra_tasks()
            .iter()
            .map(|t| format!("{} ({})", t.abbr, t.name))
            .collect();
        if !extra.is_empty() {
            notes.push(format!(
                "Tasks registered here that the paper's Table 1 lacks (not part of Avg.): {}.",
                extra.join(", ")
            ));
        }
        let seeded: Vec<&Row> = self.rows.iter().filter(|r| r.has_seeds()).collect();
        if !seeded.is_empty() {
            notes.push(
                "a ± b: mean ± sample standard deviation (n − 1) of the per-seed success rates of runs that differ only in the seed; Avg. is the mean over tasks of the per-task means, its ± the sample standard deviation over seeds of the per-seed averages over tasks (given only when every task of the row has the same seeds)."
                    .to_string(),
            );
            let described: Vec<String> = seeded
                .iter()
                .map(|r| format!("{} ({})", r.method, self.seed_list(r)))
                .collect();
            notes.push(format!("Seeds: {}.", described.join("; ")));
        }
        if self.rows.iter().any(|r| r.kind == RowKind::Reference) {
            notes.push(format!(
                "{REFERENCE_CATEGORY}: the built-in policies (oracle: the task expert, reading true simulator state; perception: the same expert on poses fitted to the cameras' segmented depth with the objects' models; noop: holds still) bound what a policy can score, and learned (the keypose network committed with this harness, trained here on its own exported demos) is the baseline of the collect-train-evaluate loop; they are not methods and get no marks."
            ));
        }
        notes
    }
}

impl Table {
    /// The seeds of a row's cells: `seeds 11, 12, 13` when every task has the same ones, else per task
    /// (`LB: 11, 12 / PB: 11`); an unknown seed is `?`.
    fn seed_list(&self, r: &Row) -> String {
        let show = |v: &[SeedValue]| {
            v.iter()
                .map(|s| s.seed.map_or("?".to_string(), |x| x.to_string()))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let cells: Vec<(usize, &Vec<SeedValue>)> = r
            .seeds
            .iter()
            .enumerate()
            .filter(|(_, v)| !v.is_empty())
            .collect();
        let first = cells.first().map(|(_, v)| show(v)).unwrap_or_default();
        if cells.iter().all(|(_, v)| show(v) == first) {
            format!("seeds {first}")
        } else {
            cells
                .iter()
                .map(|(t, v)| format!("{}: {}", self.layout.tasks()[*t].abbr, show(v)))
                .collect::<Vec<_>>()
                .join(" / ")
        }
    }
}

/// Marks best and second-best per column among the ranked rows (not reference
/// rows). The Avg. column only ranks rows averaged over all the paper's tasks.
fn rank(rows: &mut [Row]) {
    let Some(ncols) = rows.first().map(|r| r.marks.len()) else {
        return;
    };
    for col in 0..ncols {
        let eligible = |r: &Row| r.kind != RowKind::Reference && (col > 0 || r.is_full());
        let mut distinct: Vec<i64> = rows
            .iter()
            .filter(|r| eligible(r))
            .filter_map(|r| r.value_tenths(col))
            .collect();
        distinct.sort_unstable_by(|a, b| b.cmp(a));
        distinct.dedup();
        for r in rows.iter_mut() {
            let v = if eligible(r) { r.value_tenths(col) } else { None };
            r.marks[col] = match v {
                Some(v) if Some(&v) == distinct.first() => Mark::Best,
                Some(v) if Some(&v) == distinct.get(1) => Mark::Second,
                _ => Mark::Plain,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn cell(method: &str, policy: &str, task: &str, pct: f64) -> MeasuredCell {
        MeasuredCell {
            method: method.into(),
            policy: policy.into(),
            task: task.into(),
            success_pct: pct,
            episodes: 100,
            source: PathBuf::from(format!("{method}/{task}/summary.json")),
            seed: Some(1),
            config: serde_json::json!({}),
        }
    }

    #[test]
    fn the_committed_learned_baseline_is_a_reference_row_and_a_model_of_ones_own_is_ranked() {
        // Both beat every cited PB cell (96.7 at best): only the ranked one takes the mark.
        let t = Table::build(
            &Layout::paper(),
            &[
                cell("learned (ours, 100 demos)", "learned", "PB", 99.0),
                cell("my model", "learned:/m.safetensors", "PB", 98.0),
                cell("oracle", "oracle", "PB", 100.0),
            ],
        )
        .unwrap();
        let row = |m: &str| t.rows().iter().find(|r| r.method == m).unwrap();
        let ours = row("learned (ours, 100 demos)");
        assert_eq!(
            (ours.kind, ours.category.as_str()),
            (RowKind::Reference, REFERENCE_CATEGORY)
        );
        assert!(ours.marks.iter().all(|m| *m == Mark::Plain));
        let mine = row("my model");
        assert_eq!(mine.kind, RowKind::Measured);
        assert_eq!(
            mine.marks[1 + Layout::paper().task_index("PB").unwrap()],
            Mark::Best
        );
        // Reference rows go last, oracle before the learned baseline.
        let order: Vec<&str> = t.rows().iter().rev().take(2).map(|r| r.method.as_str()).collect();
        assert_eq!(order, ["learned (ours, 100 demos)", "oracle"]);
    }
}
