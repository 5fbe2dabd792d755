//! Property tests: generated snooker, hexagonal and fcc packings give consistent counts:
//! dimension = forces - rank, rank <= rows, and a periodic packing's balance rank is d N - d.

use fne::constraints::ForceNetwork;
use fne::geometry::{Packing, PackingFile};
use fne::nullspace::{self, NullSpaceSettings};
use proptest::prelude::*;
use std::path::Path;

fn counts(f: PackingFile) -> (ForceNetwork, nullspace::NullSpace) {
    let p = Packing::from_file(f, Path::new("generated")).expect("generated packing validates");
    let net = ForceNetwork::from_packing(&p).expect("network");
    let ns = nullspace::dense(&net, &NullSpaceSettings::default()).expect("null space");
    (net, ns)
}

fn check(net: &ForceNetwork, ns: &nullspace::NullSpace) -> std::result::Result<(), TestCaseError> {
    let rows = net.balance.n_rows() + net.scale.n_rows() + net.pins.len();
    prop_assert_eq!(ns.n_rows, rows);
    prop_assert!(ns.rank <= rows, "rank {} > rows {}", ns.rank, rows);
    prop_assert!(ns.rank <= ns.n_forces);
    prop_assert_eq!(ns.dimension, ns.n_forces - ns.rank);
    prop_assert!(ns.balance_rank <= net.balance.n_rows());
    // The scale rows add at most their number to the rank.
    prop_assert!(ns.rank <= ns.balance_rank + net.scale.n_rows());
    prop_assert!(
        ns.residual_particular < 1e-10,
        "residual {}",
        ns.residual_particular
    );
    if net.periodic {
        let d = net.dimension;
        prop_assert_eq!(
            ns.balance_rank,
            d * net.n_particles - d,
            "periodic balance rank"
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn snooker_counts(rows in 2usize..9) {
        let (net, ns) = counts(fne::geometry::generate::snooker(rows).expect("gen"));
        check(&net, &ns)?;
        prop_assert_eq!(net.n_particles, rows * (rows + 1) / 2);
        // A boxed scene has no dependent balance rows.
        prop_assert_eq!(ns.balance_rank, 2 * net.n_particles);
    }

    #[test]
    fn hexagonal_counts(lx in 3usize..7, half_ly in 2usize..4, angle in -90.0f64..90.0, p in 0.1f64..10.0, a in -0.4f64..0.9) {
        let (net, ns) = counts(fne::geometry::generate::hexagonal_with_anisotropy(lx, 2 * half_ly, angle, p, a).expect("gen"));
        check(&net, &ns)?;
        let n = lx * 2 * half_ly;
        prop_assert_eq!(net.n_forces(), 3 * n);
        prop_assert_eq!(ns.balance_rank, 2 * n - 2);
        // pressure, anisotropy and shear rows are independent of balance: rank 2N - 2 + 3.
        prop_assert_eq!(ns.rank, 2 * n + 1);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4, ..ProptestConfig::default() })]

    #[test]
    fn fcc_counts(six in any::<bool>(), p in 0.1f64..10.0) {
        let (net, ns) = counts(fne::geometry::generate::fcc(2, p, six).expect("gen"));
        check(&net, &ns)?;
        prop_assert_eq!(net.n_forces(), 6 * 32);
        prop_assert_eq!(ns.balance_rank, 3 * 32 - 3);
        prop_assert_eq!(ns.rank, 3 * 32 - 3 + if six { 6 } else { 1 });
    }
}
