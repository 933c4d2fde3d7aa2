//! `harness report`: a static HTML site of run and sweep directories, readable from the file system with
//! nothing fetched from the network and no script: `index.html` (the Table 1 rows of the runs beside the
//! cited baselines, every run's per-task success, every sweep's plot and table) and one page per task of a
//! run (success with its Wilson interval, per-variation rates, stages reached, failure reasons, and a
//! filmstrip of the front view at every keypose of a few failed episodes, made by `replay`).
//!
//! The failures shown are the first `failures_per_task` failed episodes by index, so the same directories
//! give the same report. Only those episodes are replayed (one scene load per task), at the thumbnail size,
//! so a report costs a few replays per task whatever the run's length. Numbers come from each run's
//! `summary.json` as the runner wrote it; the page marks them with `data-` attributes (task, successes,
//! episodes) so that a reader (or a test) can check them against the file.

use crate::records::{RunAllSummary, Summary};
use crate::replay::{frame_name, FrameOptions, RecordedRun, Replayer};
use anyhow::{Context, Result};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `harness report` makes and how.
#[derive(Clone, Debug)]
pub struct ReportOptions {
    pub out: PathBuf,
    /// Failed episodes per task shown with a filmstrip.
    pub failures_per_task: usize,
    /// Width and height of the filmstrip images, pixels.
    pub thumbnail: usize,
    /// The camera of the filmstrips.
    pub camera: String,
    /// Directories `run --record` wrote recordings to (`DIR/<task>/epNNNN.rrd`); episodes with a recording
    /// there get a link to it.
    pub recordings: Vec<PathBuf>,
}

impl ReportOptions {
    pub fn new(out: PathBuf) -> ReportOptions {
        ReportOptions {
            out,
            failures_per_task: 3,
            thumbnail: 128,
            camera: "front".into(),
            recordings: Vec::new(),
        }
    }
}

/// What a report holds, for the CLI's closing line.
#[derive(Clone, Debug, Default)]
pub struct ReportStats {
    pub runs: usize,
    pub sweeps: usize,
    pub task_pages: usize,
    pub filmstrips: usize,
    pub images: usize,
    /// Replays that did not reproduce their record (shown on their pages).
    pub diverged: usize,
    pub bytes: u64,
}

/// One task of one run.
struct TaskRun {
    dir: PathBuf,
    summary: Summary,
}

/// A run directory: one task's, or `run --task all`'s with a subdirectory per task.
struct Run {
    dir: PathBuf,
    slug: String,
    label: String,
    tasks: Vec<TaskRun>,
}

/// A sweep directory (`robustness.json`).
struct Sweep {
    dir: PathBuf,
    slug: String,
    report: serde_json::Value,
}

enum Input {
    Run(Run),
    Sweep(Sweep),
}

fn read_summary(path: &Path) -> Result<serde_json::Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))
}

/// A name for a directory's pages that no other input of the report has.
fn unique_slug(dir: &Path, taken: &mut Vec<String>) -> String {
    let base: String = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    let base: String = base
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect();
    let mut slug = base.clone();
    let mut k = 2;
    while taken.contains(&slug) {
        slug = format!("{base}-{k}");
        k += 1;
    }
    taken.push(slug.clone());
    slug
}

fn load_input(dir: &Path, taken: &mut Vec<String>) -> Result<Input> {
    if dir.join("robustness.json").exists() {
        let report = read_summary(&dir.join("robustness.json"))?;
        return Ok(Input::Sweep(Sweep {
            dir: dir.to_path_buf(),
            slug: unique_slug(dir, taken),
            report,
        }));
    }
    let path = dir.join("summary.json");
    if !path.exists() {
        anyhow::bail!(
            "{} holds neither summary.json (a run directory) nor robustness.json (a sweep directory)",
            dir.display()
        );
    }
    let v = read_summary(&path)?;
    let (label, tasks) = if v.get("tasks").is_some() {
        let all: RunAllSummary =
            serde_json::from_value(v).with_context(|| format!("{} is not a run summary", path.display()))?;
        let label = if all.label.is_empty() {
            all.policy.clone()
        } else {
            all.label.clone()
        };
        (
            label,
            all.tasks
                .into_iter()
                .map(|s| TaskRun {
                    dir: dir.join(&s.task),
                    summary: s,
                })
                .collect::<Vec<_>>(),
        )
    } else {
        let s: Summary =
            serde_json::from_value(v).with_context(|| format!("{} is not a run summary", path.display()))?;
        let label = if s.label.is_empty() {
            s.policy.clone()
        } else {
            s.label.clone()
        };
        (
            label,
            vec![TaskRun {
                dir: dir.to_path_buf(),
                summary: s,
            }],
        )
    };
    Ok(Input::Run(Run {
        dir: dir.to_path_buf(),
        slug: unique_slug(dir, taken),
        label,
        tasks,
    }))
}

