//! The mixed basis (`--basis mixed`: the verified wheels of a diluted lattice plus a dense
//! orthonormal complement, src/nullspace/mixed.rs): it spans null(A), a broken one (a wheel
//! or a complement column dropped from the span check, a complement not orthogonal to the
//! wheels) is refused, and the mixed route samples the dense route's ensemble (P(f) bin by
//! bin within 5 combined standard errors; a wrong reference is rejected).

mod common;
use common::max_z;
use faer::MatRef;
use fne::analysis::observe::ClassResult;
use fne::constraints::ForceNetwork;
use fne::geometry::generate;
use fne::geometry::Packing;
use fne::nullspace::basis::Column;
use fne::nullspace::mixed::{check_span, mixed_basis};
use fne::nullspace::wheels::LocalSettings;
use fne::run::{prepare, BasisKind, BasisRoute, RunResults, SampleSettings, Setup};
use std::path::Path;

fn diluted(n: usize, seed: u64, dilution: f64) -> ForceNetwork {
    let file = generate::diluted::disordered(n, seed, dilution).unwrap();
    let p = Packing::from_file(file, Path::new("diluted")).unwrap();
    ForceNetwork::from_packing(&p).unwrap()
}

/// The wheels (sparse columns) and the complement (dense, column-major) of a mixed basis.
fn split(d: &fne::nullspace::basis::Directions) -> (Vec<Vec<(usize, f64)>>, Vec<f64>) {
    assert!(d.dense && d.n_sparse > 0);
    let ws = (0..d.n_sparse)
        .map(|k| match d.col(k) {
            Column::Sparse(r, v) => r
                .iter()
                .map(|&i| i as usize)
                .zip(v.iter().cloned())
                .collect(),
            Column::Dense(_) => panic!("wheel {k} stored dense"),
        })
        .collect();
    let comp = d.vals[d.col_ptr[d.n_sparse]..].to_vec();
    (ws, comp)
}

#[test]
fn mixed_basis_spans_null_space_and_broken_ones_are_refused() {
    let net = diluted(10, 2, 0.1);
    let ns = fne::nullspace::dense(&net, &Default::default()).unwrap();
    let (n, d) = (net.n_forces(), ns.dimension);
    let v = MatRef::from_column_major_slice(&ns.basis, n, d);
    let m = mixed_basis(&net, v, &LocalSettings::default()).unwrap();
    let k = m.wheel_particles.len();
    // wheels exist, but do not span: the complement is not empty
    assert!(
        k >= 10 && m.complement >= 10,
        "{k} wheels, {} complement",
        m.complement
    );
    assert_eq!(m.wheel_rank + m.complement, d);
    assert_eq!(m.directions.len(), k + m.complement);
    assert_eq!((m.span.rank, m.span.null_dimension), (d, d));
    assert!(m.span.orthogonality < 1e-13, "{:e}", m.span.orthogonality);
    // every column, wheel or complement, is in null(A) of the full rows
    let rows = net.rows();
    for c in 0..m.directions.len() {
        let mut x = vec![0.0; n];
        for (i, val) in m.directions.col(c).entries() {
            x[i] = val;
        }
        if c < k {
            assert_eq!(x.iter().filter(|v| **v != 0.0).count(), 12, "wheel {c}");
        }
        let ax = rows.mul_vec(&x);
        let worst = ax.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        assert!(worst < 1e-12, "column {c}: |A x| {worst:e}");
    }
    let (ws, comp) = split(&m.directions);
    // the check itself passes on the parts
    assert_eq!(check_span(v, &ws, &comp).unwrap().rank, d);
    // a wheel dropped from the span check: one dimension missing
    let e = check_span(v, &ws[1..], &comp).unwrap_err().to_string();
    assert!(
        e.contains(&format!("span {} dimensions but null(A) has {d}", d - 1)),
        "{e}"
    );
    // a complement column dropped
    let e = check_span(v, &ws, &comp[n..]).unwrap_err().to_string();
    assert!(e.contains("dimensions but null(A) has"), "{e}");
    // a complement column tilted towards a wheel: still spans, but not orthogonal
    let mut tilted = comp.clone();
    for &(i, x) in &ws[0] {
        tilted[i] += 1e-3 * x;
    }
    let e = check_span(v, &ws, &tilted).unwrap_err().to_string();
    assert!(e.contains("not orthogonal"), "{e}");
    // a column outside null(A): a unit force added to a complement column
    let mut outside = comp;
    outside[0] += 0.5;
    let e = check_span(v, &ws, &outside).unwrap_err().to_string();
    assert!(e.contains("outside null(A)"), "{e}");
}

