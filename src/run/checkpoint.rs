//! Binary checkpoints (`checkpoint.bin`): the bit-exact state of a run, compact and fast.
//!
//! Layout (docs/formats.md), all integers little-endian:
//!
//! | bytes | content |
//! |---|---|
//! | 8 | magic `FNECKPT\0` |
//! | 8 | u64 H, length of the header (a multiple of 8) |
//! | H | JSON header, padded with spaces: format, version, fne version, geometry path, display name and hash, the run without its large arrays ([`RunState`] with those vectors empty), and the table of arrays (name, type, length) |
//! | 8 × Σ len | the arrays in table order, raw f64 bits or u64 |
//! | 8 | u64 checksum of everything before it ([`checksum`]) |
//!
//! Every array of a chain (state a, f, slacks) and of its observations (counts, sums, batch
//! slots, traces, per-force sums) is in the binary part, so the header stays small. Reading
//! checks the magic, the checksum (a truncated or damaged file is refused, naming the file),
//! the format version and the fne version.

use crate::analysis::observe::{ChainObservations, Trace};
use crate::error::{FneError, Result};
use crate::run::burn_in::BurnInProgress;
use crate::run::RunState;
use crate::sample::ChainState;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of a checkpoint in a run directory.
pub const CHECKPOINT_FILE: &str = "checkpoint.bin";
/// File name of the JSON checkpoints of earlier fne versions (format `fne-checkpoint-1`).
pub const LEGACY_CHECKPOINT_FILE: &str = "checkpoint.json";
/// Format name in the header.
pub const FORMAT: &str = "fne-checkpoint";
/// Version of the layout and of the run state it holds.
pub const VERSION: u32 = 2;
const MAGIC: &[u8; 8] = b"FNECKPT\0";

/// The input a checkpoint belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// Absolute path of the geometry file.
    pub geometry: PathBuf,
    /// The geometry path as the user typed it (shown in summaries, so that a resumed or merged
    /// run writes the same summary as an uninterrupted one).
    pub geometry_display: String,
    /// FNV-1a 64 hash of the geometry file's bytes, hex.
    pub geometry_hash: String,
}

/// A resumable checkpoint: the input it belongs to and the full run state.
#[derive(Debug, Clone, PartialEq)]
pub struct Checkpoint {
    /// The geometry the run belongs to.
    pub input: Input,
    /// The run: settings, chains, observations.
    pub run: RunState,
}

