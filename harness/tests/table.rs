//! Tests of `harness table`: the cited rows of the paper's Table 1 must come
//! out exactly, the 3DFA average must be flagged (and nothing else), marks must
//! match the paper, measured rows must load, merge and rank correctly,
//! reference rows must never be ranked, and columns must follow the data and
//! the registry.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use harness::records::{RunAllSummary, Summary};
use harness::table::{
    load_measured, Layout, Mark, MeasuredCell, RowKind, Table, MEASURED_CATEGORY, REFERENCE_CATEGORY,
};
use serde_json::{json, Value};

mod common;

/// The project's copy of the data (the same file the library embeds).
fn data() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("table/data/mv_actor_tables.json");
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

fn cited_rows() -> Vec<Value> {
    data()["table1_peract2"]["rows"].as_array().unwrap().clone()
}

/// One row of the paper's Table 1 as its LaTeX source prints it.
struct PaperRow {
    method: String,
    category: String,
    /// The printed average (first half only).
    avg: f64,
    /// Per task abbreviation: the printed value, None where the paper prints `\pending` (not reported).
    cells: BTreeMap<String, Option<f64>>,
}

/// The paper's Table 1 read from its LaTeX rows (`tests/table/paper_table1.tex`), not from the JSON the
/// library embeds: a transcription error in either shows as a difference. Method names as the data names
/// them (`π0-keypose` is `pi0-keypose`, the paper's "Ours" is MV-Actor); a `\multirow` category holds for
/// the rows below it.
fn paper_rows() -> Vec<PaperRow> {
    let text = fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/table/paper_table1.tex"))
        .unwrap();
    let strip = |c: &str| -> String {
        let mut c = c.trim().trim_end_matches("\\\\").trim().to_string();
        for m in ["\\best{", "\\second{", "\\textbf{", "\\mbox{"] {
            while let Some(i) = c.find(m) {
                let j = i + c[i..].find('}').unwrap();
                c = format!("{}{}{}", &c[..i], &c[i + m.len()..j], &c[j + 1..]);
            }
        }
        c.trim().to_string()
    };
    let (mut rows, mut header, mut category): (Vec<PaperRow>, Vec<String>, String) =
        (Vec::new(), Vec::new(), String::new());
    let mut half = 0;
    for line in text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with('%') && !l.starts_with("\\midrule"))
    {
        let cells: Vec<String> = if let Some(args) = line.strip_prefix("\\oursbar{") {
            // \oursbar{name}{category}{v1}...: the braces' contents, in order.
            let mut out = vec![String::new()];
            let mut depth = 1;
            for ch in args.chars() {
                match ch {
                    '{' if depth == 0 => {
                        depth = 1;
                        out.push(String::new());
                    }
                    '{' => {
                        depth += 1;
                        out.last_mut().unwrap().push(ch);
                    }
                    '}' if depth == 1 => depth = 0,
                    '}' => {
                        depth -= 1;
                        out.last_mut().unwrap().push(ch);
                    }
                    _ if depth > 0 => out.last_mut().unwrap().push(ch),
                    _ => {}
                }
            }
            out.iter().map(|c| strip(c)).collect()
        } else {
            line.split('&').map(strip).collect()
        };
        if cells[0] == "Method" {
            header = cells[2..].to_vec();
            half += 1;
            continue;
        }
        let method = match cells[0].split('~').next().unwrap().trim() {
            "$\\pi_0$-keypose" => "pi0-keypose".to_string(),
            "Ours" => "MV-Actor".to_string(),
            m => m.to_string(),
        };
        if let Some(c) = cells[1].strip_prefix("\\multirow{") {
            category = c.split("}{*}{").nth(1).unwrap().trim_end_matches('}').to_string();
        } else if !cells[1].is_empty() {
            category = cells[1].clone();
        }
        let values: Vec<Option<f64>> = cells[2..]
            .iter()
            .map(|c| (c != "\\pending").then(|| c.parse().unwrap_or_else(|_| panic!("{method}: `{c}`"))))
            .collect();
        assert_eq!(values.len(), header.len(), "{method}: {cells:?}");
        if half == 1 {
            let mut cells = BTreeMap::new();
            for (h, v) in header.iter().zip(&values).skip(1) {
                cells.insert(h.clone(), *v);
            }
            rows.push(PaperRow {
                method,
                category: category.clone(),
                avg: values[0].unwrap(),
                cells,
            });
        } else {
            let row = rows.iter_mut().find(|r| r.method == method).unwrap();
            for (h, v) in header.iter().zip(&values) {
                row.cells.insert(h.clone(), *v);
            }
        }
    }
    assert_eq!(rows.len(), 11, "the paper's eleven rows");
    assert!(rows.iter().all(|r| r.cells.len() == 13));
    rows
}

/// The paper's column order, read from the data file (not from the library).
fn paper_order() -> Vec<String> {
    let d = data();
    d["table1_peract2"]["task_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

/// The registry's tasks, with extra `(name, abbr)` registered after them.
fn registry_with(extra: &[(&'static str, &'static str)]) -> Layout {
    Layout::new(
        tasks::REGISTRY
            .iter()
            .map(|t| (t.name, t.abbr))
            .chain(extra.iter().copied()),
    )
    .unwrap()
}

/// Minimal RFC 4180 reader (quoted fields, doubled quotes), enough to read back our CSV.
fn parse_csv(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for line in text.lines() {
        let (mut row, mut field, mut quoted, mut chars) =
            (Vec::new(), String::new(), false, line.chars().peekable());
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    field.push('"');
                    chars.next();
                }
                ('"', _) => quoted = !quoted,
                (',', false) => row.push(std::mem::take(&mut field)),
                _ => field.push(c),
            }
        }
        row.push(field);
        rows.push(row);
    }
    rows
}

/// CSV as a list of header-keyed records.
fn csv_records(table: &Table) -> Vec<std::collections::HashMap<String, String>> {
    let rows = parse_csv(&table.to_csv());
    let header = rows[0].clone();
    rows[1..]
        .iter()
        .map(|r| header.iter().cloned().zip(r.iter().cloned()).collect())
        .collect()
}

