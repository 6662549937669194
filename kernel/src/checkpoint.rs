//! Checkpoints exist so a long search survives a killed job: the planner's whole state — tree,
//! candidate buffer, learned modules with their optimiser moments, every random stream and the
//! counters — as one self-checking byte string that [`crate::Planner::restore`] turns back into
//! the same search, bit for bit.
//!
//! ## Format
//!
//! ```text
//! magic "CURIOCKP" (8 bytes) | format version u32 | payload length u64 | FNV-1a-64 of the payload u64 | payload
//! ```
//!
//! All integers are little-endian and floats are stored as their bit patterns, so a restored
//! value is the saved one exactly. The payload is a sequence of length-prefixed sections read
//! by [`Reader`], whose every read is bounds-checked: a truncated, corrupted or foreign byte
//! string is a [`CheckpointError`], never a panic or an allocation larger than the input.
//!
//! ## States
//!
//! A tree node's simulator state is either encoded by the simulator ([`StateStorage::Encoded`],
//! through [`StateCodec`]) or not stored at all ([`StateStorage::Replayed`]): the restore then
//! rebuilds it by expanding the node's recorded action and seed from its parent's state, which
//! the [`Simulator`] contract (expansion is a pure function of state, action and seed) makes the
//! very state the search had. Either way the restored state's observation is checked against the
//! stored row bit for bit.

use crate::sim::Simulator;

/// The first bytes of every checkpoint.
pub const MAGIC: &[u8; 8] = b"CURIOCKP";

/// The format version this build writes and the only one it reads.
pub const VERSION: u32 = 1;

/// Bytes before the payload: magic, version, length, checksum.
pub const HEADER_LEN: usize = 8 + 4 + 8 + 8;

/// Why a checkpoint cannot be written or restored. Every variant's message is one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckpointError {
    /// The bytes do not start with [`MAGIC`].
    #[error("not a curio checkpoint")]
    NotACheckpoint,
    /// Written by a build with another format version.
    #[error("checkpoint format version {found}, this build reads version {expected}")]
    Version {
        /// The file's version.
        found: u32,
        /// [`VERSION`].
        expected: u32,
    },
    /// Shorter than its header says (a write cut short, a truncated copy).
    #[error("checkpoint is truncated ({got} of {expected} bytes)")]
    Truncated {
        /// Bytes present.
        got: u64,
        /// Bytes the header announces.
        expected: u64,
    },
    /// The payload's checksum does not match: the bytes were changed after writing.
    #[error("checkpoint is corrupt (checksum mismatch)")]
    Checksum,
    /// The payload parsed but holds values no planner wrote.
    #[error("checkpoint is corrupt: {0}")]
    Corrupt(String),
    /// The checkpoint belongs to another search (task, seed, configuration, modules).
    #[error("checkpoint does not match this run: {0}")]
    Mismatch(String),
    /// A part of the search cannot be saved (a module or simulator without checkpoint support).
    #[error("cannot checkpoint: {0}")]
    Unsupported(String),
    /// A restored state does not reproduce the observation saved with it: the simulator is not
    /// deterministic, or not the one the checkpoint was written with.
    #[error("restoring node {node} gave another state than the saved one: the simulator is not deterministic or not this run's")]
    Diverged {
        /// The node (or, past the tree, the candidate buffer row `nodes + row`).
        node: usize,
    },
}

/// How a simulator's states go into a checkpoint.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StateStorage {
    /// [`StateCodec::encode_state`] writes each state and [`StateCodec::decode_state`] reads it.
    Encoded,
    /// Nothing is stored; each state is rebuilt by re-expanding its edge from its parent (see the
    /// module docs). For worlds whose state is an engine's internals (contact caches, islands),
    /// which no stable encoding captures but re-simulation reproduces exactly.
    Replayed,
}

/// A simulator whose search can be checkpointed: how its states are saved and restored.
///
/// Contract for [`StateStorage::Encoded`]: `decode_state(encode_state(s))` is a state that
/// behaves exactly as `s` does (same observation, same expansions, same goal test).
pub trait StateCodec: Simulator {
    /// How this simulator's states are stored.
    fn state_storage(&self) -> StateStorage;

    /// Appends `state`'s encoding to `out`. Only called for [`StateStorage::Encoded`]; the
    /// default refuses.
    fn encode_state(&self, state: &Self::State, out: &mut Vec<u8>) -> Result<(), CheckpointError> {
        let _ = (state, out);
        Err(CheckpointError::Unsupported("this simulator does not encode its states".into()))
    }

