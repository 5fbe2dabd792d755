//! Hand-edited checkpoints (issue 14, item 11): a checkpoint whose checksum is valid but whose
//! decoded state is not (NaN or infinite chain states, forces below zero, an all-zero random
//! stream, chain counts that disagree with the stored states, a broken histogram
//! specification, counters and counts that do not add up, target-ESS checks in a fixed run)
//! is refused by `checkpoint::read` and by `fne sample --resume` (exit 2, within seconds),
//! naming the field. Each case decodes a valid checkpoint, edits it and re-encodes it with a
//! valid checksum.
//!
//! `fuzz_checkpoint_decoder` (ignored; `FNE_FUZZ_SECS`, default 60, `FNE_FUZZ_SEED`) mutates
//! valid checkpoints (bit flips, truncations, splices, special words, header number edits,
//! insertions and deletions, most with the checksum fixed up) and checks that decoding
//! returns Ok or a typed error, never panics, hangs or allocates much more than the input;
//! decoded states that pass are checked against the geometry and advanced a few samples.
//! Results are recorded in docs/robustness.md.
//!
//! `FNE_BIN=/path/to/fne` runs the binary cases against another binary.

use fne::run::checkpoint::{self, Checkpoint, CHECKPOINT_FILE};
use fne::run::driver::RunDriver;
use fne::run::{SampleSettings, StopReason};
use std::alloc::{GlobalAlloc, Layout, System};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Records the largest single allocation while `TRACK` is on.
struct Tracking;
static TRACK: AtomicBool = AtomicBool::new(false);
static LARGEST: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        if TRACK.load(Ordering::Relaxed) {
            LARGEST.fetch_max(l.size(), Ordering::Relaxed);
        }
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        if TRACK.load(Ordering::Relaxed) {
            LARGEST.fetch_max(n, Ordering::Relaxed);
        }
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static ALLOC: Tracking = Tracking;

fn bin() -> PathBuf {
    std::env::var_os("FNE_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_fne")))
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("fne-ckstate-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

const G: &str = "geometries/snooker-6.json";

fn geometry() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(G)
}

/// A valid checkpoint of a run past burn-in (200 of 20000 samples per chain), in `dir`.
fn valid_checkpoint(dir: &Path) -> Checkpoint {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 20_000,
        ..Default::default()
    };
    let mut d = RunDriver::start(&geometry(), dir, &settings, None).unwrap();
    d.run.burn_in(&d.setup).unwrap();
    d.run.advance(&d.setup, 200).unwrap();
    checkpoint::write(&dir.join(CHECKPOINT_FILE), &d.input, &d.run).unwrap();
    checkpoint::read(&dir.join(CHECKPOINT_FILE)).unwrap()
}

type Edit = fn(&mut Checkpoint);

fn zero_rng() -> rand_xoshiro::Xoshiro256PlusPlus {
    serde_json::from_value(serde_json::json!({"s": [0, 0, 0, 0]})).unwrap()
}

fn edits() -> Vec<(&'static str, &'static str, Edit)> {
    vec![
        ("nan force", "chain0.f[3]", |c| {
            c.run.chains[0].f[3] = f64::NAN
        }),
        ("infinite coordinate", "chain1.a[0]", |c| {
            c.run.chains[1].a[0] = f64::INFINITY
        }),
        ("negative force", "chain2.f[0]", |c| {
            c.run.chains[2].f[0] = -0.5
        }),
        ("zero random stream", "chain0.rng", |c| {
            c.run.chains[0].rng = zero_rng()
        }),
        ("fewer chains in the settings", "chains", |c| {
            c.run.settings.chains = 2
        }),
        ("an observation set missing", "observations", |c| {
            c.run.observations.pop();
        }),
        ("a chain missing", "observations", |c| {
            c.run.chains.pop();
        }),
        ("nan histogram edge", "spec", |c| {
            c.run.spec.as_mut().unwrap().upper[0] = f64::NAN
        }),
        ("histogram bins", "spec", |c| {
            c.run.spec.as_mut().unwrap().n_bins = 39
        }),
        ("zero chords beyond moves", "chain0.zero_chords", |c| {
            c.run.chains[0].zero_chords = c.run.chains[0].moves + 1
        }),
        ("nan drift", "chain3.max_drift", |c| {
            c.run.chains[3].max_drift = f64::NAN
        }),
        ("samples disagree", "obs1.samples", |c| {
            c.run.observations[1].samples += 1
        }),
        ("counts do not add up", "obs0.counts", |c| {
            c.run.observations[0].counts[5] += 1
        }),
        ("nan sum", "obs2.sum[0]", |c| {
            c.run.observations[2].sum[0] = f64::NAN
        }),
        ("a stop in a fixed run", "control", |c| {
            c.run.control.stopped = Some(StopReason::TargetReached)
        }),
        ("zero bins in the settings", "settings", |c| {
            c.run.settings.n_bins = 0
        }),
        ("samples past the end", "obs0.samples", |c| {
            for o in &mut c.run.observations {
                o.samples = 1 << 40;
            }
        }),
    ]
}

