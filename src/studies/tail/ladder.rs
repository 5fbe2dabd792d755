//! The ladder of umbrella windows on one force (placement and sampling), and [`tail`], which
//! runs one ladder per sampled force of the class and stitches each into a [`TailCurve`].

use super::curve::{stitch, TailCurve};
use super::fit::fit_tail;
use super::symmetry::{self, SymmetryCheck};
use super::{TailSettings, END_POINT_TOLERANCE};
use crate::constraints::{ForceNetwork, Inequality};
use crate::error::{FneError, Result};
use crate::lp::interior;
use crate::run::{self, SampleSettings, Setup};
use crate::sample::{DirectionSource, Polytope};
use crate::studies::scan::histogram::{
    histogram_of, ln_fraction, sample_values, ChainStart, ChainValues,
};
use serde::Serialize;
use std::time::Instant;

/// Salt of the window streams of a tail run: window w of ladder m draws its chains from
/// stream w of the seed `seed ^ TAIL_STREAM_SALT ^ m * 0x9e37_79b9_7f4a_7c15`.
const TAIL_STREAM_SALT: u64 = 0x7a11_0000_0000_0000;

/// One umbrella window on the force as placed and sampled.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TailWindow {
    /// Lower wall: lo <= f_i (force units; 0 and no wall for window 0).
    pub lo: f64,
    /// Upper wall f_i <= hi (force units), or the exact maximum f_max where there is none.
    pub hi: f64,
    /// Whether the window has an upper wall (false: it runs to f_max).
    pub upper_wall: bool,
    /// Recorded samples (chains x samples per chain).
    pub samples: u64,
    /// Upper end of the stretch [lo, shared_hi] shared with the previous window (0 for
    /// window 0).
    pub shared_hi: f64,
    /// Samples of the previous window in the shared stretch (0 for window 0).
    pub shared_counts_previous: u64,
    /// Samples of this window in the shared stretch (0 for window 0).
    pub shared_counts: u64,
    /// ln of this window's Z over that of window 0 (the free polytope), from the overlaps.
    pub ln_offset: f64,
    /// Largest value of the force seen in the window.
    pub top: f64,
    /// Slope -d ln P / df (1 / force units) measured in the previous window's top samples
    /// that placed this window's upper wall (0 for window 0, or where P did not fall).
    pub slope: f64,
}

/// A placed and sampled ladder of windows on one force.
pub(super) struct Ladder {
    /// The force index.
    pub force: usize,
    /// Its exact maximum (LP), force units.
    pub f_max: f64,
    /// The class mean force estimated from window 0 (force units).
    pub class_mean: f64,
    /// The windows, lowest first.
    pub windows: Vec<TailWindow>,
    /// The symmetry check of the free window (a class sampled through one force only).
    pub symmetry: Option<SymmetryCheck>,
    /// Their chains' recorded values (observable 0: the force).
    pub chains: Vec<Vec<ChainValues>>,
    /// Per window, per chain: the chain of the previous window whose state it started from
    /// (window 0: itself).
    pub parents: Vec<Vec<usize>>,
    /// The density fell below `down_to` in the last window.
    pub reached: bool,
    /// The ladder ended at the force's end point f_max.
    pub end_point: bool,
}

/// The result of [`tail`].
#[derive(Debug, Clone, Serialize)]
pub struct TailResult {
    /// The class sampled.
    pub class: String,
    /// Forces in the class.
    pub class_size: usize,
    /// Whether one force stands for the class (the class is taken as symmetric: every force
    /// of it has the same density).
    pub from_symmetry: bool,
    /// Where one force stands for a class of several: whether the class looked symmetric in
    /// the free window ([`SymmetryCheck`]).
    pub symmetry: Option<SymmetryCheck>,
    /// The class mean force <f> (force units), from the free polytope's samples (window 0
    /// of the first ladder); x = f/<f> in the curves.
    pub mean_force: f64,
    /// One stitched curve per sampled force.
    pub curves: Vec<TailCurve>,
    /// Wall-clock seconds of the whole run.
    pub seconds: f64,
}

