//! The depth-repair methods a camera policy applies before back-projecting: the classical ones of the
//! `depth` crate and the learned one of the `repair-net` crate, by name.
pub use depth::repair::*;

use std::path::Path;
use std::sync::Arc;

/// A repair method by its command-line name: `none`, `nearest`, `ipbasic`, `rgb`, `learned` (the committed
/// model) or `learned:PATH` (a weights file `harness train-repair` wrote). A learned model is loaded here,
/// so a missing or malformed file is an error before anything runs, naming the file.
pub fn parse(name: &str) -> Result<Repair, String> {
    let name = name.trim();
    if name == "learned" {
        let m = repair_net::default_model().map_err(|e| format!("the committed learned repair: {e:#}"))?;
        return Ok(Repair::Learned(m));
    }
    if let Some(path) = name.strip_prefix("learned:") {
        if path.is_empty() {
            return Err("`learned:` needs a weights file: learned:PATH".into());
        }
        let mut m = repair_net::RepairNet::load(Path::new(path)).map_err(|e| format!("{e:#}"))?;
        m.source = name.to_string();
        return Ok(Repair::Learned(Arc::new(m)));
    }
    Repair::parse(name)
}
