//! docs/cli.md is the command-line reference generated from the clap definitions (`harness cli-reference`);
//! this test fails when the committed file is not what the binary generates, so the reference cannot go
//! stale when a subcommand, flag, default or help text changes.

mod common;

use common::{root, run_ok};

const REGENERATE: &str = "cargo run --release -p harness -- cli-reference > docs/cli.md";

#[test]
fn docs_cli_md_is_what_the_binary_generates() {
    let generated = String::from_utf8(run_ok(&["cli-reference"]).stdout).unwrap();
    // What it covers: every visible subcommand with its flags and defaults, not the hidden ones.
    for heading in [
        "## `harness run`",
        "## `harness table`",
        "## `harness merge`",
        "## `harness sweep`",
    ] {
        assert!(generated.contains(heading), "the reference lacks {heading}");
    }
    assert!(
        generated.contains("* `--seed <SEED>`"),
        "the reference lacks run's --seed"
    );
    assert!(
        !generated.contains("worker-process") && !generated.contains("## `harness cli-reference`"),
        "hidden subcommands are documented"
    );
    assert!(
        generated.contains(REGENERATE),
        "the reference does not say how to regenerate it"
    );
    let committed = std::fs::read_to_string(root().join("docs/cli.md")).unwrap_or_default();
    if committed != generated {
        let line = committed
            .lines()
            .zip(generated.lines())
            .position(|(a, b)| a != b)
            .unwrap_or_else(|| committed.lines().count().min(generated.lines().count()));
        panic!(
            "docs/cli.md is stale (first difference at line {}: committed {:?}, generated {:?}); regenerate it with\n    {REGENERATE}",
            line + 1,
            committed.lines().nth(line).unwrap_or("<end of file>"),
            generated.lines().nth(line).unwrap_or("<end of file>")
        );
    }
}