/// HTML-escapes text.
pub fn esc(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => o.push_str("&amp;"),
            '<' => o.push_str("&lt;"),
            '>' => o.push_str("&gt;"),
            '"' => o.push_str("&quot;"),
            '\'' => o.push_str("&#39;"),
            c => o.push(c),
        }
    }
    o
}

/// Inline Markdown of the harness's own tables: `**bold**`, `<u>underline</u>` (as the table renders the
/// paper's marks) and `` `code` ``; everything else is text.
fn inline_md(s: &str) -> String {
    let mut t = esc(s).replace("&lt;u&gt;", "<u>").replace("&lt;/u&gt;", "</u>");
    for (mark, open, close) in [("**", "<strong>", "</strong>"), ("`", "<code>", "</code>")] {
        // An odd count of a mark is text, not markup.
        if t.matches(mark).count() % 2 != 0 {
            continue;
        }
        let mut out = String::new();
        for (k, piece) in t.split(mark).enumerate() {
            if k > 0 {
                out.push_str(if k % 2 == 1 { open } else { close });
            }
            out.push_str(piece);
        }
        t = out;
    }
    t
}

/// The Markdown the harness writes (`table.md`, `robustness.md`: headings, pipe tables, paragraphs) as HTML.
pub fn markdown_to_html(md: &str) -> String {
    let mut html = String::new();
    let lines: Vec<&str> = md.lines().collect();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i].trim();
        if line.is_empty() {
            i += 1;
            continue;
        }
        if line.starts_with('|') {
            let row = |l: &str| -> Vec<String> {
                l.trim()
                    .trim_matches('|')
                    .split('|')
                    .map(|c| c.trim().to_string())
                    .collect()
            };
            let header = row(line);
            let _ = write!(
                html,
                "<table><thead><tr>{}</tr></thead><tbody>",
                header
                    .iter()
                    .map(|c| format!("<th>{}</th>", inline_md(c)))
                    .collect::<String>()
            );
            i += 1;
            if i < lines.len() && lines[i].trim().starts_with('|') && lines[i].contains("---") {
                i += 1;
            }
            while i < lines.len() && lines[i].trim().starts_with('|') {
                let _ = write!(
                    html,
                    "<tr>{}</tr>",
                    row(lines[i])
                        .iter()
                        .map(|c| format!("<td>{}</td>", inline_md(c)))
                        .collect::<String>()
                );
                i += 1;
            }
            html.push_str("</tbody></table>\n");
            continue;
        }
        if let Some(h) = line.strip_prefix('#') {
            let level = 1 + h.chars().take_while(|&c| c == '#').count();
            let level = (level + 1).min(6);
            let _ = writeln!(
                html,
                "<h{level}>{}</h{level}>",
                inline_md(h.trim_start_matches('#').trim())
            );
        } else {
            let _ = writeln!(html, "<p>{}</p>", inline_md(line));
        }
        i += 1;
    }
    html
}