/// The stitched tail of P(f/<f>) of class `s.class` of `net`: one ladder of windows per
/// sampled force ([`TailSettings::forces`], spread evenly over the class members), each
/// stitched and fitted (module docs). The setup (null space, interior point) is computed once
/// for the free network; every window samples the same directions with its walls added and
/// starts from the previous window's highest sample. Errors: invalid settings, an unknown or
/// empty class, a class force that is zero in every network, a window whose shared stretch
/// has no sample ([`FneError::ScanWindows`], naming the force value), and the setup's own.
pub fn tail(net: ForceNetwork, s: &TailSettings) -> Result<TailResult> {
    s.validate()?;
    let t0 = Instant::now();
    let classes = net.classes();
    let Some(ci) = classes.names.iter().position(|n| *n == s.class) else {
        return Err(FneError::setting(
            "class",
            format!(
                "no class '{}' in {} (classes: {})",
                s.class,
                net.name,
                classes.names.join(", ")
            ),
        ));
    };
    let members = classes.members[ci].clone();
    if members.is_empty() {
        return Err(FneError::setting(
            "class",
            format!("class '{}' has no forces", s.class),
        ));
    }
    let m = s.forces.min(members.len());
    let picked: Vec<usize> = (0..m).map(|j| members[j * members.len() / m]).collect();
    let sample = SampleSettings {
        exact_fmax_limit: 0,
        ..s.sample.clone()
    };
    let setup = run::prepare(net, &sample)?;
    let inv = 1.0 / members.len() as f64;
    let class_obs: Vec<(usize, f64)> = members.iter().map(|&i| (i, inv)).collect();
    // one force for a class of several: a second member, half the class away, is compared
    let second = (m == 1 && members.len() > 1).then(|| members[members.len() / 2]);
    let mut ladders = Vec::with_capacity(m);
    for (l, &force) in picked.iter().enumerate() {
        ladders.push(ladder(&setup, force, &class_obs, second, s, l)?);
    }
    let symmetry = ladders[0].symmetry.clone();
    let mean_force = ladders[0].class_mean;
    let curves = ladders
        .iter()
        .map(|l| {
            let mut c = stitch(l, mean_force, s)?;
            c.fit = fit_tail(&c, s.fit_p_max, s.fit_p_min).ok();
            Ok(c)
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(TailResult {
        class: s.class.clone(),
        class_size: members.len(),
        from_symmetry: m == 1,
        symmetry,
        mean_force,
        curves,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// Slope s > 0 of a density ~ exp(-s u) on [0, len] whose mean u is `mean` (truncated
/// exponential: mean = 1/s - len/(e^{s len} - 1)); 0 where the mean is at least len/2 (the
/// density does not fall).
fn truncated_exponential_slope(mean: f64, len: f64) -> f64 {
    let r = mean / len;
    if !(r.is_finite() && len > 0.0) || r >= 0.5 - 1e-9 {
        return 0.0;
    }
    if r <= 0.0 {
        return f64::INFINITY;
    }
    // g(t) = 1/t - 1/(e^t - 1) falls from 1/2 to 0: bisect in ln t
    let g = |t: f64| 1.0 / t - 1.0 / t.exp_m1();
    let (mut lo, mut hi) = (-20.0f64, 20.0f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid.exp()) > r {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp() / len
}

/// The polytope of `setup` with walls `lo <= f_force` and (where `hi` is Some) `f_force <=
/// hi` (same offset and directions; chains start at points given to them).
fn window_polytope(setup: &Setup, force: usize, lo: f64, hi: Option<f64>) -> Polytope {
    let mut rows = vec![Inequality {
        name: format!("f_{force} >= lo"),
        coeffs: vec![(force, -1.0)],
        upper: -lo,
    }];
    if let Some(hi) = hi {
        rows.push(Inequality {
            name: format!("f_{force} <= hi"),
            coeffs: vec![(force, 1.0)],
            upper: hi,
        });
    }
    let p = &setup.polytope;
    match &p.source {
        DirectionSource::Columns(d) => {
            Polytope::new(p.offset.clone(), d.clone(), rows, p.force_unit)
        }
        DirectionSource::Projected(pr) => {
            Polytope::projected(p.offset.clone(), pr.clone(), rows, p.force_unit)
        }
    }
}

/// States kept per chain of a window (starting points of the next window).
const KEEP_STATES: usize = 32;

/// Starting points of the next window's chains: states of the previous window (`chains`)
/// whose force lies in the shared stretch (a, s_hi), spread evenly over them. Such a state is
/// a draw of the next window conditioned on the stretch (both are uniform on the polytope's
/// slices), so the next window starts near equilibrium. Where no kept state lies there, the
/// previous window's highest sample. With [`TailSettings::lineages`], chain c starts from a
/// state of chain c where every chain has one in the stretch. Returns the starts and, per
/// chain, the chain of the previous window its start came from.
fn start_points(
    chains: &[ChainValues],
    a: f64,
    s_hi: f64,
    s: &TailSettings,
) -> Result<(Vec<ChainStart>, Vec<usize>)> {
    let inside: Vec<(usize, &ChainStart)> = chains
        .iter()
        .enumerate()
        .flat_map(|(c, ch)| ch.states.iter().map(move |st| (c, st)))
        .filter(|(_, (v, _))| *v > a && *v < s_hi)
        .map(|(c, (_, x))| (c, x))
        .collect();
    let m = s.sample.chains;
    if s.lineages {
        // chain c from the middle one of chain c's kept states in the stretch, else from
        // chain c's highest sample if that lies there, else (the lineage merges) as below
        let pooled = (!inside.is_empty()).then(|| inside.clone());
        let mut starts = Vec::with_capacity(m);
        let mut parents = Vec::with_capacity(m);
        for c in 0..m {
            let mine: Vec<&ChainStart> = inside
                .iter()
                .filter(|(k, _)| *k == c)
                .map(|(_, x)| *x)
                .collect();
            let top = chains
                .get(c)
                .and_then(|ch| ch.top.as_ref())
                .filter(|(v, _)| *v > a && *v < s_hi)
                .map(|t| &t.1);
            let (x, p) = match (mine.get(mine.len() / 2), top, &pooled) {
                (Some(x), _, _) => (*x, c),
                (None, Some(x), _) => (x, c),
                (None, None, Some(v)) => (v[c * v.len() / m].1, v[c * v.len() / m].0),
                (None, None, None) => break,
            };
            starts.push(x.clone());
            parents.push(p);
        }
        if starts.len() == m {
            return Ok((starts, parents));
        }
    }
    if !inside.is_empty() {
        let picked: Vec<&(usize, &ChainStart)> =
            (0..m).map(|c| &inside[c * inside.len() / m]).collect();
        return Ok((
            picked.iter().map(|(_, x)| (*x).clone()).collect(),
            picked.iter().map(|(c, _)| *c).collect(),
        ));
    }
    let (parent, top) = chains
        .iter()
        .enumerate()
        .filter_map(|(c, ch)| ch.top.as_ref().map(|t| (c, t)))
        .max_by(|x, y| x.1 .0.total_cmp(&y.1 .0))
        .map(|(c, t)| (c, t.1.clone()))
        .ok_or_else(|| FneError::State("a tail window recorded no samples".into()))?;
    Ok((vec![top; m], vec![parent; m]))
}

/// Values of observable 0 of all chains, sorted.
fn sorted_values(chains: &[ChainValues]) -> Vec<f64> {
    let mut v: Vec<f64> = chains.iter().flat_map(|c| c.values[0].clone()).collect();
    v.sort_by(f64::total_cmp);
    v
}

/// Place and sample the ladder of force `force` (ladder index `l`: its streams).
fn ladder(
    setup: &Setup,
    force: usize,
    class_obs: &[(usize, f64)],
    second: Option<usize>,
    s: &TailSettings,
    l: usize,
) -> Result<Ladder> {
    // the LP's optimum (to its tolerance); raised below to the largest value sampled
    let mut f_max =
        interior::maximise(&setup.network, &[(force, 1.0)], &s.sample.numerics.interior)?.x[force];
    if f_max.is_nan() || f_max <= 0.0 {
        return Err(FneError::setting(
            "class",
            format!(
                "force {force} of class '{}' is zero in every repulsive network (f_max = \
                 {f_max}): it has no tail",
                s.class
            ),
        ));
    }
    let seed = s.sample.seed ^ TAIL_STREAM_SALT ^ (l as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    let k_moves = s.sample.moves_per_sweep(setup);
    let obs = vec![(force, 1.0)];
    let obs_second = second.map(|b| vec![(b, 1.0)]);
    let mut observables: Vec<&[(usize, f64)]> = vec![&obs, class_obs];
    if let Some(o) = &obs_second {
        observables.push(o);
    }
    let ch0 = sample_values(
        &setup.polytope,
        &setup.chain,
        k_moves,
        &observables,
        &s.sample,
        (seed, 0),
        None,
        KEEP_STATES,
    )?;
    let n0: usize = ch0.iter().map(|c| c.values[1].len()).sum();
    let class_mean = ch0.iter().flat_map(|c| c.values[1].iter()).sum::<f64>() / n0 as f64;
    let sym_check =
        second.map(|b| symmetry::check(&ch0, [force, b], class_mean, s.sample.n_batches));
    let v0 = sorted_values(&ch0);
    let mut windows = vec![TailWindow {
        lo: 0.0,
        hi: f_max,
        upper_wall: false,
        samples: v0.len() as u64,
        shared_hi: 0.0,
        shared_counts_previous: 0,
        shared_counts: 0,
        ln_offset: 0.0,
        top: v0.last().copied().unwrap_or(0.0),
        slope: 0.0,
    }];
    let mut chains = vec![ch0];
    let mut parents = vec![(0..s.sample.chains).collect::<Vec<usize>>()];
    let mut sorted = v0;
    let k = s.shared_samples() as usize;
    let ln_down = s.down_to.ln();
    let (mut reached, mut end_point) = (false, false);
    loop {
        let w = windows.last().expect("window 0 exists");
        let n = sorted.len();
        if n <= k {
            break;
        }
        let a = 0.5 * (sorted[n - k] + sorted[n - k - 1]);
        let top = sorted[n - 1];
        f_max = f_max.max(top);
        // the density of the top K samples, in units of f/<f>
        let ln_top = w.ln_offset + (k as f64 / n as f64).ln() - (top - a).ln() + class_mean.ln();
        if ln_top <= ln_down {
            reached = true;
            break;
        }
        if f_max - a <= END_POINT_TOLERANCE * f_max || !(top > a && a > w.lo) {
            end_point = true;
            break;
        }
        if windows.len() >= s.max_windows {
            break;
        }
        let hi_w = if w.upper_wall { w.hi } else { top };
        let above: Vec<f64> = sorted[n - k..].iter().map(|v| v - a).collect();
        let mean_excess = above.iter().sum::<f64>() / k as f64;
        let len = if w.upper_wall { w.hi - a } else { f_max - a };
        let slope = truncated_exponential_slope(mean_excess, len);
        let span = (hi_w - w.lo).max(hi_w - a);
        let want = if slope > 0.0 && slope.is_finite() {
            s.drop / slope
        } else if slope.is_infinite() {
            0.0
        } else {
            2.0 * span
        };
        let b = (a + want.min(4.0 * span)).max(hi_w + 0.25 * (hi_w - a));
        let wall = w.upper_wall || windows.len() == 1;
        let wall = wall && b < f_max * (1.0 - 1e-9);
        let hi = if wall { b } else { f_max };
        let prev_hi = if w.upper_wall { w.hi } else { f_max };
        let s_hi = prev_hi.min(hi);
        let (starts, parent) = start_points(chains.last().map_or(&[][..], |c| c), a, s_hi, s)?;
        let p = window_polytope(setup, force, a, wall.then_some(hi));
        let ch = sample_values(
            &p,
            &setup.chain,
            k_moves,
            &[&obs],
            &s.sample,
            (seed, windows.len()),
            Some(&starts),
            KEEP_STATES,
        )?;
        let v = sorted_values(&ch);
        // shared stretch [a, s_hi]: both windows' samples there
        let c_prev = sorted.iter().filter(|&&x| x >= a && x <= s_hi).count();
        let c_new = v.iter().filter(|&&x| x <= s_hi).count();
        if c_new == 0 || c_prev == 0 {
            return Err(FneError::ScanWindows {
                tau: a,
                problem: format!(
                    "tail windows {} and {} of force {force} share no sample in [{a:.6e}, \
                     {s_hi:.6e}]: use more samples per window (--samples)",
                    windows.len() - 1,
                    windows.len()
                ),
            });
        }
        let ln_offset =
            w.ln_offset + (c_prev as f64 / n as f64).ln() - (c_new as f64 / v.len() as f64).ln();
        windows.push(TailWindow {
            lo: a,
            hi,
            upper_wall: wall,
            samples: v.len() as u64,
            shared_hi: s_hi,
            shared_counts_previous: c_prev as u64,
            shared_counts: c_new as u64,
            ln_offset,
            top: v.last().copied().unwrap_or(a),
            slope: if slope.is_finite() { slope } else { 0.0 },
        });
        chains.push(ch);
        parents.push(parent);
        sorted = v;
    }
    Ok(Ladder {
        force,
        f_max,
        class_mean,
        windows,
        symmetry: sym_check,
        chains,
        parents,
        reached,
        end_point,
    })
}

#[cfg(test)]
pub(super) fn slope_for_tests(mean: f64, len: f64) -> f64 {
    truncated_exponential_slope(mean, len)
}

/// A direct histogram of force `force` in the free polytope of `net` (no windows; for
/// cross-checks of a stitched curve): per bin `(lo, hi)` (force units) ln of the fraction of
/// the samples there over its width (ln P(f)), its standard error (batch means), and the
/// counts. Chains draw from their own stream of `s.seed`.
pub fn direct_ln_p(
    net: ForceNetwork,
    force: usize,
    bins: &[(f64, f64)],
    s: &SampleSettings,
) -> Result<Vec<(f64, f64, u64)>> {
    if force >= net.n_forces() {
        return Err(FneError::setting(
            "force",
            format!(
                "{force} is not a force index (the network has {})",
                net.n_forces()
            ),
        ));
    }
    let settings = SampleSettings {
        exact_fmax_limit: 0,
        ..s.clone()
    };
    let setup = run::prepare(net, &settings)?;
    let k = settings.moves_per_sweep(&setup);
    let obs = vec![(force, 1.0)];
    let chains = sample_values(
        &setup.polytope,
        &setup.chain,
        k,
        &[&obs],
        &settings,
        (s.seed ^ TAIL_STREAM_SALT ^ 0xd1ec7, 0),
        None,
        0,
    )?;
    let mut out = Vec::with_capacity(bins.len());
    for &(lo, hi) in bins {
        let h = histogram_of(&chains, 0, 0, 2, &settings, |v| {
            Some(usize::from(v >= lo && v < hi))
        });
        match ln_fraction(&h, 1..2) {
            Some((l, e)) => out.push((l - (hi - lo).ln(), e, h.counts[1])),
            None => out.push((f64::NEG_INFINITY, f64::NAN, 0)),
        }
    }
    Ok(out)
}