/// Run `fne sample --resume dir`, killed after 60 s (a hang fails the test).
fn resume_binary(dir: &Path) -> (Option<i32>, String) {
    let mut child = Command::new(bin())
        .args(["sample", "--resume"])
        .arg(dir)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            let o = child.wait_with_output().unwrap();
            return (
                o.status.code(),
                String::from_utf8_lossy(&o.stderr).into_owned(),
            );
        }
        if t0.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            return (None, "still running after 60 s (hangs)".into());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn edited_checkpoints_are_refused_naming_the_field() {
    let d = scratch("edits");
    let good = valid_checkpoint(&d.join("good"));
    for (what, field, edit) in edits() {
        let dir = d.join(what.replace(' ', "-"));
        std::fs::create_dir_all(&dir).unwrap();
        let mut ck = good.clone();
        edit(&mut ck);
        let path = dir.join(CHECKPOINT_FILE);
        checkpoint::write(&path, &ck.input, &ck.run).unwrap();
        let e = checkpoint::read(&path).expect_err(what).to_string();
        assert!(
            e.contains(field) && e.contains(CHECKPOINT_FILE),
            "{what}: message does not name {field}: {e}"
        );
        let (code, err) = resume_binary(&dir);
        assert_eq!(code, Some(2), "{what}: fne sample --resume: {err}");
        assert!(err.contains(field), "{what}: {err}");
        assert!(
            !dir.join("summary.json").exists(),
            "{what}: results written"
        );
    }
    // forces off the constraints (finite, not negative): refused against the geometry
    let dir = d.join("off-constraints");
    std::fs::create_dir_all(&dir).unwrap();
    let mut ck = good.clone();
    for f in &mut ck.run.chains[1].f {
        *f *= 1.5;
    }
    checkpoint::write(&dir.join(CHECKPOINT_FILE), &ck.input, &ck.run).unwrap();
    let (code, err) = resume_binary(&dir);
    assert_eq!(code, Some(2), "forces off the constraints: {err}");
    assert!(err.contains("chain 1"), "{err}");
    // the unedited checkpoint resumes
    let dir = d.join("unedited");
    std::fs::create_dir_all(&dir).unwrap();
    checkpoint::write(&dir.join(CHECKPOINT_FILE), &good.input, &good.run).unwrap();
    let (code, err) = resume_binary(&dir);
    assert_eq!(code, Some(0), "unedited: {err}");
    std::fs::remove_dir_all(&d).unwrap();
}

/// xorshift64*: the fuzzer's own small generator (fixed seed, reproducible inputs).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const SPECIAL_WORDS: [u64; 10] = [
    0,
    1,
    u64::MAX,
    0x7ff8_0000_0000_0000, // NaN
    0x7ff0_0000_0000_0000, // inf
    0xbff0_0000_0000_0000, // -1.0
    1 << 62,
    1 << 40,
    0x8000_0000_0000_0000, // -0.0
    0x0000_0000_0000_0001, // smallest subnormal
];

const SPECIAL_NUMBERS: [&str; 9] = [
    "0",
    "1",
    "18446744073709551615",
    "4294967296",
    "1e308",
    "-1",
    "1099511627776",
    "3",
    "null",
];

/// Rewrite the checksum (the last word) to match the rest.
fn fix_checksum(b: &mut [u8]) {
    if b.len() >= 24 && b.len().is_multiple_of(8) {
        let n = b.len() - 8;
        let h = checkpoint::checksum(&b[..n]);
        b[n..].copy_from_slice(&h.to_le_bytes());
    }
}

