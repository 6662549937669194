//! Network weights in safetensors files, so trained curiosity and policy networks can move
//! between runs and tasks. Tensors are named by layer (`predictor.layer0.weight`, PyTorch's
//! `out × in` layout), next to the normaliser statistics and the RND permutation; every shape,
//! name or kind mismatch is an [`Error::Weights`].

use super::adam::Adam;
use super::mlp::Mlp;
use super::norm::RunningNorm;
use super::real::Real;
use crate::error::Error;
use safetensors::Dtype;
use safetensors::tensor::{SafeTensors, TensorView};
use std::collections::HashMap;
use std::path::Path;

/// Value of the `format` metadata key of every file curio writes.
pub const FORMAT: &str = "curio-nn/1";

/// Collects named tensors and writes one safetensors file.
#[derive(Debug)]
pub struct TensorWriter {
    meta: HashMap<String, String>,
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
}

impl TensorWriter {
    /// A file for a module of kind `kind` (`rnd`, `fd`, `ppo`, …; checked on load).
    pub fn new(kind: &str) -> Self {
        let mut meta = HashMap::new();
        meta.insert("format".to_string(), FORMAT.to_string());
        meta.insert("kind".to_string(), kind.to_string());
        Self { meta, tensors: Vec::new() }
    }

    /// Adds a metadata entry.
    pub fn meta(&mut self, key: &str, value: String) {
        self.meta.insert(key.to_string(), value);
    }

    /// Adds a tensor of scalars.
    pub fn real<T: Real>(&mut self, name: &str, shape: &[usize], data: &[T]) {
        debug_assert_eq!(shape.iter().product::<usize>(), data.len());
        let mut bytes = vec![0u8; data.len() * T::BYTES];
        for (b, &v) in bytes.chunks_exact_mut(T::BYTES).zip(data) {
            v.write_le(b);
        }
        self.tensors.push((name.to_string(), T::DTYPE, shape.to_vec(), bytes));
    }

    /// Adds an index vector as an I64 tensor.
    pub fn index(&mut self, name: &str, data: &[usize]) {
        let bytes: Vec<u8> = data.iter().flat_map(|&v| (v as i64).to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::I64, vec![data.len()], bytes));
    }

    /// Adds every layer of `mlp` as `{prefix}layer{l}.weight` (`out × in`) and `.bias`.
    pub fn mlp<T: Real>(&mut self, prefix: &str, mlp: &Mlp<T>) {
        let sizes = mlp.sizes();
        self.meta(&format!("{prefix}sizes"), sizes.iter().map(|s| s.to_string()).collect::<Vec<_>>().join(","));
        let acts: Vec<&str> = (0..mlp.layers()).map(|l| mlp.activation(l).name()).collect();
        self.meta(&format!("{prefix}activations"), acts.join(","));
        for l in 0..mlp.layers() {
            let (i, o) = (sizes[l], sizes[l + 1]);
            let (w, b) = mlp.layer(l);
            let mut wt = vec![T::ZERO; i * o];
            for r in 0..i {
                for c in 0..o {
                    wt[c * i + r] = w[r * o + c];
                }
            }
            self.real(&format!("{prefix}layer{l}.weight"), &[o, i], &wt);
            self.real(&format!("{prefix}layer{l}.bias"), &[o], b);
        }
    }

    /// Adds a normaliser's mean, variance and count (f64).
    pub fn norm(&mut self, prefix: &str, norm: &RunningNorm) {
        let d = norm.dim();
        self.real(&format!("{prefix}mean"), &[d], norm.mean());
        self.real(&format!("{prefix}var"), &[d], norm.var());
        self.real(&format!("{prefix}count"), &[1], &[norm.count()]);
    }

    /// Adds an optimiser's step count (`{prefix}steps` metadata) and moments (`{prefix}m`,
    /// `{prefix}v`), for a checkpoint.
    pub fn adam<T: Real>(&mut self, prefix: &str, adam: &Adam<T>) {
        let (t, m, v) = adam.state();
        self.meta(&format!("{prefix}steps"), t.to_string());
        self.real(&format!("{prefix}m"), &[m.len()], m);
        self.real(&format!("{prefix}v"), &[v.len()], v);
    }

    /// Writes the file.
    pub fn write(self, path: &Path) -> Result<(), Error> {
        let bytes = self.to_bytes()?;
        std::fs::write(path, bytes).map_err(|e| Error::Io(format!("{}: {e}", path.display())))
    }

    /// The file's bytes (what [`TensorWriter::write`] writes), e.g. for a checkpoint.
    pub fn to_bytes(self) -> Result<Vec<u8>, Error> {
        let mut views = Vec::with_capacity(self.tensors.len());
        for (name, dtype, shape, bytes) in &self.tensors {
            let v = TensorView::new(*dtype, shape.clone(), bytes).map_err(|e| Error::Weights(format!("tensor {name}: {e}")))?;
            views.push((name.clone(), v));
        }
        safetensors::serialize(views, Some(self.meta)).map_err(|e| Error::Weights(format!("serialising: {e}")))
    }
}

