//! The depth-corruption spec language (`--depth-corruption SPEC`) and its presets.
//!
//! ```text
//! spec    := section (";" section)*
//! section := [cameras "="] term ("," term)*      cameras: names or prefix globs joined by "|", e.g. wrist_*
//! term    := preset | model (":" arg)*            arg: a value, or key=value
//! ```
//! A term `paper:N` is the paper preset at severity N (`level_spec`): what the sweep's `--severity paper`
//! cell at level N runs, and the name the robustness table gives it; `holes:R` and `blocks:N` are models
//! whose defaults make them the `holes` and `blocks` ladders' cells.
//!
//! A view gets the models of the first section whose cameras match it (a section without cameras matches
//! every camera and must come last). Within a section each model appears at most once, and models run in
//! the fixed order of `Model::ORDER`, whatever order they are written in. Every parameter has a default and
//! can be set; every error names the token it is about.

use anyhow::{bail, Result};

/// Stereo-camera constants shared by the sensor models (`axial:d435`, `shadow:d405`, `range:d405`, ...).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensor {
    pub name: &'static str,
    /// Stereo baseline, metres.
    pub baseline: f32,
    /// Subpixel RMS of the disparity match, pixels (Intel's D400 tuning guide: typically 0.08).
    pub subpixel: f32,
    /// Disparity quantization step, pixels.
    pub disparity_step: f32,
    /// Valid depth range, metres.
    pub range: [f32; 2],
}

/// D405: 18 mm baseline; Min-Z 7 cm at 848×480, "ideal range 7–50 cm" (Intel), gated here at 1 m where its
/// RMS passes 6 mm. D435: 50 mm baseline, Min-Z 0.11 m, gated at 3 m (beyond the tabletop scene's floor).
/// D415: 55 mm baseline, Min-Z 0.16 m. Subpixel RMS 0.08 px and 1/32-px disparity steps for all three
/// (Intel's D400 tuning guide and subpixel-linearity white paper).
pub const SENSORS: &[Sensor] = &[
    Sensor {
        name: "d405",
        baseline: 0.018,
        subpixel: 0.08,
        disparity_step: 1.0 / 32.0,
        range: [0.07, 1.0],
    },
    Sensor {
        name: "d435",
        baseline: 0.050,
        subpixel: 0.08,
        disparity_step: 1.0 / 32.0,
        range: [0.11, 3.0],
    },
    Sensor {
        name: "d415",
        baseline: 0.055,
        subpixel: 0.08,
        disparity_step: 1.0 / 32.0,
        range: [0.16, 3.0],
    },
];

/// Named specs. `paper`: MV-Actor's two removal masks (its parameters are unpublished; see docs/depth.md:
/// sparse
/// holes at 1% and five blocks of 28–60 px covering about a tenth of a 256×256 view, which reproduces the
/// structure of its "sensor only" row). `d405`/`d435`: the realistic models with that sensor's constants.
/// `realsense`: D405 on the wrist cameras and D435 on the others, as a real bimanual rig would mount them.
pub const PRESETS: &[(&str, &str)] = &[
    ("none", ""),
    ("paper", "holes:0.01,blocks:5x(28-60px)"),
    ("d405", "range:d405,material:reflective=0.5:transparent=1,shadow:d405,edge:0.02:drop=0.6:fly=0.1,axial:d405,quant:d405"),
    ("d435", "range:d435,material:reflective=0.5:transparent=1,shadow:d435,edge:0.02:drop=0.5:fly=0.1,axial:d435,quant:d435"),
    ("realsense", "wrist_*=d405;d435"),
];

/// The severity ladders of `harness sweep --severity NAME[:LEVELS]`, by name.
pub const LADDERS: &[&str] = &["holes", "blocks", "paper"];

