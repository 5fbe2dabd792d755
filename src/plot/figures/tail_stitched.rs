//! The stitched tail of `fne tail`: log10 P(f/<f>) against f/<f> with error bars, and the
//! fitted exp(-c x^alpha) over its fit range.

use crate::error::Result;
use crate::plot::{Figure, Series};
use crate::studies::tail::{TailBin, TailFitLine};

/// The figure of the bins of tail.csv (`(force, bin)` rows) and the fits of summary.json.
pub fn stitched_tail_figure(
    bins: &[(usize, TailBin)],
    fits: &[TailFitLine],
    title: &str,
) -> Result<Figure> {
    let mut forces: Vec<usize> = bins.iter().map(|b| b.0).collect();
    forces.dedup();
    let ln10 = std::f64::consts::LN_10;
    let mut series = Vec::new();
    for &f in &forces {
        let rows: Vec<&TailBin> = bins
            .iter()
            .filter(|b| b.0 == f && b.1.counts > 0 && b.1.ln_p.is_finite())
            .map(|b| &b.1)
            .collect();
        series.push(Series::points(
            format!("force {f}, stitched windows"),
            rows.iter().map(|b| b.x).collect(),
            rows.iter().map(|b| b.ln_p / ln10).collect(),
            Some(rows.iter().map(|b| b.ln_p_se / ln10).collect()),
        ));
    }
    for l in fits {
        let xs: Vec<f64> = (0..=60)
            .map(|k| l.x_min + (l.x_max - l.x_min) * k as f64 / 60.0)
            .collect();
        let ys: Vec<f64> = xs.iter().map(|&x| -l.c * x.powf(l.alpha) / ln10).collect();
        series.push(Series::dashed(
            format!(
                "force {}: exp(-{:.3} x^{:.3}) (fit{})",
                l.force,
                l.c,
                l.alpha,
                match (l.alpha_se, l.errors.as_deref()) {
                    (Some(e), Some("lineages")) => format!(", alpha ± {e:.3} from the lineages"),
                    (Some(e), _) => format!(", alpha ± {e:.3}"),
                    (None, _) => String::new(),
                }
            ),
            xs,
            ys,
        ));
    }
    Ok(Figure {
        title: title.into(),
        x_label: "f / <f>".into(),
        y_label: "log10 P(f/<f>)".into(),
        series,
        ..Figure::default()
    })
}
