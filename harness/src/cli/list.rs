//! `harness list`: tasks, policies and cameras.

use harness::observe::{ALL_CAMERAS, DEFAULT_CAMERAS};

pub fn run() {
    println!("tasks:");
    for t in tasks::REGISTRY {
        println!("  {:<24} {}  ({} variation(s))", t.name, t.abbr, t.variations);
    }
    println!(
        "policies: {}, python:PATH.py:ClassName, python:module.path:ClassName, ws://HOST:PORT",
        policy::builtin_forms()
    );
    println!(
        "cameras: {} (default: {})",
        ALL_CAMERAS.join(", "),
        DEFAULT_CAMERAS.join(",")
    );
}