/// The spec of ladder `name` at severity `level`, as the sweep writes a cell's spec (its directory name
/// and its row in the robustness table come from this text): `none` at 0; `holes:R` (a hole rate in
/// [0, 1]); `blocks:Nx(28-60px)` (a whole number of blocks); `paper` at N: N × the paper preset, holes
/// 0.01·N and round(5·N) blocks of 28–60 px (N in [0, 100], so that the hole rate stays a rate). The token
/// `paper:N` of a spec expands to this, and `holes:R` / `blocks:N` parse to the same models as these texts.
pub fn level_spec(name: &str, level: f64) -> Result<String> {
    let out_of_range = || -> Result<String> {
        bail!("level {level} of `{name}` is out of range (holes: a rate in [0, 1]; blocks: a whole count ≥ 0; paper: a multiple of the paper preset in [0, 100])")
    };
    let ok = level.is_finite()
        && level >= 0.0
        && match name {
            "holes" => level <= 1.0,
            "blocks" => level.fract() == 0.0,
            "paper" => level <= 100.0,
            _ => bail!(
                "unknown severity ladder `{name}` (ladders: {})",
                LADDERS.join(", ")
            ),
        };
    if !ok {
        return out_of_range();
    }
    if level == 0.0 {
        return Ok("none".into());
    }
    Ok(match name {
        "holes" => format!("holes:{level}"),
        "blocks" => format!("blocks:{}x(28-60px)", level as u64),
        _ => format!(
            "holes:{},blocks:{}x(28-60px)",
            fmt_level(0.01 * level),
            (5.0 * level).round() as u64
        ),
    })
}