/// The Markdown cells of `method`'s row in both halves, keyed by column name.
fn markdown_cells(md: &str, method: &str) -> std::collections::HashMap<String, String> {
    let mut out = std::collections::HashMap::new();
    let mut header: Vec<String> = Vec::new();
    for line in md.lines().filter(|l| l.starts_with('|')) {
        let cells: Vec<String> = line
            .trim_matches('|')
            .split(" | ")
            .map(|c| c.trim().to_string())
            .collect();
        if cells[0] == "Method" {
            header = cells;
        } else if cells[0] == method {
            out.extend(header.iter().cloned().zip(cells));
        }
    }
    out
}

fn unmark(s: &str) -> String {
    s.replace("**", "").replace("<u>", "").replace("</u>", "")
}

fn temp_dir(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let dir = std::env::temp_dir().join(format!(
        "harness-table-{}-{}-{name}",
        std::process::id(),
        N.fetch_add(1, Ordering::SeqCst)
    ));
    fs::create_dir_all(&dir).unwrap();
    dir
}

fn write_json(dir: &Path, summary: &impl serde::Serialize) -> PathBuf {
    fs::create_dir_all(dir).unwrap();
    let file = dir.join("summary.json");
    fs::write(&file, serde_json::to_string_pretty(summary).unwrap()).unwrap();
    file
}

/// A summary as the runner writes it (typed), label = policy.
fn task_summary(task: &str, policy: &str, episodes: u64, successes: u64) -> Summary {
    Summary {
        task: task.into(),
        task_abbr: String::new(),
        policy: policy.into(),
        label: policy.into(),
        episodes,
        successes,
        success_rate: successes as f64 / episodes as f64,
        wilson95: [0.9, 1.0],
        mean_staged_score: successes as f64 / episodes as f64,
        stage_counts: vec![episodes - successes, successes],
        stage_names: vec!["success".into()],
        per_variation: BTreeMap::new(),
        mean_keyposes: 4.0,
        failure_reasons: BTreeMap::new(),
        harness_version: "0.1.0".into(),
        mujoco_version: "4.0.1".into(),
        mean_episode_wall_s: 0.1,
        config: json!({"seed": 7}),
        policy_metadata: Value::Null,
        depth_error: None,
        provenance: None,
    }
}

fn cell(method: &str, policy: &str, task: &str, pct: f64, src: &str) -> MeasuredCell {
    MeasuredCell {
        method: method.into(),
        policy: policy.into(),
        task: task.into(),
        success_pct: pct,
        episodes: 10,
        source: src.into(),
        seed: None,
        config: Value::Null,
    }
}

fn col(name: &str) -> usize {
    Layout::paper().column_index(name).unwrap()
}

#[test]
fn task_order_names_and_halves_match_data() {
    let d = data();
    let layout = Layout::paper();
    let abbrs: Vec<&str> = layout.tasks().iter().map(|t| t.abbr.as_str()).collect();
    assert_eq!(abbrs, paper_order());
    assert!(layout.tasks().iter().all(|t| t.in_paper));
    assert_eq!(layout.paper_tasks(), 13);
    for (abbr, name) in d["table1_peract2"]["task_names"].as_object().unwrap() {
        assert_eq!(layout.task_abbr(name.as_str().unwrap()), Some(abbr.as_str()));
        assert_eq!(layout.task_abbr(abbr), Some(abbr.as_str()));
        assert_eq!(layout.task_full_name(abbr), name.as_str());
    }
    assert_eq!(layout.task_abbr("lift_ball"), Some("LB"));
    assert_eq!(layout.task_abbr("lb"), Some("LB"));
    assert_eq!(layout.task_abbr("stack_blocks"), None);
    assert_eq!(layout.column_index("Avg."), Some(0));
    assert_eq!(layout.columns()[col("TO")], "TO");
    // The halves are the data file's, column for column.
    let columns = layout.columns();
    let halves: Vec<Vec<&str>> = layout
        .groups()
        .iter()
        .map(|g| g.iter().map(|&c| columns[c]).collect())
        .collect();
    let want: Vec<Vec<&str>> = d["table1_peract2"]["halves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|h| {
            h.as_array()
                .unwrap()
                .iter()
                .map(|c| c.as_str().unwrap())
                .collect()
        })
        .collect();
    assert_eq!(halves, want);
}

/// The registry lists its tasks in the paper's column order (its paper tasks
/// are a subsequence of the data file's task_order, with the paper's names),
/// and every registered task has a column.
#[test]
fn registry_follows_the_papers_column_order() {
    let order = paper_order();
    let d = data();
    let names = &d["table1_peract2"]["task_names"];
    let layout = harness::config::table_layout().unwrap();
    let mut next = 0;
    for t in tasks::REGISTRY {
        let col = layout
            .column_index(t.abbr)
            .unwrap_or_else(|| panic!("{} has no column", t.abbr));
        assert_eq!(layout.columns()[col], t.abbr);
        assert_eq!(layout.task_abbr(t.name), Some(t.abbr), "{}", t.name);
        if let Some(i) = order.iter().position(|a| a == t.abbr) {
            assert!(
                i >= next,
                "tasks::REGISTRY lists {} after a task the paper puts later (paper order: {order:?})",
                t.abbr
            );
            next = i + 1;
            assert_eq!(names[t.abbr], t.name, "the paper's {} is another task", t.abbr);
        }
    }
    // Only registered tasks the paper lacks add columns.
    let extra = tasks::REGISTRY
        .iter()
        .filter(|t| !order.iter().any(|a| a == t.abbr));
    assert_eq!(layout.tasks().len(), order.len() + extra.count());
}

#[test]
fn registered_tasks_must_not_clash_with_the_paper() {
    for (task, clash) in [
        (("lift_balls", "LB"), "lift_ball (LB) of the paper"),
        (("lift_ball", "LX"), "lift_ball (LB) of the paper"),
        (("average", "Avg"), "Avg."),
    ] {
        let err = format!("{:#}", Layout::new([task]).unwrap_err());
        assert!(err.contains(clash), "{task:?}: {err}");
    }
    let err = format!("{:#}", Layout::new([("a", "XA"), ("a", "XA")]).unwrap_err());
    assert!(err.contains("twice"), "{err}");
    // The paper's own tasks, registered as the paper names them, add nothing.
    assert_eq!(Layout::new([("lift_ball", "LB")]).unwrap().tasks().len(), 13);
}

