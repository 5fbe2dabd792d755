//! Kernels of a move along a dense column `w` (n values, zeros included): the chord
//! `[lo, hi]` of `f + lambda w >= 0` and the update `f += lambda w`; and the chord of a
//! sparse column ([`sparse_chord`]).
//!
//! All give bit for bit what the sequential per-entry loop over the column's non-zeros gives
//! (`ChainState::chord_end` in order, the sparse path until session 12):
//! - the chord end of one force is `t = -max(f, 0) / w` computed as `-max(f, 0) * (1 / w)`
//!   with the stored reciprocal, the same product; a zero of `w` bounds neither end (like an
//!   absent entry). `lo` is the maximum of the `t` with `w > 0`, `hi` the minimum of those
//!   with `w < 0`: a maximum is exact and does not depend on the order it is taken in, so
//!   the several independent accumulators that let it vectorise give the same value (only
//!   the sign of a zero end may differ, which no use of the chord can see: `lo + (hi - lo) u`
//!   and `lo + hi` are the same for either sign, and `hi <= lo` treats them as equal);
//! - the update leaves `f_i` untouched where `w_i = 0` and computes `f_i + lambda * w_i`
//!   (two roundings, no fused multiply-add) elsewhere.
//!
//! The loops are branch-free (selects, compare-based max/min) over `L` lanes, `L` chosen
//! per instruction set at run time (AVX-512, AVX2, baseline); every path computes the same
//! per-element results.

/// Chord `(lo, hi)` of `f + lambda w >= 0` for a dense column `w` with reciprocals `inv`
/// (`1 / w_i`, anything where `w_i = 0`): lo = max over `w_i > 0` of `-max(f_i, 0) inv_i`,
/// hi = min over `w_i < 0`; `(-inf, inf)` when no entry bounds an end.
#[inline]
pub(crate) fn dense_chord(f: &[f64], w: &[f64], inv: &[f64]) -> (f64, f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { chord_avx512(f, w, inv) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { chord_avx2(f, w, inv) };
        }
    }
    chord::<8>(f, w, inv)
}

/// `f_i += lambda w_i` where `w_i != 0` (f_i untouched elsewhere).
#[inline]
pub(crate) fn dense_update(f: &mut [f64], w: &[f64], lambda: f64) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F.
            return unsafe { update_avx512(f, w, lambda) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU has AVX2.
            return unsafe { update_avx2(f, w, lambda) };
        }
    }
    update(f, w, lambda)
}

/// Chord `(lo, hi)` of `f + lambda w >= 0` for a sparse column (`rows`, `vals`) with
/// reciprocals `inv`: the same value as [`dense_chord`] on the column's dense form, bit for
/// bit (module docs), from [`SPARSE_LANES`] independent accumulators so that the gathers of
/// consecutive entries overlap instead of waiting on one min/max chain. Panics if a row is
/// out of range of `f`.
#[inline]
pub(crate) fn sparse_chord(f: &[f64], rows: &[u32], vals: &[f64], inv: &[f64]) -> (f64, f64) {
    const L: usize = SPARSE_LANES;
    let n = rows.len().min(vals.len()).min(inv.len());
    let (rows, vals, inv) = (&rows[..n], &vals[..n], &inv[..n]);
    let mut lo = [f64::NEG_INFINITY; L];
    let mut hi = [f64::INFINITY; L];
    let (rc, wc, ic) = (
        rows.chunks_exact(L),
        vals.chunks_exact(L),
        inv.chunks_exact(L),
    );
    let (rr, wr, ir) = (rc.remainder(), wc.remainder(), ic.remainder());
    for ((r, w), iv) in rc.zip(wc).zip(ic) {
        for j in 0..L {
            lane(&mut lo[j], &mut hi[j], f[r[j] as usize], w[j], iv[j]);
        }
    }
    for j in 0..rr.len() {
        lane(&mut lo[j], &mut hi[j], f[rr[j] as usize], wr[j], ir[j]);
    }
    combine(&lo, &hi)
}

