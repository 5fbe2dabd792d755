//! Figures from fne's own output files (`fne plot`): P(f) per class with error bars and an
//! optional exact curve, the tail against f_max - f (Fig. 6.6 inset), ln Omega against the
//! anisotropy, and force networks drawn on the packing.

use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing};
use crate::plot::clip::clip_to_box;
use crate::plot::{render_network_svg, render_svg, Figure, NetworkPicture, Scale, Segment, Series};
use std::collections::BTreeMap;
use std::path::Path;

mod yield_figure;
pub use yield_figure::{read_yield_csv, yield_figure};
mod tail_stitched;
pub use tail_stitched::stitched_tail_figure;

/// One histogram row of `histograms.csv` (written by [`crate::run::report::histograms_csv`]).
#[derive(Debug, Clone, serde::Deserialize)]
pub struct HistogramRow {
    /// Name of the contact class ("all" holds every contact).
    pub class: String,
    /// Index of the bin within its class, from 0.
    pub bin: usize,
    /// Lower edge of the bin, in the run's force units.
    pub f_lo: f64,
    /// Upper edge of the bin, in the run's force units.
    pub f_hi: f64,
    /// Number of force samples in the bin (over all chains and contacts of the class).
    pub count: u64,
    /// P(f) in the bin, per force unit.
    pub density: f64,
    /// Batch-means standard error of `density`, per force unit.
    pub density_se: f64,
    /// Lower edge of the bin in `x = f / <f>` (`<f>` the class's mean force).
    pub x_lo: f64,
    /// Upper edge of the bin in `x = f / <f>`.
    pub x_hi: f64,
    /// `P(x) = <f> P(f)` in the bin (dimensionless).
    pub density_x: f64,
    /// Standard error of `density_x`.
    pub density_x_se: f64,
}

/// Reads `histograms.csv`, grouped by class in file order. A file that is not what fne
/// writes is an [`FneError::Parse`] naming the row.
pub fn read_histograms(path: &Path) -> Result<Vec<(String, Vec<HistogramRow>)>> {
    let mut r = csv::Reader::from_path(path)
        .map_err(|e| FneError::parse(path, "file", format!("cannot read histograms: {e}")))?;
    let mut out: Vec<(String, Vec<HistogramRow>)> = Vec::new();
    for (k, row) in r.deserialize::<HistogramRow>().enumerate() {
        let row =
            row.map_err(|e| FneError::parse(path, format!("row {}", k + 2), e.to_string()))?;
        if !(row.f_lo.is_finite() && row.f_hi.is_finite() && row.density.is_finite()) {
            return Err(FneError::parse(
                path,
                format!("row {}", k + 2),
                format!(
                    "f_lo, f_hi and density must be finite numbers, found {}, {}, {}",
                    row.f_lo, row.f_hi, row.density
                ),
            ));
        }
        match out.iter_mut().find(|(c, _)| *c == row.class) {
            Some((_, v)) => v.push(row),
            None => out.push((row.class.clone(), vec![row])),
        }
    }
    if out.is_empty() {
        return Err(FneError::parse(
            path,
            "file",
            "no histogram rows (empty, or only a header): nothing to plot",
        ));
    }
    Ok(out)
}

/// An exact density to overlay, P(f) as a function of f: `snooker3-interparticle`,
/// `snooker3-wall` (the three-disk snooker scene) or `boltzmann:N:X` (Eq. 6.3.3: N forces
/// summing to X). An unknown name is a setting error of `exact`.
pub fn exact_density(name: &str) -> Result<Box<dyn Fn(f64) -> f64>> {
    let s3 = 3f64.sqrt();
    match name {
        "snooker3-interparticle" => Ok(Box::new(move |f: f64| {
            if (0.0..=s3).contains(&f) {
                2.0 / 3.0 * (s3 - f)
            } else {
                0.0
            }
        })),
        "snooker3-wall" => Ok(Box::new(|f: f64| {
            if (0.0..=1.0).contains(&f) {
                f
            } else if f > 1.0 && f <= 2.0 {
                2.0 - f
            } else {
                0.0
            }
        })),
        _ => {
            // boltzmann:N:X — Eq. 6.3.3
            let parts: Vec<&str> = name.split(':').collect();
            if parts.len() == 3 && parts[0] == "boltzmann" {
                let n: f64 = parts[1]
                    .parse()
                    .map_err(|_| FneError::setting("exact", "boltzmann:N:X needs a number N"))?;
                let x: f64 = parts[2]
                    .parse()
                    .map_err(|_| FneError::setting("exact", "boltzmann:N:X needs a number X"))?;
                return Ok(Box::new(move |f: f64| {
                    if (0.0..=x).contains(&f) {
                        (n - 1.0) / x * (1.0 - f / x).powf(n - 2.0)
                    } else {
                        0.0
                    }
                }));
            }
            Err(FneError::setting(
                "exact",
                format!("unknown exact curve '{name}': use snooker3-interparticle, snooker3-wall or boltzmann:N:X"),
            ))
        }
    }
}

