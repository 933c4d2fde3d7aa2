//! `harness table`: the success-rate table (MV-Actor Table 1 layout), cited baselines beside measured rows.

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use harness::table::{load_measured, Table};
use std::path::PathBuf;

#[derive(Clone, Copy, ValueEnum, PartialEq)]
pub enum Format {
    Markdown,
    Latex,
    Csv,
    /// Every row and cell with its per-seed runs (seed, success rate, episodes).
    Json,
    /// Markdown, LaTeX and CSV.
    All,
}

#[derive(Args)]
pub struct TableArgs {
    /// Result directories (or summary.json files) to add as measured rows. Several directories of one row
    /// (label) and task that differ only in the seed are averaged: mean ± sample standard deviation (n − 1)
    /// of the per-seed success rates; directories that differ in anything else, or repeat a seed, are
    /// refused.
    pub dirs: Vec<PathBuf>,
    #[arg(long, value_enum, default_value_t = Format::Markdown)]
    pub format: Format,
    /// Also write table.md, table.tex, table.csv and table.json into this directory.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also print the staged scores in the layout of the MV-Actor paper's Table 2 beside the success table
    /// (and write table_staged.md with --out).
    #[arg(long)]
    pub staged: bool,
}

pub fn run(a: TableArgs) -> Result<()> {
    let layout = harness::config::table_layout()?;
    let measured = load_measured(&layout, &a.dirs)?;
    let table = Table::build(&layout, &measured)?;
    let md = table.to_markdown();
    let tex = table.to_latex();
    let csv = table.to_csv();
    let json = table.to_json();
    match a.format {
        Format::Markdown => print!("{md}"),
        Format::Latex => print!("{tex}"),
        Format::Csv => print!("{csv}"),
        Format::Json => print!("{json}"),
        Format::All => print!("{md}\n{tex}\n{csv}"),
    }
    let staged = if a.staged {
        Some(harness::table::staged_markdown(
            &layout,
            &harness::table::load_staged(&layout, &a.dirs)?,
        )?)
    } else {
        None
    };
    if let Some(s) = &staged {
        print!("\n{s}");
    }
    if let Some(dir) = a.out {
        std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
        if let Some(s) = &staged {
            std::fs::write(dir.join("table_staged.md"), s)?;
        }
        std::fs::write(dir.join("table.md"), &md)?;
        std::fs::write(dir.join("table.tex"), &tex)?;
        std::fs::write(dir.join("table.csv"), &csv)?;
        std::fs::write(dir.join("table.json"), &json)?;
        eprintln!(
            "wrote table.md, table.tex, table.csv, table.json to {}",
            dir.display()
        );
    }
    Ok(())
}