#[test]
fn csv_reproduces_every_cited_row() {
    let records = csv_records(&Table::cited_only());
    let paper = paper_rows();
    assert_eq!(records.len(), paper.len());
    for (rec, row) in records.iter().zip(&paper) {
        assert_eq!(rec["method"], row.method);
        assert_eq!(rec["category"], row.category);
        assert_eq!(rec["avg_cited"], format!("{:.1}", row.avg));
        assert!(rec["source"].contains("tab:main_results"), "{}", rec["source"]);
        assert_eq!(rec["episodes"], "");
        for (abbr, v) in &row.cells {
            let want = v.map_or(String::new(), |x| format!("{x:.1}"));
            assert_eq!(rec[abbr.as_str()], want, "{} {abbr}", row.method);
        }
        let n = row.cells.values().filter(|v| v.is_some()).count();
        assert_eq!(rec["avg_over_tasks"], n.to_string());
    }
}

#[test]
fn markdown_reproduces_every_cited_row() {
    let md = Table::cited_only().to_markdown();
    for row in paper_rows() {
        let cells = markdown_cells(&md, &row.method);
        assert_eq!(cells.len(), 3 + 13, "{}: {cells:?}", row.method);
        assert_eq!(cells["Category"], row.category);
        for (abbr, v) in &row.cells {
            let want = v.map_or("-".to_string(), |x| format!("{x:.1}"));
            assert_eq!(unmark(&cells[abbr.as_str()]), want, "{} {abbr}", row.method);
        }
    }
    // Two halves, laid out as in the paper.
    let headers: Vec<&str> = md.lines().filter(|l| l.starts_with("| Method")).collect();
    assert_eq!(
        headers,
        [
            "| Method | Category | Avg. | PB | LB | DB | PP | ID | BF |",
            "| Method | Category | HO | PL | SR | SW | LT | HE | TO |"
        ]
    );
}

#[test]
fn averages_recomputed_and_only_3dfa_flagged() {
    let table = Table::cited_only();
    for row in cited_rows() {
        let method = row["method"].as_str().unwrap();
        let r = table.row(method).unwrap();
        let cited = row["avg_cited"].as_f64().unwrap();
        if method == "3DFA" {
            assert!(r.avg_disagrees());
            assert_eq!(r.avg(), Some(86.6));
            assert_eq!(r.avg_cited, Some(85.1));
        } else {
            assert!(!r.avg_disagrees(), "{method}");
            assert!(
                (r.avg().unwrap() - cited).abs() < 1e-9,
                "{method}: {:?} vs {cited}",
                r.avg()
            );
        }
    }
    let notes = table.notes();
    let flags: Vec<&String> = notes.iter().filter(|n| n.starts_with('†')).collect();
    assert_eq!(flags.len(), 1, "{notes:?}");
    assert_eq!(
        flags[0],
        "† 3DFA: the paper prints Avg. 85.1; its 13 cells average 86.6."
    );

    let md = table.to_markdown();
    assert_eq!(markdown_cells(&md, "3DFA")["Avg."], "<u>86.6</u>†");
    assert_eq!(md.matches('†').count(), 2, "one marker, one note:\n{md}");
    assert!(md.contains(flags[0].as_str()));
    let tex = table.to_latex();
    assert!(tex.contains("\\underline{86.6}$^\\dagger$"), "{tex}");
    assert!(tex.contains("$^\\dagger$ 3DFA: the paper prints Avg. 85.1; its 13 cells average 86.6."));
    let csv = csv_records(&table);
    let dfa = csv.iter().find(|r| r["method"] == "3DFA").unwrap();
    assert_eq!((dfa["avg"].as_str(), dfa["avg_cited"].as_str()), ("86.6", "85.1"));
}

#[test]
fn partial_averages_say_over_how_many() {
    let table = Table::cited_only();
    let md = table.to_markdown();
    for (method, avg) in [
        ("DP3", "25.6 (5/13)"),
        ("KStarDiffuser", "68.3 (5/13)"),
        ("PPI", "80.8 (7/13)"),
        ("AnyBimanual", "32.0 (12/13)"),
    ] {
        assert_eq!(markdown_cells(&md, method)["Avg."], avg);
        assert_eq!(
            table.row(method).unwrap().mark(0),
            Mark::Plain,
            "partial averages are not ranked"
        );
    }
    assert_eq!(markdown_cells(&md, "RVT-LF")["Avg."], "10.5");
    let note = table
        .notes()
        .into_iter()
        .find(|n| n.starts_with("Avg. over fewer"))
        .unwrap();
    assert!(
        note.contains("DP3 5/13") && note.contains("PPI 7/13") && note.contains("AnyBimanual 12/13"),
        "{note}"
    );
    assert!(!note.contains("3DFA") && !note.contains("MV-Actor"), "{note}");
    let csv = csv_records(&table);
    let dp3 = csv.iter().find(|r| r["method"] == "DP3").unwrap();
    assert_eq!(
        (dp3["avg"].as_str(), dp3["avg_over_tasks"].as_str()),
        ("25.6", "5")
    );
}