/// Options of a P(f) figure.
#[derive(Debug, Clone, Default)]
pub struct PdfOptions {
    /// Classes to draw (empty: every class except "all" when others exist).
    pub classes: Vec<String>,
    /// Plot `P(f / <f>)` instead of P(f).
    pub scaled: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// Exact curves (see [`exact_density`]), each drawn as a line in unscaled f (so only
    /// without `scaled`).
    pub exact: Vec<String>,
    /// Caption of the figure (empty: none).
    pub title: String,
}

impl PdfOptions {
    /// Checks the options that do not depend on the histograms: every `exact` name is known
    /// (see [`exact_density`]) and `exact` is empty when `scaled` (the exact curves are
    /// densities in f). Errors name the field `exact`. ([`pdf_figure`] checks `classes`
    /// against the histograms.)
    pub fn validate(&self) -> Result<()> {
        if self.scaled && !self.exact.is_empty() {
            return Err(FneError::setting(
                "exact",
                "exact curves are densities in f: draw them without --scaled",
            ));
        }
        for name in &self.exact {
            let _curve = exact_density(name)?;
        }
        Ok(())
    }
}

/// P(f) per class with error bars, plus the exact curves of `o` (see [`PdfOptions`]).
pub fn pdf_figure(hist: &[(String, Vec<HistogramRow>)], o: &PdfOptions) -> Result<Figure> {
    let chosen: Vec<&(String, Vec<HistogramRow>)> = if o.classes.is_empty() {
        let others: Vec<_> = hist.iter().filter(|(c, _)| c != "all").collect();
        if others.is_empty() {
            hist.iter().collect()
        } else {
            others
        }
    } else {
        o.classes
            .iter()
            .map(|c| {
                hist.iter().find(|(n, _)| n == c).ok_or_else(|| {
                    FneError::setting("classes", format!("no class '{c}' in the histograms"))
                })
            })
            .collect::<Result<_>>()?
    };
    let mut series = Vec::new();
    let mut fmax: f64 = 0.0;
    for (name, rows) in chosen {
        let rows: Vec<&HistogramRow> = rows.iter().filter(|r| r.count > 0).collect();
        let (x, y, e): (Vec<f64>, Vec<f64>, Vec<f64>) = if o.scaled {
            (
                rows.iter().map(|r| 0.5 * (r.x_lo + r.x_hi)).collect(),
                rows.iter().map(|r| r.density_x).collect(),
                rows.iter().map(|r| r.density_x_se).collect(),
            )
        } else {
            (
                rows.iter().map(|r| 0.5 * (r.f_lo + r.f_hi)).collect(),
                rows.iter().map(|r| r.density).collect(),
                rows.iter().map(|r| r.density_se).collect(),
            )
        };
        fmax = fmax.max(
            rows.iter()
                .map(|r| if o.scaled { r.x_hi } else { r.f_hi })
                .fold(0.0, f64::max),
        );
        series.push(Series::points(name.clone(), x, y, Some(e)));
    }
    o.validate()?;
    for name in &o.exact {
        let p = exact_density(name)?;
        let xs: Vec<f64> = (0..=400).map(|k| fmax * k as f64 / 400.0).collect();
        let ys: Vec<f64> = xs.iter().map(|&x| p(x)).collect();
        series.push(Series::line(format!("exact: {name}"), xs, ys));
    }
    Ok(Figure {
        title: o.title.clone(),
        x_label: if o.scaled {
            "f / <f>".into()
        } else {
            "f".into()
        },
        y_label: if o.scaled {
            "P(f / <f>)".into()
        } else {
            "P(f)".into()
        },
        y_scale: if o.log_y { Scale::Log } else { Scale::Linear },
        series,
        ..Figure::default()
    })
}

