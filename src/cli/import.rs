//! `fne import`: a packing file from a LAMMPS dump, an XYZ file or a CSV particle list.

use super::out::note;
use clap::{Args, Subcommand};
use fne::error::FneError;
use fne::geometry::import::{
    self, csv::CsvSettings, lammps::LammpsSettings, parse_box, xyz::XyzSettings, ImportSettings,
    ImportTarget,
};
use std::path::PathBuf;

/// Options shared by every format.
#[derive(Args)]
pub(crate) struct Common {
    /// Relative contact tolerance t: pairs within (1 +- t)(r_i + r_j) touch, closer pairs are
    /// an error.
    #[arg(long, default_value_t = import::DEFAULT_IMPORT_TOLERANCE)]
    tolerance: f64,
    /// Only overlapping pairs are contacts (soft-sphere MD: a gap carries no force); the
    /// tolerance then bounds the overlaps.
    #[arg(long)]
    overlapping: bool,
    /// Keep rattlers' contacts (default: rattlers, fewer than d + 1 contacts, are removed
    /// iteratively as in `fne generate jammed`).
    #[arg(long)]
    keep_rattlers: bool,
    /// Target: auto (pressure 1 in a periodic box, else the sum of forces = the number of
    /// contacts), pressure, isotropic, total-force.
    #[arg(long, value_enum, default_value = "auto")]
    target: ImportTarget,
    /// Name written to the packing file (default: the input's file name and frame).
    #[arg(long)]
    name: Option<String>,
    /// Name of the radius column.
    #[arg(long, conflicts_with = "diameter_column")]
    radius_column: Option<String>,
    /// Name of the diameter column (halved).
    #[arg(long)]
    diameter_column: Option<String>,
    /// Output packing file (JSON).
    #[arg(long)]
    out: PathBuf,
    /// Print nothing on success.
    #[arg(long)]
    quiet: bool,
}

#[derive(Subcommand)]
pub(crate) enum Format {
    /// A LAMMPS text dump (custom style: id x y [z] radius|diameter, any order; box flags pp
    /// periodic, f/m walls, s open).
    Lammps {
        /// The dump file.
        dump: PathBuf,
        /// Timestep to read (default: the last in the file).
        #[arg(long)]
        timestep: Option<u64>,
        /// 2 or 3 (default: 3 when the z coordinates differ, else 2).
        #[arg(long)]
        dimension: Option<usize>,
        /// Read the box as periodic with these sides L1,L2[,L3] instead of the dump's bounds.
        #[arg(long = "box")]
        lbox: Option<String>,
        #[command(flatten)]
        common: Common,
    },
    /// An XYZ file (plain: species x y z radius; extended: Properties= and Lattice=).
    Xyz {
        file: PathBuf,
        /// Frame to read, 0-based (default: the last).
        #[arg(long)]
        frame: Option<usize>,
        #[arg(long)]
        dimension: Option<usize>,
        /// Periodic box sides L1,L2[,L3] (origin 0); overrides a Lattice.
        #[arg(long = "box")]
        lbox: Option<String>,
        #[command(flatten)]
        common: Common,
    },
    /// A CSV file with a header row (x,y[,z],radius|diameter).
    Csv {
        file: PathBuf,
        /// Periodic box sides L1,L2[,L3] (origin 0); default: no box (a free cluster).
        #[arg(long = "box")]
        lbox: Option<String>,
        #[command(flatten)]
        common: Common,
    },
}

/// `fne import` arguments.
#[derive(Args)]
pub(crate) struct ImportArgs {
    #[command(subcommand)]
    format: Format,
}

fn settings(c: &Common) -> ImportSettings {
    ImportSettings {
        tolerance: c.tolerance,
        overlapping_only: c.overlapping,
        remove_rattlers: !c.keep_rattlers,
        target: c.target,
        name: c.name.clone().unwrap_or_default(),
    }
}

/// Run `fne import`.
pub(crate) fn run(args: ImportArgs) -> fne::Result<()> {
    let boxed = |b: &Option<String>| b.as_deref().map(parse_box).transpose();
    let (raw, input, common, note) = match &args.format {
        Format::Lammps {
            dump,
            timestep,
            dimension,
            lbox,
            common,
        } => {
            let s = LammpsSettings {
                radius_column: common.radius_column.clone(),
                diameter_column: common.diameter_column.clone(),
                timestep: *timestep,
                dimension: *dimension,
                periodic_box: boxed(lbox)?,
            };
            let (raw, info) = import::lammps::read(dump, &s)?;
            let note = format!(
                "timestep {}{} of {} in the dump",
                info.timestep,
                if timestep.is_none() {
                    " (the last; choose with --timestep)"
                } else {
                    ""
                },
                info.timesteps.len()
            );
            (raw, dump, common, note)
        }
        Format::Xyz {
            file,
            frame,
            dimension,
            lbox,
            common,
        } => {
            let s = XyzSettings {
                radius_column: common.radius_column.clone(),
                diameter_column: common.diameter_column.clone(),
                frame: *frame,
                dimension: *dimension,
                periodic_box: boxed(lbox)?,
            };
            let (raw, n) = import::xyz::read(file, &s)?;
            let note = format!(
                "frame {}{} of {n}",
                frame.unwrap_or(n - 1),
                if frame.is_none() {
                    " (the last; choose with --frame)"
                } else {
                    ""
                }
            );
            (raw, file, common, note)
        }
        Format::Csv { file, lbox, common } => {
            let s = CsvSettings {
                radius_column: common.radius_column.clone(),
                diameter_column: common.diameter_column.clone(),
                periodic_box: boxed(lbox)?,
            };
            (
                import::csv::read(file, &s)?,
                file,
                common,
                "CSV".to_string(),
            )
        }
    };
    fne::io::outdir::check_output_file(&common.out, &[input])?;
    let im = import::build(&raw, &settings(common), input)?;
    let text = serde_json::to_string_pretty(&im.file).map_err(|e| FneError::Write {
        path: common.out.clone(),
        source: std::io::Error::other(e),
    })?;
    fne::io::write_atomic(&common.out, text.as_bytes())?;
    if !common.quiet {
        let r = &im.report;
        note!(
            "read {}: {note}; {}D, {}",
            input.display(),
            raw.dimension,
            match &raw.boundary {
                import::Boundary::Periodic(l) => format!("periodic box {l:?}"),
                import::Boundary::Box { .. } => "closed box".to_string(),
                import::Boundary::Free => "no box".to_string(),
            }
        );
        note!(
            "contacts within tolerance {:e}: {} interparticle, {} wall; rattlers removed {}; z {:.4}; largest overlap {:.3e}",
            r.tolerance, r.contacts, r.wall_contacts, r.rattlers, r.z, r.max_overlap
        );
        note!("wrote {} ({} particles)", common.out.display(), r.particles);
    }
    Ok(())
}
