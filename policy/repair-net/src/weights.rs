//! Weights files: safetensors (little-endian F32 tensors by name, a JSON header with `__metadata__`), read
//! and written here so that the bytes are a function of the tensors alone (names in sorted order, no
//! random map order) and so that every way a file can be wrong is named with the file's path.
//!
//! A weights file's metadata holds `format` (`FORMAT`) and `arch` (the `Arch` as JSON); a checkpoint also
//! holds the optimizer's moments (`adam.m.<name>`, `adam.v.<name>`) and its own metadata.

use crate::arch::{Arch, FORMAT};
use anyhow::{anyhow, bail, Context, Result};
use serde_json::{json, Map, Value};
use std::collections::BTreeMap;
use std::path::Path;

/// Tensors by name (shape, values) and string metadata.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TensorFile {
    pub tensors: BTreeMap<String, (Vec<usize>, Vec<f32>)>,
    pub metadata: BTreeMap<String, String>,
}

impl TensorFile {
    /// The safetensors bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut header = Map::new();
        let mut offset = 0usize;
        for (name, (shape, values)) in &self.tensors {
            let end = offset + 4 * values.len();
            header.insert(
                name.clone(),
                json!({"dtype": "F32", "shape": shape, "data_offsets": [offset, end]}),
            );
            offset = end;
        }
        if !self.metadata.is_empty() {
            header.insert("__metadata__".into(), json!(self.metadata));
        }
        let mut text = serde_json::to_string(&Value::Object(header)).expect("a JSON map serialises");
        while !(8 + text.len()).is_multiple_of(8) {
            text.push(' ');
        }
        let mut out = Vec::with_capacity(8 + text.len() + offset);
        out.extend_from_slice(&(text.len() as u64).to_le_bytes());
        out.extend_from_slice(text.as_bytes());
        for (_, values) in self.tensors.values() {
            for v in values {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        out
    }

    /// Parses safetensors bytes (F32 tensors only); `what` names the file in every error.
    pub fn from_bytes(bytes: &[u8], what: &str) -> Result<TensorFile> {
        let raw = RawFile::parse(bytes, what)?;
        let mut file = TensorFile {
            metadata: raw.metadata.clone(),
            ..TensorFile::default()
        };
        for (name, t) in &raw.tensors {
            if t.dtype != "F32" {
                bail!(
                    "{what} is not a valid weights file: tensor `{name}` is {}, not F32",
                    t.dtype
                );
            }
            let values = t.f32s();
            if let Some(i) = values.iter().position(|v| !v.is_finite()) {
                bail!("{what} is not a valid weights file: tensor `{name}` holds a non-finite value at {i}");
            }
            file.tensors.insert(name.clone(), (t.shape.clone(), values));
        }
        Ok(file)
    }

    pub fn read(path: &Path) -> Result<TensorFile> {
        let bytes = std::fs::read(path)
            .with_context(|| format!("cannot read the weights file {}", path.display()))?;
        TensorFile::from_bytes(&bytes, &format!("{}", path.display()))
    }

    /// Writes to a temporary file beside `path` and renames it, so a kill never leaves a half-written file.
    pub fn write(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        }
        let tmp = path.with_extension("safetensors.tmp");
        std::fs::write(&tmp, self.to_bytes()).with_context(|| format!("cannot write {}", tmp.display()))?;
        std::fs::rename(&tmp, path)
            .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))
    }
}

/// The network's weights as values by name, checked against the architecture the file declares.
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    pub arch: Arch,
    /// In `Arch::params` order.
    pub values: Vec<(String, Vec<usize>, Vec<f32>)>,
    /// The file's metadata (training provenance among it).
    pub metadata: BTreeMap<String, String>,
}

impl Weights {
    pub fn from_values(arch: &Arch, values: Vec<(String, Vec<usize>, Vec<f32>)>) -> Weights {
        Weights {
            arch: arch.clone(),
            values,
            metadata: BTreeMap::new(),
        }
    }

    /// Reads the network's weights from a tensor file: its format and architecture from the metadata, then
    /// every parameter by name with its shape. Extra tensors (a checkpoint's optimizer state) are ignored.
    pub fn from_file(file: &TensorFile, what: &str) -> Result<Weights> {
        let format = file.metadata.get("format").map(String::as_str);
        if format != Some(FORMAT) {
            bail!(
                "{what} is not a depth-repair weights file: its metadata `format` is {} (want `{FORMAT}`; \
                 `harness train-repair` writes them)",
                format.map_or("missing".to_string(), |f| format!("`{f}`"))
            );
        }
        let arch: Arch = file
            .metadata
            .get("arch")
            .and_then(|a| serde_json::from_str(a).ok())
            .ok_or_else(|| anyhow!("{what}: its metadata has no valid `arch`"))?;
        let mut values = Vec::new();
        for p in arch.params() {
            let Some((shape, v)) = file.tensors.get(&p.name) else {
                bail!(
                    "{what}: tensor `{}` is missing (a file of another architecture?)",
                    p.name
                )
            };
            if *shape != p.shape {
                bail!(
                    "{what}: tensor `{}` has shape {shape:?}, the architecture needs {:?}",
                    p.name,
                    p.shape
                );
            }
            values.push((p.name, shape.clone(), v.clone()));
        }
        Ok(Weights {
            arch,
            values,
            metadata: file.metadata.clone(),
        })
    }

