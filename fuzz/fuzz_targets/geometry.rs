//! Fuzz the packing loader: any bytes must give a typed error or a packing whose constraint
//! system assembles, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::path::Path;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(p) = fne::geometry::Packing::from_json_str(text, Path::new("fuzz.json")) {
            let _ = fne::constraints::ForceNetwork::from_packing(&p);
        }
    }
});
