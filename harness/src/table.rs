//! Engine of `harness table DIR...`: the PerAct2 success-rate table in the layout
//! of the MV-Actor paper's Table 1 (`tab:main_results`), as Markdown, LaTeX
//! (booktabs) and CSV.
//!
//! The table holds the baseline rows the paper cites (embedded at compile time
//! from `harness/data/mv_actor_tables.json`, so the binary never depends on the
//! reference material being present) followed by one row per policy measured by
//! this harness (read from `summary.json` files written by the runner).
//!
//! Design choices, and why:
//! * Every average is recomputed from the cells shown, never taken from the
//!   data file: the paper's 3DFA row prints Avg. 85.1 while its 13 cells average
//!   86.6, so trusting a printed average would silently propagate the error.
//!   A cited average that disagrees with its cells is kept visible (`86.6†` plus
//!   a note naming both numbers) instead of being corrected quietly.
//! * Values are handled as integer tenths of a percent, the precision the table
//!   prints. Averages, ranking and display then all use the same numbers, so a
//!   reader can check every average and every mark by hand from the table, and
//!   ties are exact rather than subject to float noise.
//! * An average over fewer than 13 tasks is printed as `25.6 (5/13)` and is not
//!   ranked: a mean over easier subsets is not comparable with a full mean.
//! * Best/second-best are computed per column over all rows (cited and
//!   measured) with reported entries; all rows sharing the best value are best,
//!   and second best is the next distinct value. On the cited rows this
//!   reproduces every mark the paper prints.
//! * The three formats are rendered from one cell model ([`Row`] with its marks)
//!   so they cannot drift apart. Markdown marks best as `**x**` and second as
//!   `<u>x</u>` (the paper underlines; `_x_` would render as italics, which is
//!   not what the paper means, while GitHub renders `<u>`). LaTeX uses
//!   `\textbf{x}` / `\underline{x}`. CSV carries no marks (it is for machines).

use std::collections::BTreeMap;
use std::fs;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use anyhow::{anyhow, bail, ensure, Context, Result};
use serde::Deserialize;
use serde_json::Value;

/// Task columns in the paper's order (first half PB..BF, second half HO..TO).
pub const TASK_ORDER: [&str; 13] = [
    "PB", "LB", "DB", "PP", "ID", "BF", "HO", "PL", "SR", "SW", "LT", "HE", "TO",
];

/// All value columns: index 0 is the average, index `i + 1` is `TASK_ORDER[i]`.
pub const COLUMNS: [&str; 14] = [
    "Avg.", "PB", "LB", "DB", "PP", "ID", "BF", "HO", "PL", "SR", "SW", "LT", "HE", "TO",
];

/// Category given to rows measured by this harness; they go at the bottom.
pub const MEASURED_CATEGORY: &str = "Measured (this harness)";

/// Marker on a cited average that disagrees with the mean of its cells.
pub const DAGGER: &str = "†";

/// The paper's two halves, as ranges of [`COLUMNS`].
const HALVES: [Range<usize>; 2] = [0..7, 7..14];

pub(crate) const DATA: &str = include_str!("../data/mv_actor_tables.json");

/// One measured success rate: one policy (row) on one task (column).
#[derive(Debug, Clone, PartialEq)]
pub struct MeasuredCell {
    /// Row name: the summary's `label`, else its `policy`.
    pub method: String,
    /// Task abbreviation, e.g. "LB" (full names are accepted by [`Table::build`]).
    pub task: String,
    /// 100 × success rate.
    pub success_pct: f64,
    pub episodes: u64,
    /// The summary.json this cell came from (for error messages and the CSV).
    pub source: PathBuf,
}

/// Best / second-best mark of one cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    Plain,
    Best,
    Second,
}

/// One table row: the intermediate model all three formats render from.
#[derive(Debug, Clone)]
pub struct Row {
    pub method: String,
    pub category: String,
    /// Where the numbers come from: the paper for cited rows, summary paths for measured rows.
    pub source: String,
    /// The average printed in the paper (cited rows only).
    pub avg_cited: Option<f64>,
    /// Episode counts per task in `TASK_ORDER` (measured rows only).
    pub episodes: [Option<u64>; 13],
    /// Per-task cells in tenths of a percent, in `TASK_ORDER`; `None` = unreported.
    tenths: [Option<i64>; 13],
    /// Marks per column of [`COLUMNS`].
    marks: [Mark; 14],
}