/// Every bold/underline in the paper's Table 1, transcribed from its LaTeX.
#[test]
fn marks_match_the_paper() {
    let paper: [(&str, &str, &str); 14] = [
        ("Avg.", "MV-Actor", "3DFA"),
        ("PB", "PPI", "pi0-keypose"),
        ("LB", "MV-Actor", "3DFA"),
        ("DB", "MV-Actor", "3DFA"),
        ("PP", "MV-Actor", "3DFA"),
        ("ID", "MV-Actor", "3DFA"),
        ("BF", "MV-Actor", "3DFA"),
        ("HO", "MV-Actor", "3DFA"),
        ("PL", "3DFA", "MV-Actor"),
        ("SR", "MV-Actor", "3DFA"),
        ("SW", "3DFA", "PPI"),
        ("LT", "3DFA", "MV-Actor"),
        ("HE", "3DFA", "MV-Actor"),
        ("TO", "3DFA", "MV-Actor"),
    ];
    let table = Table::cited_only();
    for (column, best, second) in paper {
        let c = col(column);
        let with = |m: Mark| -> Vec<&str> {
            table
                .rows()
                .iter()
                .filter(|r| r.mark(c) == m)
                .map(|r| r.method.as_str())
                .collect()
        };
        assert_eq!(with(Mark::Best), [best], "{column} best");
        assert_eq!(with(Mark::Second), [second], "{column} second");
    }
    // Recomputed, 3DFA's average (86.6) is still second to MV-Actor's 87.8.
    assert_eq!(table.row("MV-Actor").unwrap().avg(), Some(87.8));
    assert_eq!(table.row("3DFA").unwrap().mark(0), Mark::Second);

    let md = table.to_markdown();
    assert_eq!(markdown_cells(&md, "PPI")["PB"], "**96.7**");
    assert_eq!(markdown_cells(&md, "pi0-keypose")["PB"], "<u>93.0</u>");
    assert_eq!(markdown_cells(&md, "MV-Actor")["LB"], "**100.0**");
    assert_eq!(markdown_cells(&md, "3DFA")["LB"], "<u>99.7</u>");
    assert_eq!(markdown_cells(&md, "MV-Actor")["Avg."], "**87.8**");
    assert_eq!(markdown_cells(&md, "MV-Actor")["SW"], "95.0");
}

#[test]
fn latex_is_two_booktabs_tabulars() {
    let tex = Table::cited_only().to_latex();
    assert_eq!(tex.matches("\\begin{tabular}").count(), 2);
    assert_eq!(tex.matches("\\toprule").count(), 2);
    assert_eq!(tex.matches("\\bottomrule").count(), 2);
    // Per half: one after the header, two between the three category groups.
    assert_eq!(tex.matches("\\midrule").count(), 6);
    assert!(tex.contains("Method & Category & Avg. & PB & LB & DB & PP & ID & BF \\\\"));
    assert!(tex.contains("Method & Category & HO & PL & SR & SW & LT & HE & TO \\\\"));
    assert!(
        tex.contains("PPI &  & 80.8 (7/13) & \\textbf{96.7} & 89.3 & -- & -- & 79.7 & -- \\\\"),
        "{tex}"
    );
    assert!(tex.contains("pi0-keypose &  & 43.7 & \\underline{93.0} &"));
    assert!(tex.contains("RVT-LF & RGB-D explicit 3D & 10.5 &"));
    assert!(tex.contains("MV-Actor & RGB-D repaired depth & \\textbf{87.8} & 89.0 & \\textbf{100.0} &"));
}

