//! `fne info`: counts, ranks, null-space route and interior margin of a packing.

use super::out::outln;
use clap::Args;
use fne::constraints::ForceNetwork;
use fne::geometry::Packing;
use fne::run::{self, SampleSettings};
use std::path::{Path, PathBuf};

/// `fne info` arguments.
#[derive(Args)]
pub(crate) struct InfoArgs {
    geometry: PathBuf,
    /// Print JSON instead of text.
    #[arg(long)]
    json: bool,
}

/// Run `fne info`.
pub(crate) fn run(args: InfoArgs) -> fne::Result<()> {
    info(&args.geometry, args.json)
}

fn info(path: &Path, json: bool) -> fne::Result<()> {
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..Default::default()
    };
    let setup = run::prepare(net, &settings)?;
    if json {
        let v = serde_json::json!({
            "scene": setup.network.name,
            "particles": setup.network.n_particles,
            "dimension": setup.network.dimension,
            "counts": setup.nullspace,
            "implicit_zeros": setup.implicit_zeros,
            "interior": setup.interior,
            "classes": setup.classes.names.iter().zip(&setup.classes.members).map(|(n, m)| serde_json::json!({"name": n, "forces": m.len()})).collect::<Vec<_>>(),
        });
        outln!("{}", serde_json::to_string_pretty(&v).unwrap_or_default());
        return Ok(());
    }
    let ns = &setup.nullspace;
    outln!("scene            {}", setup.network.name);
    outln!(
        "particles        {} (d = {})",
        setup.network.n_particles,
        setup.network.dimension
    );
    outln!("forces           {}", ns.n_forces);
    outln!(
        "equations        {} ({} balance, {} scale/stress {:?}, {} pinned)",
        ns.n_equations,
        ns.balance_rows,
        ns.scale_rows,
        setup.network.scale_names,
        ns.pinned_rows
    );
    let how = match &ns.route {
        run::BasisRoute::Projected | run::BasisRoute::DenseFromProjector => {
            "from the pivots of the sparse Cholesky factor of A Aᵀ, no SVD".to_string()
        }
        run::BasisRoute::DenseSvd(f) | run::BasisRoute::Mixed { from: Some(f), .. }
            if f.rank_tol > 0.0 =>
        {
            format!("SVD, tolerance {:.2e}", f.rank_tol)
        }
        run::BasisRoute::Mixed { from: None, .. } => {
            "from the pivots of the sparse Cholesky factor of A Aᵀ, no SVD".to_string()
        }
        _ => "from the wheel-basis span check, no SVD".to_string(),
    };
    outln!(
        "rank             {} (balance block {}), {how}",
        ns.rank,
        ns.balance_rank
    );
    outln!("dimension        {} = forces - rank", ns.dimension);
    outln!("basis            {:?} ({})", ns.basis(), ns.basis_note);
    if let fne::sample::DirectionSource::Projected(p) = &setup.polytope.source {
        outln!(
            "projector        A Aᵀ formed, ordered and factored in {:.3} s",
            p.report.factor_seconds
        );
    }
    outln!(
        "residuals        |AV| {:.1e}, |Af0-b|/|b| {:.1e}",
        ns.residual_basis,
        ns.residual_particular
    );
    outln!(
        "interior margin  t = {:.6e} (t/<f> = {:.4}), LP {}",
        setup.interior.margin,
        setup.interior.margin_relative,
        setup.interior.lp_status
    );
    if !setup.implicit_zeros.is_empty() {
        outln!(
            "implicit zeros   {:?} (zero in every solution; the face they leave is sampled)",
            setup.implicit_zeros
        );
    }
    for (n, m) in setup.classes.names.iter().zip(&setup.classes.members) {
        outln!("class            {n}: {} forces", m.len());
    }
    Ok(())
}
