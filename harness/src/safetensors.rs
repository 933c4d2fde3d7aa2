//! The `safetensors` file format, written (and read back) by hand: an 8-byte little-endian header length,
//! a JSON header naming each tensor's dtype, shape and byte range (`data_offsets`, relative to the data
//! that follows the header; `__metadata__` holds string pairs), padded with spaces to a multiple of 8 bytes,
//! then the tensors' raw little-endian data, contiguous and in header order. What Hugging Face's
//! `safetensors` package reads (`safetensors.numpy.load_file`; `harness/tests/repair_data.rs` loads the files
//! with it). Written here rather than with the `safetensors` crate so that the bytes are a function of the
//! data alone (the crate keeps `__metadata__` in a randomly seeded hash map) and so that a file streams to
//! disk tensor by tensor.

use anyhow::{bail, ensure, Context, Result};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// The element types this project writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    U8,
    I32,
    F32,
}

impl Dtype {
    pub fn name(self) -> &'static str {
        match self {
            Dtype::U8 => "U8",
            Dtype::I32 => "I32",
            Dtype::F32 => "F32",
        }
    }
    pub fn size(self) -> usize {
        match self {
            Dtype::U8 => 1,
            Dtype::I32 | Dtype::F32 => 4,
        }
    }
    fn parse(s: &str) -> Option<Dtype> {
        match s {
            "U8" => Some(Dtype::U8),
            "I32" => Some(Dtype::I32),
            "F32" => Some(Dtype::F32),
            _ => None,
        }
    }
}

/// One tensor's name, element type and shape.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TensorInfo {
    pub name: String,
    pub dtype: Dtype,
    pub shape: Vec<usize>,
}

impl TensorInfo {
    pub fn new(name: &str, dtype: Dtype, shape: &[usize]) -> TensorInfo {
        TensorInfo {
            name: name.into(),
            dtype,
            shape: shape.to_vec(),
        }
    }
    pub fn bytes(&self) -> usize {
        self.shape.iter().product::<usize>() * self.dtype.size()
    }
}

/// The header: the JSON object (keys sorted, so the text is a function of its content) padded with spaces to
/// a multiple of 8 bytes, as the reference writer pads it.
fn header(metadata: &BTreeMap<String, String>, tensors: &[TensorInfo]) -> Result<Vec<u8>> {
    let mut obj = serde_json::Map::new();
    if !metadata.is_empty() {
        obj.insert("__metadata__".into(), serde_json::to_value(metadata)?);
    }
    let mut offset = 0usize;
    for t in tensors {
        ensure!(
            t.name != "__metadata__" && !obj.contains_key(&t.name),
            "tensor name `{}` is reserved or repeated",
            t.name
        );
        let n = t.bytes();
        obj.insert(
            t.name.clone(),
            serde_json::json!({"dtype": t.dtype.name(), "shape": t.shape, "data_offsets": [offset, offset + n]}),
        );
        offset += n;
    }
    let mut text = serde_json::to_string(&serde_json::Value::Object(obj))?.into_bytes();
    text.resize(text.len().next_multiple_of(8), b' ');
    Ok(text)
}

/// Counts what passes through, so that each tensor's writer is checked against its declared size.
struct Counting<W> {
    inner: W,
    n: usize,
}

impl<W: Write> Write for Counting<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let k = self.inner.write(buf)?;
        self.n += k;
        Ok(k)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes a safetensors file at `path` (created or truncated): `write_data(i, w)` writes tensor i's data, in
/// the order of `tensors`; each must write exactly its declared size. Returns the file's size in bytes.
pub fn write_file(
    path: &Path,
    metadata: &BTreeMap<String, String>,
    tensors: &[TensorInfo],
    mut write_data: impl FnMut(usize, &mut dyn Write) -> std::io::Result<()>,
) -> Result<u64> {
    let head = header(metadata, tensors)?;
    let file = std::fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = Counting {
        inner: std::io::BufWriter::with_capacity(8 << 20, file),
        n: 0,
    };
    let io = |e: std::io::Error| anyhow::Error::from(e).context(format!("cannot write {}", path.display()));
    w.write_all(&(head.len() as u64).to_le_bytes()).map_err(io)?;
    w.write_all(&head).map_err(io)?;
    for (i, t) in tensors.iter().enumerate() {
        let before = w.n;
        write_data(i, &mut w).map_err(io)?;
        let wrote = w.n - before;
        if wrote != t.bytes() {
            bail!(
                "tensor `{}` of {}: {wrote} bytes written for a declared {:?} {}",
                t.name,
                path.display(),
                t.shape,
                t.dtype.name()
            );
        }
    }
    w.flush().map_err(io)?;
    Ok(w.n as u64)
}

/// Writes values as little-endian bytes.
pub fn write_f32(w: &mut dyn Write, v: &[f32]) -> std::io::Result<()> {
    let mut buf = [0u8; 4096];
    for chunk in v.chunks(1024) {
        for (b, x) in buf.chunks_exact_mut(4).zip(chunk) {
            b.copy_from_slice(&x.to_le_bytes());
        }
        w.write_all(&buf[..4 * chunk.len()])?;
    }
    Ok(())
}