impl Row {
    fn new(method: &str, category: &str, source: String) -> Row {
        Row {
            method: method.to_string(),
            category: category.to_string(),
            source,
            avg_cited: None,
            episodes: [None; 13],
            tenths: [None; 13],
            marks: [Mark::Plain; 14],
        }
    }

    /// Number of tasks with a reported cell.
    pub fn reported(&self) -> usize {
        self.tenths.iter().flatten().count()
    }

    /// Mean of the reported cells in tenths, rounded half up with integer
    /// arithmetic so that e.g. 68.25 never becomes 68.2 through float error.
    fn avg_tenths(&self) -> Option<i64> {
        let n = self.reported() as i64;
        let sum: i64 = self.tenths.iter().flatten().sum();
        (n > 0).then(|| (2 * sum + n) / (2 * n))
    }

    fn value_tenths(&self, col: usize) -> Option<i64> {
        if col == 0 {
            self.avg_tenths()
        } else {
            self.tenths[col - 1]
        }
    }

    /// Value of a column of [`COLUMNS`] as shown (0 = recomputed average).
    pub fn value(&self, col: usize) -> Option<f64> {
        self.value_tenths(col).map(|t| t as f64 / 10.0)
    }

    /// Recomputed average over the reported cells, rounded to 0.1.
    pub fn avg(&self) -> Option<f64> {
        self.value(0)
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

/// The whole table: cited rows in the paper's order, then measured rows.
#[derive(Debug, Clone)]
pub struct Table {
    rows: Vec<Row>,
}

// ---------------------------------------------------------------------------
// Embedded cited data

#[derive(Deserialize)]
struct DataFile {
    table1_peract2: Table1,
}

#[derive(Deserialize)]
struct Table1 {
    source: String,
    task_order: Vec<String>,
    task_names: BTreeMap<String, String>,
    rows: Vec<CitedRow>,
}

#[derive(Deserialize)]
struct CitedRow {
    method: String,
    category: String,
    avg_cited: f64,
    per_task: BTreeMap<String, Option<f64>>,
}

struct Cited {
    /// Full task names in `TASK_ORDER`.
    names: Vec<String>,
    rows: Vec<Row>,
}

/// The embedded data, parsed and checked once. It is a compile-time constant,
/// so a failure here is a build defect (caught by the tests), hence the panic.
fn cited() -> &'static Cited {
    static CITED: OnceLock<Cited> = OnceLock::new();
    CITED.get_or_init(|| parse_cited(DATA).expect("embedded data/mv_actor_tables.json is invalid"))
}

fn parse_cited(text: &str) -> Result<Cited> {
    let t: Table1 = serde_json::from_str::<DataFile>(text)?.table1_peract2;
    ensure!(
        t.task_order == TASK_ORDER,
        "task_order differs from TASK_ORDER"
    );
    let names = TASK_ORDER
        .iter()
        .map(|a| {
            t.task_names
                .get(*a)
                .cloned()
                .ok_or_else(|| anyhow!("no task name for {a}"))
        })
        .collect::<Result<Vec<_>>>()?;
    let mut rows = Vec::new();
    for r in &t.rows {
        let mut row = Row::new(&r.method, &r.category, t.source.clone());
        row.avg_cited = Some(r.avg_cited);
        for (abbr, v) in &r.per_task {
            let i = task_index(abbr).ok_or_else(|| anyhow!("{}: unknown task {abbr}", r.method))?;
            if let Some(v) = v {
                row.tenths[i] =
                    Some(pct_tenths(*v).with_context(|| format!("{} {abbr}", r.method))?);
            }
        }
        rows.push(row);
    }
    Ok(Cited { names, rows })
}

// ---------------------------------------------------------------------------
// Tasks and numbers

/// "lift_ball" or "LB" (case-insensitive) -> "LB".
pub fn task_abbr(name: &str) -> Option<&'static str> {
    let name = name.trim();
    TASK_ORDER
        .iter()
        .copied()
        .find(|a| a.eq_ignore_ascii_case(name))
        .or_else(|| {
            let i = cited()
                .names
                .iter()
                .position(|n| n.eq_ignore_ascii_case(name))?;
            Some(TASK_ORDER[i])
        })
}