    /// The state `bytes` encode (all of them). Only called for [`StateStorage::Encoded`]; the
    /// default refuses. Bad bytes are an error, never a panic.
    fn decode_state(&self, bytes: &[u8]) -> Result<Self::State, CheckpointError> {
        let _ = bytes;
        Err(CheckpointError::Unsupported("this simulator does not decode states".into()))
    }
}

/// FNV-1a, 64 bits: a checksum against torn or altered files (not against an adversary), with
/// no dependency and fixed output on every platform.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    fnv1a64_continue(FNV1A64_START, bytes)
}

/// [`fnv1a64`]'s value before any byte: `fnv1a64_continue(FNV1A64_START, b) == fnv1a64(b)`.
pub const FNV1A64_START: u64 = 0xcbf2_9ce4_8422_2325;

/// [`fnv1a64`] of the bytes `h` was the checksum of followed by `bytes`, for a file that grows
/// by appending (the CLI's batches.jsonl, whose checksummed length a checkpoint records).
pub fn fnv1a64_continue(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Wraps `payload` in the header (magic, version, length, checksum).
pub fn seal(payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&fnv1a64(payload).to_le_bytes());
    out.extend_from_slice(payload);
    out
}

/// The payload of a sealed checkpoint, after checking magic, version, length and checksum.
pub fn open(bytes: &[u8]) -> Result<&[u8], CheckpointError> {
    if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
        return Err(CheckpointError::NotACheckpoint);
    }
    if bytes.len() < HEADER_LEN {
        return Err(CheckpointError::Truncated { got: bytes.len() as u64, expected: HEADER_LEN as u64 });
    }
    let u32_at = |i: usize| u32::from_le_bytes(bytes[i..i + 4].try_into().expect("4 bytes"));
    let u64_at = |i: usize| u64::from_le_bytes(bytes[i..i + 8].try_into().expect("8 bytes"));
    let version = u32_at(8);
    if version != VERSION {
        return Err(CheckpointError::Version { found: version, expected: VERSION });
    }
    let len = u64_at(12);
    let body = &bytes[HEADER_LEN..];
    if (body.len() as u64) < len {
        return Err(CheckpointError::Truncated { got: bytes.len() as u64, expected: HEADER_LEN as u64 + len });
    }
    if body.len() as u64 > len {
        return Err(CheckpointError::Corrupt(format!("{} bytes past the announced end", body.len() as u64 - len)));
    }
    if fnv1a64(body) != u64_at(20) {
        return Err(CheckpointError::Checksum);
    }
    Ok(body)
}

/// The caller's metadata a checkpoint stores ([`crate::Planner::checkpoint`]'s `meta`), after
/// checking the header and checksum, without building a planner.
pub fn caller_meta(bytes: &[u8]) -> Result<&[u8], CheckpointError> {
    Reader::new(open(bytes)?).bytes("caller metadata")
}

/// Appends what every search's checkpoint opens with, in this order: the caller's `meta` bytes
/// verbatim, the search's identity (what [`read_head`] compares), its counters and its random
/// streams.
pub(crate) fn write_head(
    w: &mut Writer,
    meta: &[u8],
    identity: &str,
    progress: &crate::progress::Progress,
    streams: &[&crate::rng::PlanRng],
) {
    w.bytes(meta);
    w.bytes(identity.as_bytes());
    write_progress(w, progress);
    for s in streams {
        write_rng(w, s);
    }
}

/// Opens a checkpoint (header and checksum) and reads what [`write_head`] wrote, refusing one
/// whose identity is not `identity`: the reader past the head, the counters, and the random
/// streams named (for error messages) by `streams`.
pub(crate) fn read_head<'a, const N: usize>(
    bytes: &'a [u8],
    identity: &str,
    streams: [&str; N],
) -> Result<(Reader<'a>, crate::progress::Progress, [crate::rng::PlanRng; N]), CheckpointError> {
    let mut r = Reader::new(open(bytes)?);
    r.bytes("caller metadata")?;
    check_identity(r.bytes("kernel identity")?, identity)?;
    let progress = read_progress(&mut r)?;
    let mut read = Vec::with_capacity(N);
    for what in streams {
        read.push(read_rng(&mut r, what)?);
    }
    let read = read.try_into().map_err(|_| CheckpointError::Corrupt("random streams".into()))?;
    Ok((r, progress, read))
}

