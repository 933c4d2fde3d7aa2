//! `harness merge DIR... --out DIR`: joins the run directories of `--shard K/N` runs (or any runs of one
//! configuration whose episodes do not overlap) into one run directory, as if one unsharded run had made
//! it: config.json without the shard, episodes.jsonl in episode order (each record's line exactly as its
//! shard wrote it), summary.json computed from those records. Only timings can differ from an unsharded
//! run's. The inputs are read, never written, and need no lock; `--out` is locked while it is written.
//!
//! Refused, with the problem named: inputs of different configurations (which fields), episodes missing
//! (which, and which shard is absent or unfinished) or held twice (overlapping shards), an `--out` that
//! holds anything but an earlier merge of the same run. Directories of `run --task all` merge task by task,
//! with the combined summary.json rebuilt.

use crate::lock::{DirLock, LOCK_FILE};
use crate::provenance::Versions;
use crate::{
    config_diff, write_atomic, EpisodeRecord, Provenance, RunAllSummary, RunConfig, Shard, Summary,
    IDENTITY_EXCEPT,
};
use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

pub const MERGE_FILE: &str = "merge.json";

#[derive(Clone, Debug)]
pub struct MergeOptions {
    /// The run's episode count (default: the `episodes` of the inputs' summaries, which must agree).
    pub episodes: Option<u64>,
    /// Row label of the merged summary (default: the first input's).
    pub label: Option<String>,
    /// The simulator's versions for the merged summaries' provenance, asked when the first is written (after
    /// the inputs are checked); the caller's, since this crate does not link the simulator.
    pub versions: fn() -> Result<Versions>,
}

/// One merged task.
#[derive(Debug)]
pub struct MergedTask {
    pub summary: Summary,
    pub out: PathBuf,
    pub inputs: usize,
}

/// One input run directory of one task, as read.
struct Input {
    dir: PathBuf,
    config: RunConfig,
    config_json: Value,
    /// Each record's line as written, with the record, by episode.
    records: BTreeMap<u64, (String, EpisodeRecord)>,
    summary: Option<Value>,
}

fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{} is not valid JSON", path.display()))
}

impl Input {
    fn load(dir: &Path) -> Result<Input> {
        let config_json = read_json(&dir.join("config.json"))?;
        let config: RunConfig = serde_json::from_value(config_json.clone())
            .with_context(|| format!("{} is not a run configuration", dir.join("config.json").display()))?;
        let path = dir.join("episodes.jsonl");
        let bytes = if path.exists() {
            std::fs::read(&path).with_context(|| format!("cannot read {}", path.display()))?
        } else {
            Vec::new()
        };
        // A trailing partial line is an episode being written (or a killed run's): not finished, so left out.
        let complete = bytes
            .iter()
            .rposition(|&b| b == b'\n')
            .map(|i| i + 1)
            .unwrap_or(0);
        let text = std::str::from_utf8(&bytes[..complete])
            .with_context(|| format!("{} is not UTF-8", path.display()))?;
        let mut records = BTreeMap::new();
        for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
            let r: EpisodeRecord = serde_json::from_str(line)
                .with_context(|| format!("{} line {} is not an episode record", path.display(), i + 1))?;
            let ep = r.episode;
            if records.insert(ep, (line.to_string(), r)).is_some() {
                bail!("{} records episode {ep} twice (line {}); the file was edited by hand, or two runs wrote into it at once", path.display(), i + 1);
            }
        }
        let summary_path = dir.join("summary.json");
        let summary = if summary_path.exists() {
            Some(read_json(&summary_path)?)
        } else {
            None
        };
        Ok(Input {
            dir: dir.to_path_buf(),
            config,
            config_json,
            records,
            summary,
        })
    }

    fn name(&self) -> String {
        match self.config.shard {
            Some(s) => format!("{} (shard {s})", self.dir.display()),
            None => format!("{} (unsharded)", self.dir.display()),
        }
    }

    fn summary_field(&self, name: &str) -> Option<&Value> {
        self.summary.as_ref()?.get(name)
    }
}