/// "LB" -> "lift_ball".
pub fn task_full_name(abbr: &str) -> Option<&'static str> {
    task_index(abbr).map(|i| cited().names[i].as_str())
}

fn task_index(abbr: &str) -> Option<usize> {
    TASK_ORDER.iter().position(|a| *a == abbr)
}

/// Column index in [`COLUMNS`] for "Avg."/"Avg" or a task name/abbreviation.
pub fn column_index(name: &str) -> Option<usize> {
    if name.trim_end_matches('.').eq_ignore_ascii_case("avg") {
        return Some(0);
    }
    task_abbr(name).and_then(task_index).map(|i| i + 1)
}

fn to_tenths(pct: f64) -> i64 {
    (pct * 10.0).round() as i64
}

fn pct_tenths(pct: f64) -> Result<i64> {
    ensure!(
        pct.is_finite() && (0.0..=100.0).contains(&pct),
        "success rate {pct}% is not in 0..=100"
    );
    Ok(to_tenths(pct))
}

fn fmt_tenths(t: i64) -> String {
    format!("{}.{}", t / 10, t % 10)
}

fn unknown_task(file: &Path, name: &str) -> anyhow::Error {
    let valid: Vec<String> = TASK_ORDER
        .iter()
        .zip(&cited().names)
        .map(|(a, n)| format!("{n} ({a})"))
        .collect();
    anyhow!(
        "{}: unknown task '{name}'; valid names: {}",
        file.display(),
        valid.join(", ")
    )
}

/// Checks measured cells (known task, valid percentage, each task at most once
/// per row) and returns each cell's task index. Shared by [`load_measured`],
/// which wants to fail early, and [`Table::build`], which may get cells from
/// elsewhere.
fn resolve(cells: &[MeasuredCell]) -> Result<Vec<usize>> {
    let mut seen: BTreeMap<(&str, usize), &Path> = BTreeMap::new();
    let mut out = Vec::with_capacity(cells.len());
    for c in cells {
        let t = task_abbr(&c.task)
            .and_then(task_index)
            .ok_or_else(|| unknown_task(&c.source, &c.task))?;
        pct_tenths(c.success_pct)
            .with_context(|| format!("{}: {} on {}", c.source.display(), c.method, c.task))?;
        if let Some(prev) = seen.insert((c.method.as_str(), t), &c.source) {
            bail!(
                "row '{}' has task {} ({}) twice: {} and {}",
                c.method,
                TASK_ORDER[t],
                cited().names[t],
                prev.display(),
                c.source.display()
            );
        }
        out.push(t);
    }
    Ok(out)
}

// ---------------------------------------------------------------------------
// Measured rows

/// Reads measured cells from result directories (each holding `summary.json`)
/// or from summary files given directly. A summary is either single-task
/// (`{"task", "policy", "label"?, "episodes", "success_rate", ...}`) or
/// multi-task (`{"tasks": [single-task summary, ...], ...}`); the row name is
/// `label`, else `policy`; in a multi-task summary an entry's own fields come
/// first, then the enclosing summary's (label before policy either way). Unknown keys are ignored so the runner can add fields.
pub fn load_measured(paths: &[PathBuf]) -> Result<Vec<MeasuredCell>> {
    let mut cells = Vec::new();
    for p in paths {
        let file = if p.is_dir() {
            p.join("summary.json")
        } else {
            p.clone()
        };
        let text =
            fs::read_to_string(&file).with_context(|| format!("reading {}", file.display()))?;
        let v: Value =
            serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
        match (v.get("tasks"), v.get("task")) {
            (Some(tasks), _) => {
                let list = tasks
                    .as_array()
                    .ok_or_else(|| anyhow!("{}: \"tasks\" is not an array", file.display()))?;
                for t in list {
                    cells.push(parse_task_summary(t, Some(&v), &file)?);
                }
            }
            (None, Some(_)) => cells.push(parse_task_summary(&v, None, &file)?),
            (None, None) => bail!(
                "{}: summary has neither \"task\" nor \"tasks\"",
                file.display()
            ),
        }
    }
    resolve(&cells)?;
    Ok(cells)
}

