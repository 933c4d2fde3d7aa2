//! The table's columns and the cited rows, both driven by data: the paper's
//! tasks, their order and its two halves come from the embedded
//! `harness/table/data/mv_actor_tables.json`; every registered task the paper lacks
//! gets a column of its own, in a group after the paper's halves.

use std::collections::BTreeMap;
use std::sync::OnceLock;

use anyhow::{anyhow, bail, ensure, Context, Result};
use serde::Deserialize;

pub const DATA: &str = include_str!("../data/mv_actor_tables.json");

/// Name of the average column (as in the paper's header).
pub const AVG: &str = "Avg.";

#[derive(Deserialize)]
struct DataFile {
    table1_peract2: Table1,
}

#[derive(Deserialize)]
struct Table1 {
    source: String,
    task_order: Vec<String>,
    halves: Vec<Vec<String>>,
    task_names: BTreeMap<String, String>,
    rows: Vec<CitedRowData>,
}

#[derive(Deserialize)]
struct CitedRowData {
    method: String,
    category: String,
    avg_cited: f64,
    per_task: BTreeMap<String, Option<f64>>,
}

/// One cited row: its reported cells in tenths of a percent, by abbreviation.
pub(crate) struct CitedRow {
    pub method: String,
    pub category: String,
    pub avg_cited: f64,
    pub cells: BTreeMap<String, i64>,
}

/// The paper's Table 1 as parsed from the data file.
pub(crate) struct Paper {
    pub source: String,
    /// (abbreviation, full name) in the paper's column order.
    pub tasks: Vec<(String, String)>,
    /// The paper's halves: column names ([`AVG`] or an abbreviation).
    pub halves: Vec<Vec<String>>,
    pub rows: Vec<CitedRow>,
}

/// The embedded data, parsed and checked once. It is a compile-time constant,
/// so a failure here is a build defect (caught by the tests), hence the panic.
pub(crate) fn paper() -> &'static Paper {
    static PAPER: OnceLock<Paper> = OnceLock::new();
    PAPER.get_or_init(|| parse_paper(DATA).expect("embedded data/mv_actor_tables.json is invalid"))
}

fn parse_paper(text: &str) -> Result<Paper> {
    let t: Table1 = serde_json::from_str::<DataFile>(text)?.table1_peract2;
    ensure!(!t.task_order.is_empty(), "task_order is empty");
    let mut tasks = Vec::new();
    for a in &t.task_order {
        ensure!(!tasks.iter().any(|(b, _)| b == a), "task_order lists {a} twice");
        let name = t
            .task_names
            .get(a)
            .ok_or_else(|| anyhow!("no task name for {a}"))?;
        tasks.push((a.clone(), name.clone()));
    }
    ensure!(
        t.task_names.len() == tasks.len(),
        "task_names has tasks that task_order lacks"
    );
    let flat: Vec<&String> = t.halves.iter().flatten().filter(|c| *c != AVG).collect();
    ensure!(
        flat.iter().copied().eq(&t.task_order)
            && t.halves.iter().flatten().filter(|c| *c == AVG).count() == 1,
        "halves must hold {AVG} once and then task_order, in order"
    );
    let mut rows = Vec::new();
    for r in t.rows {
        let mut cells = BTreeMap::new();
        for (abbr, v) in &r.per_task {
            ensure!(
                tasks.iter().any(|(a, _)| a == abbr),
                "{}: unknown task {abbr}",
                r.method
            );
            if let Some(v) = v {
                let t = pct_tenths(*v).with_context(|| format!("{} {abbr}", r.method))?;
                cells.insert(abbr.clone(), t);
            }
        }
        rows.push(CitedRow {
            method: r.method,
            category: r.category,
            avg_cited: r.avg_cited,
            cells,
        });
    }
    Ok(Paper {
        source: t.source,
        tasks,
        halves: t.halves,
        rows,
    })
}

/// One task column.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TaskColumn {
    /// Abbreviation, e.g. "LB" (the column header).
    pub abbr: String,
    /// Full name, e.g. "lift_ball".
    pub name: String,
    /// In the paper's Table 1; false for a registered task the paper lacks
    /// (shown, but not part of Avg.).
    pub in_paper: bool,
}

/// The table's columns: index 0 is [`AVG`], index `i + 1` is `tasks()[i]`.
/// The paper's tasks come first, in its order; then the registered tasks it
/// lacks, in registration order.
#[derive(Debug, Clone)]
pub struct Layout {
    tasks: Vec<TaskColumn>,
    paper_tasks: usize,
    groups: Vec<Vec<usize>>,
}

impl Layout {
    /// The paper's columns alone.
    pub fn paper() -> Layout {
        Layout::new([]).expect("the paper's own columns are valid")
    }