/// `0–4, 7, 9–12`, at most 20 items.
pub fn format_indices(v: &[u64]) -> String {
    let mut runs: Vec<(u64, u64)> = Vec::new();
    for &i in v {
        match runs.last_mut() {
            Some((_, end)) if *end + 1 == i => *end = i,
            _ => runs.push((i, i)),
        }
    }
    let mut parts: Vec<String> = runs
        .iter()
        .take(20)
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}–{b}")
            }
        })
        .collect();
    if runs.len() > 20 {
        parts.push(format!("… ({} in all)", v.len()));
    }
    parts.join(", ")
}

/// What one task's merge will write, checked in full before anything is written.
struct Plan {
    inputs: Vec<Input>,
    episodes: u64,
    /// (input, episode) in episode order.
    order: Vec<(usize, u64)>,
    out: PathBuf,
    label: Option<String>,
    versions: fn() -> Result<Versions>,
}

fn plan_task(dirs: &[PathBuf], out: &Path, opts: &MergeOptions) -> Result<Plan> {
    let inputs: Vec<Input> = dirs.iter().map(|d| Input::load(d)).collect::<Result<_>>()?;
    let first = &inputs[0];
    // One configuration: everything but the shard.
    let mut differ = Vec::new();
    for other in &inputs[1..] {
        let diff = config_diff(&first.config_json, &other.config_json, IDENTITY_EXCEPT);
        if !diff.is_empty() {
            differ.push(format!(
                "{} differs from {} in {}",
                other.dir.display(),
                first.dir.display(),
                diff.join("; ")
            ));
        }
    }
    if !differ.is_empty() {
        bail!(
            "the inputs are not parts of one run (different configurations): {}",
            differ.join(". ")
        );
    }
    let episodes = match opts.episodes {
        Some(n) => n,
        None => {
            let mut counts = Vec::new();
            for i in &inputs {
                let Some(n) = i
                    .summary_field("config")
                    .and_then(|c| c.get("episodes"))
                    .and_then(Value::as_u64)
                else {
                    bail!("{} has no summary.json with the run's episode count: its run has not finished (rerun its command to resume it), or pass --episodes N", i.name());
                };
                counts.push((i, n));
            }
            if counts.iter().any(|(_, n)| *n != counts[0].1) {
                let list: Vec<String> = counts
                    .iter()
                    .map(|(i, n)| format!("{}: {n}", i.dir.display()))
                    .collect();
                bail!("the inputs were run with different --episodes ({}); pass --episodes N to merge episodes 0..N", list.join(", "));
            }
            counts[0].1
        }
    };
    if episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    // Every episode exactly once.
    let mut owners: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (k, i) in inputs.iter().enumerate() {
        for &e in i.records.keys().filter(|&&e| e < episodes) {
            owners.entry(e).or_default().push(k);
        }
    }
    let mut problems = Vec::new();
    let doubled: Vec<u64> = owners
        .iter()
        .filter(|(_, o)| o.len() > 1)
        .map(|(&e, _)| e)
        .collect();
    if !doubled.is_empty() {
        let mut pairs: BTreeMap<Vec<usize>, Vec<u64>> = BTreeMap::new();
        for &e in &doubled {
            pairs.entry(owners[&e].clone()).or_default().push(e);
        }
        let detail: Vec<String> = pairs
            .iter()
            .map(|(o, eps)| {
                format!(
                    "{} in {}",
                    format_indices(eps),
                    o.iter()
                        .map(|&k| inputs[k].name())
                        .collect::<Vec<_>>()
                        .join(" and ")
                )
            })
            .collect();
        problems.push(format!(
            "{} episode(s) are held by more than one input (overlapping shards, or one given twice): {}",
            doubled.len(),
            detail.join("; ")
        ));
    }
    let missing: Vec<u64> = (0..episodes).filter(|e| !owners.contains_key(e)).collect();
    if !missing.is_empty() {
        let mut why = Vec::new();
        let counts: BTreeSet<u64> = inputs
            .iter()
            .filter_map(|i| i.config.shard.map(|s| s.count))
            .collect();
        if counts.len() == 1 && inputs.iter().all(|i| i.config.shard.is_some()) {
            let n = *counts.iter().next().unwrap();
            let have: BTreeSet<u64> = inputs
                .iter()
                .filter_map(|i| i.config.shard.map(|s| s.index))
                .collect();
            let absent: Vec<String> = (1..=n)
                .filter(|k| !have.contains(k))
                .map(|k| Shard { index: k, count: n }.to_string())
                .collect();
            if !absent.is_empty() {
                why.push(format!("shard(s) {} not among the inputs", absent.join(", ")));
            }
        }
        for i in &inputs {
            if let Some(s) = i.config.shard {
                let lacks: Vec<u64> = s
                    .episodes(episodes)
                    .filter(|e| !i.records.contains_key(e))
                    .collect();
                if !lacks.is_empty() {
                    let busy = if DirLock::check_free(&i.dir).is_err() {
                        ", and a process is still running in it"
                    } else {
                        ""
                    };
                    why.push(format!(
                        "{} lacks its episode(s) {}: not finished{busy} (rerun its command to resume it)",
                        i.name(),
                        format_indices(&lacks)
                    ));
                }
            }
        }
        let why = if why.is_empty() {
            String::new()
        } else {
            format!(" ({})", why.join("; "))
        };
        problems.push(format!(
            "{} of the run's {episodes} episode(s) are missing: {}{why}",
            missing.len(),
            format_indices(&missing)
        ));
    }
    if !problems.is_empty() {
        bail!("cannot merge {}: {}", inputs[0].config.task, problems.join(". "));
    }
    let order = owners.iter().map(|(&e, o)| (o[0], e)).collect();
    Ok(Plan {
        inputs,
        episodes,
        order,
        out: out.to_path_buf(),
        label: opts.label.clone(),
        versions: opts.versions,
    })
}