/// The largest weights file [`read_weights_file`] reads. curio's networks are MLPs of a few
/// hundred thousand parameters (~1 MB of f32); a file 256× that is not one of them, and a path
/// such as `/dev/zero` must end in an error, not in reading until memory runs out.
pub const MAX_WEIGHTS_FILE: u64 = 256 << 20;

/// The bytes of the weights file at `path`, at most [`MAX_WEIGHTS_FILE`] of them: a longer file
/// (or an endless one) is an [`Error::Weights`] after reading one byte past the limit.
pub fn read_weights_file(path: &Path) -> Result<Vec<u8>, Error> {
    use std::io::Read;
    let io = |e: std::io::Error| Error::Io(format!("{}: {e}", path.display()));
    let mut bytes = Vec::new();
    std::fs::File::open(path).map_err(io)?.take(MAX_WEIGHTS_FILE + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > MAX_WEIGHTS_FILE {
        return Err(Error::Weights(format!(
            "{} is longer than {} MiB, larger than any curio network",
            path.display(),
            MAX_WEIGHTS_FILE >> 20
        )));
    }
    Ok(bytes)
}

/// Reads named tensors of one safetensors file, checking names, dtypes and shapes.
pub struct TensorReader<'a> {
    st: SafeTensors<'a>,
    meta: HashMap<String, String>,
}

impl<'a> TensorReader<'a> {
    /// Parses `bytes`; the file must be curio's format and of kind `kind`.
    pub fn new(bytes: &'a [u8], kind: &str) -> Result<Self, Error> {
        let st = SafeTensors::deserialize(bytes).map_err(|e| Error::Weights(format!("not a valid safetensors file: {e}")))?;
        let (_, md) = SafeTensors::read_metadata(bytes).map_err(|e| Error::Weights(format!("not a valid safetensors file: {e}")))?;
        let meta = md.metadata().clone().unwrap_or_default();
        match meta.get("format") {
            Some(f) if f == FORMAT => {}
            Some(f) => return Err(Error::Weights(format!("not a curio weights file (format '{f}', expected '{FORMAT}')"))),
            None => return Err(Error::Weights(format!("not a curio weights file (no format, expected '{FORMAT}')"))),
        }
        match meta.get("kind") {
            Some(k) if k == kind => {}
            Some(k) => return Err(Error::Weights(format!("the file holds '{k}' networks, not '{kind}' ones"))),
            None => return Err(Error::Weights(format!("the file names no network kind, expected '{kind}'"))),
        }
        Ok(Self { st, meta })
    }

    /// A metadata value.
    pub fn meta(&self, key: &str) -> Option<&str> {
        self.meta.get(key).map(String::as_str)
    }

    fn raw(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<&'a [u8], Error> {
        let t = self.st.tensor(name).map_err(|_| Error::Weights(format!("tensor {name} missing")))?;
        if t.dtype() != dtype {
            return Err(Error::Weights(format!("tensor {name} has dtype {:?}, expected {dtype:?}", t.dtype())));
        }
        if t.shape() != shape {
            return Err(Error::Weights(format!("tensor {name} has shape {:?}, expected {shape:?}", t.shape())));
        }
        Ok(t.data())
    }

    /// Reads a scalar tensor of exactly `shape` into `out`.
    pub fn real<T: Real>(&self, name: &str, shape: &[usize], out: &mut [T]) -> Result<(), Error> {
        let data = self.raw(name, T::DTYPE, shape)?;
        if data.len() != out.len() * T::BYTES {
            return Err(Error::Weights(format!("tensor {name} holds {} bytes, expected {}", data.len(), out.len() * T::BYTES)));
        }
        for (o, b) in out.iter_mut().zip(data.chunks_exact(T::BYTES)) {
            *o = T::read_le(b);
            if !o.to_f64().is_finite() {
                return Err(Error::Weights(format!("tensor {name} contains a non-finite value")));
            }
        }
        Ok(())
    }