const STYLE: &str = "body{font-family:system-ui,sans-serif;margin:2em auto;max-width:80em;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0;font-size:.9em}th,td{border:1px solid #ccc;padding:.25em .5em;text-align:right}
th:first-child,td:first-child{text-align:left}th{background:#f3f3f3}code{background:#f3f3f3;padding:0 .2em}
.strip{display:flex;flex-wrap:wrap;gap:.4em;margin:.5em 0 1.5em}.strip figure{margin:0;text-align:center;font-size:.75em}
.strip img{display:block;border:1px solid #bbb}.rejected{color:#b00}.bad{color:#b00;font-weight:bold}.ok{color:#070}
.note{color:#555;font-size:.9em}img.plot{max-width:100%;border:1px solid #ddd}";

fn page(title: &str, up: &str, body: &str) -> String {
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title><link rel=\"stylesheet\" href=\"{up}style.css\"></head>\n<body>\n{body}</body></html>\n",
        esc(title)
    )
}

fn pct(x: f64) -> String {
    format!("{:.1}", 100.0 * x)
}

/// The path of `target` relative to the directory `from` (both made absolute), for links that survive
/// moving the report together with what it links to.
fn relative(from: &Path, target: &Path) -> PathBuf {
    let abs = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            std::env::current_dir()
                .map(|d| d.join(p))
                .unwrap_or_else(|_| p.to_path_buf())
        })
    };
    let (from, target) = (abs(from), abs(target));
    let f: Vec<_> = from.components().collect();
    let t: Vec<_> = target.components().collect();
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut rel = PathBuf::new();
    for _ in common..f.len() {
        rel.push("..");
    }
    for c in &t[common..] {
        rel.push(c.as_os_str());
    }
    rel
}

/// A path as a relative URL (forward slashes; spaces and the like escaped).
fn url(p: &Path) -> String {
    p.components()
        .map(|c| {
            c.as_os_str()
                .to_string_lossy()
                .bytes()
                .map(|b| {
                    if b.is_ascii_alphanumeric() || b"-_.~".contains(&b) {
                        (b as char).to_string()
                    } else {
                        format!("%{b:02X}")
                    }
                })
                .collect::<String>()
        })
        .collect::<Vec<_>>()
        .join("/")
}