/// Writes values as little-endian bytes.
pub fn write_i32(w: &mut dyn Write, v: &[i32]) -> std::io::Result<()> {
    let mut buf = [0u8; 4096];
    for chunk in v.chunks(1024) {
        for (b, x) in buf.chunks_exact_mut(4).zip(chunk) {
            b.copy_from_slice(&x.to_le_bytes());
        }
        w.write_all(&buf[..4 * chunk.len()])?;
    }
    Ok(())
}

/// A file read back: its metadata and each tensor with its raw little-endian bytes.
pub struct File {
    pub metadata: BTreeMap<String, String>,
    pub tensors: BTreeMap<String, (TensorInfo, Vec<u8>)>,
}

impl File {
    /// Reads and checks a file: the header parses, the byte ranges tile the data exactly and match each
    /// tensor's shape and type.
    pub fn read(path: &Path) -> Result<File> {
        let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let bad = |what: &str| anyhow::anyhow!("{} is not a safetensors file: {what}", path.display());
        ensure!(bytes.len() >= 8, bad("shorter than its header length"));
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let data = bytes
            .get(8 + n..)
            .ok_or_else(|| bad("header longer than the file"))?;
        let head: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&bytes[8..8 + n]).map_err(|e| bad(&format!("header: {e}")))?;
        let mut metadata = BTreeMap::new();
        let mut ranges: Vec<(usize, usize, TensorInfo)> = Vec::new();
        for (name, v) in head {
            if name == "__metadata__" {
                metadata = serde_json::from_value(v).map_err(|e| bad(&format!("__metadata__: {e}")))?;
                continue;
            }
            let dtype = v["dtype"]
                .as_str()
                .and_then(Dtype::parse)
                .ok_or_else(|| bad(&format!("tensor {name}: dtype")))?;
            let shape: Vec<usize> = serde_json::from_value(v["shape"].clone())
                .map_err(|_| bad(&format!("tensor {name}: shape")))?;
            let [a, b]: [usize; 2] = serde_json::from_value(v["data_offsets"].clone())
                .map_err(|_| bad(&format!("tensor {name}: data_offsets")))?;
            let info = TensorInfo { name, dtype, shape };
            ensure!(
                b >= a && b - a == info.bytes(),
                bad(&format!("tensor {}: range and shape disagree", info.name))
            );
            ranges.push((a, b, info));
        }
        ranges.sort_by_key(|r| r.0);
        let mut end = 0;
        let mut tensors = BTreeMap::new();
        for (a, b, info) in ranges {
            ensure!(
                a == end,
                bad(&format!("tensor {}: a gap or an overlap", info.name))
            );
            end = b;
            tensors.insert(info.name.clone(), (info, data[a..b].to_vec()));
        }
        ensure!(end == data.len(), bad("data beyond the last tensor"));
        Ok(File { metadata, tensors })
    }

    pub fn info(&self, name: &str) -> Option<&TensorInfo> {
        self.tensors.get(name).map(|t| &t.0)
    }
    pub fn u8(&self, name: &str) -> &[u8] {
        &self.tensors[name].1
    }
    pub fn f32(&self, name: &str) -> Vec<f32> {
        self.tensors[name]
            .1
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
    pub fn i32(&self, name: &str) -> Vec<i32> {
        self.tensors[name]
            .1
            .chunks_exact(4)
            .map(|c| i32::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_reads_back_as_written_with_an_aligned_header() {
        let dir = std::env::temp_dir().join(format!("harness-safetensors-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.safetensors");
        let tensors = [
            TensorInfo::new("b", Dtype::F32, &[2, 3]),
            TensorInfo::new("a", Dtype::I32, &[1]),
            TensorInfo::new("c", Dtype::U8, &[5]),
        ];
        let meta = BTreeMap::from([("k".to_string(), "v".to_string())]);
        let f: Vec<f32> = (0..6).map(|i| i as f32 * 0.5).collect();
        let size = write_file(&path, &meta, &tensors, |i, w| match i {
            0 => write_f32(w, &f),
            1 => write_i32(w, &[-7]),
            _ => w.write_all(&[1, 2, 3, 4, 5]),
        })
        .unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(bytes.len() as u64, size);
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap());
        assert_eq!(n % 8, 0, "the header is padded to 8 bytes");
        let back = File::read(&path).unwrap();
        assert_eq!(back.metadata, meta);
        assert_eq!(back.f32("b"), f);
        assert_eq!(back.i32("a"), [-7]);
        assert_eq!(back.u8("c"), [1, 2, 3, 4, 5]);
        assert_eq!(back.info("b").unwrap().shape, [2, 3]);
        // A writer that writes the wrong amount is refused.
        assert!(write_file(&path, &meta, &tensors[2..], |_, w| w.write_all(&[1])).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