#[test]
fn mixed_route_is_refused_without_wheels() {
    // the boxed snooker triangle has walls: no wheel, no mixed basis
    let file = generate::snooker(3).unwrap();
    let p = Packing::from_file(file, Path::new("snooker")).unwrap();
    let net = ForceNetwork::from_packing(&p).unwrap();
    let e = prepare(
        net,
        &SampleSettings {
            basis: BasisKind::Mixed,
            ..Default::default()
        },
    )
    .unwrap_err();
    match &e {
        fne::FneError::Setting { name, problem } => {
            assert_eq!(name, "basis");
            assert!(problem.contains("mixed basis"), "{problem}");
        }
        other => panic!("{other:?}"),
    }
}

/// Sample with fixed histogram edges [0, upper) so that runs can be compared bin by bin.
fn run(
    net: ForceNetwork,
    basis: BasisKind,
    samples: u64,
    seed: u64,
    upper: f64,
) -> (Setup, RunResults) {
    let settings = SampleSettings {
        burn_in_rule: fne::run::BurnInRule::Fixed,
        burn_in_sweeps: 2000,
        samples_per_chain: samples,
        seed,
        basis,
        exact_fmax_limit: 0,
        ..Default::default()
    };
    common::sample_with_upper(net, &settings, upper)
}

fn all(res: &RunResults) -> &ClassResult {
    common::class(&res.classes, "all")
}

#[test]
fn mixed_and_dense_routes_give_the_same_force_distribution() {
    let upper = 3.0;
    let (sd, dense) = run(diluted(12, 3, 0.1), BasisKind::Dense, 6000, 21, upper);
    let (sm, mixed) = run(diluted(12, 3, 0.1), BasisKind::Mixed, 6000, 22, upper);
    assert_eq!(sd.nullspace.basis(), BasisKind::Dense);
    assert_eq!(sm.nullspace.basis(), BasisKind::Mixed);
    assert_eq!(sm.nullspace.dimension, sd.nullspace.dimension);
    assert_eq!(sm.implicit_zeros, sd.implicit_zeros);
    match &sm.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            wheel_rank,
            complement,
            span,
            from,
            patches,
        } => {
            assert!(!patches);
            assert!(*wheels > 0 && *complement > 0);
            assert_eq!(wheel_rank + complement, sd.nullspace.dimension);
            assert_eq!(span.rank, sd.nullspace.dimension);
            assert!(from.is_some(), "12x12 is on the SVD side");
        }
        other => panic!("{other:?}"),
    }
    // coordinate moves, no rounding on the mixed route
    assert_eq!(sm.chain.moves, fne::sample::MoveKind::Coordinate);
    assert!(!sm.rounding.applied);
    assert!(mixed.final_residual < 1e-11, "{}", mixed.final_residual);
    assert!(mixed.min_force_seen_relative >= -1e-12);
    let (z, used) = max_z(all(&dense), all(&mixed));
    eprintln!("diluted 12x12: dense vs mixed max z {z:.2} over {used} bins");
    assert!(used >= 20 && z < 5.0, "max z {z:.2} over {used} bins");
    // the wrong reference: the same lattice diluted from another seed
    let (_, other) = run(diluted(12, 4, 0.1), BasisKind::Dense, 6000, 23, upper);
    let (zw, _) = max_z(all(&other), all(&mixed));
    eprintln!("other lattice vs mixed: max z {zw:.2}");
    assert!(
        zw > 5.0,
        "a different lattice was not rejected (max z {zw:.2})"
    );
}

#[test]
fn auto_chooses_the_mixed_basis_only_where_wheels_are_at_least_half_the_dimension() {
    let auto = SampleSettings::default();
    // 3 % of the bonds removed: most particles keep their wheel
    let s = prepare(diluted(16, 1, 0.03), &auto).unwrap();
    assert_eq!(
        s.nullspace.basis(),
        BasisKind::Mixed,
        "{}",
        s.nullspace.basis_note
    );
    assert!(
        s.nullspace.basis_note.starts_with("mixed: auto"),
        "{}",
        s.nullspace.basis_note
    );
    match &s.nullspace.route {
        BasisRoute::Mixed { wheels, from, .. } => {
            assert!(*wheels as f64 >= 0.5 * s.nullspace.dimension as f64);
            assert!(from.is_none(), "above 500 forces: the projector's basis");
        }
        other => panic!("{other:?}"),
    }
    // the shipped diluted lattice (10 %): 53 wheels for D = 178, the dense basis stays
    let s = prepare(common::shipped_network("diluted-16x16.json"), &auto).unwrap();
    assert_eq!(
        s.nullspace.basis(),
        BasisKind::Dense,
        "{}",
        s.nullspace.basis_note
    );
    // asked for, the mixed basis is built there too, from the projector's dense basis
    let mixed = SampleSettings {
        basis: BasisKind::Mixed,
        ..Default::default()
    };
    let s = prepare(common::shipped_network("diluted-16x16.json"), &mixed).unwrap();
    match &s.nullspace.route {
        BasisRoute::Mixed {
            wheels,
            complement,
            span,
            ..
        } => assert_eq!((*wheels, *complement, span.rank), (53, 125, 178)),
        other => panic!("{other:?}"),
    }
}