/// A guide line c (f_max - f)^p of a tail figure, for one class or (class `None`) for every
/// class drawn.
#[derive(Debug, Clone, PartialEq)]
pub struct Guide {
    /// The class the guide is drawn for (`None`: every class drawn).
    pub class: Option<String>,
    /// The exponent p of (f_max - f)^p; finite.
    pub exponent: f64,
}

impl Guide {
    /// Parses `P` (every class) or `CLASS=P` (one class), e.g. `4` or `typeI=4`.
    pub fn parse(s: &str) -> Result<Guide> {
        let (class, p) = match s.split_once('=') {
            Some((c, p)) => (Some(c.trim().to_string()), p),
            None => (None, s),
        };
        let exponent: f64 = p.trim().parse().map_err(|_| {
            FneError::setting(
                "guides",
                format!("'{s}' is not an exponent P or CLASS=P (e.g. 4 or typeI=4)"),
            )
        })?;
        if !exponent.is_finite() {
            return Err(FneError::setting(
                "guides",
                format!("'{s}': exponent must be finite"),
            ));
        }
        Ok(Guide { class, exponent })
    }

    /// Checks that `exponent` is finite (a setting error of `guides` otherwise).
    pub fn validate(&self) -> Result<()> {
        if self.exponent.is_finite() {
            Ok(())
        } else {
            Err(FneError::setting(
                "guides",
                format!("exponent {} must be finite", self.exponent),
            ))
        }
    }
}

/// Fraction of f_max defining the tail window f_max - f < TAIL_WINDOW f_max in which guide
/// lines are anchored (the window of the tail-exponent test, docs/theory.md).
pub const TAIL_WINDOW: f64 = 0.25;

/// The prefactor c of c g^p fitted to tail points (g, P, se) by weighted least squares on
/// ln P - p ln g, weights (P/se)^2 (the inverse variance of ln P); points without a finite
/// positive error get the weight of the median. `None` without points.
fn anchor(pts: &[(f64, f64, f64)], p: f64) -> Option<f64> {
    let usable: Vec<&(f64, f64, f64)> = pts.iter().filter(|q| q.0 > 0.0 && q.1 > 0.0).collect();
    if usable.is_empty() {
        return None;
    }
    let (mut sw, mut swy) = (0.0, 0.0);
    for q in usable {
        let w = if q.2.is_finite() && q.2 > 0.0 {
            (q.1 / q.2).powi(2)
        } else {
            1.0
        };
        sw += w;
        swy += w * (q.1.ln() - p * q.0.ln());
    }
    (sw > 0.0).then(|| (swy / sw).exp())
}

/// P(f) against f_max - f on log-log axes (Fig. 6.6 inset). `classes` pairs each class with
/// its exact maximum f_max (in the histogram's force unit). Each guide line c (f_max - f)^p is
/// anchored by a weighted least-squares fit of c to the class's points in the tail window
/// f_max - f < [`TAIL_WINDOW`] f_max (or to its three smallest gaps if the window holds fewer
/// than three populated bins) and drawn across that window.
pub fn tail_figure(
    hist: &[(String, Vec<HistogramRow>)],
    classes: &[(String, f64)],
    guides: &[Guide],
    title: &str,
) -> Result<Figure> {
    for g in guides {
        g.validate()?;
        if let Some(c) = &g.class {
            if !classes.iter().any(|(n, _)| n == c) {
                return Err(FneError::setting(
                    "guides",
                    format!("guide for class '{c}', which is not drawn"),
                ));
            }
        }
    }
    let mut series = Vec::new();
    for (name, fmax) in classes {
        let rows = &hist
            .iter()
            .find(|(n, _)| n == name)
            .ok_or_else(|| FneError::setting("classes", format!("no class '{name}'")))?
            .1;
        let mut pts: Vec<(f64, f64, f64)> = rows
            .iter()
            .filter(|r| r.count > 0)
            .map(|r| (fmax - 0.5 * (r.f_lo + r.f_hi), r.density, r.density_se))
            .filter(|p| p.0 > 0.0)
            .collect();
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        series.push(Series::points(
            format!("{name} (f_max = {fmax:.4})"),
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
            Some(pts.iter().map(|p| p.2).collect()),
        ));
        let window = TAIL_WINDOW * fmax.abs();
        let mut tail: Vec<(f64, f64, f64)> = pts.iter().copied().filter(|p| p.0 < window).collect();
        if tail.len() < 3 {
            tail = pts.iter().copied().take(3).collect();
        }
        let (Some(g_lo), Some(g_hi)) = (tail.first().map(|p| p.0), tail.last().map(|p| p.0)) else {
            continue;
        };
        for g in guides
            .iter()
            .filter(|g| g.class.as_deref().is_none_or(|c| c == name.as_str()))
        {
            let Some(c) = anchor(&tail, g.exponent) else {
                continue;
            };
            let (a, b) = (g_lo / 1.5, (g_hi * 1.5).max(g_lo));
            let xs: Vec<f64> = (0..=50)
                .map(|k| a * (b / a).powf(k as f64 / 50.0))
                .collect();
            let ys: Vec<f64> = xs.iter().map(|&x| c * x.powf(g.exponent)).collect();
            series.push(Series::dashed(
                format!("{name}: c (f_max - f)^{}", g.exponent),
                xs,
                ys,
            ));
        }
    }
    Ok(Figure {
        title: title.into(),
        x_label: "f_max - f".into(),
        y_label: "P(f)".into(),
        x_scale: Scale::Log,
        y_scale: Scale::Log,
        series,
        ..Figure::default()
    })
}