    /// Reads an I64 index vector of length `len`.
    pub fn index(&self, name: &str, len: usize) -> Result<Vec<usize>, Error> {
        let data = self.raw(name, Dtype::I64, &[len])?;
        data.chunks_exact(8)
            .map(|b| {
                let v = i64::from_le_bytes(b.try_into().expect("chunks of 8"));
                usize::try_from(v).map_err(|_| Error::Weights(format!("tensor {name} has a negative index")))
            })
            .collect()
    }

    /// Reads every layer of `mlp` (whose architecture must match the file's).
    pub fn mlp<T: Real>(&self, prefix: &str, mlp: &mut Mlp<T>) -> Result<(), Error> {
        let want: String = mlp.sizes().iter().map(|s| s.to_string()).collect::<Vec<_>>().join(",");
        match self.meta(&format!("{prefix}sizes")) {
            Some(s) if s == want => {}
            other => return Err(Error::Weights(format!("{prefix}: layer sizes {other:?} in file, network has [{want}]"))),
        }
        let acts: Vec<&str> = (0..mlp.layers()).map(|l| mlp.activation(l).name()).collect();
        let want_acts = acts.join(",");
        match self.meta(&format!("{prefix}activations")) {
            Some(s) if s == want_acts => {}
            other => return Err(Error::Weights(format!("{prefix}: activations {other:?} in file, network has [{want_acts}]"))),
        }
        let sizes = mlp.sizes().to_vec();
        for l in 0..mlp.layers() {
            let (i, o) = (sizes[l], sizes[l + 1]);
            let mut wt = vec![T::ZERO; i * o];
            self.real(&format!("{prefix}layer{l}.weight"), &[o, i], &mut wt)?;
            let (w, b) = mlp.layer_mut(l);
            for r in 0..i {
                for c in 0..o {
                    w[r * o + c] = wt[c * i + r];
                }
            }
            self.real(&format!("{prefix}layer{l}.bias"), &[o], b)?;
        }
        Ok(())
    }

    /// Reads an optimiser's state ([`TensorWriter::adam`]) into `adam`, whose size must match;
    /// on error `adam` is unchanged.
    pub fn adam<T: Real>(&self, prefix: &str, adam: &mut Adam<T>) -> Result<(), Error> {
        let n = adam.state().1.len();
        let t: u32 = self
            .meta(&format!("{prefix}steps"))
            .and_then(|s| s.parse().ok())
            .ok_or_else(|| Error::Weights(format!("{prefix}steps missing or not a count")))?;
        let mut m = vec![T::ZERO; n];
        let mut v = vec![T::ZERO; n];
        self.real(&format!("{prefix}m"), &[n], &mut m)?;
        self.real(&format!("{prefix}v"), &[n], &mut v)?;
        if v.iter().any(|x| x.to_f64() < 0.0) {
            return Err(Error::Weights(format!("{prefix}v holds a negative second moment")));
        }
        adam.set_state(t, &m, &v);
        Ok(())
    }

    /// Reads a scalar stored as a metadata entry (counters of a checkpoint).
    pub fn meta_parse<V: std::str::FromStr>(&self, key: &str) -> Result<V, Error> {
        self.meta(key).and_then(|s| s.parse().ok()).ok_or_else(|| Error::Weights(format!("{key} missing or malformed")))
    }

    /// Reads a normaliser's statistics.
    pub fn norm(&self, prefix: &str, norm: &mut RunningNorm) -> Result<(), Error> {
        let d = norm.dim();
        let mut mean = vec![0.0f64; d];
        let mut var = vec![0.0f64; d];
        let mut count = [0.0f64];
        self.real(&format!("{prefix}mean"), &[d], &mut mean)?;
        self.real(&format!("{prefix}var"), &[d], &mut var)?;
        self.real(&format!("{prefix}count"), &[1], &mut count)?;
        if var.iter().any(|&v| v < 0.0) || count[0] < 0.0 {
            return Err(Error::Weights(format!("{prefix}: negative variance or count")));
        }
        norm.set(&mean, &var, count[0]);
        Ok(())
    }
}