/// A number without float noise (0.01 × 3 prints as 0.03).
fn fmt_level(x: f64) -> String {
    let s = format!("{x:.6}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

/// The `paper:N` term's expansion (`level_spec`), None for any other token.
fn paper_level(token: &str) -> Option<Result<String>> {
    let level = token.strip_prefix("paper:")?;
    Some(match level.trim().parse::<f64>() {
        Ok(n) => level_spec("paper", n).map_err(|e| anyhow::anyhow!("token `{token}`: {e:#}")),
        Err(_) => Err(anyhow::anyhow!(
            "token `{token}`: `{level}` is not a severity level (paper:N is N × the paper preset, holes 0.01·N and round(5·N) blocks of 28-60 px, N a number in [0, 100], e.g. paper:4)"
        )),
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BlockShape {
    Rect,
    Blob,
    /// Each block is a rectangle or a blob with equal chance.
    Mixed,
}

/// One corruption model with its parameters. `None` focal lengths mean "the camera's own fx".
#[derive(Clone, Debug, PartialEq)]
pub enum Model {
    /// Depth outside [min, max] metres is invalid.
    Range { min: f32, max: f32 },
    /// Pixels of geoms whose material is tagged reflective/transparent drop out at these rates.
    Material { reflective: f32, transparent: f32 },
    /// Pixels the second imager (baseline to the right) cannot see are invalid.
    Shadow { baseline: f32, focal: Option<f32> },
    /// Within `width` px of a depth jump larger than max(threshold, relative·z): drop with probability
    /// `drop`, else become a flying pixel (between foreground and background) with probability `fly`.
    Edge {
        threshold: f32,
        relative: f32,
        width: usize,
        drop: f32,
        fly: f32,
    },
    /// Gaussian axial noise with the D4xx RMS: σ = z²·s/(f·B).
    Axial {
        subpixel: f32,
        baseline: f32,
        focal: Option<f32>,
    },
    /// Disparity f·B/z rounded to multiples of `step` px.
    Quant {
        step: f32,
        baseline: f32,
        focal: Option<f32>,
    },
    /// i.i.d. pixel dropout (MV-Actor's sparse random holes).
    Holes { rate: f32 },
    /// `count` contiguous regions with sides in [size[0], size[1]] px (MV-Actor's block-missing mask).
    Blocks {
        count: usize,
        size: [usize; 2],
        shape: BlockShape,
    },
}

impl Model {
    /// Model names in the order they are applied: geometry-driven removal on the clean render first (range,
    /// material, stereo shadow, edges), then the measurement of what remains (noise, quantization), then the
    /// paper's masks, which remove pixels whatever their value.
    pub const ORDER: [&'static str; 8] = [
        "range", "material", "shadow", "edge", "axial", "quant", "holes", "blocks",
    ];

    pub fn name(&self) -> &'static str {
        match self {
            Model::Range { .. } => "range",
            Model::Material { .. } => "material",
            Model::Shadow { .. } => "shadow",
            Model::Edge { .. } => "edge",
            Model::Axial { .. } => "axial",
            Model::Quant { .. } => "quant",
            Model::Holes { .. } => "holes",
            Model::Blocks { .. } => "blocks",
        }
    }

    fn order(&self) -> usize {
        Self::ORDER
            .iter()
            .position(|n| *n == self.name())
            .expect("every model is in ORDER")
    }

    /// The model in spec syntax with every parameter spelled out.
    pub fn canonical(&self) -> String {
        let f = |v: &Option<f32>| v.map(|x| format!(":f={x}")).unwrap_or_default();
        match self {
            Model::Range { min, max } if max.is_infinite() => format!("range:min={min}"),
            Model::Range { min, max } => format!("range:{min}-{max}"),
            Model::Material {
                reflective,
                transparent,
            } => format!("material:reflective={reflective}:transparent={transparent}"),
            Model::Shadow { baseline, focal } => format!("shadow:b={baseline}{}", f(focal)),
            Model::Edge {
                threshold,
                relative,
                width,
                drop,
                fly,
            } => format!("edge:{threshold}:rel={relative}:width={width}:drop={drop}:fly={fly}"),
            Model::Axial {
                subpixel,
                baseline,
                focal,
            } => format!("axial:s={subpixel}:b={baseline}{}", f(focal)),
            Model::Quant {
                step,
                baseline,
                focal,
            } => format!("quant:step={step}:b={baseline}{}", f(focal)),
            Model::Holes { rate } => format!("holes:{rate}"),
            Model::Blocks { count, size, shape } => {
                let shape = match shape {
                    BlockShape::Rect => "rect",
                    BlockShape::Blob => "blob",
                    BlockShape::Mixed => "mixed",
                };
                format!("blocks:{count}x({}-{}px):shape={shape}", size[0], size[1])
            }
        }
    }
}

/// Cameras a section applies to: exact names or `prefix*` globs.
#[derive(Clone, Debug, PartialEq)]
pub struct Scope(pub Vec<String>);

impl Scope {
    pub fn matches(&self, camera: &str) -> bool {
        self.0.iter().any(|p| match p.strip_suffix('*') {
            Some(prefix) => camera.starts_with(prefix),
            None => camera == p,
        })
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// None: every camera.
    pub scope: Option<Scope>,
    /// Sorted into application order.
    pub models: Vec<Model>,
}

/// A parsed spec.
#[derive(Clone, Debug, PartialEq)]
pub struct Spec {
    pub text: String,
    pub sections: Vec<Section>,
}

fn preset(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|(n, _)| *n == name).map(|(_, s)| *s)
}

fn sensor(name: &str) -> Option<&'static Sensor> {
    SENSORS.iter().find(|s| s.name == name)
}

fn sensor_names() -> String {
    SENSORS.iter().map(|s| s.name).collect::<Vec<_>>().join(", ")
}

/// Arguments of one term: positional values and key=value pairs, consumed as the model reads them so that
/// anything left over is reported.
struct Args<'a> {
    token: &'a str,
    positional: Vec<&'a str>,
    keyed: Vec<(&'a str, &'a str)>,
}

impl<'a> Args<'a> {
    fn new(token: &'a str, parts: &[&'a str]) -> Result<Args<'a>> {
        let mut a = Args {
            token,
            positional: Vec::new(),
            keyed: Vec::new(),
        };
        for p in parts {
            if p.is_empty() {
                bail!("token `{token}`: empty argument");
            }
            match p.split_once('=') {
                Some((k, v)) => {
                    if a.keyed.iter().any(|(kk, _)| *kk == k) {
                        bail!("token `{token}`: `{k}` is given twice");
                    }
                    a.keyed.push((k, v));
                }
                None => a.positional.push(p),
            }
        }
        Ok(a)
    }

    fn key(&mut self, k: &str) -> Option<&'a str> {
        let i = self.keyed.iter().position(|(kk, _)| *kk == k)?;
        Some(self.keyed.remove(i).1)
    }

    fn positional(&mut self) -> Option<&'a str> {
        (!self.positional.is_empty()).then(|| self.positional.remove(0))
    }

    /// A leading positional that names a sensor (e.g. `axial:d405`), if any.
    fn sensor(&mut self) -> Result<Option<&'static Sensor>> {
        match self.positional.first() {
            Some(p) if p.chars().next().is_some_and(|c| c.is_ascii_alphabetic()) => {
                let s = sensor(p).ok_or_else(|| {
                    anyhow::anyhow!(
                        "token `{}`: unknown sensor `{p}` (known: {})",
                        self.token,
                        sensor_names()
                    )
                })?;
                self.positional.remove(0);
                Ok(Some(s))
            }
            _ => Ok(None),
        }
    }

    fn num(&self, what: &str, v: &str) -> Result<f32> {
        let t = v.trim_end_matches("px").trim_end_matches('m');
        match t.parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => bail!("token `{}`: {what} `{v}` is not a number", self.token),
        }
    }

    fn rate(&self, what: &str, v: &str) -> Result<f32> {
        let x = self.num(what, v)?;
        if !(0.0..=1.0).contains(&x) {
            bail!("token `{}`: {what} {x} is outside [0, 1]", self.token);
        }
        Ok(x)
    }

    fn positive(&self, what: &str, v: &str) -> Result<f32> {
        let x = self.num(what, v)?;
        if x <= 0.0 {
            bail!("token `{}`: {what} must be positive (got {x})", self.token);
        }
        Ok(x)
    }

    fn pixels(&self, what: &str, v: &str) -> Result<usize> {
        let t = v.trim_end_matches("px");
        match t.parse::<usize>() {
            Ok(x) if x > 0 => Ok(x),
            _ => bail!(
                "token `{}`: {what} `{v}` is not a positive whole number of pixels",
                self.token
            ),
        }
    }

    /// `a-b` (or a single value `a`, meaning a-a) in pixels.
    fn pixel_range(&self, what: &str, v: &str) -> Result<[usize; 2]> {
        let (a, b) = v.split_once('-').unwrap_or((v, v));
        let r = [self.pixels(what, a)?, self.pixels(what, b)?];
        if r[0] > r[1] {
            bail!(
                "token `{}`: {what} {}-{} has its minimum above its maximum",
                self.token,
                r[0],
                r[1]
            );
        }
        Ok(r)
    }

    fn focal(&mut self) -> Result<Option<f32>> {
        self.key("f")
            .map(|v| self.positive("focal length f", v))
            .transpose()
    }

    fn finish(self) -> Result<()> {
        if let Some(p) = self.positional.first() {
            bail!("token `{}`: unexpected argument `{p}`", self.token);
        }
        if let Some((k, _)) = self.keyed.first() {
            bail!("token `{}`: unknown parameter `{k}`", self.token);
        }
        Ok(())
    }
}