/// ln Omega(tau) from `omega.csv` (columns tau_lo, tau_hi, ln Omega, its error), with
/// error bars. A file that is not what fne writes is an [`FneError::Parse`].
pub fn omega_figure(path: &Path, title: &str) -> Result<Figure> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| FneError::parse(path, "file", e.to_string()))?;
    let (mut x, mut y, mut e) = (Vec::new(), Vec::new(), Vec::new());
    for (k, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| FneError::parse(path, format!("row {}", k + 2), e.to_string()))?;
        let num = |i: usize| -> Result<f64> {
            rec.get(i)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| {
                    FneError::parse(
                        path,
                        format!("row {}, column {}", k + 2, i + 1),
                        "not a number",
                    )
                })
        };
        let (lo, hi, l, s) = (num(0)?, num(1)?, num(2)?, num(3)?);
        if l.is_finite() {
            x.push(0.5 * (lo + hi));
            y.push(l);
            e.push(s);
        }
    }
    Ok(Figure {
        title: title.into(),
        x_label: "anisotropy (sxx - syy)/(sxx + syy)".into(),
        y_label: "ln Omega(tau) - ln Omega(0)".into(),
        series: vec![Series::points("umbrella windows, stitched", x, y, Some(e))],
        ..Figure::default()
    })
}

/// Reads a force column (by header `force`) keyed by header `contact` (or row order), in
/// contact order. A file that is not a forces CSV is an [`FneError::Parse`].
pub fn read_forces(path: &Path) -> Result<Vec<f64>> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| FneError::parse(path, "file", e.to_string()))?;
    let headers = r
        .headers()
        .map_err(|e| FneError::parse(path, "header", e.to_string()))?
        .clone();
    let fcol = headers
        .iter()
        .position(|h| h == "force")
        .ok_or_else(|| FneError::parse(path, "header", "needs a column named 'force'"))?;
    let ccol = headers.iter().position(|h| h == "contact");
    let mut map = BTreeMap::new();
    for (k, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| FneError::parse(path, format!("row {}", k + 2), e.to_string()))?;
        let f: f64 = rec
            .get(fcol)
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| {
                FneError::parse(path, format!("row {}, column force", k + 2), "not a number")
            })?;
        let c: usize = match ccol {
            Some(c) => rec
                .get(c)
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| {
                    FneError::parse(
                        path,
                        format!("row {}, column contact", k + 2),
                        "not an index",
                    )
                })?,
            None => k,
        };
        if !f.is_finite() {
            return Err(FneError::parse(
                path,
                format!("row {}, column force", k + 2),
                format!("{f} is not a finite force"),
            ));
        }
        map.insert(c, f);
    }
    if map.is_empty() {
        return Err(FneError::parse(path, "file", "no forces: nothing to draw"));
    }
    // repulsive forces: tolerate the sampler's round-off (>= -1e-9 of the largest force)
    let top = map.values().fold(0.0f64, |a, f| a.max(f.abs()));
    if let Some((c, f)) = map.iter().find(|(_, &f)| f < -1e-9 * top) {
        return Err(FneError::parse(
            path,
            format!("contact {c}"),
            format!("negative force {f}: a force network of repulsive contacts has f >= 0"),
        ));
    }
    Ok(map.values().cloned().collect())
}