/// Replace one number in the JSON header and re-pad it (the header length is updated).
fn edit_header(b: &[u8], r: &mut Rng) -> Vec<u8> {
    if b.len() < 16 {
        return b.to_vec();
    }
    let hlen = u64::from_le_bytes(b[8..16].try_into().unwrap()) as usize;
    let Some(end) = hlen.checked_add(16).filter(|&e| e <= b.len()) else {
        return b.to_vec();
    };
    let h = &b[16..end];
    let starts: Vec<usize> = (0..h.len())
        .filter(|&i| h[i].is_ascii_digit() && (i == 0 || !h[i - 1].is_ascii_digit()))
        .collect();
    if starts.is_empty() {
        return b.to_vec();
    }
    let at = starts[r.below(starts.len())];
    let len = h[at..].iter().take_while(|c| c.is_ascii_digit()).count();
    let mut nh = h[..at].to_vec();
    nh.extend_from_slice(SPECIAL_NUMBERS[r.below(SPECIAL_NUMBERS.len())].as_bytes());
    nh.extend_from_slice(&h[at + len..]);
    while nh.last() == Some(&b' ') {
        nh.pop();
    }
    while !nh.len().is_multiple_of(8) {
        nh.push(b' ');
    }
    let mut out = b[..8].to_vec();
    out.extend_from_slice(&(nh.len() as u64).to_le_bytes());
    out.extend_from_slice(&nh);
    out.extend_from_slice(&b[end..]);
    out
}

fn mutate(base: &[u8], r: &mut Rng) -> (Vec<u8>, &'static str) {
    let mut b = base.to_vec();
    let n = b.len().max(1);
    let kind = match r.below(7) {
        0 => {
            for _ in 0..1 + r.below(8) {
                let i = r.below(n);
                if i < b.len() {
                    b[i] ^= 1 << r.below(8);
                }
            }
            "bit flips"
        }
        1 => {
            b.truncate(r.below(n));
            "truncation"
        }
        2 => {
            let (from, to, len) = (r.below(n), r.below(n), 1 + r.below(256));
            let len = len.min(b.len() - from).min(b.len() - to);
            let piece = b[from..from + len].to_vec();
            b[to..to + len].copy_from_slice(&piece);
            "splice"
        }
        3 => {
            let words = b.len() / 8;
            for _ in 0..1 + r.below(4) {
                let w = r.below(words) * 8;
                let v = SPECIAL_WORDS[r.below(SPECIAL_WORDS.len())];
                if w + 8 <= b.len() {
                    b[w..w + 8].copy_from_slice(&v.to_le_bytes());
                }
            }
            "special words"
        }
        4 | 5 => {
            b = edit_header(&b, r);
            "header number"
        }
        _ => {
            let at = r.below(n).min(b.len());
            if r.below(2) == 0 {
                let k = 8 * (1 + r.below(4));
                let fill: Vec<u8> = (0..k).map(|_| r.next() as u8).collect();
                b.splice(at..at, fill);
            } else {
                let k = (8 * (1 + r.below(4))).min(b.len() - at);
                b.drain(at..at + k);
            }
            "insert/delete"
        }
    };
    if r.below(10) < 7 {
        fix_checksum(&mut b);
    }
    (b, kind)
}

/// A refusal's kind, for the fuzzer's tally: the check that caught it (and for the state
/// checks the field, with indices as N).
fn category(m: &str) -> String {
    let m = m.split_once("checkpoint.bin: ").map_or(m, |x| x.1);
    if let Some(rest) = m.strip_prefix("its run state is not valid: ") {
        let field: String = rest
            .split([' ', ':'])
            .next()
            .unwrap_or("")
            .chars()
            .map(|c| if c.is_ascii_digit() { 'N' } else { c })
            .collect();
        let field = field.split('[').next().unwrap_or("").replace("NN", "N");
        return format!("state: {field}");
    }
    for (key, name) in [
        ("checksum", "checksum"),
        ("header is not valid", "header JSON"),
        ("not an fne checkpoint", "magic"),
        ("JSON checkpoint", "magic (JSON)"),
        ("truncated", "length"),
        ("array table", "array table"),
        ("wrong type", "array type"),
        ("format version", "format version"),
        ("written by fne", "fne version"),
        ("format ", "format name"),
    ] {
        if m.contains(key) {
            return name.into();
        }
    }
    m.split_whitespace().take(5).collect::<Vec<_>>().join(" ")
}

