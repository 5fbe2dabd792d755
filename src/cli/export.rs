//! `fne export`: the repulsive force polytope as JSON for peer samplers.

use super::out::note;
use clap::Args;
use fne::constraints::ForceNetwork;
use fne::error::FneError;
use fne::geometry::Packing;
use std::path::{Path, PathBuf};

/// `fne export` arguments.
#[derive(Args)]
pub(crate) struct ExportArgs {
    geometry: PathBuf,
    /// Output file (`-`: stdout).
    #[arg(long)]
    out: PathBuf,
    /// Also write the local wheel basis of null(A) (triplets, one dependent wheel dropped).
    #[arg(long)]
    basis_out: Option<PathBuf>,
}

/// Run `fne export`.
pub(crate) fn run(args: ExportArgs) -> fne::Result<()> {
    export(&args.geometry, &args.out, args.basis_out.as_deref())
}

fn export(path: &Path, out: &Path, basis_out: Option<&Path>) -> fne::Result<()> {
    fne::io::outdir::check_output_file(out, &[path])?;
    if let Some(bp) = basis_out {
        fne::io::outdir::check_output_file(bp, &[path, out])?;
    }
    let packing = Packing::load(path)?;
    let net = ForceNetwork::from_packing(&packing)?;
    if let Some(bp) = basis_out {
        let b = fne::export::wheel_basis(&net)?;
        let json = serde_json::to_vec(&b).map_err(|err| FneError::Write {
            path: bp.to_path_buf(),
            source: std::io::Error::other(err),
        })?;
        fne::io::write_atomic(bp, &json)?;
        note!(
            "wrote {} ({} x {} wheel basis, {} non-zeros)",
            bp.display(),
            b.n_forces,
            b.n_directions,
            b.vals.len()
        );
    }
    let e = fne::export::polytope(&net);
    let json = serde_json::to_vec(&e).map_err(|err| FneError::Write {
        path: out.to_path_buf(),
        source: std::io::Error::other(err),
    })?;
    super::write_out(out, &json)?;
    note!(
        "wrote {} ({} forces, {} equality rows)",
        super::shown(out),
        e.n_forces,
        e.n_eq
    );
    Ok(())
}