fn parse_model(token: &str) -> Result<Model> {
    let mut parts: Vec<&str> = token.split(':').collect();
    let name = parts.remove(0);
    let mut a = Args::new(token, &parts)?;
    let model = match name {
        "range" => {
            let s = a.sensor()?;
            let [mut min, mut max] = s.map(|s| s.range).unwrap_or([0.0, f32::INFINITY]);
            if let Some(p) = a.positional() {
                let (lo, hi) = p.split_once('-').ok_or_else(|| anyhow::anyhow!("token `{token}`: range `{p}` is not MIN-MAX metres"))?;
                (min, max) = (a.num("minimum depth", lo)?, a.num("maximum depth", hi)?);
            }
            if let Some(v) = a.key("min") {
                min = a.num("minimum depth", v)?;
            }
            if let Some(v) = a.key("max") {
                max = a.num("maximum depth", v)?;
            }
            if s.is_none() && min == 0.0 && max.is_infinite() {
                bail!("token `{token}`: give MIN-MAX metres or a sensor ({})", sensor_names());
            }
            if min < 0.0 || min >= max {
                bail!("token `{token}`: needs 0 ≤ min < max (got {min}-{max})");
            }
            Model::Range { min, max }
        }
        "material" => {
            let r = a.key("reflective").map(|v| a.rate("reflective rate", v)).transpose()?;
            let t = a.key("transparent").map(|v| a.rate("transparent rate", v)).transpose()?;
            Model::Material { reflective: r.unwrap_or(1.0), transparent: t.unwrap_or(1.0) }
        }
        "shadow" | "axial" | "quant" => {
            let s = a.sensor()?;
            let b = a.key("b").map(|v| a.positive("baseline b", v)).transpose()?;
            let baseline = b.or(s.map(|s| s.baseline)).ok_or_else(|| anyhow::anyhow!("token `{token}`: give a sensor ({}) or a baseline b=METRES", sensor_names()))?;
            let focal = a.focal()?;
            match name {
                "shadow" => Model::Shadow { baseline, focal },
                "axial" => {
                    let sp = a.key("s").map(|v| a.num("subpixel RMS s", v)).transpose()?;
                    let subpixel = sp.or(s.map(|s| s.subpixel)).unwrap_or(0.08);
                    if subpixel < 0.0 {
                        bail!("token `{token}`: subpixel RMS s must not be negative");
                    }
                    Model::Axial { subpixel, baseline, focal }
                }
                _ => {
                    let st = a.key("step").map(|v| a.positive("disparity step", v)).transpose()?;
                    Model::Quant { step: st.or(s.map(|s| s.disparity_step)).unwrap_or(1.0 / 32.0), baseline, focal }
                }
            }
        }
        "edge" => {
            let mut threshold = 0.02;
            if let Some(v) = a.positional().or(a.key("thresh")) {
                threshold = a.positive("jump threshold", v)?;
            }
            let relative = a.key("rel").map(|v| a.num("relative threshold", v)).transpose()?.unwrap_or(0.03);
            if relative < 0.0 {
                bail!("token `{token}`: relative threshold must not be negative");
            }
            let width = a.key("width").map(|v| a.pixels("band width", v)).transpose()?.unwrap_or(1);
            let drop = a.key("drop").map(|v| a.rate("drop probability", v)).transpose()?.unwrap_or(0.5);
            let fly = a.key("fly").map(|v| a.rate("flying-pixel probability", v)).transpose()?.unwrap_or(0.0);
            if drop + fly > 1.0 + 1e-6 {
                bail!("token `{token}`: drop + fly = {} exceeds 1", drop + fly);
            }
            Model::Edge { threshold, relative, width, drop, fly }
        }
        "holes" => {
            let v = a.positional().or(a.key("rate")).ok_or_else(|| anyhow::anyhow!("token `{token}`: give the hole rate, e.g. holes:0.05"))?;
            Model::Holes { rate: a.rate("hole rate", v)? }
        }
        "blocks" => {
            let (mut count, mut size) = (4, [28, 60]);
            if let Some(p) = a.positional() {
                // N, or Nx(A-Bpx), or Nx(Apx)
                let (n, sz) = match p.split_once('x') {
                    Some((n, sz)) => (n, Some(sz.trim_start_matches('(').trim_end_matches(')'))),
                    None => (p, None),
                };
                count = n.parse().map_err(|_| anyhow::anyhow!("token `{token}`: block count `{n}` is not a whole number"))?;
                if let Some(sz) = sz {
                    size = a.pixel_range("block size", sz)?;
                }
            }
            if let Some(v) = a.key("count") {
                count = v.parse().map_err(|_| anyhow::anyhow!("token `{token}`: block count `{v}` is not a whole number"))?;
            }
            if let Some(v) = a.key("size") {
                size = a.pixel_range("block size", v)?;
            }
            let shape = match a.key("shape") {
                None | Some("mixed") => BlockShape::Mixed,
                Some("rect") => BlockShape::Rect,
                Some("blob") => BlockShape::Blob,
                Some(other) => bail!("token `{token}`: unknown block shape `{other}` (rect, blob, mixed)"),
            };
            Model::Blocks { count, size, shape }
        }
        other => bail!(
            "unknown model or preset `{other}` in token `{token}` (models: {}; presets: {}; paper:N for N × the paper preset)",
            Model::ORDER.join(", "),
            PRESETS.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
        ),
    };
    a.finish()?;
    Ok(model)
}