#[test]
#[ignore = "bounded-time fuzzer of the checkpoint decoder (FNE_FUZZ_SECS, default 60)"]
fn fuzz_checkpoint_decoder() {
    use std::collections::BTreeMap;
    let secs: u64 = std::env::var("FNE_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = std::env::var("FNE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(0x5EED);
    let d = scratch("fuzz");
    valid_checkpoint(&d.join("mid"));
    // also a checkpoint before burn-in, and one of a finished short run
    let early = d.join("early");
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        samples_per_chain: 300,
        chains: 2,
        ..Default::default()
    };
    {
        let dd = RunDriver::start(&geometry(), &early, &settings, None).unwrap();
        checkpoint::write(&early.join(CHECKPOINT_FILE), &dd.input, &dd.run).unwrap();
    }
    let done = d.join("done");
    RunDriver::start(&geometry(), &done, &settings, None)
        .unwrap()
        .run_to_completion(&Default::default(), &mut ())
        .unwrap();
    let bases: Vec<Vec<u8>> = ["mid", "early", "done"]
        .iter()
        .map(|n| std::fs::read(d.join(n).join(CHECKPOINT_FILE)).unwrap())
        .collect();
    let setup = RunDriver::resume(&d.join("mid")).unwrap().setup;
    let base_settings: Vec<SampleSettings> = bases
        .iter()
        .map(|b| {
            checkpoint::decode(Path::new("base"), b)
                .unwrap()
                .run
                .settings
        })
        .collect();
    let mut r = Rng(seed | 1);
    let t0 = Instant::now();
    let mut tried = 0u64;
    let mut outcomes: BTreeMap<String, u64> = BTreeMap::new();
    let mut panics = Vec::new();
    let mut slowest = (0.0f64, String::new());
    let mut worst_alloc = 0f64;
    let path = Path::new("fuzz/checkpoint.bin");
    while t0.elapsed().as_secs() < secs {
        let base = &bases[r.below(bases.len())];
        let (mut bytes, mut kind) = mutate(base, &mut r);
        if r.below(4) == 0 {
            // stack a second mutation
            let (b2, k2) = mutate(&bytes, &mut r);
            bytes = b2;
            kind = if k2 == kind { kind } else { "two mutations" };
        }
        tried += 1;
        let t = Instant::now();
        LARGEST.store(0, Ordering::Relaxed);
        TRACK.store(true, Ordering::Relaxed);
        let got = std::panic::catch_unwind(|| checkpoint::decode(path, &bytes));
        TRACK.store(false, Ordering::Relaxed);
        let ratio = LARGEST.load(Ordering::Relaxed) as f64 / bytes.len().max(1024) as f64;
        worst_alloc = worst_alloc.max(ratio);
        let label = match got {
            Err(_) => {
                panics.push((kind, bytes.len()));
                "panic".to_string()
            }
            Ok(Err(e)) => format!("refused: {}", category(&e.to_string())),
            Ok(Ok(ck)) => {
                // accepted: it must fit the geometry or be refused by it, and then run
                let mut run = ck.run;
                match run.check_against(&setup) {
                    Err(_) => "decoded, refused by check_against".into(),
                    // settings edited to other valid values (e.g. 10^19 burn-in sweeps) would
                    // run as long as they ask: run only states with a base's settings
                    Ok(()) if !base_settings.contains(&run.settings) => {
                        "decoded with other valid settings (not run)".into()
                    }
                    Ok(()) => {
                        let s = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                            if !run.burned_in {
                                run.burn_in(&setup)?;
                            }
                            run.advance(&setup, 3)?;
                            run.results(&setup).map(|_| ())
                        }));
                        match s {
                            Err(_) => {
                                panics.push((kind, bytes.len()));
                                "panic after decoding".into()
                            }
                            Ok(Err(_)) => "decoded, error while running".into(),
                            Ok(Ok(())) => format!("decoded and ran ({kind})"),
                        }
                    }
                }
            }
        };
        let el = t.elapsed().as_secs_f64();
        if el > slowest.0 {
            slowest = (el, kind.to_string());
        }
        *outcomes.entry(label).or_default() += 1;
    }
    eprintln!(
        "fuzz_checkpoint_decoder: {tried} inputs in {:.0} s (seed {seed}), base sizes {:?} bytes",
        t0.elapsed().as_secs_f64(),
        bases.iter().map(|b| b.len()).collect::<Vec<_>>()
    );
    for (k, v) in &outcomes {
        eprintln!("  {v:>8}  {k}");
    }
    eprintln!(
        "  slowest input {:.3} s ({}); largest allocation {:.2} x the input size",
        slowest.0, slowest.1, worst_alloc
    );
    assert!(panics.is_empty(), "panics: {panics:?}");
    assert!(slowest.0 < 5.0, "an input took {:.1} s", slowest.0);
    assert!(
        worst_alloc < 16.0,
        "an allocation of {worst_alloc:.1} x the input"
    );
    std::fs::remove_dir_all(&d).unwrap();
}