#[test]
fn measured_single_task_row() {
    let dir = temp_dir("single");
    let file = write_json(&dir, &task_summary("lift_ball", "mine", 100, 100));
    let layout = Layout::paper();
    let cells = load_measured(&layout, std::slice::from_ref(&dir)).unwrap();
    assert_eq!(
        cells,
        [cell("mine", "mine", "LB", 100.0, "x")].map(|c| MeasuredCell {
            episodes: 100,
            source: file.clone(),
            seed: Some(7),
            config: json!({"seed": 7}),
            ..c
        })
    );
    let table = Table::build(&layout, &cells).unwrap();
    let row = table.rows().last().unwrap();
    assert_eq!(
        (row.method.as_str(), row.category.as_str(), row.kind),
        ("mine", MEASURED_CATEGORY, RowKind::Measured)
    );

    let md = table.to_markdown();
    let m = markdown_cells(&md, "mine");
    assert_eq!(m["Avg."], "100.0 (1/13)");
    assert_eq!(m["LB"], "**100.0**");
    for abbr in paper_order().iter().filter(|a| *a != "LB") {
        assert_eq!(m[abbr], "-", "{abbr}");
    }
    // Tied with MV-Actor at 100.0: both best; 3DFA stays second.
    assert_eq!(markdown_cells(&md, "MV-Actor")["LB"], "**100.0**");
    assert_eq!(table.row("3DFA").unwrap().mark(col("LB")), Mark::Second);
    assert_eq!(row.mark(0), Mark::Plain);
    assert!(
        table.notes().iter().any(|n| n.contains("mine 1/13")),
        "{:?}",
        table.notes()
    );

    let tex = table.to_latex();
    assert!(
        tex.contains(&format!(
            "\\midrule\nmine & {MEASURED_CATEGORY} & 100.0 (1/13) & -- & \\textbf{{100.0}} & -- &"
        )),
        "{tex}"
    );

    let csv = csv_records(&table);
    let rec = csv.last().unwrap();
    assert_eq!(rec["LB"], "100.0");
    assert_eq!(
        (rec["avg"].as_str(), rec["avg_over_tasks"].as_str()),
        ("100.0", "1")
    );
    assert_eq!(rec["episodes"], "LB:100");
    assert_eq!(rec["source"], file.display().to_string());
    assert_eq!(rec["avg_cited"], "");
    // One run: no ±, and its seed in `seeds` (seed = success % / episodes).
    assert_eq!(
        (
            rec["avg_std"].as_str(),
            rec["std"].as_str(),
            rec["seeds"].as_str()
        ),
        ("", "", "LB:7=100.0/100")
    );
    assert!(!md.contains('±') && !tex.contains("\\pm"), "{md}");
    assert!(paper_order()
        .iter()
        .filter(|a| *a != "LB")
        .all(|a| rec[a].is_empty()));
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn measured_rows_merge_across_dirs_and_label_wins() {
    let root = temp_dir("merge");
    let unlabelled = |task, eps, succ| Summary {
        label: String::new(),
        ..task_summary(task, "mv_actor", eps, succ)
    };
    // A combined summary (`run --task all`) whose entries carry no label: the enclosing label wins.
    let multi = write_json(
        &root.join("a"),
        &RunAllSummary {
            policy: "mv_actor".into(),
            label: "mine".into(),
            tasks: vec![unlabelled("push_box", 50, 45), unlabelled("HO", 50, 25)],
        },
    );
    let single = write_json(
        &root.join("b"),
        &Summary {
            label: "mine".into(),
            ..task_summary("pick_laptop", "mv_actor", 20, 13)
        },
    );
    // A minimal hand-written summary (only the fields that place a cell) loads too.
    let other = write_json(
        &root.join("c"),
        &json!({"task": "lift_ball", "policy": "random", "episodes": 10, "successes": 0, "success_rate": 0.0}),
    );
    // A summary file can be given directly instead of its directory.
    let layout = Layout::paper();
    let cells = load_measured(&layout, &[root.join("a"), single.clone(), root.join("c")]).unwrap();
    let table = Table::build(&layout, &cells).unwrap();
    let measured: Vec<&str> = table
        .rows()
        .iter()
        .filter(|r| r.category == MEASURED_CATEGORY)
        .map(|r| r.method.as_str())
        .collect();
    assert_eq!(measured, ["mine", "random"]);
    let mine = table.row("mine").unwrap();
    assert_eq!(mine.value(col("PB")), Some(90.0));
    assert_eq!(mine.value(col("HO")), Some(50.0));
    assert_eq!(mine.value(col("PL")), Some(65.0));
    assert_eq!(mine.avg(), Some(68.3));
    assert_eq!(mine.source, format!("{}; {}", multi.display(), single.display()));
    let csv = csv_records(&table);
    assert_eq!(
        csv.iter().find(|r| r["method"] == "mine").unwrap()["episodes"],
        "PB:50;HO:50;PL:20"
    );
    assert_eq!(table.row("random").unwrap().source, other.display().to_string());
    // Counts that contradict the rate are refused.
    write_json(
        &root.join("d"),
        &Summary {
            successes: 3,
            ..task_summary("lift_ball", "p", 10, 5)
        },
    );
    let err = format!("{:#}", load_measured(&layout, &[root.join("d")]).unwrap_err());
    assert!(err.contains("3 successes of 10 episodes"), "{err}");
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn full_measured_row_is_ranked_in_avg() {
    let cells: Vec<MeasuredCell> = paper_order()
        .iter()
        .map(|t| cell("perfect", "python:p.py:P", t, 99.0, "x"))
        .collect();
    let table = Table::build(&Layout::paper(), &cells).unwrap();
    assert_eq!(table.row("perfect").unwrap().mark(0), Mark::Best);
    assert_eq!(table.row("MV-Actor").unwrap().mark(0), Mark::Second);
    assert_eq!(table.row("3DFA").unwrap().mark(0), Mark::Plain);
    assert_eq!(
        markdown_cells(&table.to_markdown(), "perfect")["Avg."],
        "**99.0**"
    );
}

/// The oracle (true simulator state) and noop are shown under their own rule
/// and category, never marked, and leave the paper's marks as the paper prints
/// them; a learned policy beside them is still ranked.
#[test]
fn reference_rows_are_shown_but_never_ranked() {
    let full = |method: &str, policy: &str, pct: f64| -> Vec<MeasuredCell> {
        paper_order()
            .iter()
            .map(|t| cell(method, policy, t, pct, "x"))
            .collect()
    };
    // noop given first still goes after the oracle; the learned row goes before both.
    let mut cells = full("noop", "noop", 0.0);
    cells.extend(full("oracle (this harness)", "oracle", 100.0));
    cells.push(cell("mine", "python:m.py:M", "SR", 60.0, "y"));
    let table = Table::build(&Layout::paper(), &cells).unwrap();
    let methods: Vec<&str> = table.rows().iter().map(|r| r.method.as_str()).collect();
    assert_eq!(
        methods[methods.len() - 3..],
        ["mine", "oracle (this harness)", "noop"]
    );
    let columns = Layout::paper().columns().len();
    for name in ["oracle (this harness)", "noop"] {
        let r = table.row(name).unwrap();
        assert_eq!(
            (r.kind, r.category.as_str()),
            (RowKind::Reference, REFERENCE_CATEGORY)
        );
        assert!((0..columns).all(|c| r.mark(c) == Mark::Plain), "{name} is marked");
    }
    // The paper's marks are untouched by a 100.0 oracle (the paper's own table has none).
    let cited = Table::cited_only();
    for c in (0..columns).filter(|&c| c != col("SR")) {
        for r in cited.rows() {
            assert_eq!(
                table.row(&r.method).unwrap().mark(c),
                r.mark(c),
                "{} column {c}",
                r.method
            );
        }
    }
    // The learned row is ranked: its 60.0 beats MV-Actor's 55.0 on SR.
    assert_eq!(table.row("mine").unwrap().mark(col("SR")), Mark::Best);
    assert_eq!(table.row("MV-Actor").unwrap().mark(col("SR")), Mark::Second);

    let md = table.to_markdown();
    let o = markdown_cells(&md, "oracle (this harness)");
    assert_eq!((o["Avg."].as_str(), o["PB"].as_str()), ("100.0", "100.0"));
    assert_eq!(o["Category"], REFERENCE_CATEGORY);
    assert!(table
        .notes()
        .iter()
        .any(|n| n.starts_with(REFERENCE_CATEGORY) && n.contains("simulator state")));
    let tex = table.to_latex();
    assert!(
        tex.contains(&format!(
            "\\midrule\noracle (this harness) & {REFERENCE_CATEGORY} & 100.0 & 100.0 & 100.0 &"
        )),
        "{tex}"
    );
    assert!(!tex.contains("\\textbf{100.0} & \\textbf{100.0} & \\textbf{100.0} & \\textbf{100.0}"));

    // One label may not hold a reference policy and a learned one.
    let err = Table::build(
        &Layout::paper(),
        &[
            cell("r", "oracle", "LB", 1.0, "a.json"),
            cell("r", "mine", "PB", 1.0, "b.json"),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("mixes") && err.contains("a.json") && err.contains("b.json"),
        "{err}"
    );
}

/// A registered task the paper's Table 1 lacks gets a column in a group of its
/// own after the paper's halves; it is ranked but not part of Avg.
#[test]
fn a_task_the_paper_lacks_gets_its_own_column() {
    let root = temp_dir("extra");
    let sb = write_json(
        &root.join("sb"),
        &Summary {
            task_abbr: "SB".into(),
            ..task_summary("stack_blocks", "mine", 10, 7)
        },
    );
    write_json(&root.join("lb"), &task_summary("lift_ball", "mine", 10, 5));
    write_json(&root.join("oracle"), &task_summary("SB", "oracle", 10, 10));
    let dirs = [root.join("sb"), root.join("lb"), root.join("oracle")];
    // Unknown to a layout without it (the CLI's, while nobody registers it) ...
    let err = load_measured(&harness::config::table_layout().unwrap(), &dirs)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&sb.display().to_string()) && err.contains("stack_blocks"),
        "{err}"
    );
    // ... and a column of its own once registered.
    let layout = registry_with(&[("stack_blocks", "SB")]);
    let cells = load_measured(&layout, &dirs).unwrap();
    let table = Table::build(&layout, &cells).unwrap();
    let mine = table.row("mine").unwrap();
    assert_eq!(mine.avg(), Some(50.0), "SB is not part of Avg.");
    assert_eq!(mine.reported(), 1);
    let sb_col = layout.column_index("SB").unwrap();
    assert_eq!(sb_col, 14);
    assert_eq!((mine.value(sb_col), mine.mark(sb_col)), (Some(70.0), Mark::Best));
    assert_eq!(table.row("oracle").unwrap().mark(sb_col), Mark::Plain);

    let md = table.to_markdown();
    let headers: Vec<&str> = md.lines().filter(|l| l.starts_with("| Method")).collect();
    assert_eq!(
        headers,
        [
            "| Method | Category | Avg. | PB | LB | DB | PP | ID | BF |",
            "| Method | Category | HO | PL | SR | SW | LT | HE | TO |",
            "| Method | Category | SB |",
        ]
    );
    let m = markdown_cells(&md, "mine");
    assert_eq!(
        (m["Avg."].as_str(), m["LB"].as_str(), m["SB"].as_str()),
        ("50.0 (1/13)", "50.0", "**70.0**")
    );
    assert_eq!(markdown_cells(&md, "3DFA")["SB"], "-");
    assert_eq!(markdown_cells(&md, "oracle")["SB"], "100.0");
    assert!(
        md.contains("lacks (not part of Avg.): SB (stack\\_blocks)."),
        "{md}"
    );
    let tex = table.to_latex();
    assert_eq!(tex.matches("\\begin{tabular}").count(), 3);
    assert!(tex.contains("Method & Category & SB \\\\"), "{tex}");
    let csv = csv_records(&table);
    let header = parse_csv(&table.to_csv())[0].clone();
    assert_eq!(
        header[header.len() - 8..],
        [
            "TO",
            "SB",
            "source",
            "avg_cited",
            "episodes",
            "avg_std",
            "std",
            "seeds"
        ]
    );
    let rec = csv.iter().find(|r| r["method"] == "mine").unwrap();
    assert_eq!(
        (
            rec["SB"].as_str(),
            rec["avg_over_tasks"].as_str(),
            rec["episodes"].as_str()
        ),
        ("70.0", "1", "LB:10;SB:10")
    );
    fs::remove_dir_all(root).unwrap();
}

/// The committed summaries in results/reference/ still load, and the committed
/// tables are what the current code makes of them.
#[test]
fn committed_reference_tables_are_regenerated() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../results/reference");
    let mut dirs: Vec<PathBuf> = fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("summary.json").is_file())
        .collect();
    dirs.sort();
    // The reference runs of results/README.md: the oracle in both grasp modes and noop on every task of
    // `run --task all` at seed 9797 (all 13 tasks), and the committed learned policy on its six tasks.
    let names: Vec<String> = dirs
        .iter()
        .map(|d| d.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for run in [
        "learned-seed8585",
        "noop-seed9797",
        "oracle-physical-seed9797",
        "oracle-rlbench-seed9797",
    ] {
        assert!(names.iter().any(|n| n == run), "{run} missing from {dirs:?}");
    }
    let layout = harness::config::table_layout().unwrap();
    let table = Table::build(&layout, &load_measured(&layout, &dirs).unwrap()).unwrap();
    let prefix = format!("{}/", root.display());
    let csv = table.to_csv().replace(&prefix, "results/reference/");
    let json = table.to_json().replace(&prefix, "results/reference/");
    for (file, text) in [
        ("table.md", table.to_markdown()),
        ("table.tex", table.to_latex()),
        ("table.csv", csv),
        ("table.json", json),
    ] {
        assert_eq!(
            fs::read_to_string(root.join(file)).unwrap(),
            text,
            "results/reference/{file} is stale: regenerate it with `harness table results/reference/*-seed* --format all --out results/reference`"
        );
    }
}