/// Refuses an `--out` that holds anything but an earlier merge of the same configuration (whose episodes the
/// new merge holds too), or that is one of the inputs.
fn check_out(out: &Path, config: Option<&Value>, episodes: &BTreeSet<u64>, inputs: &[PathBuf]) -> Result<()> {
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    if inputs.iter().any(|i| canon(i) == canon(out)) {
        bail!(
            "--out {} is one of the inputs; merge writes a directory of its own",
            out.display()
        );
    }
    let Ok(entries) = std::fs::read_dir(out) else {
        return Ok(());
    };
    let names: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n != LOCK_FILE)
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    let refuse = |why: String| -> Result<()> {
        bail!("--out {} already holds {why}; merge writes a directory of its own: choose a new --out or delete that one", out.display())
    };
    if !names.iter().any(|n| n == MERGE_FILE) {
        let mut shown = names.clone();
        shown.sort();
        return refuse(format!("something else ({})", shown.join(", ")));
    }
    if let Some(ours) = config {
        let theirs = read_json(&out.join("config.json")).unwrap_or(Value::Null);
        let diff = config_diff(&theirs, ours, &[]);
        if !diff.is_empty() {
            return refuse(format!("a merge of another configuration ({})", diff.join("; ")));
        }
        let path = out.join("episodes.jsonl");
        let text = std::fs::read_to_string(&path).unwrap_or_default();
        for line in text.lines().filter(|l| !l.trim().is_empty()) {
            let e = serde_json::from_str::<Value>(line)
                .ok()
                .and_then(|v| v.get("episode").and_then(Value::as_u64));
            if !e.is_some_and(|e| episodes.contains(&e)) {
                return refuse(format!(
                    "a merge with episodes this one lacks (episode {}; extended by a later run?)",
                    e.map(|e| e.to_string()).unwrap_or("?".into())
                ));
            }
        }
    }
    Ok(())
}

fn merged_config(p: &Plan) -> RunConfig {
    let mut c = p.inputs[0].config.clone();
    c.shard = None;
    c
}