/// Appends the curiosity module's and the policy's own saved state
/// ([`crate::Curiosity::save_state`], [`crate::Policy::save_state`]), each length-prefixed.
pub(crate) fn write_modules(w: &mut Writer, curiosity: &impl crate::Curiosity, policy: &impl crate::Policy) -> Result<(), crate::Error> {
    let mut part = Vec::new();
    curiosity.save_state(&mut part)?;
    w.bytes(&part);
    part.clear();
    policy.save_state(&mut part)?;
    w.bytes(&part);
    Ok(())
}

/// Appends a random stream's whole state.
fn write_rng(w: &mut Writer, rng: &crate::rng::PlanRng) {
    w.bytes(serde_json::to_string(rng).expect("a PCG state serialises").as_bytes());
}

/// Reads what [`write_rng`] wrote.
fn read_rng(r: &mut Reader<'_>, what: &str) -> Result<crate::rng::PlanRng, CheckpointError> {
    let b = r.bytes(what)?;
    serde_json::from_slice(b).map_err(|_| CheckpointError::Corrupt(format!("{what} is not a generator state")))
}

/// Appends a search's counters (all but `nodes`, which the restored tree gives).
fn write_progress(w: &mut Writer, p: &crate::progress::Progress) {
    w.u64(p.samples);
    w.u64(p.feasible);
    w.u64s(&p.infeasible.to_array());
    w.u64(p.batches);
    w.u64(u64::try_from(p.elapsed.as_nanos()).unwrap_or(u64::MAX));
    w.f32(p.train_loss);
    w.f32(p.mean_novelty);
    w.f32(p.feasible_fraction);
}

/// Reads an infeasibility count per reason.
pub(crate) fn read_infeasible(r: &mut Reader<'_>, what: &str) -> Result<crate::sim::InfeasibleCounts, CheckpointError> {
    let counts: [u64; 7] = r.u64s(what)?.try_into().map_err(|_| CheckpointError::Corrupt(format!("{what}: wrong number of reasons")))?;
    Ok(crate::sim::InfeasibleCounts::from_array(counts))
}

/// Reads what [`write_progress`] wrote, checking that the sample counts add up.
fn read_progress(r: &mut Reader<'_>) -> Result<crate::progress::Progress, CheckpointError> {
    let samples = r.u64("samples")?;
    let feasible = r.u64("feasible samples")?;
    let infeasible = read_infeasible(r, "infeasible counts")?;
    if feasible.checked_add(infeasible.iter().map(|(_, n)| n).fold(0u64, u64::saturating_add)) != Some(samples) {
        return Err(CheckpointError::Corrupt("the sample counts do not add up".into()));
    }
    Ok(crate::progress::Progress {
        samples,
        feasible,
        infeasible,
        batches: r.u64("batches")?,
        elapsed: std::time::Duration::from_nanos(r.u64("elapsed")?),
        train_loss: r.f32("train loss")?,
        mean_novelty: r.f32("mean novelty")?,
        feasible_fraction: r.f32("feasible fraction")?,
        nodes: 0,
    })
}

/// Refuses a checkpoint whose saved identity (a search's description, JSON) is not `ours`,
/// naming the first field that differs.
fn check_identity(saved: &[u8], ours: &str) -> Result<(), CheckpointError> {
    if saved == ours.as_bytes() {
        return Ok(());
    }
    let saved: serde_json::Value = serde_json::from_slice(saved).unwrap_or(serde_json::Value::Null);
    let ours: serde_json::Value = serde_json::from_str(ours).expect("our identity is JSON");
    let differs = ours.as_object().into_iter().flatten().find(|(k, v)| saved.get(k.as_str()) != Some(v)).map_or_else(
        || "its description".to_string(),
        |(k, v)| format!("{k} is {} there, {v} here", saved.get(k.as_str()).unwrap_or(&serde_json::Value::Null)),
    );
    Err(CheckpointError::Mismatch(format!("it was written by another search ({differs})")))
}

/// The states `states` as the one byte string a checkpoint stores them in: each encoded by the
/// simulator when it encodes states, nothing when they are rebuilt by replay ([`Restorer`]).
pub(crate) fn encode_states<'s, S: StateCodec>(sim: &S, states: impl Iterator<Item = &'s S::State>) -> Result<Vec<u8>, CheckpointError>
where
    S::State: 's,
{
    let mut w = Writer::new();
    if sim.state_storage() == StateStorage::Encoded {
        let mut one = Vec::new();
        for st in states {
            one.clear();
            sim.encode_state(st, &mut one)?;
            w.bytes(&one);
        }
    }
    Ok(w.buf)
}

