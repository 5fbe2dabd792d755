//! The yield surface of `fne yield` (yield.csv) in the deviatoric plane at fixed pressure:
//! X = (σxx − σyy)/(σxx + σyy) against Y = 2σxy/(σxx + σyy), i.e. τ_c(θ) in polar form at
//! polar angle 2θ, with the perfect triangular lattice's closed form overlaid on request.

use crate::error::{FneError, Result};
use crate::plot::{Figure, Series};
use crate::studies::yield_surface::lattice_closed_form;
use std::path::Path;

/// `(θ, τ_max, τ_min)` per carried angle of a yield.csv (rows with empty fields skipped).
/// A file that is not what `fne yield` writes is an [`FneError::Parse`].
pub fn read_yield_csv(path: &Path) -> Result<Vec<(f64, f64, f64)>> {
    let mut r =
        csv::Reader::from_path(path).map_err(|e| FneError::parse(path, "file", e.to_string()))?;
    let headers = r
        .headers()
        .map_err(|e| FneError::parse(path, "header", e.to_string()))?
        .clone();
    let col = |name: &str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| FneError::parse(path, "header", format!("no column {name:?}")))
    };
    let (ct, cmax, cmin) = (col("theta_deg")?, col("tau_max")?, col("tau_min")?);
    let mut out = Vec::new();
    for (k, rec) in r.records().enumerate() {
        let rec =
            rec.map_err(|e| FneError::parse(path, format!("row {}", k + 2), e.to_string()))?;
        let field = |i: usize| -> Result<Option<f64>> {
            let s = rec.get(i).unwrap_or("").trim();
            if s.is_empty() {
                return Ok(None);
            }
            s.parse::<f64>().map(Some).map_err(|_| {
                FneError::parse(
                    path,
                    format!("row {}, column {}", k + 2, i + 1),
                    "not a number",
                )
            })
        };
        if let (Some(t), Some(hi), Some(lo)) = (field(ct)?, field(cmax)?, field(cmin)?) {
            out.push((t, hi, lo));
        }
    }
    if out.is_empty() {
        return Err(FneError::parse(path, "file", "no carried angle"));
    }
    Ok(out)
}

/// The closed curve through the points `τ (cos 2θ, sin 2θ)` of both thresholds, in the order
/// of their polar angle.
fn curve(rows: &[(f64, f64, f64)]) -> (Vec<f64>, Vec<f64>) {
    let mut pts: Vec<(f64, f64, f64)> = Vec::with_capacity(2 * rows.len());
    for &(th, hi, lo) in rows {
        let a = (2.0 * th).to_radians();
        for t in [hi, lo] {
            let (x, y) = (t * a.cos(), t * a.sin());
            pts.push((y.atan2(x), x, y));
        }
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut x: Vec<f64> = pts.iter().map(|p| p.1).collect();
    let mut y: Vec<f64> = pts.iter().map(|p| p.2).collect();
    if let (Some(&x0), Some(&y0)) = (x.first(), y.first()) {
        x.push(x0);
        y.push(y0);
    }
    (x, y)
}

/// The figure of a yield.csv: the surface as a closed line in the (X, Y) plane, equal axes,
/// and with `lattice` the closed form of a triangular lattice with bonds at 0, 60, 120
/// degrees (dashed) at 720 angles.
pub fn yield_figure(path: &Path, title: &str, lattice: bool) -> Result<Figure> {
    let rows = read_yield_csv(path)?;
    let (x, y) = curve(&rows);
    let mut series = vec![Series::line("yield surface (yield.csv)", x, y)];
    if lattice {
        let exact: Vec<(f64, f64, f64)> = (0..=360)
            .map(|i| {
                let th = 0.5 * i as f64;
                let (lo, hi) = lattice_closed_form(th, 0.0);
                (th, hi, lo)
            })
            .collect();
        let (ex, ey) = curve(&exact);
        series.push(Series::dashed("triangular lattice, closed form", ex, ey));
    }
    let r = series
        .iter()
        .flat_map(|s| s.x.iter().chain(&s.y))
        .fold(0.0f64, |a, v| a.max(v.abs()))
        * 1.08;
    Ok(Figure {
        title: title.into(),
        x_label: "(sxx - syy)/(sxx + syy)".into(),
        y_label: "2 sxy/(sxx + syy)".into(),
        series,
        width: 640,
        height: 640,
        x_range: Some((-r, r)),
        y_range: Some((-r, r)),
        ..Figure::default()
    })
}