fn write_plan(p: Plan, lock: DirLock) -> Result<MergedTask> {
    let started = std::time::SystemTime::now();
    let config = merged_config(&p);
    let out = lock.dir().to_path_buf();
    let mut lines = String::new();
    let mut records = Vec::with_capacity(p.order.len());
    for &(k, e) in &p.order {
        let (line, r) = &p.inputs[k].records[&e];
        lines.push_str(line);
        lines.push('\n');
        records.push(r.clone());
    }
    let tmp = out.join("episodes.jsonl.tmp");
    std::fs::write(&tmp, &lines).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, out.join("episodes.jsonl"))
        .with_context(|| format!("cannot write {}", out.join("episodes.jsonl").display()))?;
    write_atomic(&out.join("config.json"), &serde_json::to_string_pretty(&config)?)?;
    // The summary's `config` as an unsharded run writes it: the configuration, the run's episode count,
    // the worker count when the inputs agree on it, and the other facts the first input recorded.
    let mut full = p.inputs[0]
        .summary_field("config")
        .cloned()
        .filter(Value::is_object)
        .unwrap_or_else(|| serde_json::json!({}));
    let obj = full.as_object_mut().expect("an object");
    for (k, v) in serde_json::to_value(&config)?
        .as_object()
        .expect("a struct")
        .iter()
    {
        obj.insert(k.clone(), v.clone());
    }
    obj.remove("shard");
    obj.insert("episodes".into(), p.episodes.into());
    let workers: BTreeSet<String> = p
        .inputs
        .iter()
        .map(|i| {
            i.summary_field("config")
                .and_then(|c| c.get("workers"))
                .map(|w| w.to_string())
                .unwrap_or_default()
        })
        .collect();
    if workers.len() > 1 {
        obj.remove("workers");
    }
    let abbr = p
        .inputs
        .iter()
        .find_map(|i| i.summary_field("task_abbr").and_then(Value::as_str))
        .unwrap_or("")
        .to_string();
    let metadata = p
        .inputs
        .iter()
        .find_map(|i| {
            i.summary_field("policy_metadata")
                .filter(|m| !m.is_null())
                .cloned()
        })
        .unwrap_or(Value::Null);
    let mut summary = Summary::from_records(&records, &config, &abbr, full, metadata);
    summary.label = p
        .label
        .clone()
        .or_else(|| {
            p.inputs
                .iter()
                .find_map(|i| i.summary_field("label").and_then(Value::as_str).map(String::from))
        })
        .unwrap_or_else(|| config.policy.clone());
    summary.stage_names = p
        .inputs
        .iter()
        .find_map(|i| {
            i.summary_field("stage_names")
                .and_then(|v| serde_json::from_value::<Vec<String>>(v.clone()).ok())
                .filter(|v| !v.is_empty())
        })
        .unwrap_or_default();
    let mut provenance = Provenance::collect(started, (p.versions)()?);
    provenance.parts = p
        .inputs
        .iter()
        .filter_map(|i| {
            i.summary_field("provenance")
                .and_then(|v| serde_json::from_value(v.clone()).ok())
        })
        .collect();
    summary.provenance = Some(provenance);
    write_atomic(
        &out.join("summary.json"),
        &serde_json::to_string_pretty(&summary)?,
    )?;
    let provenance: Vec<Value> = p
        .inputs
        .iter()
        .map(|i| serde_json::json!({ "dir": i.dir.display().to_string(), "shard": i.config.shard, "episodes": p.order.iter().filter(|(k, _)| p.inputs[*k].dir == i.dir).count() }))
        .collect();
    write_atomic(
        &out.join(MERGE_FILE),
        &serde_json::to_string_pretty(&serde_json::json!({ "episodes": p.episodes, "inputs": provenance }))?,
    )?;
    Ok(MergedTask {
        summary,
        out: p.out,
        inputs: p.inputs.len(),
    })
}

/// Whether `dir` is one task's run directory (else it may be a `run --task all` directory).
fn is_task_dir(dir: &Path) -> bool {
    dir.join("config.json").is_file()
}