/// Longer side of a [`network_picture`], in pixels.
pub const NETWORK_PICTURE_SIZE: u32 = 700;

/// The force network on a 2D packing: one segment per contact (centre to centre, or centre to
/// the wall contact point), width proportional to the force (round-off negative forces drawn
/// as 0; [`read_forces`] refuses non-finite and clearly negative forces);
/// [`NETWORK_PICTURE_SIZE`] pixels on the longer side.
pub fn network_picture(p: &Packing, forces: &[f64], title: &str) -> Result<NetworkPicture> {
    if p.dimension != 2 {
        return Err(FneError::setting(
            "geometry",
            "force networks can be drawn for 2D packings only",
        ));
    }
    if forces.len() != p.contacts.len() {
        return Err(FneError::setting(
            "forces",
            format!("{} forces for {} contacts", forces.len(), p.contacts.len()),
        ));
    }
    if let Some((k, f)) = forces.iter().enumerate().find(|(_, f)| !f.is_finite()) {
        return Err(FneError::setting(
            "forces",
            format!("force {k} is {f}: a network picture needs finite forces"),
        ));
    }
    // In a periodic box, particles are drawn at their positions wrapped into [0, L) and a
    // contact that crosses the box boundary is drawn as two pieces, one from each particle
    // towards the other's periodic image, each clipped to the box: nothing leaves the box.
    let lbox: Option<[f64; 2]> = p
        .periodic_box
        .as_ref()
        .and_then(|l| (l.len() == 2 && l[0] > 0.0 && l[1] > 0.0).then(|| [l[0], l[1]]));
    let wrap = |x: &[f64]| -> [f64; 2] {
        match lbox {
            Some(l) => [x[0].rem_euclid(l[0]), x[1].rem_euclid(l[1])],
            None => [x[0], x[1]],
        }
    };
    let disks = p
        .positions
        .iter()
        .zip(&p.radii)
        .map(|(x, &r)| (wrap(x), r))
        .collect();
    let mut segments = Vec::new();
    for (c, &f) in p.contacts.iter().zip(forces) {
        let force = f.max(0.0);
        match &c.kind {
            ContactKind::Interparticle { i, j, .. } => {
                let d = [
                    c.direction[0] * c.branch_length,
                    c.direction[1] * c.branch_length,
                ];
                let xi = wrap(&p.positions[*i]);
                let a = [xi[0] + d[0], xi[1] + d[1]];
                match lbox {
                    Some(l) if !inside(a, l) => {
                        let xj = wrap(&p.positions[*j]);
                        let b = [xj[0] - d[0], xj[1] - d[1]];
                        for (u, v) in [(xi, a), (xj, b)] {
                            if let Some((u, v)) = clip_to_box(u, v, l) {
                                segments.push(Segment { a: u, b: v, force });
                            }
                        }
                    }
                    _ => segments.push(Segment { a: xi, b: a, force }),
                }
            }
            ContactKind::Wall { particle, .. } => {
                let x = wrap(&p.positions[*particle]);
                let r = p.radii[*particle];
                segments.push(Segment {
                    a: x,
                    b: [x[0] - c.direction[0] * r, x[1] - c.direction[1] * r],
                    force,
                });
            }
        }
    }
    Ok(NetworkPicture {
        title: title.into(),
        disks,
        segments,
        size: NETWORK_PICTURE_SIZE,
    })
}

/// Whether `x` lies in the box [0, l0] x [0, l1] (up to rounding).
fn inside(x: [f64; 2], l: [f64; 2]) -> bool {
    let eps = 1e-9 * (l[0] + l[1]);
    (-eps..=l[0] + eps).contains(&x[0]) && (-eps..=l[1] + eps).contains(&x[1])
}

/// Renders a figure to the SVG file `path` ([`render_svg`]).
pub fn save(fig: &Figure, path: &Path) -> Result<()> {
    render_svg(fig, path)
}

/// Renders a network picture to the SVG file `path` ([`render_network_svg`]).
pub fn save_network(pic: &NetworkPicture, path: &Path) -> Result<()> {
    render_network_svg(pic, path)
}

#[cfg(test)]
mod tests;
