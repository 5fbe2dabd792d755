//! (temporary stub; replaced by the diagnostics branch)
#[derive(Debug, Clone, serde::Serialize)]
pub struct Diagnostics { pub rhat: f64, pub ess_bulk: f64, pub ess_tail: f64 }
impl Diagnostics { pub fn of(_c: &[&[f64]]) -> Diagnostics { Diagnostics { rhat: f64::NAN, ess_bulk: f64::NAN, ess_tail: f64::NAN } } }