/// Splits `cameras=terms` when the part before the first `=` is a camera list rather than a model's key.
fn split_scope(section: &str) -> (Option<&str>, &str) {
    match section.split_once('=') {
        Some((scope, rest)) if !scope.contains(':') && !scope.contains(',') => (Some(scope.trim()), rest),
        _ => (None, section),
    }
}

/// Parses the terms of one section (presets expanded) into models in application order.
fn parse_terms(terms: &str, depth: usize) -> Result<Vec<Model>> {
    let mut models: Vec<Model> = Vec::new();
    for token in terms.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        let expanded = match paper_level(token) {
            Some(level) => match level? {
                // Level 0: no model.
                t if t == "none" => Vec::new(),
                t => parse_terms(&t, depth + 1)?,
            },
            None => match preset(token) {
                Some(p) if p.contains(';') || p.contains('=') && split_scope(p).0.is_some() => {
                    bail!("preset `{token}` sets per-camera sections; use it alone (e.g. --depth-corruption {token})")
                }
                Some(p) if depth == 0 => parse_terms(p, depth + 1)?,
                Some(_) => bail!("preset `{token}` refers to another preset"),
                None => vec![parse_model(token)?],
            },
        };
        for m in expanded {
            if models.iter().any(|x| x.name() == m.name()) {
                bail!(
                    "model `{}` is given twice in `{terms}` (a preset may already set it)",
                    m.name()
                );
            }
            models.push(m);
        }
    }
    models.sort_by_key(Model::order);
    Ok(models)
}