/// Writes the report of `dirs` into `opts.out`.
pub fn write_report(
    dirs: &[PathBuf],
    opts: &ReportOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<ReportStats> {
    let mut taken = vec!["style.css".to_string(), "index.html".to_string()];
    let inputs = dirs
        .iter()
        .map(|d| load_input(d, &mut taken))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(&opts.out).with_context(|| format!("cannot create {}", opts.out.display()))?;
    std::fs::write(opts.out.join("style.css"), STYLE)?;
    let mut stats = ReportStats::default();
    let mut body = String::new();
    let _ = writeln!(
        body,
        "<h1>bimanual-harness report</h1>\n<p class=\"note\">Made by <code>harness report {}</code>.</p>",
        esc(&dirs
            .iter()
            .map(|d| d.display().to_string())
            .collect::<Vec<_>>()
            .join(" "))
    );

    let run_dirs: Vec<PathBuf> = inputs
        .iter()
        .filter_map(|i| {
            if let Input::Run(r) = i {
                Some(r.dir.clone())
            } else {
                None
            }
        })
        .collect();
    if !run_dirs.is_empty() {
        body.push_str("<h2>Table 1</h2>\n");
        body.push_str(&table_one(&run_dirs));
    }
    for input in &inputs {
        match input {
            Input::Run(run) => {
                stats.runs += 1;
                body.push_str(&run_section(run, opts, &mut stats, progress)?);
            }
            Input::Sweep(sweep) => {
                stats.sweeps += 1;
                body.push_str(&sweep_section(sweep, opts)?);
            }
        }
    }
    std::fs::write(
        opts.out.join("index.html"),
        page("bimanual-harness report", "", &body),
    )?;
    stats.bytes = dir_size(&opts.out);
    Ok(stats)
}

fn dir_size(dir: &Path) -> u64 {
    let Ok(rd) = std::fs::read_dir(dir) else { return 0 };
    rd.flatten()
        .map(|e| {
            if e.path().is_dir() {
                dir_size(&e.path())
            } else {
                e.metadata().map(|m| m.len()).unwrap_or(0)
            }
        })
        .sum()
}

/// Table 1 of the runs beside the paper's rows, as `harness table` renders it; a table the runs cannot make
/// (e.g. one task given twice for one row) is named instead.
fn table_one(dirs: &[PathBuf]) -> String {
    let built = (|| -> Result<String> {
        let layout = crate::config::table_layout()?;
        let measured = tables::load_measured(&layout, dirs)?;
        Ok(tables::Table::build(&layout, &measured)?.to_markdown())
    })();
    match built {
        Ok(md) => markdown_to_html(&md),
        Err(e) => format!(
            "<p class=\"bad\">No Table 1 from these runs: {}</p>\n",
            esc(&format!("{e:#}"))
        ),
    }
}

fn config_line(s: &Summary) -> String {
    let c = &s.config;
    let get = |k: &str| {
        c.get(k)
            .map(|v| v.as_str().map(str::to_string).unwrap_or_else(|| v.to_string()))
    };
    let grasp = c
        .get("control")
        .and_then(|k| k.get("grasp"))
        .and_then(|g| g.as_str())
        .map(str::to_string);
    let mut parts = vec![format!("policy <code>{}</code>", esc(&s.policy))];
    for (name, v) in [
        ("seed", get("seed")),
        ("grasp", grasp),
        ("depth corruption", get("depth_corruption")),
        ("depth repair", get("depth_repair")),
    ] {
        if let Some(v) = v {
            parts.push(format!("{name} <code>{}</code>", esc(&v)));
        }
    }
    parts.join(", ")
}

fn run_section(
    run: &Run,
    opts: &ReportOptions,
    stats: &mut ReportStats,
    progress: &mut dyn FnMut(&str),
) -> Result<String> {
    let mut h = String::new();
    let _ = writeln!(h, "<h2 id=\"{}\">Run {}</h2>", esc(&run.slug), esc(&run.label));
    let _ = writeln!(
        h,
        "<p class=\"note\"><code>{}</code>{}</p>",
        esc(&run.dir.display().to_string()),
        run.tasks
            .first()
            .map(|t| format!(": {}", config_line(&t.summary)))
            .unwrap_or_default()
    );
    h.push_str("<table><thead><tr><th>task</th><th>successes</th><th>success %</th><th>Wilson 95%</th><th>mean staged score</th><th>mean keyposes</th></tr></thead><tbody>\n");
    let run_out = opts.out.join(&run.slug);
    std::fs::create_dir_all(&run_out)?;
    for t in &run.tasks {
        let s = &t.summary;
        progress(&format!("{} {}", run.slug, s.task));
        let page_name = format!("{}.html", s.task);
        let _ = writeln!(
            h,
            "<tr data-task=\"{task}\" data-successes=\"{succ}\" data-episodes=\"{n}\"><td><a href=\"{link}\">{task}</a> ({abbr})</td><td>{succ}/{n}</td><td>{rate}</td><td>[{lo}, {hi}]</td><td>{staged:.3}</td><td>{kp:.1}</td></tr>",
            task = esc(&s.task),
            abbr = esc(&s.task_abbr),
            succ = s.successes,
            n = s.episodes,
            link = url(&Path::new(&run.slug).join(&page_name)),
            rate = pct(s.success_rate),
            lo = pct(s.wilson95[0]),
            hi = pct(s.wilson95[1]),
            staged = s.mean_staged_score,
            kp = s.mean_keyposes,
        );
        let task_page = task_page(run, t, opts, &run_out, stats)?;
        std::fs::write(run_out.join(&page_name), task_page)?;
        stats.task_pages += 1;
    }
    h.push_str("</tbody></table>\n");
    Ok(h)
}

fn task_page(
    run: &Run,
    t: &TaskRun,
    opts: &ReportOptions,
    run_out: &Path,
    stats: &mut ReportStats,
) -> Result<String> {
    let s = &t.summary;
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<p><a href=\"../index.html#{}\">← report</a></p>",
        esc(&run.slug)
    );
    let _ = writeln!(
        h,
        "<h1>{} ({}) — {}</h1>",
        esc(&s.task),
        esc(&s.task_abbr),
        esc(&run.label)
    );
    let _ = writeln!(
        h,
        "<p class=\"note\"><code>{}</code>: {}</p>",
        esc(&t.dir.display().to_string()),
        config_line(s)
    );
    let _ = writeln!(
        h,
        "<p id=\"success\" data-task=\"{}\" data-successes=\"{}\" data-episodes=\"{}\"><strong>{}/{} successes ({}%)</strong>, Wilson 95% interval [{}, {}]%; mean staged score {:.3}; mean keyposes {:.1}.</p>",
        esc(&s.task),
        s.successes,
        s.episodes,
        s.successes,
        s.episodes,
        pct(s.success_rate),
        pct(s.wilson95[0]),
        pct(s.wilson95[1]),
        s.mean_staged_score,
        s.mean_keyposes
    );
    if !s.per_variation.is_empty() {
        h.push_str(
            "<h2>Variations</h2>\n<table><thead><tr><th>variation</th><th>episodes</th><th>successes</th><th>success %</th><th>mean staged score</th></tr></thead><tbody>\n",
        );
        for (v, st) in &s.per_variation {
            let _ = writeln!(
                h,
                "<tr><td>{v}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td></tr>",
                st.episodes,
                st.successes,
                pct(st.success_rate),
                st.mean_staged_score
            );
        }
        h.push_str("</tbody></table>\n");
    }
    if !s.stage_counts.is_empty() {
        // stage_counts[k]: episodes that reached exactly k stages; a stage is reached by every episode that
        // reached it or a later one.
        h.push_str("<h2>Stages reached</h2>\n<table><thead><tr><th>stage</th><th>episodes reaching it</th><th>%</th></tr></thead><tbody>\n");
        let n = s.episodes.max(1) as f64;
        let stages = s.stage_names.len().max(s.stage_counts.len().saturating_sub(1));
        for k in 1..=stages {
            let reached: u64 = s.stage_counts.iter().skip(k).sum();
            let name = s
                .stage_names
                .get(k - 1)
                .cloned()
                .unwrap_or_else(|| format!("stage {k}"));
            let _ = writeln!(
                h,
                "<tr><td>{k}. {}</td><td>{reached}</td><td>{}</td></tr>",
                esc(&name),
                pct(reached as f64 / n)
            );
        }
        h.push_str("</tbody></table>\n");
    }
    if !s.failure_reasons.is_empty() {
        h.push_str("<h2>Failure reasons</h2>\n<table><thead><tr><th>reason</th><th>episodes</th></tr></thead><tbody>\n");
        let mut reasons: Vec<(&String, &u64)> = s.failure_reasons.iter().collect();
        reasons.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
        for (r, n) in reasons {
            let _ = writeln!(h, "<tr><td>{}</td><td>{n}</td></tr>", esc(r));
        }
        h.push_str("</tbody></table>\n");
    }
    h.push_str(&failures(t, opts, run_out, stats));
    Ok(page(&format!("{} — {}", s.task, run.label), "../", &h))
}