/// The small facts in a checkpoint's header, readable without loading the arrays.
#[derive(Debug, Clone)]
pub struct Peek {
    /// Version of the fne that wrote the checkpoint.
    pub fne_version: String,
    /// Whether burn-in was complete.
    pub burned_in: bool,
    /// Samples recorded per chain.
    pub samples_per_chain: u64,
    /// Chains stored in the checkpoint.
    pub chains: usize,
    /// Whether sampling is over (fixed length reached, or the target-ESS rule stopped it).
    pub complete: bool,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum Kind {
    F64,
    U64,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
struct ArrayInfo {
    name: String,
    kind: Kind,
    len: u64,
}

#[derive(Serialize, Deserialize)]
struct Header {
    format: String,
    version: u32,
    fne_version: String,
    geometry: PathBuf,
    geometry_display: String,
    geometry_hash: String,
    run: RunState,
    arrays: Vec<ArrayInfo>,
}

enum Arr<'a> {
    F64(&'a [f64]),
    U64(&'a [u64]),
}

enum ArrMut<'a> {
    F64(&'a mut Vec<f64>),
    U64(&'a mut Vec<u64>),
}

/// The run without its large arrays (all other fields as they are). Struct literals without
/// `..`: a new field must be placed here (header) or in [`arrays`].
fn skeleton(run: &RunState) -> RunState {
    let strip = |c: &ChainState| ChainState {
        a: Vec::new(),
        f: Vec::new(),
        slack: Vec::new(),
        rng: c.rng.clone(),
        moves: c.moves,
        zero_chords: c.zero_chords,
        max_drift: c.max_drift,
        direction_rng: c.direction_rng.clone(),
    };
    RunState {
        settings: run.settings.clone(),
        spec: run.spec.clone(),
        first_chain: run.first_chain,
        chains: run.chains.iter().map(strip).collect(),
        observations: run
            .observations
            .iter()
            .map(|o| ChainObservations {
                samples: o.samples,
                batch_len: o.batch_len,
                trace_stride: o.trace_stride,
                counts: Vec::new(),
                overflow: Vec::new(),
                batch_counts: Vec::new(),
                sum: Vec::new(),
                sum2: Vec::new(),
                batch_mean_sum: Vec::new(),
                max_seen: Vec::new(),
                min_seen: Vec::new(),
                trace_mean: vec![Trace::default(); o.trace_mean.len()],
                trace_m2: vec![Trace::default(); o.trace_m2.len()],
                force_batch_sum: Vec::new(),
                force_sum2: Vec::new(),
            })
            .collect(),
        burned_in: run.burned_in,
        control: run.control.clone(),
        burn: run.burn.as_ref().map(|b| BurnInProgress {
            sweeps_done: b.sweeps_done,
            window: b.window,
            pilot: strip(&b.pilot),
            pilot_max: b.pilot_max.clone(),
            current: b.current.clone(),
            previous: b.previous.clone(),
            checks: b.checks.clone(),
        }),
        burn_in_record: run.burn_in_record.clone(),
    }
}

/// The large arrays of a run, in file order. Must list the same arrays as [`arrays_mut`].
fn arrays(run: &RunState) -> Vec<(String, Arr<'_>)> {
    let mut v = Vec::new();
    for (c, ch) in run.chains.iter().enumerate() {
        v.push((format!("chain{c}.a"), Arr::F64(&ch.a)));
        v.push((format!("chain{c}.f"), Arr::F64(&ch.f)));
        v.push((format!("chain{c}.slack"), Arr::F64(&ch.slack)));
    }
    if let Some(b) = &run.burn {
        v.push(("pilot.a".into(), Arr::F64(&b.pilot.a)));
        v.push(("pilot.f".into(), Arr::F64(&b.pilot.f)));
        v.push(("pilot.slack".into(), Arr::F64(&b.pilot.slack)));
    }
    for (c, o) in run.observations.iter().enumerate() {
        v.push((format!("obs{c}.counts"), Arr::U64(&o.counts)));
        v.push((format!("obs{c}.overflow"), Arr::U64(&o.overflow)));
        v.push((format!("obs{c}.batch_counts"), Arr::U64(&o.batch_counts)));
        v.push((format!("obs{c}.sum"), Arr::F64(&o.sum)));
        v.push((format!("obs{c}.sum2"), Arr::F64(&o.sum2)));
        v.push((
            format!("obs{c}.batch_mean_sum"),
            Arr::F64(&o.batch_mean_sum),
        ));
        v.push((format!("obs{c}.max_seen"), Arr::F64(&o.max_seen)));
        v.push((format!("obs{c}.min_seen"), Arr::F64(&o.min_seen)));
        for (k, t) in o.trace_mean.iter().enumerate() {
            v.push((format!("obs{c}.trace_mean{k}"), Arr::F64(&t.0)));
        }
        for (k, t) in o.trace_m2.iter().enumerate() {
            v.push((format!("obs{c}.trace_m2_{k}"), Arr::F64(&t.0)));
        }
        v.push((
            format!("obs{c}.force_batch_sum"),
            Arr::F64(&o.force_batch_sum),
        ));
        v.push((format!("obs{c}.force_sum2"), Arr::F64(&o.force_sum2)));
    }
    v
}

/// [`arrays`], to fill in.
fn arrays_mut(run: &mut RunState) -> Vec<(String, ArrMut<'_>)> {
    let mut v = Vec::new();
    for (c, ch) in run.chains.iter_mut().enumerate() {
        v.push((format!("chain{c}.a"), ArrMut::F64(&mut ch.a)));
        v.push((format!("chain{c}.f"), ArrMut::F64(&mut ch.f)));
        v.push((format!("chain{c}.slack"), ArrMut::F64(&mut ch.slack)));
    }
    if let Some(b) = &mut run.burn {
        v.push(("pilot.a".into(), ArrMut::F64(&mut b.pilot.a)));
        v.push(("pilot.f".into(), ArrMut::F64(&mut b.pilot.f)));
        v.push(("pilot.slack".into(), ArrMut::F64(&mut b.pilot.slack)));
    }
    for (c, o) in run.observations.iter_mut().enumerate() {
        v.push((format!("obs{c}.counts"), ArrMut::U64(&mut o.counts)));
        v.push((format!("obs{c}.overflow"), ArrMut::U64(&mut o.overflow)));
        v.push((
            format!("obs{c}.batch_counts"),
            ArrMut::U64(&mut o.batch_counts),
        ));
        v.push((format!("obs{c}.sum"), ArrMut::F64(&mut o.sum)));
        v.push((format!("obs{c}.sum2"), ArrMut::F64(&mut o.sum2)));
        v.push((
            format!("obs{c}.batch_mean_sum"),
            ArrMut::F64(&mut o.batch_mean_sum),
        ));
        v.push((format!("obs{c}.max_seen"), ArrMut::F64(&mut o.max_seen)));
        v.push((format!("obs{c}.min_seen"), ArrMut::F64(&mut o.min_seen)));
        for (k, t) in o.trace_mean.iter_mut().enumerate() {
            v.push((format!("obs{c}.trace_mean{k}"), ArrMut::F64(&mut t.0)));
        }
        for (k, t) in o.trace_m2.iter_mut().enumerate() {
            v.push((format!("obs{c}.trace_m2_{k}"), ArrMut::F64(&mut t.0)));
        }
        v.push((
            format!("obs{c}.force_batch_sum"),
            ArrMut::F64(&mut o.force_batch_sum),
        ));
        v.push((format!("obs{c}.force_sum2"), ArrMut::F64(&mut o.force_sum2)));
    }
    v
}

/// Word hash of the checkpoint: over the file's 8-byte little-endian words w,
/// h ← m(h ⊕ w) with m(x) = y ⊕ (y ≫ 32), y = x · 0x9E3779B97F4A7C15 (mod 2^64), from
/// h = 0x243F6A8885A308D3. Every step is a bijection of h, so a change in any one word always
/// changes the result.
#[derive(Debug, Clone, Copy)]
pub struct Checksum(u64);

impl Default for Checksum {
    fn default() -> Self {
        Checksum(0x243F_6A88_85A3_08D3)
    }
}

impl Checksum {
    #[inline]
    /// Add one 64-bit word.
    pub fn word(&mut self, w: u64) {
        let y = (self.0 ^ w).wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.0 = y ^ (y >> 32);
    }

    /// Hash `bytes` (a multiple of 8 long) as little-endian words.
    pub fn bytes(&mut self, bytes: &[u8]) {
        debug_assert_eq!(bytes.len() % 8, 0);
        for c in bytes.chunks_exact(8) {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            self.word(u64::from_le_bytes(w));
        }
    }

    /// The checksum of the words added so far.
    pub fn value(&self) -> u64 {
        self.0
    }
}

/// [`Checksum`] of `bytes` (a multiple of 8 long).
pub fn checksum(bytes: &[u8]) -> u64 {
    let mut h = Checksum::default();
    h.bytes(bytes);
    h.value()
}

fn header_bytes(
    input: &Input,
    run: &RunState,
    infos: Vec<ArrayInfo>,
) -> serde_json::Result<Vec<u8>> {
    let header = Header {
        format: FORMAT.into(),
        version: VERSION,
        fne_version: env!("CARGO_PKG_VERSION").into(),
        geometry: input.geometry.clone(),
        geometry_display: input.geometry_display.clone(),
        geometry_hash: input.geometry_hash.clone(),
        run: skeleton(run),
        arrays: infos,
    };
    let mut json = serde_json::to_vec(&header)?;
    while json.len() % 8 != 0 {
        json.push(b' ');
    }
    Ok(json)
}

/// Write the checkpoint of `run` atomically (temporary file, fsync, rename); returns the bytes
/// written.
pub fn write(path: &Path, input: &Input, run: &RunState) -> Result<u64> {
    let arrs = arrays(run);
    let infos = arrs
        .iter()
        .map(|(name, a)| {
            let (kind, len) = match a {
                Arr::F64(x) => (Kind::F64, x.len()),
                Arr::U64(x) => (Kind::U64, x.len()),
            };
            ArrayInfo {
                name: name.clone(),
                kind,
                len: len as u64,
            }
        })
        .collect();
    let json = header_bytes(input, run, infos).map_err(|e| FneError::Write {
        path: path.to_path_buf(),
        source: std::io::Error::other(e),
    })?;
    let mut written = 0u64;
    crate::io::write_atomic_with(path, |w| {
        let mut h = Checksum::default();
        let len = (json.len() as u64).to_le_bytes();
        for piece in [&MAGIC[..], &len[..], &json[..]] {
            h.bytes(piece);
            w.write_all(piece)?;
            written += piece.len() as u64;
        }
        let mut buf: Vec<u8> = Vec::with_capacity(8 * CHUNK);
        for (_, a) in &arrs {
            match a {
                Arr::F64(x) => {
                    for c in x.chunks(CHUNK) {
                        written += put_words(c.iter().map(|v| v.to_bits()), &mut h, &mut buf, w)?;
                    }
                }
                Arr::U64(x) => {
                    for c in x.chunks(CHUNK) {
                        written += put_words(c.iter().copied(), &mut h, &mut buf, w)?;
                    }
                }
            }
        }
        w.write_all(&h.value().to_le_bytes())?;
        written += 8;
        Ok(())
    })?;
    Ok(written)
}

/// Words per write in [`write`].
const CHUNK: usize = 8192;

/// Hash `words` and write them little-endian; returns the bytes written.
fn put_words(
    words: impl Iterator<Item = u64>,
    h: &mut Checksum,
    buf: &mut Vec<u8>,
    w: &mut dyn std::io::Write,
) -> std::io::Result<u64> {
    buf.clear();
    for word in words {
        h.word(word);
        buf.extend_from_slice(&word.to_le_bytes());
    }
    w.write_all(buf)?;
    Ok(buf.len() as u64)
}

fn bad(path: &Path, problem: impl Into<String>) -> FneError {
    FneError::Resume {
        path: path.to_path_buf(),
        problem: problem.into(),
    }
}

/// Split a checkpoint file into its header and data, checking magic, length and checksum.
fn open_bytes<'a>(path: &Path, bytes: &'a [u8], verify: bool) -> Result<(Header, &'a [u8])> {
    if bytes.first() == Some(&b'{') {
        return Err(bad(
            path,
            "this is a JSON checkpoint of an earlier fne (format fne-checkpoint-1); this fne writes binary checkpoints with growable batches and cannot continue it: finish that run with the fne version that started it, or start it again",
        ));
    }
    if bytes.len() < 16 || &bytes[..8] != MAGIC {
        return Err(bad(path, "it is not an fne checkpoint (no FNECKPT header)"));
    }
    let mut w = [0u8; 8];
    w.copy_from_slice(&bytes[8..16]);
    let hlen = u64::from_le_bytes(w);
    let truncated = || {
        bad(
            path,
            format!(
                "the file is truncated ({} bytes) or corrupted: its header does not fit",
                bytes.len()
            ),
        )
    };
    let hend = usize::try_from(hlen)
        .ok()
        .and_then(|h| h.checked_add(16))
        .filter(|&e| e <= bytes.len())
        .ok_or_else(truncated)?;
    if verify {
        if !bytes.len().is_multiple_of(8) || bytes.len() < hend + 8 {
            return Err(truncated());
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        w.copy_from_slice(tail);
        let want = u64::from_le_bytes(w);
        let got = checksum(body);
        if got != want {
            return Err(bad(
                path,
                format!("the checksum does not match (stored {want:016x}, computed {got:016x}): the file is truncated or corrupted"),
            ));
        }
    }
    let header: Header = serde_json::from_slice(&bytes[16..hend])
        .map_err(|e| bad(path, format!("its header is not valid: {e}")))?;
    if header.format != FORMAT {
        return Err(bad(
            path,
            format!("format {} is not {FORMAT}", header.format),
        ));
    }
    if header.version != VERSION {
        return Err(bad(
            path,
            format!(
                "checkpoint format version {} is not {VERSION}, the version this fne reads",
                header.version
            ),
        ));
    }
    Ok((
        header,
        &bytes[hend..bytes.len().saturating_sub(8).max(hend)],
    ))
}

/// Read and check a checkpoint: magic, checksum, format version, fne version, array table,
/// and the decoded state ([`decode`]).
pub fn read(path: &Path) -> Result<Checkpoint> {
    let bytes = std::fs::read(path).map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    decode(path, &bytes)
}

/// Decode the bytes of a checkpoint (`path` names it in messages): magic, checksum, format
/// version, fne version, array table, then the decoded state itself
/// ([`RunState::validate_decoded`]: finite, feasible chain states, non-zero random streams,
/// consistent counts and checks), so that a hand-edited file with a valid checksum is refused
/// too, naming the field. Never panics and allocates at most about the size of `bytes` for
/// the arrays.
pub fn decode(path: &Path, bytes: &[u8]) -> Result<Checkpoint> {
    let (header, data) = open_bytes(path, bytes, true)?;
    let this = env!("CARGO_PKG_VERSION");
    if header.fne_version != this {
        return Err(bad(
            path,
            format!(
                "it was written by fne {}, this is fne {this}: resume it with the version that started it",
                header.fne_version
            ),
        ));
    }
    let mut run = header.run;
    let slots = arrays_mut(&mut run);
    if slots.len() != header.arrays.len()
        || slots
            .iter()
            .zip(&header.arrays)
            .any(|((n, _), info)| *n != info.name)
    {
        return Err(bad(
            path,
            "its array table does not match the run it describes",
        ));
    }
    let need: u64 = header
        .arrays
        .iter()
        .map(|a| a.len.saturating_mul(8))
        .fold(0, u64::saturating_add);
    if need != data.len() as u64 {
        return Err(bad(
            path,
            format!(
                "the arrays need {need} bytes, the file holds {}: truncated or corrupted",
                data.len()
            ),
        ));
    }
    let mut at = 0usize;
    for ((_, slot), info) in slots.into_iter().zip(&header.arrays) {
        let n = info.len as usize;
        let words = data[at..at + 8 * n].chunks_exact(8).map(|c| {
            let mut w = [0u8; 8];
            w.copy_from_slice(c);
            u64::from_le_bytes(w)
        });
        match (slot, info.kind) {
            (ArrMut::F64(v), Kind::F64) => *v = words.map(f64::from_bits).collect(),
            (ArrMut::U64(v), Kind::U64) => *v = words.collect(),
            _ => return Err(bad(path, format!("array {} has the wrong type", info.name))),
        }
        at += 8 * n;
    }
    run.validate_decoded()
        .map_err(|problem| bad(path, format!("its run state is not valid: {problem}")))?;
    Ok(Checkpoint {
        input: Input {
            geometry: header.geometry,
            geometry_display: header.geometry_display,
            geometry_hash: header.geometry_hash,
        },
        run,
    })
}

/// Read only the header of a checkpoint (no checksum check): progress of a run in progress.
pub fn peek(path: &Path) -> Result<Peek> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| bad(path, format!("cannot read it: {e}")))?;
    let mut head = [0u8; 16];
    f.read_exact(&mut head)
        .map_err(|e| bad(path, format!("cannot read its header: {e}")))?;
    let mut w = [0u8; 8];
    w.copy_from_slice(&head[8..16]);
    let hlen = usize::try_from(u64::from_le_bytes(w))
        .ok()
        .filter(|&h| h <= 1 << 34)
        .ok_or_else(|| bad(path, "its header length is not plausible"))?;
    let mut bytes = head.to_vec();
    bytes.resize(16 + hlen, 0);
    f.read_exact(&mut bytes[16..])
        .map_err(|e| bad(path, format!("cannot read its header: {e}")))?;
    let (h, _) = open_bytes(path, &bytes, false)?;
    Ok(Peek {
        fne_version: h.fne_version,
        burned_in: h.run.burned_in,
        samples_per_chain: h.run.samples_done(),
        chains: h.run.chains.len(),
        complete: h.run.is_complete(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_changed_word_changes_the_checksum() {
        let base: Vec<u8> = (0..64u8).collect();
        let h0 = checksum(&base);
        for i in 0..base.len() {
            for bit in [0u8, 3, 7] {
                let mut b = base.clone();
                b[i] ^= 1 << bit;
                assert_ne!(checksum(&b), h0, "byte {i} bit {bit}");
            }
        }
        // swapping two words is noticed too
        let mut b = base.clone();
        b.copy_within(0..8, 56);
        b[..8].copy_from_slice(&base[56..64]);
        assert_ne!(checksum(&b), h0);
    }
}