/// The tasks of a `run --task all` directory: its subdirectories holding a run, in the order of its
/// combined summary where it has one.
fn tasks_of(dir: &Path) -> Result<Vec<String>> {
    let mut found: Vec<String> = std::fs::read_dir(dir)
        .with_context(|| format!("cannot read {}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter(|e| is_task_dir(&e.path()))
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    found.sort();
    let listed: Vec<String> = read_json(&dir.join("summary.json"))
        .ok()
        .and_then(|s| {
            s.get("tasks").and_then(Value::as_array).map(|t| {
                t.iter()
                    .filter_map(|t| t.get("task").and_then(Value::as_str).map(String::from))
                    .collect()
            })
        })
        .unwrap_or_default();
    let mut order: Vec<String> = listed.into_iter().filter(|t| found.contains(t)).collect();
    order.extend(
        found
            .into_iter()
            .filter(|t| !order.contains(t))
            .collect::<Vec<_>>(),
    );
    Ok(order)
}

/// Merges `inputs` into `out` (see the module docs); returns one entry per task merged.
pub fn merge(inputs: &[PathBuf], out: &Path, opts: &MergeOptions) -> Result<Vec<MergedTask>> {
    if inputs.is_empty() {
        bail!("name the run directories to merge");
    }
    for i in inputs {
        if !i.is_dir() {
            bail!("{} is not a directory", i.display());
        }
    }
    let task_dirs: Vec<bool> = inputs.iter().map(|i| is_task_dir(i)).collect();
    if task_dirs.iter().all(|&t| t) {
        let plan = plan_task(inputs, out, opts)?;
        let indices: BTreeSet<u64> = plan.order.iter().map(|&(_, e)| e).collect();
        check_out(
            out,
            Some(&serde_json::to_value(merged_config(&plan))?),
            &indices,
            inputs,
        )?;
        let lock = DirLock::acquire(out)?;
        return Ok(vec![write_plan(plan, lock)?]);
    }
    if let Some(k) = task_dirs.iter().position(|&t| t) {
        bail!(
            "{} is one task's run directory but {} is not; merge the shards of one task, or the directories of `run --task all` runs",
            inputs[k].display(),
            inputs[task_dirs.iter().position(|&t| !t).unwrap()].display()
        );
    }
    // `run --task all` directories: task by task.
    let per_input: Vec<Vec<String>> = inputs.iter().map(|i| tasks_of(i)).collect::<Result<_>>()?;
    let mut tasks: Vec<String> = Vec::new();
    for t in per_input.iter().flatten() {
        if !tasks.contains(t) {
            tasks.push(t.clone());
        }
    }
    if tasks.is_empty() {
        bail!(
            "{} is not a run directory (no config.json, and no task directories of `run --task all`)",
            inputs[0].display()
        );
    }
    let mut plans = Vec::new();
    for t in &tasks {
        if let Some(k) = per_input.iter().position(|ts| !ts.contains(t)) {
            bail!("cannot merge {t}: {} has no {t}/ run (its `run --task all` has not reached that task; rerun its command to resume it)", inputs[k].display());
        }
        let dirs: Vec<PathBuf> = inputs.iter().map(|i| i.join(t)).collect();
        plans.push(plan_task(&dirs, &out.join(t), opts)?);
    }
    // The top level may hold an earlier merge's combined summary and task directories, nothing else.
    if let Ok(entries) = std::fs::read_dir(out) {
        let extra: Vec<String> = entries
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| ![LOCK_FILE, MERGE_FILE, "summary.json"].contains(&n.as_str()) && !tasks.contains(n))
            .collect();
        let has_any = out.join("summary.json").exists() || tasks.iter().any(|t| out.join(t).exists());
        if !extra.is_empty() || (has_any && !out.join(MERGE_FILE).exists()) {
            bail!("--out {} already holds something else; merge writes a directory of its own: choose a new --out or delete that one", out.display());
        }
    }
    for p in &plans {
        let indices: BTreeSet<u64> = p.order.iter().map(|&(_, e)| e).collect();
        let dirs: Vec<PathBuf> = p.inputs.iter().map(|i| i.dir.clone()).collect();
        check_out(
            &p.out,
            Some(&serde_json::to_value(merged_config(p))?),
            &indices,
            &dirs,
        )?;
    }
    let top = DirLock::acquire(out)?;
    let locks: Vec<DirLock> = plans
        .iter()
        .map(|p| DirLock::acquire(&p.out))
        .collect::<Result<_>>()?;
    let first_top = read_json(&inputs[0].join("summary.json")).ok();
    let merged: Vec<MergedTask> = plans
        .into_iter()
        .zip(locks)
        .map(|(p, l)| write_plan(p, l))
        .collect::<Result<_>>()?;
    let policy = merged[0].summary.policy.clone();
    let label = opts
        .label
        .clone()
        .or_else(|| {
            first_top
                .as_ref()
                .and_then(|s| s.get("label").and_then(Value::as_str).map(String::from))
        })
        .unwrap_or_else(|| policy.clone());
    let all = RunAllSummary {
        policy,
        label,
        tasks: merged.iter().map(|m| m.summary.clone()).collect(),
    };
    write_atomic(
        &top.dir().join("summary.json"),
        &serde_json::to_string_pretty(&all)?,
    )?;
    let dirs: Vec<String> = inputs.iter().map(|i| i.display().to_string()).collect();
    write_atomic(
        &top.dir().join(MERGE_FILE),
        &serde_json::to_string_pretty(&serde_json::json!({ "tasks": tasks, "inputs": dirs }))?,
    )?;
    Ok(merged)
}
