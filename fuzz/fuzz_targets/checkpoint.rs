//! Fuzz the checkpoint decoder (`run::checkpoint::decode` with the decoded-state validation)
//! and what a resumed run does with a state that passes: any bytes must give a typed error,
//! or a state that `check_against` refuses, or one that continues and reports, never a panic.
//!
//! The checksum (the last word) is rewritten to match the rest before decoding, so that the
//! fuzzer explores the header and the arrays instead of only the checksum comparison (an
//! input whose length is not a multiple of 8 is decoded as it is). Seeds: real checkpoints
//! of small runs of geometries/snooker-6.json (`fuzz/seed-corpus.sh`). A decoded state
//! is continued (burn-in if not done, 3 samples per chain, results) only when its settings
//! are cheap (a hand-edited `burn_in_sweeps` of 10^19 would run as long as it asks).
#![no_main]

use fne::run::checkpoint;
use fne::run::{prepare, SampleSettings, Setup};
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use std::sync::OnceLock;

fn setup() -> &'static Setup {
    static SETUP: OnceLock<Setup> = OnceLock::new();
    SETUP.get_or_init(|| {
        let g = Path::new(env!("CARGO_MANIFEST_DIR")).join("../geometries/snooker-6.json");
        let text = std::fs::read_to_string(&g).expect("geometries/snooker-6.json");
        let p = fne::Packing::from_json_str(&text, &g).expect("snooker-6 parses");
        let net = fne::ForceNetwork::from_packing(&p).expect("snooker-6 assembles");
        prepare(net, &SampleSettings::default()).expect("snooker-6 prepares")
    })
}

/// Settings whose continuation takes milliseconds on snooker-6.
fn cheap(s: &SampleSettings) -> bool {
    s.burn_in_sweeps <= 1000
        && s.thin_sweeps <= 16
        && s.chains <= 16
        && s.n_bins <= 4096
        && s.n_batches <= 1024
        && s.sweep_moves.is_none_or(|m| m <= 1000)
}

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.to_vec();
    if bytes.len() >= 24 && bytes.len().is_multiple_of(8) {
        let n = bytes.len() - 8;
        let h = checkpoint::checksum(&bytes[..n]);
        bytes[n..].copy_from_slice(&h.to_le_bytes());
    }
    let Ok(ck) = checkpoint::decode(Path::new("fuzz/checkpoint.bin"), &bytes) else {
        return;
    };
    let mut run = ck.run;
    let setup = setup();
    if run.check_against(setup).is_err() || !cheap(&run.settings) {
        return;
    }
    if !run.burned_in && run.burn_in(setup).is_err() {
        return;
    }
    if run.advance(setup, 3).is_ok() {
        let _ = run.results(setup);
    }
});
