//! Tests of `harness table`: the cited rows of the paper's Table 1 must come
//! out exactly, the 3DFA average must be flagged (and nothing else), marks must
//! match the paper, and measured rows must load, merge and rank correctly.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use harness::table::{
    column_index, load_measured, task_abbr, task_full_name, Mark, MeasuredCell, Table, COLUMNS,
    MEASURED_CATEGORY, TASK_ORDER,
};
use serde_json::{json, Value};

/// The project's copy of the data (the same file the library embeds).
fn data() -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/mv_actor_tables.json");
    serde_json::from_str(&fs::read_to_string(path).unwrap()).unwrap()
}

fn cited_rows() -> Vec<Value> {
    data()["table1_peract2"]["rows"].as_array().unwrap().clone()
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

fn one_decimal(v: &Value) -> String {
    v.as_f64().map(|x| format!("{x:.1}")).unwrap_or_default()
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

fn write_summary(dir: &Path, summary: Value) -> PathBuf {
    fs::create_dir_all(dir).unwrap();
    let file = dir.join("summary.json");
    fs::write(&file, serde_json::to_string_pretty(&summary).unwrap()).unwrap();
    file
}

fn task_summary(task: &str, policy: &str, episodes: u64, successes: u64) -> Value {
    json!({
        "task": task, "policy": policy, "episodes": episodes, "successes": successes,
        "success_rate": successes as f64 / episodes as f64, "wilson95": [0.9, 1.0], "seed": 7
    })
}

fn col(name: &str) -> usize {
    column_index(name).unwrap()
}

#[test]
fn task_order_and_names_match_data() {
    let d = data();
    let order: Vec<&str> = d["table1_peract2"]["task_order"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(order, TASK_ORDER);
    for (abbr, name) in d["table1_peract2"]["task_names"].as_object().unwrap() {
        assert_eq!(
            task_abbr(name.as_str().unwrap()),
            Some(TASK_ORDER[TASK_ORDER.iter().position(|a| a == abbr).unwrap()])
        );
        assert_eq!(task_abbr(abbr).unwrap(), abbr);
        assert_eq!(task_full_name(abbr), name.as_str());
    }
    assert_eq!(task_abbr("lift_ball"), Some("LB"));
    assert_eq!(task_abbr("lb"), Some("LB"));
    assert_eq!(task_abbr("stack_blocks"), None);
    assert_eq!(column_index("Avg."), Some(0));
    assert_eq!(COLUMNS[col("TO")], "TO");
}

#[test]
fn csv_reproduces_every_cited_row() {
    let records = csv_records(&Table::cited_only());
    let cited = cited_rows();
    assert_eq!(records.len(), cited.len());
    for (rec, row) in records.iter().zip(&cited) {
        assert_eq!(rec["method"], row["method"].as_str().unwrap());
        assert_eq!(rec["category"], row["category"].as_str().unwrap());
        assert_eq!(rec["avg_cited"], one_decimal(&row["avg_cited"]));
        assert!(
            rec["source"].contains("tab:main_results"),
            "{}",
            rec["source"]
        );
        assert_eq!(rec["episodes"], "");
        let mut n = 0;
        for abbr in TASK_ORDER {
            let v = &row["per_task"][abbr];
            assert_eq!(rec[abbr], one_decimal(v), "{} {abbr}", rec["method"]);
            n += v.is_number() as usize;
        }
        assert_eq!(rec["avg_over_tasks"], n.to_string());
    }
}

#[test]
fn markdown_reproduces_every_cited_row() {
    let md = Table::cited_only().to_markdown();
    for row in cited_rows() {
        let method = row["method"].as_str().unwrap();
        let cells = markdown_cells(&md, method);
        assert_eq!(cells.len(), 3 + TASK_ORDER.len(), "{method}: {cells:?}");
        assert_eq!(cells["Category"], row["category"].as_str().unwrap());
        for abbr in TASK_ORDER {
            let want = match row["per_task"][abbr].as_f64() {
                Some(x) => format!("{x:.1}"),
                None => "-".to_string(),
            };
            assert_eq!(unmark(&cells[abbr]), want, "{method} {abbr}");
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
    assert!(
        tex.contains("$^\\dagger$ 3DFA: the paper prints Avg. 85.1; its 13 cells average 86.6.")
    );
    let csv = csv_records(&table);
    let dfa = csv.iter().find(|r| r["method"] == "3DFA").unwrap();
    assert_eq!(
        (dfa["avg"].as_str(), dfa["avg_cited"].as_str()),
        ("86.6", "85.1")
    );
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
        note.contains("DP3 5/13")
            && note.contains("PPI 7/13")
            && note.contains("AnyBimanual 12/13"),
        "{note}"
    );
    assert!(
        !note.contains("3DFA") && !note.contains("MV-Actor"),
        "{note}"
    );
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
    assert!(
        tex.contains("MV-Actor & RGB-D repaired depth & \\textbf{87.8} & 89.0 & \\textbf{100.0} &")
    );
}

#[test]
fn measured_single_task_row() {
    let dir = temp_dir("single");
    let file = write_summary(&dir, task_summary("lift_ball", "oracle", 100, 100));
    let cells = load_measured(std::slice::from_ref(&dir)).unwrap();
    assert_eq!(
        cells,
        [MeasuredCell {
            method: "oracle".into(),
            task: "LB".into(),
            success_pct: 100.0,
            episodes: 100,
            source: file.clone()
        }]
    );
    let table = Table::build(&cells).unwrap();
    let row = table.rows().last().unwrap();
    assert_eq!(
        (row.method.as_str(), row.category.as_str()),
        ("oracle", MEASURED_CATEGORY)
    );

    let md = table.to_markdown();
    let m = markdown_cells(&md, "oracle");
    assert_eq!(m["Avg."], "100.0 (1/13)");
    assert_eq!(m["LB"], "**100.0**");
    for abbr in TASK_ORDER.iter().filter(|a| **a != "LB") {
        assert_eq!(m[*abbr], "-", "{abbr}");
    }
    // Tied with MV-Actor at 100.0: both best; 3DFA stays second.
    assert_eq!(markdown_cells(&md, "MV-Actor")["LB"], "**100.0**");
    assert_eq!(table.row("3DFA").unwrap().mark(col("LB")), Mark::Second);
    assert_eq!(row.mark(0), Mark::Plain);
    assert!(
        table.notes().iter().any(|n| n.contains("oracle 1/13")),
        "{:?}",
        table.notes()
    );

    let tex = table.to_latex();
    assert!(tex.contains(&format!("\\midrule\noracle & {MEASURED_CATEGORY} & 100.0 (1/13) & -- & \\textbf{{100.0}} & -- &")), "{tex}");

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
    assert!(TASK_ORDER
        .iter()
        .filter(|a| **a != "LB")
        .all(|a| rec[*a].is_empty()));
    fs::remove_dir_all(dir).unwrap();
}

#[test]
fn measured_rows_merge_across_dirs_and_label_wins() {
    let root = temp_dir("merge");
    let multi = write_summary(
        &root.join("a"),
        json!({"label": "mine", "tasks": [task_summary("push_box", "mv_actor", 50, 45), task_summary("HO", "mv_actor", 50, 25)]}),
    );
    let single = write_summary(&root.join("b"), {
        let mut s = task_summary("pick_laptop", "mv_actor", 20, 13);
        s["label"] = json!("mine");
        s
    });
    let other = write_summary(&root.join("c"), task_summary("lift_ball", "random", 10, 0));
    // A summary file can be given directly instead of its directory.
    let cells = load_measured(&[root.join("a"), single.clone(), root.join("c")]).unwrap();
    let table = Table::build(&cells).unwrap();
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
    assert_eq!(
        mine.source,
        format!("{}; {}", multi.display(), single.display())
    );
    let csv = csv_records(&table);
    assert_eq!(
        csv.iter().find(|r| r["method"] == "mine").unwrap()["episodes"],
        "PB:50;HO:50;PL:20"
    );
    assert_eq!(
        table.row("random").unwrap().source,
        other.display().to_string()
    );
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn full_measured_row_is_ranked_in_avg() {
    let cells: Vec<MeasuredCell> = TASK_ORDER
        .iter()
        .map(|t| MeasuredCell {
            method: "perfect".into(),
            task: t.to_string(),
            success_pct: 99.0,
            episodes: 10,
            source: "x".into(),
        })
        .collect();
    let table = Table::build(&cells).unwrap();
    assert_eq!(table.row("perfect").unwrap().mark(0), Mark::Best);
    assert_eq!(table.row("MV-Actor").unwrap().mark(0), Mark::Second);
    assert_eq!(table.row("3DFA").unwrap().mark(0), Mark::Plain);
    assert_eq!(
        markdown_cells(&table.to_markdown(), "perfect")["Avg."],
        "**99.0**"
    );
}

#[test]
fn duplicate_task_is_an_error_naming_both_paths() {
    let root = temp_dir("dup");
    let a = write_summary(
        &root.join("run1"),
        task_summary("lift_ball", "oracle", 100, 98),
    );
    let b = write_summary(&root.join("run2"), task_summary("LB", "oracle", 100, 97));
    let err = load_measured(&[root.join("run1"), root.join("run2")])
        .unwrap_err()
        .to_string();
    assert!(err.contains("oracle") && err.contains("LB"), "{err}");
    assert!(
        err.contains(&a.display().to_string()) && err.contains(&b.display().to_string()),
        "{err}"
    );
    // Table::build checks cells from any source the same way.
    let cell = |task: &str, src: &str| MeasuredCell {
        method: "p".into(),
        task: task.into(),
        success_pct: 50.0,
        episodes: 2,
        source: src.into(),
    };
    let err = Table::build(&[cell("LB", "one.json"), cell("lift_ball", "two.json")])
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("one.json") && err.contains("two.json"),
        "{err}"
    );
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn unknown_task_is_an_error_listing_valid_names() {
    let root = temp_dir("unknown");
    let file = write_summary(
        &root,
        json!({"tasks": [task_summary("stack_blocks", "oracle", 10, 1)]}),
    );
    let err = load_measured(std::slice::from_ref(&root))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&file.display().to_string()), "{err}");
    assert!(err.contains("stack_blocks"), "{err}");
    assert!(
        err.contains("lift_ball (LB)") && err.contains("take_tray_out_of_oven (TO)"),
        "{err}"
    );
    let cell = MeasuredCell {
        method: "p".into(),
        task: "XX".into(),
        success_pct: 1.0,
        episodes: 1,
        source: "s.json".into(),
    };
    assert!(Table::build(&[cell])
        .unwrap_err()
        .to_string()
        .contains("s.json"));
    fs::remove_dir_all(root).unwrap();
}

#[test]
fn missing_summary_is_an_error() {
    let root = temp_dir("missing");
    let err = format!(
        "{:#}",
        load_measured(std::slice::from_ref(&root)).unwrap_err()
    );
    assert!(err.contains("summary.json"), "{err}");
    fs::remove_dir_all(root).unwrap();
}