    /// The paper's columns plus one per registered task the paper lacks: `registered` is the task registry's
    /// `(name, abbreviation)` pairs in order (`harness::task_columns()`), passed in so that this crate does
    /// not link the tasks.
    pub fn registry<'a>(registered: impl IntoIterator<Item = (&'a str, &'a str)>) -> Result<Layout> {
        Layout::new(registered).context("tasks::REGISTRY disagrees with the paper's Table 1")
    }

    /// The paper's columns, then a group holding one column per registered
    /// `(name, abbreviation)` the paper lacks. A task the paper has must carry
    /// the paper's name and abbreviation both.
    pub fn new<'a>(registered: impl IntoIterator<Item = (&'a str, &'a str)>) -> Result<Layout> {
        let p = paper();
        let mut tasks: Vec<TaskColumn> = p
            .tasks
            .iter()
            .map(|(abbr, name)| TaskColumn {
                abbr: abbr.clone(),
                name: name.clone(),
                in_paper: true,
            })
            .collect();
        let paper_tasks = tasks.len();
        for (name, abbr) in registered {
            ensure!(
                !name.trim().is_empty() && !abbr.trim().is_empty(),
                "a registered task has an empty name or abbreviation"
            );
            let same_abbr = tasks.iter().find(|t| t.abbr.eq_ignore_ascii_case(abbr));
            let same_name = tasks.iter().find(|t| t.name.eq_ignore_ascii_case(name));
            match (same_abbr, same_name) {
                (None, None) if is_avg(abbr) || is_avg(name) => {
                    bail!("task {name} ({abbr}): the name is taken by the {AVG} column")
                }
                (None, None) => tasks.push(TaskColumn {
                    abbr: abbr.to_string(),
                    name: name.to_string(),
                    in_paper: false,
                }),
                (Some(a), Some(b)) if a == b && a.in_paper => {}
                (Some(a), Some(b)) if a == b => bail!("task {name} ({abbr}) is registered twice"),
                (Some(t), _) | (_, Some(t)) => bail!(
                    "task {name} ({abbr}) clashes with {} ({}){}",
                    t.name,
                    t.abbr,
                    if t.in_paper { " of the paper" } else { "" }
                ),
            }
        }
        let column = |c: &String| {
            if c == AVG {
                0
            } else {
                1 + p
                    .tasks
                    .iter()
                    .position(|(a, _)| a == c)
                    .expect("checked in parse_paper")
            }
        };
        let mut groups: Vec<Vec<usize>> = p.halves.iter().map(|h| h.iter().map(column).collect()).collect();
        if tasks.len() > paper_tasks {
            groups.push((paper_tasks + 1..=tasks.len()).collect());
        }
        Ok(Layout {
            tasks,
            paper_tasks,
            groups,
        })
    }

    /// Task columns: the paper's, then the extra ones.
    pub fn tasks(&self) -> &[TaskColumn] {
        &self.tasks
    }

    /// Number of the paper's tasks (13): what a full average is over.
    pub fn paper_tasks(&self) -> usize {
        self.paper_tasks
    }

    /// The registered tasks the paper lacks.
    pub fn extra_tasks(&self) -> &[TaskColumn] {
        &self.tasks[self.paper_tasks..]
    }

    /// Header of every column: [`AVG`], then the task abbreviations.
    pub fn columns(&self) -> Vec<&str> {
        std::iter::once(AVG)
            .chain(self.tasks.iter().map(|t| t.abbr.as_str()))
            .collect()
    }

    /// Column groups, each printed as its own table: the paper's halves, then
    /// (when there are any) the columns the paper lacks.
    pub fn groups(&self) -> &[Vec<usize>] {
        &self.groups
    }

    /// Index into [`Layout::tasks`] of a task given by abbreviation or full
    /// name (case-insensitive): "LB", "lb", "lift_ball".
    pub fn task_index(&self, name: &str) -> Option<usize> {
        let name = name.trim();
        let by = |f: fn(&TaskColumn) -> &str| self.tasks.iter().position(|t| f(t).eq_ignore_ascii_case(name));
        by(|t| t.abbr.as_str()).or_else(|| by(|t| t.name.as_str()))
    }

    /// "lift_ball" or "LB" -> "LB".
    pub fn task_abbr(&self, name: &str) -> Option<&str> {
        self.task_index(name).map(|i| self.tasks[i].abbr.as_str())
    }

    /// "LB" -> "lift_ball".
    pub fn task_full_name(&self, name: &str) -> Option<&str> {
        self.task_index(name).map(|i| self.tasks[i].name.as_str())
    }

    /// Column index for "Avg."/"Avg" or a task name/abbreviation.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        if is_avg(name) {
            return Some(0);
        }
        self.task_index(name).map(|i| i + 1)
    }

    /// "push_box (PB), lift_ball (LB), ...", for error messages.
    pub(crate) fn valid_names(&self) -> String {
        let names: Vec<String> = self
            .tasks
            .iter()
            .map(|t| format!("{} ({})", t.name, t.abbr))
            .collect();
        names.join(", ")
    }
}

fn is_avg(name: &str) -> bool {
    name.trim().trim_end_matches('.').eq_ignore_ascii_case("avg")
}

pub(crate) fn to_tenths(pct: f64) -> i64 {
    (pct * 10.0).round() as i64
}

pub(crate) fn pct_tenths(pct: f64) -> Result<i64> {
    ensure!(
        pct.is_finite() && (0.0..=100.0).contains(&pct),
        "success rate {pct}% is not in 0..=100"
    );
    Ok(to_tenths(pct))
}

pub(crate) fn fmt_tenths(t: i64) -> String {
    format!("{}.{}", t / 10, t % 10)
}
