//! The fit of a stitched tail to P ~ exp(-c (f/<f>)^alpha): ln(-ln P) = ln c + alpha ln x.

use super::curve::TailCurve;
use super::MIN_BIN_COUNTS;
use crate::error::{FneError, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Where the reported errors of a fit ([`TailFit::alpha_se`], [`TailFit::c_se`]) come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TailErrors {
    /// The spread of the chains' independent lineages ([`TailFit::alpha_se_lineages`]): the
    /// default ([`TailSettings::lineages`](super::TailSettings::lineages)).
    Lineages,
    /// The fit's covariance model of the bins ([`TailFit::alpha_se_model`]): without lineages,
    /// or where a lineage broke.
    FitModel,
}

/// A fit of ln(-ln P(x)) = ln c + alpha ln x, x = f/<f>, over the bins with
/// `p_min <= P <= p_max` (and at least [`MIN_BIN_COUNTS`] counts), by generalised least
/// squares with the covariance of the stitched bins.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TailFit {
    /// Largest P(x) of the fit range.
    pub p_max: f64,
    /// Smallest P(x) of the fit range (the deepest bin used where no lower limit was set).
    pub p_min: f64,
    /// Smallest x = f/<f> among the bins used.
    pub x_min: f64,
    /// Largest x among the bins used.
    pub x_max: f64,
    /// Bins used.
    pub bins: usize,
    /// The exponent alpha (dimensionless).
    pub alpha: f64,
    /// Its reported standard error: [`TailFit::alpha_se_lineages`] where the lineages stayed
    /// apart (the default), else [`TailFit::alpha_se_model`]; [`TailFit::errors`] says which.
    pub alpha_se: f64,
    /// The prefactor c (dimensionless: x is f/<f>).
    pub c: f64,
    /// Its reported standard error (as for alpha: [`TailFit::errors`]).
    pub c_se: f64,
    /// Where `alpha_se` and `c_se` come from.
    pub errors: TailErrors,
    /// The standard error of alpha from the fit's covariance model of the bins (not scaled by
    /// the misfit; the reported error of fits without lineages).
    pub alpha_se_model: f64,
    /// `alpha_se_model` scaled by sqrt(max(1, chi2_per_dof)) (the usual scale factor where
    /// the model does not describe the bins within their errors, e.g. a drifting exponent).
    pub alpha_se_scaled: f64,
    /// The standard error of c from the fit's covariance model.
    pub c_se_model: f64,
    /// `c_se_model` scaled by sqrt(max(1, chi2_per_dof)).
    pub c_se_scaled: f64,
    /// The standard error of alpha with the full covariance of the stitched bins (every
    /// window's batch-means errors propagated through the fit's weights, the covariance of
    /// bins of one window and of a bin with its window's stitching stretch kept:
    /// [`TailCurve::linear_se`]); None where the curve carries no window histograms. The
    /// estimate alpha is that of the fit above; only its error differs.
    pub alpha_se_full_cov: Option<f64>,
    /// The same for c.
    pub c_se_full_cov: Option<f64>,
    /// The standard error of alpha from the spread of the chains' lineages (a chain of
    /// window 0 and the chains started from its states above it, [`TailSettings::lineages`]):
    /// correlations that states carry from one window into the next are kept. None unless
    /// the lineages stayed apart in every window (`--lineages on`, the default).
    ///
    /// [`TailSettings::lineages`]: super::TailSettings::lineages
    pub alpha_se_lineages: Option<f64>,
    /// The same for c.
    pub c_se_lineages: Option<f64>,
    /// chi^2 of the fit per degree of freedom (bins - 2); well above 1 means the exponent
    /// drifts over the range (or the errors are too small).
    pub chi2_per_dof: f64,
}

