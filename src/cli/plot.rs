//! `fne plot`: SVG figures from fne's outputs.

use super::out::note;
use clap::{Args, Subcommand};
use fne::error::FneError;
use fne::geometry::Packing;
use std::path::PathBuf;

#[derive(Subcommand)]
pub(crate) enum PlotFigure {
    /// P(f) per class with error bars (from a `fne sample` output directory).
    Pdf {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Comma-separated classes (default: every class but "all").
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// P(f/<f>) instead of P(f).
        #[arg(long)]
        scaled: bool,
        /// Logarithmic P axis.
        #[arg(long)]
        log: bool,
        /// Exact curves, comma-separated: snooker3-interparticle, snooker3-wall, boltzmann:N:X.
        #[arg(long, value_delimiter = ',')]
        exact: Vec<String>,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// P(f) against f_max - f on log-log axes (Fig. 6.6 inset), f_max the exact LP maximum;
    /// for an `fne tail` directory (with tail.csv), the stitched log10 P(f/<f>) and its fit.
    Tail {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_delimiter = ',')]
        classes: Vec<String>,
        /// Guide lines c (f_max - f)^P, comma-separated: P (every class) or CLASS=P, e.g.
        /// typeI=4,boundary=3; c is fitted in the window f_max - f < f_max/4.
        #[arg(long, value_delimiter = ',', default_value = "3,4")]
        guides: Vec<String>,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// ln Omega against the anisotropy (from a `fne scan` output directory).
    Omega {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// The yield surface in the (sxx - syy, 2 sxy)/(sxx + syy) plane (from a `fne yield`
    /// output directory).
    Yield {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Overlay the perfect triangular lattice's closed form (bonds at 0, 60, 120 deg).
        #[arg(long)]
        lattice: bool,
        #[arg(long, default_value = "")]
        title: String,
    },
    /// A force network drawn on its 2D packing (line width proportional to force).
    Network {
        geometry: PathBuf,
        /// CSV with a `force` column (and optionally `contact`): e.g. extremal-max.csv of
        /// `fne threshold`, or last-sample.csv of `fne sample`.
        #[arg(long)]
        forces: PathBuf,
        #[arg(long)]
        out: PathBuf,
        #[arg(long, default_value = "")]
        title: String,
    },
}

/// `fne plot` arguments.
#[derive(Args)]
pub(crate) struct PlotArgs {
    #[command(subcommand)]
    figure: PlotFigure,
    /// Print nothing on success.
    #[arg(long, global = true)]
    quiet: bool,
}

/// Run `fne plot`.
pub(crate) fn run(args: PlotArgs) -> fne::Result<()> {
    plot(args.figure, args.quiet)
}

fn plot(figure: PlotFigure, quiet: bool) -> fne::Result<()> {
    use fne::plot::figures;
    let out = match figure {
        PlotFigure::Pdf {
            dir,
            out,
            classes,
            scaled,
            log,
            exact,
            title,
        } => {
            fne::io::outdir::check_output_file(&out, &[&dir.join("histograms.csv")])?;
            let h = figures::read_histograms(&dir.join("histograms.csv"))?;
            let fig = figures::pdf_figure(
                &h,
                &figures::PdfOptions {
                    classes,
                    scaled,
                    log_y: log,
                    exact,
                    title,
                },
            )?;
            figures::save(&fig, &out)?;
            out
        }
        PlotFigure::Tail {
            dir,
            out,
            classes,
            guides,
            title,
        } if dir.join("tail.csv").exists() => {
            // an `fne tail` directory: the stitched curve with its fit
            let bins = fne::studies::tail::read_tail_csv(&dir.join("tail.csv"))?;
            let fits = fne::studies::tail::read_tail_fits(&dir.join("summary.json"))?;
            let _ = (classes, guides);
            figures::save(&figures::stitched_tail_figure(&bins, &fits, &title)?, &out)?;
            out
        }
        PlotFigure::Tail {
            dir,
            out,
            classes,
            guides,
            title,
        } => {
            fne::io::outdir::check_output_file(
                &out,
                &[&dir.join("histograms.csv"), &dir.join("summary.json")],
            )?;
            let h = figures::read_histograms(&dir.join("histograms.csv"))?;
            let all = fne::run::report::read_summary_classes(&dir.join("summary.json"))?;
            let names: Vec<String> = if classes.is_empty() {
                all.iter()
                    .map(|c| c.name.clone())
                    .filter(|n| n != "all")
                    .collect()
            } else {
                classes
            };
            let mut with_max = Vec::new();
            for n in names {
                let c = all
                    .iter()
                    .find(|c| c.name == n)
                    .ok_or_else(|| FneError::setting("classes", format!("no class '{n}'")))?;
                let m = c.f_max_exact.ok_or_else(|| {
                    FneError::setting(
                        "classes",
                        format!(
                            "class '{n}' has no exact f_max (computed for scenes up to {} forces)",
                            fne::run::DEFAULT_EXACT_FMAX_LIMIT
                        ),
                    )
                })?;
                with_max.push((n, m));
            }
            let guides = guides
                .iter()
                .map(|g| figures::Guide::parse(g))
                .collect::<fne::Result<Vec<_>>>()?;
            figures::save(&figures::tail_figure(&h, &with_max, &guides, &title)?, &out)?;
            out
        }
        PlotFigure::Omega { dir, out, title } => {
            fne::io::outdir::check_output_file(&out, &[&dir.join("omega.csv")])?;
            figures::save(
                &figures::omega_figure(&dir.join("omega.csv"), &title)?,
                &out,
            )?;
            out
        }
        PlotFigure::Yield {
            dir,
            out,
            lattice,
            title,
        } => {
            figures::save(
                &figures::yield_figure(&dir.join("yield.csv"), &title, lattice)?,
                &out,
            )?;
            out
        }
        PlotFigure::Network {
            geometry,
            forces,
            out,
            title,
        } => {
            fne::io::outdir::check_output_file(&out, &[&geometry, &forces])?;
            let p = Packing::load(&geometry)?;
            let f = figures::read_forces(&forces)?;
            let title = if title.is_empty() {
                let file = forces.file_name().map(|n| n.to_string_lossy().into_owned());
                format!("{}: {}", p.name, file.unwrap_or_default())
            } else {
                title
            };
            figures::save_network(&figures::network_picture(&p, &f, &title)?, &out)?;
            out
        }
    };
    if !quiet {
        note!("wrote {}", out.display());
    }
    Ok(())
}
