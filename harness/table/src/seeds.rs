//! Several run directories of one row and task that differ only in the seed: their per-seed rates are
//! averaged into one cell, shown as mean ± sample standard deviation (n − 1, as papers report it).

use std::path::{Path, PathBuf};

use anyhow::{bail, Result};

/// The config.json fields (as a summary's `config` carries them) that seeds of one cell may differ in: the
/// seed itself, and the worker count, which changes no outcome (`records::RunConfig`).
pub const SEED_FREE_FIELDS: &[&str] = &["seed", "workers"];

/// One seed's value in a cell.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedValue {
    /// The run's seed (`config.seed` of its summary); None for a summary that does not record it.
    pub seed: Option<u64>,
    /// 100 × success rate (or staged score) of this seed's run.
    pub pct: f64,
    pub episodes: u64,
    pub source: PathBuf,
}

pub fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// Sample standard deviation (n − 1 in the denominator); None for fewer than two values.
pub fn sample_std(v: &[f64]) -> Option<f64> {
    (v.len() >= 2).then(|| {
        let m = mean(v);
        (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    })
}

/// The seeds of a cell, in the order given (None when one is unknown).
pub fn seeds_of(values: &[SeedValue]) -> Option<Vec<u64>> {
    values.iter().map(|v| v.seed).collect()
}

/// The per-seed averages over `cells` (one entry per task, each with its seeds), sorted by seed, when every
/// cell holds the same two or more known seeds; None otherwise (then an average has no ±).
pub fn seed_averages(cells: &[&[SeedValue]]) -> Option<Vec<(u64, f64)>> {
    let first = cells.first()?;
    let mut seeds = seeds_of(first)?;
    seeds.sort_unstable();
    if seeds.len() < 2 {
        return None;
    }
    for c in cells {
        let mut s = seeds_of(c)?;
        s.sort_unstable();
        if s != seeds {
            return None;
        }
    }
    Some(
        seeds
            .iter()
            .map(|&seed| {
                (
                    seed,
                    mean(
                        &cells
                            .iter()
                            .map(|c| c.iter().find(|v| v.seed == Some(seed)).map_or(0.0, |v| v.pct))
                            .collect::<Vec<_>>(),
                    ),
                )
            })
            .collect(),
    )
}

/// Refuses a second run of one row and task unless the two differ in the seed alone: both must record a
/// seed, the seeds must differ, and their configurations must agree but for [`SEED_FREE_FIELDS`] (a field
/// that differs is named with both values).
pub fn check_same_run_but_seed(
    row: &str,
    task: &str,
    a: (Option<u64>, &serde_json::Value, &Path),
    b: (Option<u64>, &serde_json::Value, &Path),
) -> Result<()> {
    let (pa, pb) = (a.2.display(), b.2.display());
    match (a.0, b.0) {
        (Some(x), Some(y)) if x == y => bail!("row '{row}' has task {task} twice with seed {x}: {pa} and {pb}; give each seed once"),
        (Some(_), Some(_)) => {}
        _ => bail!("row '{row}' has task {task} twice: {pa} and {pb}, and runs without a recorded seed (the summary's config.seed) cannot be averaged"),
    }
    let diff = leaf_diff(a.1, b.1, "");
    if !diff.is_empty() {
        bail!(
            "row '{row}' has task {task} from runs that differ in more than the seed: {pa} and {pb} differ in {}; only runs that differ in the seed alone are averaged (give the other run its own --label)",
            diff.join("; ")
        );
    }
    Ok(())
}

/// The fields in which two configurations differ, in the form of `records::config_diff` (`name: a → b`,
/// `absent` for a missing field) but down to the leaves of nested objects (`control.grasp: "physical" →
/// "rlbench"`), leaving out [`SEED_FREE_FIELDS`] at the top level.
pub fn leaf_diff(a: &serde_json::Value, b: &serde_json::Value, prefix: &str) -> Vec<String> {
    let (Some(oa), Some(ob)) = (a.as_object(), b.as_object()) else {
        return if a == b {
            Vec::new()
        } else {
            vec![format!(
                "{}: {a} → {b}",
                if prefix.is_empty() { "config" } else { prefix }
            )]
        };
    };
    let keys: std::collections::BTreeSet<&String> = oa.keys().chain(ob.keys()).collect();
    let mut out = Vec::new();
    for k in keys {
        if prefix.is_empty() && SEED_FREE_FIELDS.contains(&k.as_str()) {
            continue;
        }
        let name = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match (oa.get(k), ob.get(k)) {
            (Some(x), Some(y)) if x.is_object() && y.is_object() => out.extend(leaf_diff(x, y, &name)),
            (x, y) if x != y => {
                let show =
                    |v: Option<&serde_json::Value>| v.map_or_else(|| "absent".to_string(), |v| v.to_string());
                out.push(format!("{name}: {} → {}", show(x), show(y)));
            }
            _ => {}
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_std_divides_by_n_minus_one() {
        assert_eq!(sample_std(&[1.0]), None);
        // Mean 2, squared deviations 1 + 0 + 1 = 2, over n − 1 = 2: 1.
        assert_eq!(sample_std(&[1.0, 2.0, 3.0]), Some(1.0));
        assert_eq!(sample_std(&[50.0, 50.0]), Some(0.0));
    }

    #[test]
    fn leaf_diff_names_nested_fields_and_ignores_the_seed_and_workers() {
        let a = serde_json::json!({"seed": 1, "workers": 2, "max_keyposes": 25, "control": {"grasp": "physical", "tick_steps": 10}});
        let b = serde_json::json!({"seed": 2, "workers": 1, "max_keyposes": 25, "control": {"grasp": "rlbench", "tick_steps": 10}, "shard": "1/2"});
        assert_eq!(
            leaf_diff(&a, &b, ""),
            [
                "control.grasp: \"physical\" → \"rlbench\"",
                "shard: absent → \"1/2\""
            ]
        );
        assert!(leaf_diff(&a, &a, "").is_empty());
    }

    #[test]
    fn seed_averages_need_the_same_seeds_everywhere() {
        let v = |seed, pct| SeedValue {
            seed: Some(seed),
            pct,
            episodes: 4,
            source: PathBuf::new(),
        };
        let (a, b) = ([v(1, 100.0), v(2, 50.0)], [v(2, 0.0), v(1, 50.0)]);
        assert_eq!(seed_averages(&[&a, &b]), Some(vec![(1, 75.0), (2, 25.0)]));
        let c = [v(1, 100.0), v(3, 50.0)];
        assert_eq!(seed_averages(&[&a, &c]), None);
        assert_eq!(seed_averages(&[&a[..1]]), None, "one seed has no spread");
    }
}