    /// FNV-1a (64-bit) over the architecture and every tensor's name, shape and values in order: equal
    /// digests, equal networks (the metadata, e.g. the training log, is left out).
    pub fn digest(&self) -> String {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for &b in bytes {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        eat(serde_json::to_string(&self.arch).unwrap().as_bytes());
        for (name, shape, values) in &self.values {
            eat(name.as_bytes());
            for &d in shape {
                eat(&(d as u64).to_le_bytes());
            }
            for v in values {
                eat(&v.to_le_bytes());
            }
        }
        format!("fnv1a64:{h:016x}")
    }

    /// The weights as a tensor file, with `format`, `arch` and the extra metadata.
    pub fn to_file(&self) -> TensorFile {
        let mut metadata = self.metadata.clone();
        metadata.insert("format".into(), FORMAT.into());
        metadata.insert("arch".into(), serde_json::to_string(&self.arch).unwrap());
        TensorFile {
            tensors: self
                .values
                .iter()
                .map(|(n, s, v)| (n.clone(), (s.clone(), v.clone())))
                .collect(),
            metadata,
        }
    }
}

/// One tensor of a safetensors file, its bytes borrowed.
#[derive(Clone, Debug)]
pub struct RawTensor<'a> {
    pub dtype: String,
    pub shape: Vec<usize>,
    pub bytes: &'a [u8],
}

impl RawTensor<'_> {
    pub fn f32s(&self) -> Vec<f32> {
        self.bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}

/// A safetensors file's header parsed, its tensors' bytes borrowed (any dtype).
#[derive(Clone, Debug)]
pub struct RawFile<'a> {
    pub tensors: BTreeMap<String, RawTensor<'a>>,
    pub metadata: BTreeMap<String, String>,
}

/// Bytes per element of the safetensors dtypes read here.
fn dtype_size(dtype: &str) -> Option<usize> {
    match dtype {
        "F32" | "I32" | "U32" => Some(4),
        "U8" | "I8" | "BOOL" => Some(1),
        "F16" | "BF16" | "I16" => Some(2),
        "F64" | "I64" => Some(8),
        _ => None,
    }
}

impl<'a> RawFile<'a> {
    pub fn parse(bytes: &'a [u8], what: &str) -> Result<RawFile<'a>> {
        let bad = |why: String| anyhow!("{what} is not a valid safetensors file: {why}");
        if bytes.len() < 8 {
            return Err(bad(format!(
                "{} bytes, shorter than the 8-byte header length",
                bytes.len()
            )));
        }
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap());
        if n > (bytes.len() - 8) as u64 {
            return Err(bad(format!(
                "its header claims {n} bytes but the file has {} after the length (truncated?)",
                bytes.len() - 8
            )));
        }
        let n = n as usize;
        let header: Map<String, Value> = serde_json::from_slice(&bytes[8..8 + n])
            .map_err(|e| bad(format!("its header is not a JSON object ({e})")))?;
        let data = &bytes[8 + n..];
        let mut file = RawFile {
            tensors: BTreeMap::new(),
            metadata: BTreeMap::new(),
        };
        for (name, info) in header {
            if name == "__metadata__" {
                let m = info
                    .as_object()
                    .ok_or_else(|| bad("__metadata__ is not a map".into()))?;
                for (k, v) in m {
                    let v = v
                        .as_str()
                        .ok_or_else(|| bad(format!("metadata `{k}` is not a string")))?;
                    file.metadata.insert(k.clone(), v.to_string());
                }
                continue;
            }
            let dtype = info["dtype"].as_str().unwrap_or("?").to_string();
            let size = dtype_size(&dtype).ok_or_else(|| bad(format!("tensor `{name}` has dtype {dtype}")))?;
            let shape: Vec<usize> = serde_json::from_value(info["shape"].clone())
                .map_err(|_| bad(format!("tensor `{name}` has no valid shape")))?;
            let [b, e]: [usize; 2] = serde_json::from_value(info["data_offsets"].clone())
                .map_err(|_| bad(format!("tensor `{name}` has no valid data_offsets")))?;
            let len: usize = shape.iter().product();
            if e < b || e > data.len() || e - b != size * len {
                return Err(bad(format!(
                    "tensor `{name}` ({shape:?}) has data [{b}, {e}) in {} data bytes (truncated or damaged)",
                    data.len()
                )));
            }
            file.tensors.insert(
                name,
                RawTensor {
                    dtype,
                    shape,
                    bytes: &data[b..e],
                },
            );
        }
        Ok(file)
    }
}