impl Spec {
    /// Parses a spec; `valid_cameras` are the names a camera pattern may refer to.
    pub fn parse(text: &str, valid_cameras: &[&str]) -> Result<Spec> {
        let trimmed = text.trim();
        // A preset may stand for a whole spec with sections (realsense).
        let body = preset(trimmed).filter(|p| p.contains(';')).unwrap_or(trimmed);
        let mut sections: Vec<Section> = Vec::new();
        for raw in body.split(';').map(str::trim) {
            if raw.is_empty() && body.contains(';') {
                bail!("empty section in `{trimmed}`");
            }
            if let Some(prev) = sections.last() {
                if prev.scope.is_none() {
                    bail!("the section `{raw}` comes after a section for every camera and would never apply; put sections without cameras last");
                }
            }
            let (scope, terms) = split_scope(raw);
            let scope = match scope {
                None => None,
                Some(s) => {
                    let pats: Vec<String> = s.split('|').map(|p| p.trim().to_string()).collect();
                    for p in &pats {
                        let sc = Scope(vec![p.clone()]);
                        if p.is_empty() || !valid_cameras.iter().any(|c| sc.matches(c)) {
                            bail!(
                                "camera pattern `{p}` in `{raw}` matches no camera (cameras: {})",
                                valid_cameras.join(", ")
                            );
                        }
                    }
                    Some(Scope(pats))
                }
            };
            sections.push(Section {
                scope,
                models: parse_terms(terms, 0)?,
            });
        }
        Ok(Spec {
            text: trimmed.to_string(),
            sections,
        })
    }

    /// The models applied to one camera's views (empty: that camera's depth stays clean).
    pub fn models_for(&self, camera: &str) -> &[Model] {
        self.sections
            .iter()
            .find(|s| s.scope.as_ref().is_none_or(|sc| sc.matches(camera)))
            .map(|s| s.models.as_slice())
            .unwrap_or(&[])
    }

    /// Whether some camera's models read segmentation (the material model does).
    pub fn needs_segmentation(&self) -> bool {
        self.sections
            .iter()
            .any(|s| s.models.iter().any(|m| matches!(m, Model::Material { .. })))
    }

    pub fn is_none(&self) -> bool {
        self.sections.iter().all(|s| s.models.is_empty())
    }

    /// The spec with presets expanded and every parameter spelled out (what the run summary records).
    pub fn canonical(&self) -> String {
        if self.is_none() {
            return "none".into();
        }
        self.sections
            .iter()
            .map(|s| {
                let models = s
                    .models
                    .iter()
                    .map(Model::canonical)
                    .collect::<Vec<_>>()
                    .join(",");
                match &s.scope {
                    Some(sc) => format!(
                        "{}={}",
                        sc.0.join("|"),
                        if models.is_empty() { "none".into() } else { models }
                    ),
                    None => models,
                }
            })
            .collect::<Vec<_>>()
            .join(";")
    }