/// Fit ln(-ln P) = ln c + alpha ln x over the bins of `curve` with `p_min <= P <= p_max`
/// (`p_min` None: every deeper bin). Needs at least 3 bins ([`FneError::Setting`] naming the
/// fit range otherwise). The covariance of two bins is their window's shared stitching
/// variance ([`TailCurve::common_variance`]); where it is not positive definite the fit falls
/// back to independent bins. The fields `*_full_cov` give the errors of the same estimates
/// with the full covariance of the bins ([`TailCurve::linear_se`]), `*_lineages` those from
/// the spread of the chains' lineages ([`TailCurve::lineage_se`]), which are reported as
/// `alpha_se` and `c_se` where they exist.
pub fn fit_tail(curve: &TailCurve, p_max: f64, p_min: Option<f64>) -> Result<TailFit> {
    let (lmax, lmin) = (p_max.ln(), p_min.map_or(f64::NEG_INFINITY, f64::ln));
    let used: Vec<usize> = (0..curve.bins.len())
        .filter(|&i| {
            let b = &curve.bins[i];
            b.counts >= MIN_BIN_COUNTS
                && b.ln_p <= lmax
                && b.ln_p >= lmin
                && b.ln_p < 0.0
                && b.x > 0.0
                && b.ln_p_se.is_finite()
        })
        .collect();
    let n = used.len();
    if n < 3 {
        return Err(FneError::setting(
            "fit range",
            format!(
                "only {n} bins with P(f/<f>) in [{}, {p_max:e}] (3 needed)",
                p_min.map_or("the deepest".to_string(), |m| format!("{m:e}"))
            ),
        ));
    }
    let b = |k: usize| &curve.bins[used[k]];
    let y = DVector::from_fn(n, |k, _| (-b(k).ln_p).ln());
    let x = DMatrix::from_fn(n, 2, |k, j| if j == 0 { 1.0 } else { b(k).x.ln() });
    let cov = DMatrix::from_fn(n, n, |g, h| {
        let (bg, bh) = (b(g), b(h));
        let c = if g == h {
            bg.ln_p_se * bg.ln_p_se
        } else {
            curve
                .common_variance
                .get(bg.window.min(bh.window))
                .copied()
                .unwrap_or(0.0)
        };
        c / (bg.ln_p * bh.ln_p)
    });
    let diag = DMatrix::from_diagonal(&cov.diagonal());
    let chol = cov
        .cholesky()
        .or_else(|| diag.cholesky())
        .ok_or_else(|| FneError::setting("fit range", "a bin has no finite error"))?;
    let cx = chol.solve(&x);
    let cy = chol.solve(&y);
    let normal = x.transpose() * &cx;
    let inv = normal
        .try_inverse()
        .ok_or_else(|| FneError::setting("fit range", "the bins span no range of f"))?;
    let beta = &inv * (x.transpose() * &cy);
    let r = &y - &x * &beta;
    let chi2 = (r.transpose() * chol.solve(&r))[(0, 0)];
    let (ln_c, alpha) = (beta[0], beta[1]);
    let c = ln_c.exp();
    let chi2_per_dof = if n > 2 { chi2 / (n - 2) as f64 } else { 0.0 };
    let scale = chi2_per_dof.max(1.0).sqrt();
    let (alpha_se_model, c_se_model) = (inv[(1, 1)].sqrt(), c * inv[(0, 0)].sqrt());
    // beta = W y with W = (X' C^-1 X)^-1 X' C^-1; d y_k / d ln P_k = 1 / ln P_k
    let weights = &inv * cx.transpose();
    let full = |row: usize| {
        let mut g = vec![0.0; curve.bins.len()];
        for (k, &i) in used.iter().enumerate() {
            g[i] = weights[(row, k)] / curve.bins[i].ln_p;
        }
        curve.linear_se(&g)
    };
    let lineage = |row: usize| {
        let mut g = vec![0.0; curve.bins.len()];
        for (k, &i) in used.iter().enumerate() {
            g[i] = weights[(row, k)] / curve.bins[i].ln_p;
        }
        curve.lineage_se(&g)
    };
    let (alpha_se_lineages, c_se_lineages) = (lineage(1), lineage(0).map(|se| c * se));
    let (alpha_se, c_se, errors) = match (alpha_se_lineages, c_se_lineages) {
        (Some(a), Some(e)) => (a, e, TailErrors::Lineages),
        _ => (alpha_se_model, c_se_model, TailErrors::FitModel),
    };
    Ok(TailFit {
        p_max,
        p_min: p_min.unwrap_or_else(|| (0..n).map(|k| b(k).ln_p).fold(0.0, f64::min).exp()),
        x_min: (0..n).map(|k| b(k).x).fold(f64::INFINITY, f64::min),
        x_max: (0..n).map(|k| b(k).x).fold(0.0, f64::max),
        bins: n,
        alpha,
        alpha_se,
        c,
        c_se,
        errors,
        alpha_se_model,
        alpha_se_scaled: alpha_se_model * scale,
        c_se_model,
        c_se_scaled: c_se_model * scale,
        alpha_se_full_cov: full(1),
        c_se_full_cov: full(0).map(|se| c * se),
        alpha_se_lineages,
        c_se_lineages,
        chi2_per_dof,
    })
}
