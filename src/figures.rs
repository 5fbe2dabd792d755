//! Figures from fne's own output files (`fne plot`): P(f) per class with error bars and an
//! optional exact curve, the tail against f_max - f (Fig. 6.6 inset), ln Omega against the
//! anisotropy, and force networks drawn on the packing.

use crate::error::{FneError, Result};
use crate::geometry::{ContactKind, Packing};
use crate::plot::{render_network_svg, render_svg, Figure, NetworkPicture, Scale, Segment, Series};
use std::collections::BTreeMap;
use std::path::Path;

/// One histogram row of `histograms.csv`.
#[derive(Debug, Clone, serde::Deserialize)]
pub struct HistogramRow {
    pub class: String,
    pub bin: usize,
    pub f_lo: f64,
    pub f_hi: f64,
    pub count: u64,
    pub density: f64,
    pub density_se: f64,
    pub x_lo: f64,
    pub x_hi: f64,
    pub density_x: f64,
    pub density_x_se: f64,
}

/// Read `histograms.csv`, grouped by class in file order.
pub fn read_histograms(path: &Path) -> Result<Vec<(String, Vec<HistogramRow>)>> {
    let mut r = csv::Reader::from_path(path)
        .map_err(|e| FneError::geometry(path, "file", format!("cannot read histograms: {e}")))?;
    let mut out: Vec<(String, Vec<HistogramRow>)> = Vec::new();
    for (k, row) in r.deserialize::<HistogramRow>().enumerate() {
        let row =
            row.map_err(|e| FneError::geometry(path, format!("row {}", k + 2), e.to_string()))?;
        match out.iter_mut().find(|(c, _)| *c == row.class) {
            Some((_, v)) => v.push(row),
            None => out.push((row.class.clone(), vec![row])),
        }
    }
    Ok(out)
}

/// An exact density to overlay: P(f) as a function of f.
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
    /// Plot P(f/<f>) instead of P(f).
    pub scaled: bool,
    pub log_y: bool,
    /// Exact curve (see [`exact_density`]), drawn in unscaled f.
    pub exact: Option<String>,
    pub title: String,
}

/// P(f) per class with error bars.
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
    if let Some(name) = &o.exact {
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

/// P(f) against f_max - f on log-log axes (Fig. 6.6 inset), with guide lines
/// c (f_max - f)^p for the given exponents, anchored at the third-smallest populated gap.
pub fn tail_figure(
    hist: &[(String, Vec<HistogramRow>)],
    classes: &[(String, f64)],
    guides: &[f64],
    title: &str,
) -> Result<Figure> {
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
        if let Some(&(g0, p0, _)) = pts.get(2) {
            for &e in guides {
                let gmax = pts.last().map_or(g0, |p| p.0);
                let xs: Vec<f64> = (0..=50)
                    .map(|k| g0 / 4.0 * (4.0 * gmax / g0).powf(k as f64 / 50.0))
                    .collect();
                let ys: Vec<f64> = xs.iter().map(|&x| p0 * (x / g0).powf(e)).collect();
                series.push(Series::dashed(format!("{name}: (f_max - f)^{e}"), xs, ys));
            }
        }
        series.push(Series::points(
            format!("{name} (f_max = {fmax:.4})"),
            pts.iter().map(|p| p.0).collect(),
            pts.iter().map(|p| p.1).collect(),
            Some(pts.iter().map(|p| p.2).collect()),
        ));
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

/// ln Omega(tau) from `omega.csv`, with error bars.
pub fn omega_figure(path: &Path, title: &str) -> Result<Figure> {
    let mut r = csv::Reader::from_path(path)
        .map_err(|e| FneError::geometry(path, "file", e.to_string()))?;
    let (mut x, mut y, mut e) = (Vec::new(), Vec::new(), Vec::new());
    for (k, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| FneError::geometry(path, format!("row {}", k + 2), e.to_string()))?;
        let num = |i: usize| -> Result<f64> {
            rec.get(i)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| {
                    FneError::geometry(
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

/// Read a force column (by header `force`) keyed by header `contact` (or row order).
pub fn read_forces(path: &Path) -> Result<Vec<f64>> {
    let mut r = csv::Reader::from_path(path)
        .map_err(|e| FneError::geometry(path, "file", e.to_string()))?;
    let headers = r
        .headers()
        .map_err(|e| FneError::geometry(path, "header", e.to_string()))?
        .clone();
    let fcol = headers
        .iter()
        .position(|h| h == "force")
        .ok_or_else(|| FneError::geometry(path, "header", "needs a column named 'force'"))?;
    let ccol = headers.iter().position(|h| h == "contact");
    let mut map = BTreeMap::new();
    for (k, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| FneError::geometry(path, format!("row {}", k + 2), e.to_string()))?;
        let f: f64 = rec
            .get(fcol)
            .and_then(|s| s.trim().parse().ok())
            .ok_or_else(|| {
                FneError::geometry(path, format!("row {}, column force", k + 2), "not a number")
            })?;
        let c: usize = match ccol {
            Some(c) => rec
                .get(c)
                .and_then(|s| s.trim().parse().ok())
                .ok_or_else(|| {
                    FneError::geometry(
                        path,
                        format!("row {}, column contact", k + 2),
                        "not an index",
                    )
                })?,
            None => k,
        };
        map.insert(c, f);
    }
    Ok(map.values().cloned().collect())
}

/// The force network on a 2D packing: one segment per contact (centre to centre, or centre to
/// the wall contact point), width proportional to the force.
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
    let disks = p
        .positions
        .iter()
        .zip(&p.radii)
        .map(|(x, &r)| ([x[0], x[1]], r))
        .collect();
    let mut segments = Vec::new();
    for (c, &f) in p.contacts.iter().zip(forces) {
        let (a, b) = match &c.kind {
            ContactKind::Interparticle { i, .. } => {
                let xi = &p.positions[*i];
                // draw from i along the branch vector (through the periodic image if any)
                (
                    [xi[0], xi[1]],
                    [
                        xi[0] + c.direction[0] * c.branch_length,
                        xi[1] + c.direction[1] * c.branch_length,
                    ],
                )
            }
            ContactKind::Wall { particle, .. } => {
                let x = &p.positions[*particle];
                let r = p.radii[*particle];
                (
                    [x[0], x[1]],
                    [x[0] - c.direction[0] * r, x[1] - c.direction[1] * r],
                )
            }
        };
        segments.push(Segment {
            a,
            b,
            force: f.max(0.0),
        });
    }
    Ok(NetworkPicture {
        title: title.into(),
        disks,
        segments,
        size: 700,
    })
}

/// Render helpers re-exported for the CLI.
pub fn save(fig: &Figure, path: &Path) -> Result<()> {
    render_svg(fig, path)
}

/// Render a network picture.
pub fn save_network(pic: &NetworkPicture, path: &Path) -> Result<()> {
    render_network_svg(pic, path)
}
