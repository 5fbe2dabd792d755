//! Unit tests of the observation accumulators.
use super::*;

#[test]
fn validate_names_the_bad_field() {
    let spec = HistogramSpec {
        class_names: vec!["all".into()],
        members: vec![vec![0, 1]],
        upper: vec![2.0],
        n_bins: 4,
        n_batches: 3,
        trace_cap: TRACE_CAP,
        n_forces: 2,
    };
    spec.validate().unwrap();
    let bad = |f: fn(&mut HistogramSpec)| {
        let mut s = spec.clone();
        f(&mut s);
        match s.validate() {
            Err(FneError::Setting { name, .. }) => name,
            other => panic!("expected a setting error, got {other:?}"),
        }
    };
    assert_eq!(bad(|s| s.upper.push(1.0)), "members/upper");
    assert_eq!(bad(|s| s.members[0].push(2)), "members");
    assert_eq!(bad(|s| s.upper[0] = f64::NAN), "upper");
    assert_eq!(bad(|s| s.n_bins = 0), "n_bins");
    assert_eq!(bad(|s| s.n_batches = 0), "n_batches");
    assert_eq!(bad(|s| s.trace_cap = 7), "trace_cap");
}

/// Two classes of two forces; sample t has forces (t mod 7, t mod 3, ...) / 7 so that every
/// sample is known.
fn forces(t: u64) -> Vec<f64> {
    vec![
        (t % 7) as f64 / 7.0,
        (t % 3) as f64 / 3.0,
        ((t * 5) % 11) as f64 / 11.0,
        0.5,
    ]
}

#[test]
fn growable_batches_and_traces_hold_exactly_the_recorded_samples() {
    let spec = HistogramSpec {
        class_names: vec!["a".into(), "b".into()],
        members: vec![vec![0, 1], vec![2, 3]],
        upper: vec![1.0, 1.0],
        n_bins: 4,
        n_batches: 3,
        trace_cap: 8,
        n_forces: 4,
    };
    let mut o = ChainObservations::new(&spec);
    for t in 0..1000u64 {
        o.record(&spec, &forces(t));
        let n = o.samples;
        let (b, m) = (o.batch_len, o.completed_batches());
        // b is the smallest power of two with n <= 2B b
        assert!(
            b.is_power_of_two() && n <= 6 * b && (b == 1 || n > 3 * b),
            "n {n} b {b}"
        );
        assert_eq!(m as u64, n / b);
        if n >= 6 {
            assert!((3..=6).contains(&m), "n {n}: {m} batches");
        }
        // batch counts are exactly the histogram of their samples
        let nc = 2;
        for j in 0..n.div_ceil(b) as usize {
            let mut want = vec![0u64; nc * 4];
            for s in (j as u64 * b)..((j as u64 + 1) * b).min(n) {
                let f = forces(s);
                for (c, mem) in spec.members.iter().enumerate() {
                    for &i in mem {
                        want[c * 4 + ((f[i] * 4.0) as usize).min(3)] += 1;
                    }
                }
            }
            assert_eq!(
                &o.batch_counts[j * nc * 4..(j + 1) * nc * 4],
                &want[..],
                "n {n} slot {j}"
            );
        }
        let total: u64 = o.batch_counts.iter().sum();
        assert_eq!(
            total,
            o.counts.iter().sum::<u64>() + o.overflow.iter().sum::<u64>()
        );
        // traces: the class mean at every stride-th sample, 4..=8 points once past 8
        let s = o.trace_stride;
        let want: Vec<f64> = (0..n)
            .filter(|t| t % s == 0)
            .map(|t| (forces(t)[0] + forces(t)[1]) / 2.0)
            .collect();
        assert_eq!(o.trace_mean[0].0, want, "n {n} stride {s}");
        assert!(want.len() <= 8 && (n < 8 || want.len() >= 4));
        let ft = o.force_totals(4);
        let exact: f64 = (0..n).map(|t| forces(t)[0]).sum();
        assert!((ft[0] - exact).abs() < 1e-9 * exact.max(1.0));
    }
}

/// The binning rule at its edges (unchanged by the faster bin conversion): a force below 0
/// (round-off) counts in bin 0, as does NaN (max(NaN, 0) = 0); a force at or above the upper
/// edge, +inf included, overflows; the extremes seen ignore NaN.
#[test]
fn forces_at_the_edges_fall_in_the_first_bin_or_overflow() {
    let spec = HistogramSpec {
        class_names: vec!["all".into()],
        members: vec![vec![0, 1, 2, 3, 4, 5, 6]],
        upper: vec![2.0],
        n_bins: 4,
        n_batches: 3,
        trace_cap: 8,
        n_forces: 7,
    };
    let mut o = ChainObservations::new(&spec);
    let below_edge = 2.0 - f64::EPSILON;
    o.record(
        &spec,
        &[
            -1e-12,
            0.0,
            0.49999,
            below_edge,
            2.0,
            f64::INFINITY,
            f64::NAN,
        ],
    );
    assert_eq!(o.counts, vec![4, 0, 0, 1]);
    assert_eq!(o.overflow, vec![2]);
    assert_eq!(o.max_seen, vec![f64::INFINITY]);
    assert_eq!(o.min_seen, vec![-1e-12]);
}