/// The filmstrips of the first failed episodes, replayed; a run without records says why there are none.
fn failures(t: &TaskRun, opts: &ReportOptions, run_out: &Path, stats: &mut ReportStats) -> String {
    let s = &t.summary;
    if s.successes == s.episodes || opts.failures_per_task == 0 {
        return String::new();
    }
    let mut h = String::from("<h2>Failed episodes</h2>\n");
    let run = match RecordedRun::load(&t.dir) {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(
                h,
                "<p class=\"note\">No filmstrips: {}.</p>",
                esc(&format!("{e:#}"))
            );
            return h;
        }
    };
    let mut failed: Vec<_> = run.episodes.iter().filter(|e| !e.success).collect();
    failed.sort_by_key(|e| e.episode);
    let shown: Vec<_> = failed.iter().take(opts.failures_per_task).collect();
    let _ = writeln!(
        h,
        "<p class=\"note\">{} failed episodes; the first {} by index, replayed from their records (<code>harness replay {} --episode E</code>), {} view at every keypose and at the end.</p>",
        failed.len(),
        shown.len(),
        esc(&t.dir.display().to_string()),
        esc(&opts.camera)
    );
    let frames = FrameOptions {
        dir: run_out.join(&s.task),
        cameras: vec![opts.camera.clone()],
        size: opts.thumbnail,
    };
    let mut replayer = match Replayer::new(&run, Some(frames.clone()), None) {
        Ok(r) => r,
        Err(e) => {
            let _ = writeln!(
                h,
                "<p class=\"bad\">The episodes could not be replayed: {}</p>",
                esc(&format!("{e:#}"))
            );
            return h;
        }
    };
    for rec in shown {
        let _ = writeln!(
            h,
            "<h3 id=\"ep{0}\">Episode {0}</h3>\n<p>seed {1}, variation {2}, {3} keyposes, stages reached {4}: {5}</p>",
            rec.episode,
            rec.seed,
            rec.variation,
            rec.keyposes,
            rec.stage,
            esc(rec.failure_reason.as_deref().unwrap_or("failure"))
        );
        for dir in &opts.recordings {
            let rrd = crate::recording::episode_path(dir, &s.task, rec.episode);
            if rrd.exists() {
                let _ = writeln!(
                    h,
                    "<p>Rerun recording: <a href=\"{}\">{}</a></p>",
                    url(&relative(run_out, &rrd)),
                    esc(&rrd.display().to_string())
                );
            }
        }
        let ep_dir = crate::replay::episode_frame_dir(&frames.dir, rec.episode);
        match replayer.replay(rec, Some(&ep_dir)) {
            Err(e) => {
                let _ = writeln!(
                    h,
                    "<p class=\"bad\">Replay failed: {}</p>",
                    esc(&format!("{e:#}"))
                );
            }
            Ok(r) => {
                match &r.divergence {
                    None => h.push_str("<p class=\"ok\">The replay reproduces the record.</p>\n"),
                    Some(d) => {
                        stats.diverged += 1;
                        let _ = writeln!(
                            h,
                            "<p class=\"bad\">The replay parts from the record: {}</p>",
                            esc(&d.to_string())
                        );
                    }
                }
                h.push_str("<div class=\"strip\">\n");
                for f in &r.frames {
                    let rel = relative(run_out, &f.path);
                    let caption = match f.keypose {
                        Some(k) => keypose_caption(rec, k),
                        None => "end".to_string(),
                    };
                    let _ = writeln!(
                        h,
                        "<figure><img src=\"{}\" width=\"{w}\" height=\"{w}\" alt=\"{} episode {} {}\"><figcaption>{caption}</figcaption></figure>",
                        url(&rel),
                        esc(&s.task),
                        rec.episode,
                        esc(&frame_name(f.keypose, &f.camera)),
                        w = opts.thumbnail
                    );
                    stats.images += 1;
                }
                h.push_str("</div>\n");
                stats.filmstrips += 1;
            }
        }
    }
    h
}

