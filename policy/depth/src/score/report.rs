//! The `depth-eval` report as Markdown, LaTeX and CSV, with the MV-Actor paper's cited Table 4 rows beside
//! the measured ones. Escaping (the markup's, and the quoting of CSV fields) is the caller's, so that every
//! table a program writes escapes alike.

use super::stats::{CameraTruth, MethodStats, ALL, MISS, OBS, REGIONS};
use anyhow::Result;
use serde::Serialize;

/// Everything `depth-eval` measured.
#[derive(Clone, Debug, Serialize)]
pub struct DepthEvalReport {
    pub task: String,
    pub seed: u64,
    pub episodes: u64,
    pub expert_successes: u64,
    pub image_size: [usize; 2],
    pub corruption: String,
    pub corruption_expanded: String,
    pub cameras: Vec<String>,
    pub methods: Vec<String>,
    /// [camera]
    pub truth: Vec<CameraTruth>,
    /// [method][camera]
    pub stats: Vec<Vec<MethodStats>>,
    pub harness_version: String,
    pub mujoco_version: String,
}

/// A table markup: Markdown (caption, then a pipe table) or LaTeX (a booktabs tabular, then the caption).
pub trait Markup {
    fn is_latex(&self) -> bool;
    /// The text with the markup's special characters escaped.
    fn escape(&self, s: &str) -> String;
    /// One table row of already escaped cells, with its line end.
    fn line(&self, cells: &[String]) -> String;
    /// The cell of a missing value.
    fn dash(&self) -> &'static str;
}

/// A cited row of the paper's Table 4: setting, MAE all, miss, obs (metres).
#[derive(Clone, Debug, PartialEq)]
pub struct CitedRow {
    pub setting: String,
    pub mae: [f64; 3],
}

/// The paper's Table 4: its rows and where they come from.
#[derive(Clone, Debug, PartialEq)]
pub struct Cited {
    pub source: String,
    pub rows: Vec<CitedRow>,
}