#[test]
fn duplicate_task_is_an_error_naming_both_paths() {
    let root = temp_dir("dup");
    let a = write_json(&root.join("run1"), &task_summary("lift_ball", "oracle", 100, 98));
    let b = write_json(&root.join("run2"), &task_summary("LB", "oracle", 100, 97));
    let err = load_measured(&Layout::paper(), &[root.join("run1"), root.join("run2")])
        .unwrap_err()
        .to_string();
    assert!(err.contains("oracle") && err.contains("LB"), "{err}");
    // Both summaries say seed 7: the same seed twice, not two seeds to average.
    assert!(err.contains("twice with seed 7"), "{err}");
    assert!(
        err.contains(&a.display().to_string()) && err.contains(&b.display().to_string()),
        "{err}"
    );
    // Table::build checks cells from any source the same way.
    let err = Table::build(
        &Layout::paper(),
        &[
            cell("p", "p", "LB", 50.0, "one.json"),
            cell("p", "p", "lift_ball", 50.0, "two.json"),
        ],
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("one.json") && err.contains("two.json"), "{err}");
    assert!(err.contains("without a recorded seed"), "{err}");
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn unknown_task_is_an_error_listing_valid_names() {
    let root = temp_dir("unknown");
    let file = write_json(
        &root,
        &RunAllSummary {
            policy: "oracle".into(),
            label: "oracle".into(),
            tasks: vec![task_summary("stack_blocks", "oracle", 10, 1)],
        },
    );
    let err = load_measured(&Layout::paper(), std::slice::from_ref(&root))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&file.display().to_string()), "{err}");
    assert!(err.contains("stack_blocks"), "{err}");
    assert!(
        err.contains("lift_ball (LB)") && err.contains("take_tray_out_of_oven (TO)"),
        "{err}"
    );
    assert!(
        Table::build(&Layout::paper(), &[cell("p", "p", "XX", 1.0, "s.json")])
            .unwrap_err()
            .to_string()
            .contains("s.json")
    );
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn missing_summary_is_an_error() {
    let root = temp_dir("missing");
    let err = format!(
        "{:#}",
        load_measured(&Layout::paper(), std::slice::from_ref(&root)).unwrap_err()
    );
    assert!(err.contains("summary.json"), "{err}");
    fs::remove_dir_all(root).unwrap();
}