/// Under the view before keypose k: what the policy then commanded and what became of it.
fn keypose_caption(rec: &crate::replay::RecordedEpisode, k: u32) -> String {
    let Some(kp) = rec.log.get(k as usize) else {
        return format!("kp {k}");
    };
    let grip = |open: bool| if open { "open" } else { "close" };
    let mut c = format!(
        "kp {k}: L {} R {}",
        grip(kp.action.left.gripper_open),
        grip(kp.action.right.gripper_open)
    );
    for (i, arm) in ["L", "R"].iter().enumerate() {
        if kp.outcome.rejected[i].is_some() {
            let _ = write!(c, "<br><span class=\"rejected\">{arm} rejected</span>");
        } else if !kp.outcome.reached[i] {
            let _ = write!(c, "<br>{arm} {:.0} mm off", 1000.0 * kp.outcome.pos_err[i]);
        }
    }
    c
}

fn sweep_section(sweep: &Sweep, opts: &ReportOptions) -> Result<String> {
    let mut h = String::new();
    let label = sweep
        .report
        .get("label")
        .and_then(|v| v.as_str())
        .unwrap_or("sweep");
    let _ = writeln!(
        h,
        "<h2 id=\"{}\">Sweep {}</h2>\n<p class=\"note\"><code>{}</code></p>",
        esc(&sweep.slug),
        esc(label),
        esc(&sweep.dir.display().to_string())
    );
    let assets = opts.out.join(&sweep.slug);
    std::fs::create_dir_all(&assets)?;
    for plot in ["robustness.png", "robustness.svg"] {
        let src = sweep.dir.join(plot);
        if src.exists() {
            std::fs::copy(&src, assets.join(plot))
                .with_context(|| format!("cannot copy {}", src.display()))?;
        }
    }
    if assets.join("robustness.png").exists() {
        let _ = writeln!(
            h,
            "<p><a href=\"{0}/robustness.svg\"><img class=\"plot\" src=\"{0}/robustness.png\" alt=\"robustness plot of {1}\"></a></p>",
            url(Path::new(&sweep.slug)),
            esc(label)
        );
    }
    match std::fs::read_to_string(sweep.dir.join("robustness.md")) {
        Ok(md) => h.push_str(&markdown_to_html(&md)),
        Err(_) => h.push_str("<p class=\"note\">No robustness.md in this sweep directory.</p>\n"),
    }
    Ok(h)
}