fn parse_task_summary(t: &Value, parent: Option<&Value>, file: &Path) -> Result<MeasuredCell> {
    let err = |msg: &str| anyhow!("{}: {msg}", file.display());
    let text = |v: &Value, k: &str| {
        v.get(k)
            .and_then(Value::as_str)
            .filter(|s| !s.is_empty())
            .map(str::to_string)
    };
    let name = text(t, "task").ok_or_else(|| err("a task summary has no \"task\" string"))?;
    let abbr = task_abbr(&name).ok_or_else(|| unknown_task(file, &name))?;
    // A label is a display-name override, so any label beats any policy name.
    let method = ["label", "policy"]
        .iter()
        .flat_map(|k| {
            [Some(t), parent]
                .into_iter()
                .flatten()
                .map(move |v| text(v, k))
        })
        .flatten()
        .next()
        .ok_or_else(|| err(&format!("{name}: no \"label\" or \"policy\"")))?;
    let episodes = t
        .get("episodes")
        .and_then(Value::as_u64)
        .filter(|&n| n > 0)
        .ok_or_else(|| err(&format!("{name}: \"episodes\" missing or zero")))?;
    let rate = match t.get("success_rate").and_then(Value::as_f64) {
        Some(r) => r,
        None => {
            let s = t.get("successes").and_then(Value::as_u64);
            s.ok_or_else(|| err(&format!("{name}: no \"success_rate\" or \"successes\"")))? as f64
                / episodes as f64
        }
    };
    Ok(MeasuredCell {
        method,
        task: abbr.to_string(),
        success_pct: 100.0 * rate,
        episodes,
        source: file.to_path_buf(),
    })
}

// ---------------------------------------------------------------------------
// Building and ranking

impl Table {
    /// Cited rows followed by one row per distinct measured `method` (in order
    /// of first appearance). Errors on unknown tasks, invalid rates, or a task
    /// given twice for one row.
    pub fn build(measured: &[MeasuredCell]) -> Result<Table> {
        let tasks = resolve(measured)?;
        let mut rows = cited().rows.clone();
        let first_measured = rows.len();
        for (c, &t) in measured.iter().zip(&tasks) {
            let i = match rows[first_measured..]
                .iter()
                .position(|r| r.method == c.method)
            {
                Some(i) => first_measured + i,
                None => {
                    rows.push(Row::new(&c.method, MEASURED_CATEGORY, String::new()));
                    rows.len() - 1
                }
            };
            let row = &mut rows[i];
            row.tenths[t] = Some(to_tenths(c.success_pct));
            row.episodes[t] = Some(c.episodes);
            let src = c.source.display().to_string();
            if !row.source.split("; ").any(|s| s == src) {
                if !row.source.is_empty() {
                    row.source.push_str("; ");
                }
                row.source.push_str(&src);
            }
        }
        rank(&mut rows);
        Ok(Table { rows })
    }

    /// The paper's cited rows alone.
    pub fn cited_only() -> Table {
        Table::build(&[]).expect("cited rows are valid")
    }

    pub fn rows(&self) -> &[Row] {
        &self.rows
    }

    /// First row with this method name.
    pub fn row(&self, method: &str) -> Option<&Row> {
        self.rows.iter().find(|r| r.method == method)
    }