/// The test policy whose lift_ball success rate differs from seed to seed (it holds still on about half the
/// episodes, chosen by where the ball starts), and the seeds of these tests (no other test uses them).
const SOME: &str = "python:harness/tests/policies/some_episodes.py:SomeEpisodes";
const HOLD: &str = "python:policy/examples/hold_policy.py:Hold";
const SEEDS: [u64; 3] = [7101, 7102, 7105];

/// `harness run` of 4 episodes into `out`, labelled `some`, then `extra` flags (at most 6 keyposes unless
/// they
/// say otherwise).
fn run_seed(out: &Path, task: &str, policy: &str, seed: u64, extra: &[&str]) -> PathBuf {
    let seed = seed.to_string();
    let mut args = vec![
        "run",
        "--task",
        task,
        "--policy",
        policy,
        "--label",
        "some",
        "--episodes",
        "4",
        "--seed",
        &seed,
        "--workers",
        "1",
        "--no-progress",
    ];
    if !extra.contains(&"--max-keyposes") {
        args.extend(["--max-keyposes", "6"]);
    }
    args.extend_from_slice(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    common::run_ok(&args);
    out.to_path_buf()
}

fn read_summary(dir: &Path) -> Summary {
    serde_json::from_str(&fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation, n − 1 (what papers report).
fn sample_sd(v: &[f64]) -> f64 {
    let m = mean(v);
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
}

/// One decimal, rounded half away from zero (as the table rounds).
fn d1(x: f64) -> String {
    format!("{:.1}", (x * 10.0).round() / 10.0)
}

/// Three seeds of one run on two tasks (lift_ball by the seed-dependent policy, push_box held still): each
/// cell is the mean ± sample std of the per-seed rates, Avg. the mean of the cells ± the sample std of the
/// per-seed averages, all computed here from the summaries; Markdown, LaTeX, CSV, JSON and --staged carry it.
#[test]
fn seeds_of_one_run_average_to_mean_and_sample_std() {
    let root = temp_dir("seeds");
    let mut dirs = Vec::new();
    for seed in SEEDS {
        dirs.push(run_seed(
            &root.join(format!("lb-{seed}")),
            "lift_ball",
            SOME,
            seed,
            &[],
        ));
        dirs.push(run_seed(
            &root.join(format!("pb-{seed}")),
            "push_box",
            HOLD,
            seed,
            &[],
        ));
    }
    let pct = |d: &PathBuf| {
        let s = read_summary(d);
        100.0 * s.successes as f64 / s.episodes as f64
    };
    let lb: Vec<f64> = dirs.iter().step_by(2).map(pct).collect();
    let pb: Vec<f64> = dirs.iter().skip(1).step_by(2).map(pct).collect();
    assert!(
        lb.iter().any(|&x| x != lb[0]),
        "the seeds must give different lift_ball rates for the test to test the spread: {lb:?}"
    );
    let (lb_mean, lb_sd, pb_mean, pb_sd) = (mean(&lb), sample_sd(&lb), mean(&pb), sample_sd(&pb));
    // Avg.: the mean of the two cells as shown; its ±: the spread of the per-seed means over the two tasks.
    let avg = ((lb_mean * 10.0).round() + (pb_mean * 10.0).round()) / 20.0;
    let per_seed: Vec<f64> = lb.iter().zip(&pb).map(|(a, b)| (a + b) / 2.0).collect();
    let avg_sd = sample_sd(&per_seed);

    let layout = harness::config::table_layout().unwrap();
    let table = Table::build(&layout, &load_measured(&layout, &dirs).unwrap()).unwrap();
    let row = table.row("some").unwrap();
    let lb_col = layout.column_index("LB").unwrap();
    assert_eq!(
        row.seeds(lb_col)
            .iter()
            .map(|v| v.seed.unwrap())
            .collect::<Vec<_>>(),
        SEEDS
    );
    assert!((row.std(lb_col).unwrap() - lb_sd).abs() < 1e-9 && (row.std(0).unwrap() - avg_sd).abs() < 1e-9);
    assert_eq!(row.episodes[layout.task_index("LB").unwrap()], Some(12));

    let m = markdown_cells(&table.to_markdown(), "some");
    assert_eq!(unmark(&m["LB"]), format!("{} ± {}", d1(lb_mean), d1(lb_sd)));
    assert_eq!(unmark(&m["PB"]), format!("{} ± {}", d1(pb_mean), d1(pb_sd)));
    assert_eq!(m["Avg."], format!("{} ± {} (2/13)", d1(avg), d1(avg_sd)));
    let notes = table.notes().join("\n");
    assert!(
        notes.contains("sample standard deviation (n − 1)")
            && notes.contains("some (seeds 7101, 7102, 7105)"),
        "{notes}"
    );
    let tex = table.to_latex();
    assert!(
        tex.contains(&format!("{} $\\pm$ {}", d1(lb_mean), d1(lb_sd))),
        "{tex}"
    );
    assert!(tex.contains("(n $-$ 1)"), "{tex}");

    let csv = csv_records(&table);
    let rec = csv.iter().find(|r| r["method"] == "some").unwrap();
    assert_eq!(
        (rec["LB"].clone(), rec["avg"].clone(), rec["avg_std"].clone()),
        (d1(lb_mean), d1(avg), d1(avg_sd))
    );
    assert_eq!(rec["std"], format!("PB:{};LB:{}", d1(pb_sd), d1(lb_sd)));
    assert_eq!(rec["episodes"], "PB:12;LB:12");
    let runs = |v: &[f64]| {
        SEEDS
            .iter()
            .zip(v)
            .map(|(s, p)| format!("{s}={}/4", d1(*p)))
            .collect::<Vec<_>>()
            .join(",")
    };
    assert_eq!(rec["seeds"], format!("PB:{};LB:{}", runs(&pb), runs(&lb)));

    // --format json: per seed, its exact rate and episodes; the spread unrounded.
    let mut args: Vec<&str> = vec!["table", "--format", "json"];
    args.extend(dirs.iter().map(|d| d.to_str().unwrap()));
    let json: Value = serde_json::from_slice(&common::run_ok(&args).stdout).unwrap();
    let row = json["rows"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["method"] == "some")
        .unwrap()
        .clone();
    let cell = &row["cells"]["LB"];
    assert!((cell["std"].as_f64().unwrap() - lb_sd).abs() < 1e-9, "{cell}");
    let seeds: Vec<(u64, f64, u64)> = cell["seeds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| {
            (
                v["seed"].as_u64().unwrap(),
                v["success_pct"].as_f64().unwrap(),
                v["episodes"].as_u64().unwrap(),
            )
        })
        .collect();
    assert_eq!(
        seeds,
        SEEDS
            .iter()
            .zip(&lb)
            .map(|(s, p)| (*s, *p, 4))
            .collect::<Vec<_>>()
    );
    assert!((row["avg_std"].as_f64().unwrap() - avg_sd).abs() < 1e-9, "{row}");
    let avg_seeds: Vec<f64> = row["avg_seeds"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["avg_pct"].as_f64().unwrap())
        .collect();
    assert_eq!(avg_seeds, per_seed);

    // --staged: the staged scores the same way.
    args[2] = "markdown";
    args.push("--staged");
    let out = String::from_utf8(common::run_ok(&args).stdout).unwrap();
    let staged: Vec<f64> = dirs
        .iter()
        .step_by(2)
        .map(|d| 100.0 * read_summary(d).mean_staged_score)
        .collect();
    let line = out.lines().find(|l| l.starts_with("| some | ")).unwrap();
    assert!(
        line.contains(&format!("| {:.1} ± {:.1} |", mean(&staged), sample_sd(&staged))),
        "{line}\n{staged:?}"
    );
    fs::remove_dir_all(root).unwrap();
}

/// A run of the row and task that differs in more than the seed (here --max-keyposes, then the grasp mode)
/// is refused, naming the field with both values and both directories; by the CLI too.
#[test]
fn a_run_differing_in_more_than_the_seed_is_refused_naming_the_field() {
    let root = temp_dir("seeds-differ");
    let base = run_seed(&root.join("base"), "lift_ball", SOME, SEEDS[0], &[]);
    let fewer = run_seed(
        &root.join("fewer"),
        "lift_ball",
        SOME,
        SEEDS[1],
        &["--max-keyposes", "5"],
    );
    let rlbench = run_seed(
        &root.join("rlbench"),
        "lift_ball",
        SOME,
        SEEDS[1],
        &["--grasp", "rlbench"],
    );
    let layout = harness::config::table_layout().unwrap();
    for (other, field) in [
        (&fewer, "max_keyposes: 6 → 5"),
        (&rlbench, "control.grasp: \"physical\" → \"rlbench\""),
    ] {
        let err = load_measured(&layout, &[base.clone(), other.clone()])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains(field) && err.contains("differ in more than the seed"),
            "{err}"
        );
        assert!(
            err.contains(&base.join("summary.json").display().to_string())
                && err.contains(&other.join("summary.json").display().to_string()),
            "{err}"
        );
        let o = common::harness(&["table", base.to_str().unwrap(), other.to_str().unwrap()]);
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains(field),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    fs::remove_dir_all(root).unwrap();
}

/// The same seed given twice (two directories of one run) is refused, naming the seed and both directories.
#[test]
fn the_same_seed_twice_is_refused() {
    let root = temp_dir("seeds-twice");
    let a = run_seed(&root.join("a"), "lift_ball", SOME, SEEDS[0], &[]);
    let b = run_seed(&root.join("b"), "lift_ball", SOME, SEEDS[0], &[]);
    let err = load_measured(&harness::config::table_layout().unwrap(), &[a.clone(), b.clone()])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("twice with seed {}", SEEDS[0])) && err.contains("some"),
        "{err}"
    );
    assert!(
        err.contains(&a.display().to_string()) && err.contains(&b.display().to_string()),
        "{err}"
    );
    fs::remove_dir_all(root).unwrap();
}