    /// Checks the parameters that depend on the image: every block must fit inside it.
    pub fn check_image(&self, width: usize, height: usize) -> Result<()> {
        for s in &self.sections {
            for m in &s.models {
                if let Model::Blocks { size, .. } = m {
                    if size[1] > width.min(height) {
                        bail!(
                            "token `{}`: a block of up to {} px does not fit a {width}×{height} image",
                            m.canonical(),
                            size[1]
                        );
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const CAMS: &[&str] = &["front", "wrist_left", "wrist_right"];

    fn err(s: &str) -> String {
        format!("{:#}", Spec::parse(s, CAMS).unwrap_err())
    }

    #[test]
    fn presets_and_models_parse() {
        for (name, _) in PRESETS {
            let s = Spec::parse(name, CAMS).unwrap();
            // The canonical text parses back to the same models.
            let again = Spec::parse(&s.canonical(), CAMS).unwrap();
            assert_eq!(again.sections, s.sections, "{name}");
        }
        let s = Spec::parse("holes:0.05,blocks:4x(20-48px),axial:d405", CAMS).unwrap();
        let names: Vec<_> = s.models_for("front").iter().map(Model::name).collect();
        assert_eq!(names, ["axial", "holes", "blocks"]);
        assert_eq!(
            s.models_for("front")[2],
            Model::Blocks {
                count: 4,
                size: [20, 48],
                shape: BlockShape::Mixed
            }
        );
        let r = Spec::parse("realsense", CAMS).unwrap();
        assert_eq!(
            r.models_for("wrist_left")[0],
            Model::Range { min: 0.07, max: 1.0 }
        );
        assert_eq!(r.models_for("front")[0], Model::Range { min: 0.11, max: 3.0 });
        let p = Spec::parse("wrist_*=d405,paper;paper", CAMS).unwrap();
        assert_eq!(p.models_for("wrist_right").len(), 8);
        assert_eq!(p.models_for("front").len(), 2);
        assert!(Spec::parse("none", CAMS).unwrap().is_none());
        assert!(Spec::parse("", CAMS).unwrap().is_none());
    }

    #[test]
    fn bad_specs_name_the_bad_token() {
        assert!(err("holes:0.05,blur:3").contains("unknown model or preset `blur`"));
        assert!(err("holes:1.5").contains("hole rate 1.5 is outside [0, 1]"));
        assert!(err("holes:-0.1").contains("outside [0, 1]"));
        assert!(err("blocks:4x(20-48px):shape=star").contains("unknown block shape `star`"));
        assert!(err("blocks:4x(48-20px)").contains("minimum above its maximum"));
        assert!(err("axial:d999").contains("unknown sensor `d999`"));
        assert!(err("axial").contains("give a sensor"));
        assert!(err("holes:0.1,holes:0.2").contains("`holes` is given twice"));
        assert!(err("paper,holes:0.2").contains("`holes` is given twice"));
        assert!(err("wrsit_*=d405;d435").contains("camera pattern `wrsit_*`"));
        assert!(err("d435;wrist_*=d405").contains("put sections without cameras last"));
        assert!(err("paper,realsense").contains("use it alone"));
        assert!(err("edge:0.02:drop=0.7:fly=0.5").contains("exceeds 1"));
        assert!(err("holes:0.1:size=3").contains("unknown parameter `size`"));
        assert!(err("range:0.5-0.2").contains("min < max"));
        assert!(
            err("paper:x").contains("token `paper:x`: `x` is not a severity level"),
            "{}",
            err("paper:x")
        );
        assert!(
            err("paper:-1").contains("token `paper:-1`: level -1 of `paper` is out of range"),
            "{}",
            err("paper:-1")
        );
        assert!(err("paper:101").contains("level 101 of `paper` is out of range"));
        assert!(err("paper:4,holes:0.1").contains("`holes` is given twice"));
        let s = Spec::parse("blocks:2x(100-300px)", CAMS).unwrap();
        assert!(
            format!("{:#}", s.check_image(256, 256).unwrap_err()).contains("does not fit a 256×256 image")
        );
        assert!(s.check_image(512, 512).is_ok());
    }

    #[test]
    fn a_ladder_level_as_a_token_is_the_sweeps_cell_at_that_level() {
        assert_eq!(
            level_spec("paper", 4.0).unwrap(),
            "holes:0.04,blocks:20x(28-60px)"
        );
        assert_eq!(level_spec("paper", 0.0).unwrap(), "none");
        for (name, levels) in [
            ("paper", &[0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 12.0][..]),
            ("holes", &[0.1, 0.3]),
            ("blocks", &[4.0, 12.0]),
        ] {
            for &n in levels {
                let cell = Spec::parse(&level_spec(name, n).unwrap(), CAMS).unwrap();
                let token = Spec::parse(&format!("{name}:{n}"), CAMS).unwrap();
                assert_eq!(token.sections, cell.sections, "{name}:{n}");
            }
        }
        // holes:0 and blocks:0 are models that remove nothing; the cells at level 0 have none.
        assert!(Spec::parse("paper:0", CAMS).unwrap().is_none());
        // paper:1 is the paper preset.
        assert_eq!(
            Spec::parse("paper:1", CAMS).unwrap().sections,
            Spec::parse("paper", CAMS).unwrap().sections
        );
        assert!(
            level_spec("holes", 1.5).is_err()
                && level_spec("blocks", 2.5).is_err()
                && level_spec("paper", f64::NAN).is_err()
        );
    }
}