    /// Notes printed under the Markdown/LaTeX tables (and available to the CLI
    /// for CSV): one per cited average disagreeing with its cells, and one
    /// listing the averages over fewer than 13 tasks.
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
        let partial: Vec<String> = self
            .rows
            .iter()
            .filter(|r| r.reported() < TASK_ORDER.len())
            .map(|r| format!("{} {}/{}", r.method, r.reported(), TASK_ORDER.len()))
            .collect();
        if !partial.is_empty() {
            notes.push(format!(
                "Avg. over fewer than 13 tasks (mean of the reported cells only; not ranked): {}.",
                partial.join(", ")
            ));
        }
        notes
    }
}

/// Marks best and second-best per column. The Avg. column only ranks rows
/// averaged over all 13 tasks.
fn rank(rows: &mut [Row]) {
    for col in 0..COLUMNS.len() {
        let eligible = |r: &Row| col > 0 || r.reported() == TASK_ORDER.len();
        let mut distinct: Vec<i64> = rows
            .iter()
            .filter(|r| eligible(r))
            .filter_map(|r| r.value_tenths(col))
            .collect();
        distinct.sort_unstable_by(|a, b| b.cmp(a));
        distinct.dedup();
        for r in rows.iter_mut() {
            let v = if eligible(r) {
                r.value_tenths(col)
            } else {
                None
            };
            r.marks[col] = match v {
                Some(v) if Some(&v) == distinct.first() => Mark::Best,
                Some(v) if Some(&v) == distinct.get(1) => Mark::Second,
                _ => Mark::Plain,
            };
        }
    }
}

// ---------------------------------------------------------------------------
// Rendering

/// Output formats with markup (shared with `depth_eval`'s tables).
#[derive(Clone, Copy, PartialEq)]
pub(crate) enum Format {
    Markdown,
    Latex,
}

impl Format {
    pub(crate) fn dash(self) -> &'static str {
        match self {
            Format::Markdown => "-",
            Format::Latex => "--",
        }
    }

    pub(crate) fn escape(self, s: &str) -> String {
        let mut out = String::with_capacity(s.len());
        for ch in s.chars() {
            match (self, ch) {
                (Format::Markdown, '\\' | '|' | '*' | '_' | '<' | '`') => {
                    out.push('\\');
                    out.push(ch);
                }
                (Format::Latex, '&' | '%' | '$' | '#' | '_' | '{' | '}') => {
                    out.push('\\');
                    out.push(ch);
                }
                (Format::Latex, '\\') => out.push_str("\\textbackslash{}"),
                (Format::Latex, '~') => out.push_str("\\textasciitilde{}"),
                (Format::Latex, '^') => out.push_str("\\textasciicircum{}"),
                (Format::Latex, '†') => out.push_str("$^\\dagger$"),
                _ => out.push(ch),
            }
        }
        out
    }

    fn marked(self, text: String, mark: Mark) -> String {
        match (self, mark) {
            (_, Mark::Plain) => text,
            (Format::Markdown, Mark::Best) => format!("**{text}**"),
            (Format::Markdown, Mark::Second) => format!("<u>{text}</u>"),
            (Format::Latex, Mark::Best) => format!("\\textbf{{{text}}}"),
            (Format::Latex, Mark::Second) => format!("\\underline{{{text}}}"),
        }
    }

    pub(crate) fn line(self, cells: &[String]) -> String {
        match self {
            Format::Markdown => format!("| {} |\n", cells.join(" | ")),
            Format::Latex => format!("{} \\\\\n", cells.join(" & ")),
        }
    }
}

impl Table {
    /// Two GitHub pipe tables (the paper's halves), then the notes.
    pub fn to_markdown(&self) -> String {
        self.render(Format::Markdown)
    }

    /// Two booktabs tabulars (needs `\usepackage{booktabs}`), `\midrule`
    /// between category groups, then the notes. The category is printed on the
    /// first row of its group, as the paper's `\multirow` does visually.
    pub fn to_latex(&self) -> String {
        self.render(Format::Latex)
    }

    /// Display text of one cell: value, mark, `(k/13)` for partial averages,
    /// dagger for a disagreeing cited average.
    fn cell_text(&self, row: &Row, col: usize, f: Format) -> String {
        let Some(t) = row.value_tenths(col) else {
            return f.dash().to_string();
        };
        let mut s = f.marked(fmt_tenths(t), row.marks[col]);
        if col == 0 {
            if row.reported() < TASK_ORDER.len() {
                s.push_str(&format!(" ({}/{})", row.reported(), TASK_ORDER.len()));
            }
            if row.avg_disagrees() {
                s.push_str(&f.escape(DAGGER));
            }
        }
        s
    }