/// Table 4 from the JSON data file of cited tables (its `table4_depth_repair` object: `columns` naming
/// `setting`, `mae_all`, `mae_miss`, `mae_obs`, `rows`, and `source`).
pub fn cited_rows(data: &str) -> Result<Cited> {
    let v: serde_json::Value = serde_json::from_str(data)?;
    let t = &v["table4_depth_repair"];
    let cols: Vec<&str> = t["columns"]
        .as_array()
        .map(|c| c.iter().filter_map(|x| x.as_str()).collect())
        .unwrap_or_default();
    let col = |name: &str| {
        cols.iter()
            .position(|c| *c == name)
            .ok_or_else(|| anyhow::anyhow!("table4_depth_repair has no column {name}"))
    };
    let (s, a, m, o) = (
        col("setting")?,
        col("mae_all")?,
        col("mae_miss")?,
        col("mae_obs")?,
    );
    let rows = t["rows"]
        .as_array()
        .ok_or_else(|| anyhow::anyhow!("table4_depth_repair has no rows"))?;
    let num = |r: &serde_json::Value, i: usize| {
        r[i].as_f64()
            .ok_or_else(|| anyhow::anyhow!("table4_depth_repair: non-numeric cell"))
    };
    let rows = rows
        .iter()
        .map(|r| {
            Ok(CitedRow {
                setting: r[s].as_str().unwrap_or_default().to_string(),
                mae: [num(r, a)?, num(r, m)?, num(r, o)?],
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(Cited {
        source: t["source"]
            .as_str()
            .unwrap_or("MV-Actor paper, Table 4")
            .to_string(),
        rows,
    })
}

/// Column headers of the Markdown and LaTeX tables.
pub const HEADER: [&str; 11] = [
    "Method",
    "Camera",
    "MAE all (m)",
    "MAE miss (m)",
    "MAE obs (m)",
    "RMSE all (m)",
    "AbsRel all",
    "≤5 mm (%)",
    "≤10 mm (%)",
    "≤20 mm (%)",
    "CPU ms/view",
];

impl DepthEvalReport {
    /// Pooled statistics of one method over every camera.
    pub fn pooled(&self, method: usize) -> MethodStats {
        let mut p = MethodStats::default();
        for s in &self.stats[method] {
            p.merge(s);
        }
        p
    }

    pub fn pooled_truth(&self) -> CameraTruth {
        let mut t = CameraTruth::default();
        for c in &self.truth {
            t.merge(c);
        }
        t
    }

    /// (method, camera label, stats) in table order: each method pooled, then per camera.
    fn measured_rows(&self) -> Vec<(String, String, MethodStats)> {
        let mut rows = Vec::new();
        for (mi, m) in self.methods.iter().enumerate() {
            rows.push((m.clone(), "pooled".to_string(), self.pooled(mi)));
            for (ci, c) in self.cameras.iter().enumerate() {
                rows.push((m.clone(), c.clone(), self.stats[mi][ci].clone()));
            }
        }
        rows
    }

    fn cells(s: &MethodStats, dash: &str) -> Vec<String> {
        let f = |x: Option<f64>, p: usize| x.map(|v| format!("{v:.p$}")).unwrap_or_else(|| dash.to_string());
        let (all, miss, obs) = (&s.regions[ALL], &s.regions[MISS], &s.regions[OBS]);
        vec![
            f(all.mae(), 3),
            f(miss.mae(), 3),
            f(obs.mae(), 3),
            f(all.rmse(), 3),
            f(all.absrel(), 3),
            f(all.within_pct(0), 1),
            f(all.within_pct(1), 1),
            f(all.within_pct(2), 1),
            f(s.ms_per_view(), 2),
        ]
    }

    fn caption(&self) -> Vec<String> {
        let t = self.pooled_truth();
        let mut lines = vec![format!(
            "Depth repair on {}: {} expert episodes ({} succeeded), {} views of {}×{} px from {}, seed {}; corruption \"{}\" = {}.",
            self.task,
            self.episodes,
            self.expert_successes,
            t.views,
            self.image_size[0],
            self.image_size[1],
            self.cameras.join(", "),
            self.seed,
            self.corruption,
            self.corruption_expanded
        )];
        let per_cam: Vec<String> = self
            .cameras
            .iter()
            .zip(&self.truth)
            .map(|(c, t)| format!("{c} {:.3}", t.mean_depth()))
            .collect();
        lines.push(format!(
            "Mean true depth (m): pooled {:.3}; {}.",
            t.mean_depth(),
            per_cam.join(", ")
        ));
        let masks: Vec<String> = t
            .mask_pixels
            .iter()
            .map(|(k, v)| format!("{k} {:.1}%", t.share(*v)))
            .collect();
        lines.push(format!(
            "Mask coverage (share of all pixels): {}; removed in all {:.1}%.",
            if masks.is_empty() {
                "none".into()
            } else {
                masks.join(", ")
            },
            t.share(t.removed_pixels)
        ));
        lines.push("Regions over pixels with a true surface: all; miss = inside the block mask; obs = valid in the corrupted input. RMSE, AbsRel and ≤k mm are over all. Cited rows: MV-Actor Table 4 (its own scenes and masks; MAE only).".into());
        lines
    }

    /// The table in markup `f`, with the cited rows after the measured ones.
    pub fn render(&self, f: &dyn Markup, cited: &Cited) -> String {
        let (source, cited) = (&cited.source, &cited.rows);
        let mut out = String::new();
        let header: Vec<String> = HEADER.iter().map(|h| f.escape(h)).collect();
        if f.is_latex() {
            out.push_str("% Generated by `harness depth-eval`; requires \\usepackage{booktabs}.\n");
            out.push_str(&format!(
                "\\begin{{tabular}}{{@{{}}ll{}@{{}}}}\n\\toprule\n",
                "r".repeat(HEADER.len() - 2)
            ));
            out.push_str(&f.line(&header));
            out.push_str("\\midrule\n");
        } else {
            for l in self.caption() {
                out.push_str(&format!("{}\n", f.escape(&l)));
            }
            out.push('\n');
            out.push_str(&f.line(&header));
            out.push_str(&format!("|:---|:---|{}\n", "---:|".repeat(HEADER.len() - 2)));
        }
        let mut prev = String::new();
        for (m, c, s) in self.measured_rows() {
            if f.is_latex() && !prev.is_empty() && prev != m {
                out.push_str("\\midrule\n");
            }
            let mut cells = vec![f.escape(if prev == m { "" } else { &m }), f.escape(&c)];
            prev = m;
            cells.extend(Self::cells(&s, f.dash()));
            out.push_str(&f.line(&cells));
        }
        if f.is_latex() {
            out.push_str("\\midrule\n");
        }
        for r in cited {
            let mut cells = vec![
                f.escape(&format!("{} (MV-Actor, cited)", r.setting)),
                f.dash().to_string(),
            ];
            cells.extend(r.mae.iter().map(|v| format!("{v:.3}")));
            cells.extend((0..HEADER.len() - 5).map(|_| f.dash().to_string()));
            out.push_str(&f.line(&cells));
        }
        if f.is_latex() {
            out.push_str("\\bottomrule\n\\end{tabular}\n");
            for l in self.caption() {
                out.push_str(&format!(
                    "\n\\par\\smallskip\\noindent{{\\footnotesize {}}}\n",
                    f.escape(&l)
                ));
            }
            out.push_str(&format!(
                "\n\\par\\noindent{{\\footnotesize Cited rows: {}.}}\n",
                f.escape(source)
            ));
        } else {
            out.push_str(&format!("\nCited rows: {}.\n", f.escape(source)));
        }
        out
    }

    /// One line per (method, camera, region), every metric; then the cited rows (region all/miss/obs MAE).
    /// `field` quotes one field (the caller's CSV quoting).
    pub fn to_csv(&self, cited: &Cited, field: fn(&str) -> String) -> String {
        let mut out = String::from("method,camera,region,pixels,mae_m,rmse_m,absrel,within_5mm_pct,within_10mm_pct,within_20mm_pct,ms_per_view,source\n");
        let opt = |x: Option<f64>| x.map(|v| format!("{v:.6}")).unwrap_or_default();
        for (m, c, s) in self.measured_rows() {
            for (ri, r) in REGIONS.iter().enumerate() {
                let g = &s.regions[ri];
                let fields = [
                    m.clone(),
                    c.clone(),
                    r.to_string(),
                    g.pixels.to_string(),
                    opt(g.mae()),
                    opt(g.rmse()),
                    opt(g.absrel()),
                    opt(g.within_pct(0)),
                    opt(g.within_pct(1)),
                    opt(g.within_pct(2)),
                    opt(s.ms_per_view()),
                    "measured".into(),
                ];
                out.push_str(&fields.iter().map(|x| field(x)).collect::<Vec<_>>().join(","));
                out.push('\n');
            }
        }
        for r in &cited.rows {
            for (ri, region) in ["all", "miss", "obs"].iter().enumerate() {
                let fields = [
                    r.setting.clone(),
                    String::new(),
                    region.to_string(),
                    String::new(),
                    format!("{:.3}", r.mae[ri]),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    String::new(),
                    cited.source.clone(),
                ];
                out.push_str(&fields.iter().map(|x| field(x)).collect::<Vec<_>>().join(","));
                out.push('\n');
            }
        }
        out
    }
}
