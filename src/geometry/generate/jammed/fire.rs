//! The FIRE quench (Bitzek et al., PRL 97, 170201, 2006) with the semi-implicit Euler
//! integrator and half-step correction of FIRE 2.0 (Guénolé et al. 2020); mass 1 per particle.

use super::soft::{Eval, SoftDisks};
use crate::error::{FneError, Result};

/// When a minimisation stops.
pub(super) struct Stop {
    /// Converged when max net force ≤ rel × mean contact force (or ≤ the rounding floor).
    pub(super) rel: f64,
    /// Stop early (unjammed) when the energy per disk falls below this.
    pub(super) energy_floor: f64,
    /// Steps allowed before [`FneError::Numerical`].
    pub(super) max_steps: usize,
}

/// FIRE 2.0 (semi-implicit Euler, half-step back on uphill motion); returns (steps, Eval).
pub(super) fn fire<const D: usize>(sys: &mut SoftDisks<D>, stop: &Stop) -> Result<(usize, Eval)> {
    let n = sys.n();
    let rmin = sys.r.iter().cloned().fold(f64::INFINITY, f64::min);
    let dt0 = 0.1 * rmin;
    let (dt_max, dt_min) = (10.0 * dt0, 0.02 * dt0);
    let (n_delay, f_inc, f_dec, alpha0, f_alpha) = (20usize, 1.1, 0.5, 0.25, 0.99);
    // Rounding floor of the net force: dx has an error of a few ulp(L), the stiffness is 1/σ².
    let floor = 16.0 * f64::EPSILON * sys.l / (4.0 * rmin * rmin);
    let mut v = vec![0.0; D * n];
    let mut f = vec![0.0; D * n];
    let (mut dt, mut alpha, mut n_pos) = (dt0, alpha0, 0usize);
    let mut ev = sys.eval(&mut f);
    for step in 0..stop.max_steps {
        if ev.energy < stop.energy_floor * n as f64
            || ev.max_force <= (stop.rel * ev.mean_contact_force).max(floor)
        {
            return Ok((step, ev));
        }
        let p: f64 = f.iter().zip(&v).map(|(a, b)| a * b).sum();
        if p > 0.0 {
            n_pos += 1;
            if n_pos > n_delay {
                dt = (dt * f_inc).min(dt_max);
                alpha *= f_alpha;
            }
        } else {
            n_pos = 0;
            if step > n_delay {
                dt = (dt * f_dec).max(dt_min);
                alpha = alpha0;
            }
            for (x, w) in sys.x.iter_mut().zip(v.iter_mut()) {
                *x -= 0.5 * dt * *w;
                *w = 0.0;
            }
        }
        for (w, a) in v.iter_mut().zip(&f) {
            *w += dt * a;
        }
        let vn = v.iter().map(|a| a * a).sum::<f64>().sqrt();
        let fnorm = f.iter().map(|a| a * a).sum::<f64>().sqrt();
        if fnorm > 0.0 {
            let c = alpha * vn / fnorm;
            for (w, a) in v.iter_mut().zip(&f) {
                *w = (1.0 - alpha) * *w + c * a;
            }
        }
        for (x, w) in sys.x.iter_mut().zip(&v) {
            *x += dt * w;
        }
        ev = sys.eval(&mut f);
        if !ev.energy.is_finite() {
            return Err(FneError::Numerical {
                stage: "FIRE minimisation".into(),
                detail: "the energy is not finite".into(),
            });
        }
    }
    Err(FneError::Numerical {
        stage: "FIRE minimisation".into(),
        detail: format!(
            "not converged in {} steps: largest net force {:.3e}, mean contact force {:.3e}, energy per disk {:.3e}",
            stop.max_steps,
            ev.max_force,
            ev.mean_contact_force,
            ev.energy / n as f64
        ),
    })
}