/// Independent min/max accumulators of [`sparse_chord`].
pub(crate) const SPARSE_LANES: usize = 4;

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn chord_avx512(f: &[f64], w: &[f64], inv: &[f64]) -> (f64, f64) {
    chord::<32>(f, w, inv)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn chord_avx2(f: &[f64], w: &[f64], inv: &[f64]) -> (f64, f64) {
    chord::<16>(f, w, inv)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn update_avx512(f: &mut [f64], w: &[f64], lambda: f64) {
    update(f, w, lambda)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn update_avx2(f: &mut [f64], w: &[f64], lambda: f64) {
    update(f, w, lambda)
}

/// One force's contribution to the chord accumulators of its lane.
#[inline(always)]
fn lane(lo: &mut f64, hi: &mut f64, f: f64, w: f64, inv: f64) {
    let t = -(if f > 0.0 { f } else { 0.0 }) * inv;
    let tl = if w > 0.0 { t } else { f64::NEG_INFINITY };
    let th = if w < 0.0 { t } else { f64::INFINITY };
    *lo = if tl > *lo { tl } else { *lo };
    *hi = if th < *hi { th } else { *hi };
}

#[inline(always)]
fn chord<const L: usize>(f: &[f64], w: &[f64], inv: &[f64]) -> (f64, f64) {
    let n = f.len().min(w.len()).min(inv.len());
    let (f, w, inv) = (&f[..n], &w[..n], &inv[..n]);
    let mut lo = [f64::NEG_INFINITY; L];
    let mut hi = [f64::INFINITY; L];
    let (fc, wc, ic) = (f.chunks_exact(L), w.chunks_exact(L), inv.chunks_exact(L));
    let (fr, wr, ir) = (fc.remainder(), wc.remainder(), ic.remainder());
    for ((f, w), inv) in fc.zip(wc).zip(ic) {
        for j in 0..L {
            lane(&mut lo[j], &mut hi[j], f[j], w[j], inv[j]);
        }
    }
    for j in 0..fr.len() {
        lane(&mut lo[j], &mut hi[j], fr[j], wr[j], ir[j]);
    }
    combine(&lo, &hi)
}

/// The chord from the lanes' accumulators: the largest lower and the smallest upper end.
#[inline(always)]
fn combine(lo: &[f64], hi: &[f64]) -> (f64, f64) {
    let lo = lo
        .iter()
        .fold(f64::NEG_INFINITY, |a, &b| if b > a { b } else { a });
    let hi = hi
        .iter()
        .fold(f64::INFINITY, |a, &b| if b < a { b } else { a });
    (lo, hi)
}

#[inline(always)]
fn update(f: &mut [f64], w: &[f64], lambda: f64) {
    for (fi, &wi) in f.iter_mut().zip(w) {
        *fi = if wi != 0.0 { *fi + lambda * wi } else { *fi };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sequential per-entry reference (the sparse path's `chord_end` over non-zeros).
    fn reference(f: &[f64], w: &[f64]) -> (f64, f64) {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (&f, &w) in f.iter().zip(w) {
            if w == 0.0 {
                continue;
            }
            let t = -f.max(0.0) * (1.0 / w);
            lo = lo.max(if w > 0.0 { t } else { f64::NEG_INFINITY });
            hi = hi.min(if w < 0.0 { t } else { f64::INFINITY });
        }
        (lo, hi)
    }

    #[test]
    fn kernels_match_the_per_entry_loop_on_every_length() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for n in 0..100 {
            let f: Vec<f64> = (0..n)
                .map(|i| if i % 11 == 3 { 0.0 } else { next() - 0.05 })
                .collect();
            let w: Vec<f64> = (0..n)
                .map(|i| if i % 5 == 1 { 0.0 } else { next() - 0.5 })
                .collect();
            let inv: Vec<f64> = w
                .iter()
                .map(|&v| if v != 0.0 { 1.0 / v } else { 0.0 })
                .collect();
            let (lo, hi) = dense_chord(&f, &w, &inv);
            let (rlo, rhi) = reference(&f, &w);
            assert!(
                lo == rlo && hi == rhi,
                "n = {n}: ({lo}, {hi}) vs ({rlo}, {rhi})"
            );
            for (a, b) in [
                (lo, hi),
                chord::<8>(&f, &w, &inv),
                chord::<32>(&f, &w, &inv),
            ] {
                assert!(a == rlo && b == rhi, "n = {n}");
            }
            // the sparse form of the same column (non-zeros only, shuffled order)
            let mut nz: Vec<u32> = (0..n as u32).filter(|&i| w[i as usize] != 0.0).collect();
            nz.reverse();
            let third = nz.len() / 3;
            nz.rotate_left(third);
            let vals: Vec<f64> = nz.iter().map(|&i| w[i as usize]).collect();
            let sinv: Vec<f64> = nz.iter().map(|&i| inv[i as usize]).collect();
            let (slo, shi) = sparse_chord(&f, &nz, &vals, &sinv);
            assert!(slo == rlo && shi == rhi, "n = {n}: sparse ({slo}, {shi})");
            let lambda = next() - 0.5;
            let mut g = f.clone();
            dense_update(&mut g, &w, lambda);
            for i in 0..n {
                let want = if w[i] != 0.0 {
                    f[i] + lambda * w[i]
                } else {
                    f[i]
                };
                assert_eq!(g[i].to_bits(), want.to_bits(), "n = {n}, i = {i}");
            }
        }
    }

    /// Coordinate (plain and over-relaxed) and isotropic moves along the dense and the sparse
    /// layout of the same columns make the same chains, bit for bit, on a small jammed
    /// packing with an extra inequality row, a pinned force and dropped small entries.
    #[test]
    fn dense_and_sparse_layouts_make_the_same_moves() {
        use crate::constraints::{ForceNetwork, Inequality};
        use crate::geometry::generate::jammed::{jammed, JammedSettings};
        use crate::geometry::Packing;
        use crate::nullspace::basis::Directions;
        use crate::sample::{chain_rng, ChainSettings, MoveKind, Polytope, Scratch};
        let file = jammed(&JammedSettings::new(64)).unwrap().file;
        let packing = Packing::from_file(file, std::path::Path::new("jammed-64")).unwrap();
        let net = ForceNetwork::from_packing(&packing).unwrap();
        let ns = crate::nullspace::dense(&net, &Default::default()).unwrap();
        let ip = crate::lp::interior::max_min_force(&net, &Default::default()).unwrap();
        let n = net.n_forces();
        // f0 = f_lp projected onto A f = b, one force pinned at 0.
        let mut f0 = ns.particular.clone();
        let diff: Vec<f64> = ip
            .forces
            .iter()
            .zip(&ns.particular)
            .map(|(a, b)| a - b)
            .collect();
        for k in 0..ns.dimension {
            let col = ns.column(k);
            let c: f64 = col.iter().zip(&diff).map(|(a, b)| a * b).sum();
            for i in 0..n {
                f0[i] += c * col[i];
            }
        }
        let pinned = 5;
        f0[pinned] = 0.0;
        let row = Inequality {
            name: "test".into(),
            coeffs: vec![(0, 1.0), (1, 2.0), (7, 1.0)],
            upper: 1.3 * (f0[0] + 2.0 * f0[1] + f0[7]),
        };
        let dense = Directions::from_dense(n, &ns.basis, 1e-3, &[pinned], true);
        assert!(dense.dense, "expected the dense layout");
        let sparse = dense.with_layout(false);
        assert!(!sparse.dense && sparse.nnz() < dense.nnz() && sparse.nnz() > n);
        assert_eq!(sparse.with_layout(true).vals, dense.vals);
        let p_dense = Polytope::new(f0.clone(), dense, vec![row.clone()], net.force_unit);
        let p_sparse = Polytope::new(f0, sparse, vec![row], net.force_unit);
        for (moves, reflect) in [
            (MoveKind::Coordinate, 0.0),
            (MoveKind::Coordinate, 0.3),
            (MoveKind::Isotropic, 0.0),
        ] {
            let settings = ChainSettings {
                moves,
                resync_every: 777,
                reflect,
            };
            let mut a = p_dense.start_chain(chain_rng(3, 1));
            let mut b = p_sparse.start_chain(chain_rng(3, 1));
            let (mut sa, mut sb) = (Scratch::default(), Scratch::default());
            for _ in 0..20 {
                a.advance(&p_dense, &settings, 500, &mut sa).unwrap();
                b.advance(&p_sparse, &settings, 500, &mut sb).unwrap();
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&a.f), bits(&b.f), "{moves:?}, reflect {reflect}: f");
                assert_eq!(bits(&a.a), bits(&b.a), "{moves:?}: a");
                assert_eq!(bits(&a.slack), bits(&b.slack), "{moves:?}: slack");
                assert_eq!(a.rng, b.rng);
                assert_eq!((a.moves, a.zero_chords), (b.moves, b.zero_chords));
                assert_eq!(a.max_drift.to_bits(), b.max_drift.to_bits());
            }
            assert!(a.f[pinned] == 0.0 && a.f.iter().all(|&x| x > -1e-9));
        }
    }
}