/// Rebuilds, in the order [`encode_states`] wrote them, the states of a restored search: decoded
/// from their encoding, or re-expanded from the parent's state with the saved action and seed
/// (see the module docs); either way checked against the saved observation bit for bit.
pub(crate) struct Restorer<'a> {
    storage: StateStorage,
    encoded: Reader<'a>,
    obs: Vec<f32>,
}

impl<'a> Restorer<'a> {
    /// A restorer of `obs_dim`-wide states from `encoded` (what [`encode_states`] wrote).
    pub(crate) fn new(storage: StateStorage, encoded: &'a [u8], obs_dim: usize) -> Self {
        Self { storage, encoded: Reader::new(encoded), obs: vec![0.0; obs_dim] }
    }

    /// The next state: `node`'s (a number for the error message), child of `parent` by `action`
    /// and `seed`, whose observation must be `want`.
    pub(crate) fn state<S: StateCodec>(
        &mut self,
        sim: &mut S,
        parent: &S::State,
        node: usize,
        seed: u64,
        action: &[f32],
        want: &[f32],
    ) -> Result<S::State, CheckpointError> {
        let st = match self.storage {
            StateStorage::Encoded => {
                let st = sim.decode_state(self.encoded.bytes("an encoded state")?)?;
                sim.observe(&st, &mut self.obs);
                st
            }
            StateStorage::Replayed => {
                let e = crate::planner::expand::expand_one(sim, parent, action, seed, &mut self.obs);
                e.child.ok_or(CheckpointError::Diverged { node })?
            }
        };
        if !same_bits(&self.obs, want) {
            return Err(CheckpointError::Diverged { node });
        }
        Ok(st)
    }

    /// Fails unless every encoded state was used.
    pub(crate) fn finish(&self) -> Result<(), CheckpointError> {
        if self.encoded.remaining() != 0 {
            return Err(CheckpointError::Corrupt("encoded states left over".into()));
        }
        Ok(())
    }
}

/// The bit patterns of `a` and `b` agree (so -0.0 ≠ 0.0 and a NaN equals only itself).
pub(crate) fn same_bits(a: &[f32], b: &[f32]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Appends little-endian values and length-prefixed byte strings.
#[derive(Debug, Default)]
pub struct Writer {
    /// The bytes so far.
    pub buf: Vec<u8>,
}

impl Writer {
    /// An empty writer.
    pub fn new() -> Self {
        Self::default()
    }
    /// Appends a `u8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// Appends a `u32`.
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends a `u64`.
    pub fn u64(&mut self, v: u64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// Appends an `f32` by its bits.
    pub fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    /// Appends an `f64` by its bits.
    pub fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    /// Appends a length-prefixed byte string.
    pub fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.buf.extend_from_slice(b);
    }
    /// Appends a length-prefixed run of `f32`s.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u64(v.len() as u64);
        self.buf.reserve(v.len() * 4);
        for &x in v {
            self.f32(x);
        }
    }
    /// Appends a length-prefixed run of `f64`s.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.f64(x);
        }
    }
    /// Appends a length-prefixed run of `u32`s.
    pub fn u32s(&mut self, v: impl ExactSizeIterator<Item = u32>) {
        self.u64(v.len() as u64);
        for x in v {
            self.u32(x);
        }
    }
    /// Appends a length-prefixed run of `u64`s.
    pub fn u64s(&mut self, v: &[u64]) {
        self.u64(v.len() as u64);
        for &x in v {
            self.u64(x);
        }
    }
    /// Appends a length-prefixed run of booleans, one byte each.
    pub fn bools(&mut self, v: &[bool]) {
        self.u64(v.len() as u64);
        self.buf.extend(v.iter().map(|&b| b as u8));
    }
}

/// Reads what [`Writer`] wrote; every read checks the bytes left, so bad input is an error.
#[derive(Debug, Clone)]
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

fn corrupt(what: &str) -> CheckpointError {
    CheckpointError::Corrupt(format!("{what} runs past the end"))
}

