//! `fne generate`: write a packing file.
use std::time::Instant;

use super::out::note;
use clap::{Args, Subcommand};
use fne::error::FneError;
use fne::geometry::Packing;
use std::path::PathBuf;

#[derive(Subcommand)]
pub(crate) enum Scene {
    /// N = rows(rows+1)/2 equal disks in an equilateral triangular frame.
    Snooker {
        #[arg(long)]
        rows: usize,
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
    /// Periodic triangular lattice of equal disks (z = 6), stress axes at --angle degrees.
    Hexagonal {
        #[arg(long)]
        lx: usize,
        #[arg(long)]
        ly: usize,
        #[arg(long, default_value_t = 0.0)]
        angle: f64,
        #[arg(long, default_value_t = 1.0)]
        pressure: f64,
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
    /// Four spheres in a tetrahedral frame (3D, boxed).
    Tetrahedron {
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
    /// Bond-diluted periodic triangular lattice of n x n disks (contacts touch exactly).
    Diluted {
        #[arg(long)]
        n: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Fraction of the 3 n^2 bonds removed, in [0, 1/3).
        #[arg(long)]
        dilution: f64,
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
    /// Disordered jammed soft-disk (--dim 3: soft-sphere) packing in a periodic box (FIRE
    /// quench, rattlers removed).
    Jammed {
        /// Number of disks or spheres (at least 16).
        #[arg(long)]
        n: usize,
        /// Dimension: 2 (disks, square box) or 3 (spheres, cubic box, six stress rows).
        #[arg(long, default_value_t = fne::geometry::generate::jammed::DEFAULT_DIM)]
        dim: usize,
        /// Radius law: bidisperse (50:50, ratio 1.4), bidisperse:RATIO, uniform:P or
        /// lognormal:P (P = std/mean of the radii).
        #[arg(long, default_value = "bidisperse")]
        radii: String,
        /// Fixed packing fraction (one quench); default: the configuration's jamming point
        /// plus --dphi.
        #[arg(long, conflicts_with = "dphi")]
        phi: Option<f64>,
        /// Compression above the jamming point found by bisection (default 0.01).
        #[arg(long)]
        dphi: Option<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Stress target (pressure 1): measured (the soft forces' anisotropy and shear; 3D
        /// their full tensor), pressure (one row), isotropic (anisotropy 0, shear 0; 3D the
        /// tensor [1,1,1,0,0,0]; may be infeasible).
        #[arg(long, value_enum, default_value = "measured")]
        stress: fne::geometry::generate::jammed::StressChoice,
        /// Also write the soft forces (contact,force; scaled to pressure 1) as CSV.
        #[arg(long)]
        forces_out: Option<PathBuf>,
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
    /// Periodic fcc crystal of 4 n^3 spheres (3D).
    Fcc {
        #[arg(long)]
        n: usize,
        #[arg(long, default_value_t = 1.0)]
        pressure: f64,
        /// Impose all six stress components instead of the pressure alone.
        #[arg(long)]
        six_rows: bool,
        /// Output packing file (`-`: stdout).
        #[arg(long)]
        out: PathBuf,
    },
}

/// `fne generate` arguments.
#[derive(Args)]
pub(crate) struct GenerateArgs {
    #[command(subcommand)]
    scene: Scene,
    /// Print nothing on success.
    #[arg(long, global = true)]
    quiet: bool,
}

/// Run `fne generate`.
pub(crate) fn run(args: GenerateArgs) -> fne::Result<()> {
    generate(args.scene, args.quiet)
}

fn generate(scene: Scene, quiet: bool) -> fne::Result<()> {
    let mut extra: Option<(
        fne::geometry::generate::jammed::JammedPacking,
        Option<PathBuf>,
        f64,
    )> = None;
    let (file, out) = match scene {
        Scene::Jammed {
            n,
            dim,
            radii,
            phi,
            dphi,
            seed,
            stress,
            forces_out,
            out,
        } => {
            let t0 = Instant::now();
            let mut s = fne::geometry::generate::jammed::JammedSettings::new(n);
            s.dim = dim;
            s.radii = fne::geometry::generate::jammed::RadiusLaw::parse(&radii)?;
            s.density = match (phi, dphi) {
                (Some(p), _) => fne::geometry::generate::jammed::Density::Phi(p),
                (None, d) => {
                    fne::geometry::generate::jammed::Density::AboveJamming(d.unwrap_or(0.01))
                }
            };
            s.seed = seed;
            s.stress = stress;
            let j = fne::geometry::generate::jammed::jammed(&s)?;
            let file = j.file.clone();
            extra = Some((j, forces_out, t0.elapsed().as_secs_f64()));
            (file, out)
        }
        Scene::Snooker { rows, out } => (fne::geometry::generate::snooker(rows)?, out),
        Scene::Hexagonal {
            lx,
            ly,
            angle,
            pressure,
            out,
        } => (
            fne::geometry::generate::hexagonal(lx, ly, angle, pressure)?,
            out,
        ),
        Scene::Diluted {
            n,
            seed,
            dilution,
            out,
        } => (
            fne::geometry::generate::diluted::disordered(n, seed, dilution)?,
            out,
        ),
        Scene::Tetrahedron { out } => (fne::geometry::generate::tetrahedral_frame()?, out),
        Scene::Fcc {
            n,
            pressure,
            six_rows,
            out,
        } => (fne::geometry::generate::fcc(n, pressure, six_rows)?, out),
    };
    // Validate before writing: a generator must never write a file fne rejects.
    Packing::from_file(file.clone(), &out)?;
    fne::io::outdir::check_output_file(&out, &[])?;
    if let Some((_, Some(fpath), _)) = &extra {
        fne::io::outdir::check_output_file(fpath, &[&out])?;
    }
    let text = serde_json::to_string_pretty(&file).map_err(|e| FneError::Write {
        path: out.clone(),
        source: std::io::Error::other(e),
    })?;
    if let Some((j, Some(fpath), _)) = &extra {
        let mut csv = String::from("contact,force\n");
        for (k, f) in j.forces.iter().enumerate() {
            csv.push_str(&format!("{k},{f:e}\n"));
        }
        fne::io::write_atomic(fpath, csv.as_bytes())?;
    }
    super::write_out(&out, text.as_bytes())?;
    if quiet {
        return Ok(());
    }
    if let Some((j, _, secs)) = &extra {
        let r = &j.report;
        let pj = r
            .phi_jamming
            .map(|p| format!(" (phi_J {p:.5})"))
            .unwrap_or_default();
        // what differs by dimension: the label, the isostatic count, the stress shown
        let (label, iso, stress) = if r.dim == 3 {
            let t: Vec<String> = r.stress_tensor.iter().map(|x| format!("{x:.3e}")).collect();
            (
                "jammed (3D)",
                6,
                format!("stress/p [xx,yy,zz,xy,xz,yz] [{}]", t.join(", ")),
            )
        } else {
            (
                "jammed",
                4,
                format!("anisotropy {:.2e}, shear/p {:.2e}", r.anisotropy, r.shear),
            )
        };
        note!(
            "{label}: N {}, phi {:.5}{pj}, rattlers {}, contacts {}, z {:.4}, z - {iso}(1 - 1/N') {:.4}, E/N {:.3e}, p {:.3e}, {stress}, residual {:.1e}, max overlap {:.2e}, {} FIRE steps in {} minimisations, {:.2} s",
            r.n,
            r.phi,
            r.rattlers,
            r.contacts,
            r.z,
            r.excess_z,
            r.energy_per_disk,
            r.soft_pressure,
            r.residual,
            r.max_overlap,
            r.fire_steps,
            r.minimisations,
            secs
        );
    }
    note!(
        "wrote {} ({} particles)",
        super::shown(&out),
        file.particles.len()
    );
    Ok(())
}