/// Avg. has a ± only when every task of the row has the same seeds: with LB on seeds 1, 2, 3 and PB on 1, 2
/// the cells keep theirs and Avg. (the mean of the cells) has none; the note lists each task's seeds.
#[test]
fn avg_has_no_spread_when_the_tasks_have_different_seeds() {
    let seeded = |task: &str, seed: u64, pct: f64| MeasuredCell {
        seed: Some(seed),
        config: json!({"seed": seed, "max_keyposes": 25}),
        ..cell("m", "python:m.py:M", task, pct, &format!("{task}-{seed}.json"))
    };
    let cells = [
        seeded("LB", 1, 40.0),
        seeded("LB", 2, 60.0),
        seeded("LB", 3, 80.0),
        seeded("PB", 1, 10.0),
        seeded("PB", 2, 30.0),
    ];
    let table = Table::build(&Layout::paper(), &cells).unwrap();
    let m = markdown_cells(&table.to_markdown(), "m");
    // LB: mean 60, sample std sqrt((400 + 0 + 400) / 2) = 20; PB: mean 20, std sqrt((100 + 100) / 1) = 14.1.
    assert_eq!(
        (m["LB"].as_str(), m["PB"].as_str(), m["Avg."].as_str()),
        ("60.0 ± 20.0", "20.0 ± 14.1", "40.0 (2/13)")
    );
    assert_eq!(table.row("m").unwrap().std(0), None);
    assert!(
        table
            .notes()
            .iter()
            .any(|n| n == "Seeds: m (PB: 1, 2 / LB: 1, 2, 3)."),
        "{:?}",
        table.notes()
    );
    let rec = csv_records(&table)
        .into_iter()
        .find(|r| r["method"] == "m")
        .unwrap();
    assert_eq!(
        (
            rec["avg_std"].as_str(),
            rec["std"].as_str(),
            rec["episodes"].as_str()
        ),
        ("", "PB:14.1;LB:20.0", "PB:20;LB:30")
    );
}