    fn render(&self, f: Format) -> String {
        let mut out = String::new();
        if f == Format::Latex {
            out.push_str("% Generated by `harness table`; requires \\usepackage{booktabs}.\n");
        }
        for (h, cols) in HALVES.iter().enumerate() {
            if h > 0 {
                out.push_str(if f == Format::Latex {
                    "\n\\vspace{4pt}\n\n"
                } else {
                    "\n"
                });
            }
            let n = cols.len();
            let mut header = vec!["Method".to_string(), "Category".to_string()];
            header.extend(COLUMNS[cols.clone()].iter().map(|c| c.to_string()));
            match f {
                Format::Markdown => {
                    out.push_str(&f.line(&header));
                    out.push_str(&format!("|:---|:---|{}\n", "---:|".repeat(n)));
                }
                Format::Latex => {
                    out.push_str(&format!(
                        "\\begin{{tabular}}{{@{{}}ll{}@{{}}}}\n\\toprule\n",
                        "c".repeat(n)
                    ));
                    out.push_str(&f.line(&header));
                    out.push_str("\\midrule\n");
                }
            }
            let mut prev: Option<&str> = None;
            for row in &self.rows {
                let new_group = prev != Some(row.category.as_str());
                if new_group && prev.is_some() && f == Format::Latex {
                    out.push_str("\\midrule\n");
                }
                prev = Some(&row.category);
                let category = if new_group || f == Format::Markdown {
                    f.escape(&row.category)
                } else {
                    String::new()
                };
                let mut cells = vec![f.escape(&row.method), category];
                cells.extend(cols.clone().map(|c| self.cell_text(row, c, f)));
                out.push_str(&f.line(&cells));
            }
            if f == Format::Latex {
                out.push_str("\\bottomrule\n\\end{tabular}\n");
            }
        }
        for note in self.notes() {
            match f {
                Format::Markdown => out.push_str(&format!("\n{}\n", f.escape(&note))),
                Format::Latex => out.push_str(&format!(
                    "\n\\par\\smallskip\\noindent{{\\footnotesize {}}}\n",
                    f.escape(&note)
                )),
            }
        }
        out
    }

    /// One flat table, all columns, no marks, empty cells for unreported.
    /// `avg` is recomputed over `avg_over_tasks` cells; `avg_cited` is the
    /// paper's printed average (so a disagreement is visible by comparing the
    /// two); `episodes` lists measured episode counts as `LB:100;PB:50`.
    pub fn to_csv(&self) -> String {
        let mut header = vec!["method", "category", "avg", "avg_over_tasks"];
        header.extend(TASK_ORDER);
        header.extend(["source", "avg_cited", "episodes"]);
        let mut out = header.join(",") + "\n";
        for r in &self.rows {
            let mut f = vec![r.method.clone(), r.category.clone()];
            f.push(r.avg_tenths().map(fmt_tenths).unwrap_or_default());
            f.push(r.reported().to_string());
            f.extend(
                r.tenths
                    .iter()
                    .map(|t| t.map(fmt_tenths).unwrap_or_default()),
            );
            f.push(r.source.clone());
            f.push(
                r.avg_cited
                    .map(|a| fmt_tenths(to_tenths(a)))
                    .unwrap_or_default(),
            );
            let eps: Vec<String> = TASK_ORDER
                .iter()
                .zip(&r.episodes)
                .filter_map(|(a, e)| e.map(|e| format!("{a}:{e}")))
                .collect();
            f.push(eps.join(";"));
            let quoted: Vec<String> = f.iter().map(|s| csv_field(s)).collect();
            out.push_str(&quoted.join(","));
            out.push('\n');
        }
        out
    }
}

/// RFC 4180 quoting: only when needed, doubling embedded quotes.
pub(crate) fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
