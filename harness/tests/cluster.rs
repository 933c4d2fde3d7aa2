//! The cluster scripts: `bash -n`, a dry run of the SLURM array job with `sbatch` and `srun` replaced by
//! recording stubs on PATH (no cluster here: the stub `srun` runs its command, so the array tasks and the
//! dependent merge job run for real, one after another), and the one-machine script end to end.

use serde_json::Value;
use std::os::unix::fs::PermissionsExt;
use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::root;

fn script(name: &str) -> PathBuf {
    root().join("harness/cluster").join(name)
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap()
}

fn stub(dir: &Path, name: &str, body: &str) {
    let p = dir.join(name);
    std::fs::write(&p, format!("#!/usr/bin/env bash\nset -eu\n{body}")).unwrap();
    std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o755)).unwrap();
}

/// One call per line, arguments separated by a unit separator.
fn calls(log: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .map(|l| l.split('\u{1f}').map(String::from).collect())
        .collect()
}

fn path_with(bin: &Path) -> String {
    format!("{}:{}", bin.display(), std::env::var("PATH").unwrap_or_default())
}

#[test]
fn the_scripts_parse() {
    for name in ["slurm_eval.sh", "local_shards.sh"] {
        let o = Command::new("bash").arg("-n").arg(script(name)).output().unwrap();
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let text = std::fs::read_to_string(script("slurm_eval.sh")).unwrap();
    for line in [
        "#SBATCH --job-name=",
        "#SBATCH --cpus-per-task=",
        "#SBATCH --time=",
    ] {
        assert!(text.contains(line), "the sbatch header lacks {line}");
    }
}

#[test]
fn slurm_dry_run_submits_an_array_of_shards_and_a_dependent_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let bin = tmp.path().join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let (sbatch_log, srun_log) = (tmp.path().join("sbatch.log"), tmp.path().join("srun.log"));
    // sbatch: records its arguments, prints a job id as --parsable does (JOBID;CLUSTER), runs nothing.
    stub(
        &bin,
        "sbatch",
        &format!(
            "(IFS=$'\\x1f'; echo \"$*\") >> {log}\nn=$(wc -l < {log})\necho \"$((4000 + n));testcluster\"\n",
            log = sbatch_log.display()
        ),
    );
    // srun: records its arguments, then runs the command (one node: this one).
    stub(
        &bin,
        "srun",
        &format!(
            "(IFS=$'\\x1f'; echo \"$*\") >> {log}\nexec \"$@\"\n",
            log = srun_log.display()
        ),
    );
    let out = tmp.path().join("eval");
    let run_args = ["--task", "lift_ball", "--episodes", "5", "--seed", "2"];
    let o = Command::new("bash")
        .arg(script("slurm_eval.sh"))
        .args([
            "--shards",
            "3",
            "--out",
            out.to_str().unwrap(),
            "--sbatch",
            "--partition=cpu --account=lab",
            "--",
        ])
        .args(run_args)
        .env("PATH", path_with(&bin))
        .env("HARNESS", env!("CARGO_BIN_EXE_harness"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("array job 4001") && stdout.contains("merge job 4002"),
        "{stdout}"
    );
    let submitted = calls(&sbatch_log);
    assert_eq!(submitted.len(), 2, "{submitted:?}");
    let (array, merge) = (&submitted[0], &submitted[1]);
    let has = |c: &[String], a: &str| c.iter().any(|x| x == a);
    assert!(
        has(array, "--array=1-3")
            && has(array, "--parsable")
            && has(array, "--partition=cpu")
            && has(array, "--account=lab"),
        "{array:?}"
    );
    assert!(
        has(merge, "--dependency=afterok:4001") && has(merge, "--partition=cpu"),
        "{merge:?}"
    );
    // Everything after the script path is what the job runs the script with.
    let job_args = |c: &[String]| -> Vec<String> {
        let at = c
            .iter()
            .position(|x| x.ends_with("slurm_eval.sh"))
            .expect("the script is submitted");
        assert!(
            Path::new(&c[at]).is_absolute(),
            "sbatch spools the script: it must be named absolutely"
        );
        c[at..].to_vec()
    };
    // The array tasks, as SLURM would start them (here one after another).
    for k in 1..=3 {
        let a = job_args(array);
        let o = Command::new("bash")
            .args(&a)
            .env("PATH", path_with(&bin))
            .env("SLURM_ARRAY_JOB_ID", "4001")
            .env("SLURM_ARRAY_TASK_ID", k.to_string())
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_MAX", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .current_dir(tmp.path())
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "array task {k}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    let steps = calls(&srun_log);
    assert_eq!(steps.len(), 3);
    for (k, step) in steps.iter().enumerate() {
        let shard = format!("{}/3", k + 1);
        let dir = format!("{}/shard-{}", out.display(), k + 1);
        assert_eq!(step[0], env!("CARGO_BIN_EXE_harness"));
        assert_eq!(step[1], "run");
        assert!(
            step.windows(2).any(|w| w[0] == "--shard" && w[1] == shard),
            "{step:?}"
        );
        assert!(
            step.windows(2).any(|w| w[0] == "--out" && w[1] == dir),
            "{step:?}"
        );
        assert!(
            step.windows(2).any(|w| w[0] == "--workers" && w[1] == "1"),
            "{step:?}"
        );
        assert!(run_args.iter().all(|a| step.contains(&a.to_string())), "{step:?}");
    }
    // The merge job, once the array succeeded.
    let o = Command::new("bash")
        .args(job_args(merge))
        .env("PATH", path_with(&bin))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "merge job: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let s = json(&out.join("merged/summary.json"));
    assert_eq!(s["episodes"], 5);
    assert_eq!(s["config"]["seed"], 2);
    assert!(s["config"].get("shard").is_none());

    // --only resubmits some shards (SLURM_ARRAY_TASK_COUNT is then the resubmission's size, not N).
    std::fs::remove_file(&sbatch_log).unwrap();
    let o = Command::new("bash")
        .arg(script("slurm_eval.sh"))
        .args([
            "--shards",
            "3",
            "--only",
            "2",
            "--out",
            out.to_str().unwrap(),
            "--",
        ])
        .args(run_args)
        .env("PATH", path_with(&bin))
        .env("HARNESS", env!("CARGO_BIN_EXE_harness"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let submitted = calls(&sbatch_log);
    assert!(
        submitted[0].contains(&"--array=2".to_string())
            && submitted[1].contains(&"--dependency=afterok:4001".to_string()),
        "{submitted:?}"
    );
    std::fs::remove_file(&srun_log).unwrap();
    let o = Command::new("bash")
        .args(job_args(&submitted[0]))
        .env("PATH", path_with(&bin))
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_COUNT", "1")
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        calls(&srun_log)[0]
            .windows(2)
            .any(|w| w[0] == "--shard" && w[1] == "2/3"),
        "{:?}",
        calls(&srun_log)
    );

    // Mistakes are caught before anything is submitted.
    std::fs::remove_file(&sbatch_log).unwrap();
    for (args, says) in [
        (
            vec!["--shards", "0", "--out", "x", "--", "--task", "lift_ball"],
            "--shards N must be",
        ),
        (
            vec!["--shards", "2", "--", "--task", "lift_ball"],
            "--out OUT is required",
        ),
        (
            vec![
                "--shards",
                "2",
                "--out",
                "x",
                "--",
                "--task",
                "lift_ball",
                "--shard",
                "1/2",
            ],
            "leave --shard to the script",
        ),
        (
            vec![
                "--shards",
                "2",
                "--out",
                "x",
                "--only",
                "3",
                "--",
                "--task",
                "lift_ball",
            ],
            "--only 3 is not a shard of 1..2",
        ),
    ] {
        let o = Command::new("bash")
            .arg(script("slurm_eval.sh"))
            .args(&args)
            .env("PATH", path_with(&bin))
            .env("HARNESS", env!("CARGO_BIN_EXE_harness"))
            .current_dir(tmp.path())
            .output()
            .unwrap();
        assert!(!o.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(says),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert!(!sbatch_log.exists(), "a refused submission called sbatch");
}

#[test]
fn local_shards_run_at_once_and_merge() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("local");
    let run_args = ["--task", "push_box", "--episodes", "5"];
    let o = Command::new("bash")
        .arg(script("local_shards.sh"))
        .args([
            "--shards",
            "2",
            "--workers",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--",
        ])
        .args(run_args)
        .env("HARNESS", env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let full = tmp.path().join("full");
    let o = Command::new(env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .args(["run"])
        .args(run_args)
        .args(["--workers", "1", "--no-progress", "--out", full.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    let merged = json(&out.join("merged/summary.json"));
    // The merge's provenance holds its two shards' (each run's own start and end).
    let parts = merged["provenance"]["parts"].as_array().unwrap();
    assert_eq!(parts.len(), 2, "{merged}");
    assert!(parts
        .iter()
        .all(|p| p["git_commit"] == merged["provenance"]["git_commit"]
            && p["started_at"].as_str().unwrap() <= p["finished_at"].as_str().unwrap()));
    // Wall times and provenance (when, where) are the run's own; everything else must agree.
    let strip = |mut v: Value| {
        v.as_object_mut().unwrap().remove("mean_episode_wall_s");
        v.as_object_mut().unwrap().remove("provenance");
        v
    };
    assert_eq!(strip(merged), strip(json(&full.join("summary.json"))));
    assert!(out.join("shard-1.log").exists() && out.join("shard-2.log").exists());
    // A shard that fails stops the merge, naming the shard.
    let o = Command::new("bash")
        .arg(script("local_shards.sh"))
        .args([
            "--shards",
            "2",
            "--out",
            tmp.path().join("bad").to_str().unwrap(),
            "--",
            "--task",
            "no_such_task",
            "--episodes",
            "2",
        ])
        .env("HARNESS", env!("CARGO_BIN_EXE_harness"))
        .current_dir(root())
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("not merging: shard(s) 1 2 failed") && err.contains("unknown task"),
        "{err}"
    );
}