impl<'a> Reader<'a> {
    /// A reader at the start of `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Self { bytes, at: 0 }
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.at
    }

    /// Fails unless every byte was read.
    pub fn finish(&self, what: &str) -> Result<(), CheckpointError> {
        if self.remaining() == 0 { Ok(()) } else { Err(CheckpointError::Corrupt(format!("{} stray bytes after {what}", self.remaining()))) }
    }

    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], CheckpointError> {
        if n > self.remaining() {
            return Err(corrupt(what));
        }
        let s = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }

    /// Reads a `u8`.
    pub fn u8(&mut self, what: &str) -> Result<u8, CheckpointError> {
        Ok(self.take(1, what)?[0])
    }
    /// Reads a `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, CheckpointError> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    /// Reads a `u64`.
    pub fn u64(&mut self, what: &str) -> Result<u64, CheckpointError> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    /// Reads an `f32`.
    pub fn f32(&mut self, what: &str) -> Result<f32, CheckpointError> {
        Ok(f32::from_bits(self.u32(what)?))
    }
    /// Reads an `f64`.
    pub fn f64(&mut self, what: &str) -> Result<f64, CheckpointError> {
        Ok(f64::from_bits(self.u64(what)?))
    }
    /// Reads a `u64` that must fit a `usize`.
    pub fn usize(&mut self, what: &str) -> Result<usize, CheckpointError> {
        usize::try_from(self.u64(what)?).map_err(|_| CheckpointError::Corrupt(format!("{what} is out of range")))
    }

    /// A length prefix for `elem`-byte elements, checked against the bytes left before anything
    /// is allocated.
    fn len(&mut self, elem: usize, what: &str) -> Result<usize, CheckpointError> {
        let n = self.u64(what)?;
        if n.checked_mul(elem as u64).is_none_or(|b| b > self.remaining() as u64) {
            return Err(corrupt(what));
        }
        Ok(n as usize)
    }

    /// Reads a length-prefixed byte string.
    pub fn bytes(&mut self, what: &str) -> Result<&'a [u8], CheckpointError> {
        let n = self.len(1, what)?;
        self.take(n, what)
    }
    /// Reads a length-prefixed run of `f32`s.
    pub fn f32s(&mut self, what: &str) -> Result<Vec<f32>, CheckpointError> {
        let n = self.len(4, what)?;
        let b = self.take(n * 4, what)?;
        Ok(b.chunks_exact(4).map(|c| f32::from_bits(u32::from_le_bytes(c.try_into().expect("4 bytes")))).collect())
    }
    /// Reads a length-prefixed run of `f64`s.
    pub fn f64s(&mut self, what: &str) -> Result<Vec<f64>, CheckpointError> {
        let n = self.len(8, what)?;
        let b = self.take(n * 8, what)?;
        Ok(b.chunks_exact(8).map(|c| f64::from_bits(u64::from_le_bytes(c.try_into().expect("8 bytes")))).collect())
    }
    /// Reads a length-prefixed run of `u32`s.
    pub fn u32s(&mut self, what: &str) -> Result<Vec<u32>, CheckpointError> {
        let n = self.len(4, what)?;
        let b = self.take(n * 4, what)?;
        Ok(b.chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().expect("4 bytes"))).collect())
    }
    /// Reads a length-prefixed run of `u64`s.
    pub fn u64s(&mut self, what: &str) -> Result<Vec<u64>, CheckpointError> {
        let n = self.len(8, what)?;
        let b = self.take(n * 8, what)?;
        Ok(b.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().expect("8 bytes"))).collect())
    }
    /// Reads a length-prefixed run of booleans (bytes 0 or 1).
    pub fn bools(&mut self, what: &str) -> Result<Vec<bool>, CheckpointError> {
        let n = self.len(1, what)?;
        self.take(n, what)?
            .iter()
            .map(|&b| match b {
                0 => Ok(false),
                1 => Ok(true),
                _ => Err(CheckpointError::Corrupt(format!("{what} holds a byte that is not a boolean"))),
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sealed_bytes_open_and_every_damage_is_an_error() {
        let mut w = Writer::new();
        w.f32s(&[1.5, -0.0, f32::MIN_POSITIVE]);
        w.bools(&[true, false]);
        let sealed = seal(&w.buf);
        let body = open(&sealed).unwrap();
        let mut r = Reader::new(body);
        let v = r.f32s("v").unwrap();
        assert_eq!(v.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), [1.5f32, -0.0, f32::MIN_POSITIVE].map(f32::to_bits));
        assert_eq!(r.bools("b").unwrap(), [true, false]);
        r.finish("test").unwrap();
        for cut in 0..sealed.len() {
            assert!(open(&sealed[..cut]).is_err(), "cut at {cut}");
        }
        let mut flipped = sealed.clone();
        *flipped.last_mut().unwrap() ^= 1;
        assert_eq!(open(&flipped), Err(CheckpointError::Checksum));
        // A huge length prefix is refused before anything is allocated.
        let mut w = Writer::new();
        w.u64(u64::MAX / 2);
        assert!(Reader::new(&w.buf).f32s("v").is_err());
    }
}
