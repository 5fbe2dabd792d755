//! Unit tests of the scan settings and output files (the sampling is tested in tests/scan.rs
//! and tests/scan_windows.rs).

use super::*;
use crate::error::FneError;
use crate::io::outdir::{OutputDir, OutputKind};
use std::path::Path;

fn valid() -> ScanSettings {
    ScanSettings {
        from: -0.5,
        to: 0.5,
        ..Default::default()
    }
}

fn refused_field(s: &ScanSettings) -> String {
    match s.validate() {
        Err(FneError::Setting { name, .. }) => name,
        other => panic!("expected a setting error, got {other:?}"),
    }
}

#[test]
fn validate_names_the_bad_field() {
    valid().validate().unwrap();
    assert_eq!(
        valid().window_budget(),
        DEFAULT_MAX_WINDOWS_FACTOR * DEFAULT_WINDOWS
    );
    let bad = |f: fn(&mut ScanSettings)| {
        let mut s = valid();
        f(&mut s);
        refused_field(&s)
    };
    assert_eq!(bad(|s| s.max_windows = 3), "max_windows");
    assert_eq!(bad(|s| s.to = s.from), "from/to");
    assert_eq!(bad(|s| s.from = f64::NAN), "from/to");
    assert_eq!(bad(|s| s.shared_fraction = f64::NAN), "shared_fraction");
    assert_eq!(bad(|s| s.shared_fraction = 1.0), "shared_fraction");
    assert_eq!(bad(|s| s.min_shared = 0), "min_shared");
    assert_eq!(bad(|s| s.sample.chains = 0), "chains");
}

#[test]
fn csv_rows_of_a_failed_point_and_of_a_curve() {
    let points = vec![ScanPoint {
        tau: 0.25,
        dimension: 0,
        implicit_zeros: 0,
        classes: Vec::new(),
        fabric: [f64::NAN; 3],
        f_cos2_over_f: f64::NAN,
        error: Some("no \"network\"".into()),
    }];
    assert_eq!(
        scan_csv(&points).lines().nth(1),
        Some("0.25,,,,,,,,,,,,\"no 'network'\"")
    );
    let curve = OmegaCurve {
        tau_lo: vec![0.0],
        tau_hi: vec![0.5],
        ln_omega: vec![0.0],
        ln_omega_se: vec![0.0],
        counts: vec![7],
        tau_ref: 0.25,
        windows: vec![ScanWindow {
            lo: 0.0,
            hi: 0.5,
            first_bin: 0,
            bins: 1,
            samples: 7,
            narrowed: false,
            attempts: 1,
            shared_bins: 0,
            shared_counts_previous: 0,
            shared_counts: 0,
        }],
    };
    assert_eq!(
        omega_csv(&curve).lines().nth(1),
        Some("0.00000000,0.50000000,0.000000e0,0.000e0,7")
    );
    assert_eq!(
        windows_csv(&curve).lines().nth(1),
        Some("0,0.00000000,0.50000000,0,1,7,false,1,0,0,0")
    );
    let dir = std::env::temp_dir().join(format!("fne-scan-outputs-{}", std::process::id()));
    let s = valid();
    let _ = std::fs::remove_dir_all(&dir);
    let out = OutputDir::create(&dir, OutputKind::Scan).unwrap();
    let names =
        write_scan_outputs(&out, Path::new("p.json"), (-1.0, 1.0), &s, &points, None).unwrap();
    assert_eq!(names, ["scan.csv", "scan.json"]);
    assert!(!dir.join("omega.csv").exists());
    drop(out);
    // a directory holding a scan is refused; a new one takes the full set
    assert!(OutputDir::create(&dir, OutputKind::Scan).is_err());
    std::fs::remove_dir_all(&dir).unwrap();
    let out = OutputDir::create(&dir, OutputKind::Scan).unwrap();
    let names = write_scan_outputs(
        &out,
        Path::new("p.json"),
        (-1.0, 1.0),
        &s,
        &points,
        Some(&curve),
    )
    .unwrap();
    assert_eq!(names, ["scan.csv", "omega.csv", "windows.csv", "scan.json"]);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("scan.json")).unwrap()).unwrap();
    assert_eq!(json["geometry"], "p.json");
    assert_eq!(json["omega"]["counts"][0], 7);
    drop(out);
    std::fs::remove_dir_all(&dir).unwrap();
}
