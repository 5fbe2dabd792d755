//! Harmonic soft disks (D = 2) or spheres (D = 3) in a periodic square or cubic box: energy,
//! forces and the Verlet neighbour list (built with a cell list). Energy unit 1, lengths in
//! small diameters. The 2D arithmetic is that of the original disk code, operation for
//! operation (sums over the axes run in axis order from the first term).

/// Soft particles in a periodic box of side `l` in dimension `D` with a Verlet neighbour list.
pub(super) struct SoftDisks<const D: usize> {
    /// Side of the box.
    pub(super) l: f64,
    /// Radii.
    pub(super) r: Vec<f64>,
    /// Centres, `[x0, y0, (z0,) x1, ...]`, wrapped into [0, l) at every list rebuild.
    pub(super) x: Vec<f64>,
    /// Verlet skin: pairs closer than σ + skin are listed.
    pub(super) skin: f64,
    /// Pairs closer than σ + skin at the last rebuild.
    pub(super) pairs: Vec<Pair<D>>,
    /// Centres at the last rebuild.
    x_ref: Vec<f64>,
    /// Whether the list must be rebuilt before the next evaluation.
    needs_rebuild: bool,
}

/// A neighbour pair: `x_j − x_i + shift` is the minimum-image vector from i to j until the
/// next rebuild (the shift is a multiple of the box length, fixed at the rebuild).
#[derive(Debug, Clone, Copy)]
pub(super) struct Pair<const D: usize> {
    /// First particle.
    pub(super) i: u32,
    /// Second particle.
    pub(super) j: u32,
    /// Contact distance r_i + r_j.
    pub(super) sigma: f64,
    /// 1 / sigma.
    inv_sigma: f64,
    /// Image offset of j (multiples of the box length per axis).
    shift: [f64; D],
}

/// Energy and forces at one configuration.
pub(super) struct Eval {
    /// Total soft energy.
    pub(super) energy: f64,
    /// Largest net force on a particle.
    pub(super) max_force: f64,
    /// Mean force of the overlapping pairs (0 without any).
    pub(super) mean_contact_force: f64,
}

/// `v` wrapped into [0, l).
fn wrap(v: f64, l: f64) -> f64 {
    let w = v.rem_euclid(l);
    if w >= l {
        w - l
    } else {
        w
    }
}

/// Σ_a v_a², summed in axis order from the first term.
pub(super) fn norm2<const D: usize>(v: &[f64]) -> f64 {
    let mut s = v[0] * v[0];
    for a in v.iter().take(D).skip(1) {
        s += a * a;
    }
    s
}

impl<const D: usize> SoftDisks<D> {
    /// Particles of radii `r` at centres `x` in a box of side `l`; skin 0.3 × the smallest
    /// radius.
    pub(super) fn new(l: f64, r: Vec<f64>, x: Vec<f64>) -> Self {
        let rmin = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let n = r.len();
        SoftDisks {
            l,
            r,
            x,
            skin: 0.3 * rmin,
            pairs: Vec::new(),
            x_ref: vec![0.0; D * n],
            needs_rebuild: true,
        }
    }

    /// Number of particles.
    pub(super) fn n(&self) -> usize {
        self.r.len()
    }

    /// Affine rescale of box and positions to the packing fraction `phi`.
    pub(super) fn set_phi(&mut self, phi: f64) {
        let l_new = box_length::<D>(&self.r, phi);
        let s = l_new / self.l;
        for v in &mut self.x {
            *v *= s;
        }
        self.l = l_new;
        self.needs_rebuild = true;
    }

    /// Go back to `x`, centres saved at packing fraction `phi` (box resized, list rebuilt).
    pub(super) fn restore(&mut self, phi: f64, x: Vec<f64>) {
        let l = box_length::<D>(&self.r, phi);
        self.x = x;
        self.l = l;
        self.needs_rebuild = true;
    }

    /// Packing fraction: particle area (volume) / box area (volume).
    pub(super) fn phi(&self) -> f64 {
        particle_volume::<D>(&self.r) / box_volume::<D>(self.l)
    }

    /// Wrap the centres into the box and rebuild the neighbour list.
    pub(super) fn rebuild(&mut self) {
        let l = self.l;
        for v in &mut self.x {
            *v = wrap(*v, l);
        }
        self.x_ref.copy_from_slice(&self.x);
        self.pairs.clear();
        let n = self.n();
        let rmax = self.r.iter().cloned().fold(0.0, f64::max);
        let cut = 2.0 * rmax + self.skin;
        let nc = (l / cut).floor() as usize;
        let x = &self.x;
        let r = &self.r;
        let skin = self.skin;
        let test = |i: usize, j: usize, pairs: &mut Vec<Pair<D>>| {
            let mut d = [0.0; D];
            let mut shift = [0.0; D];
            for a in 0..D {
                let dx = x[D * j + a] - x[D * i + a];
                shift[a] = -l * (dx / l).round();
                d[a] = dx + shift[a];
            }
            let s = r[i] + r[j];
            let c = s + skin;
            if norm2::<D>(&d) < c * c {
                pairs.push(Pair {
                    i: i as u32,
                    j: j as u32,
                    sigma: s,
                    inv_sigma: 1.0 / s,
                    shift,
                });
            }
        };
        if nc < 3 {
            for i in 0..n {
                for j in (i + 1)..n {
                    test(i, j, &mut self.pairs);
                }
            }
        } else {
            let w = l / nc as f64;
            let cell_of = |v: f64| ((v / w).floor() as usize).min(nc - 1);
            let n_cells = nc.pow(D as u32);
            // Cell index: axis 0 slowest.
            let cells: Vec<[usize; D]> = (0..n)
                .map(|i| std::array::from_fn(|a| cell_of(x[D * i + a])))
                .collect();
            let flat = |c: &[usize; D]| c.iter().fold(0usize, |acc, &k| acc * nc + k);
            // CSR bins in particle order.
            let mut start = vec![0usize; n_cells + 1];
            for c in &cells {
                start[flat(c) + 1] += 1;
            }
            for c in 0..n_cells {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut members = vec![0usize; n];
            for (i, c) in cells.iter().enumerate() {
                let c = flat(c);
                members[fill[c]] = i;
                fill[c] += 1;
            }
            // The 3^D neighbour offsets (nc − 1, 0, 1 per axis), axis 0 slowest.
            let steps = [nc - 1, 0, 1];
            let offsets: Vec<[usize; D]> = (0..3usize.pow(D as u32))
                .map(|k| std::array::from_fn(|a| steps[(k / 3usize.pow((D - 1 - a) as u32)) % 3]))
                .collect();
            for (i, ci) in cells.iter().enumerate() {
                for o in &offsets {
                    let nb: [usize; D] = std::array::from_fn(|a| (ci[a] + o[a]) % nc);
                    let c = flat(&nb);
                    for &j in &members[start[c]..start[c + 1]] {
                        if j > i {
                            test(i, j, &mut self.pairs);
                        }
                    }
                }
            }
        }
        self.needs_rebuild = false;
    }

    /// Rebuild the list if some particle moved more than skin/2 since the last rebuild.
    fn maybe_rebuild(&mut self) {
        if !self.needs_rebuild {
            let lim = 0.25 * self.skin * self.skin;
            self.needs_rebuild =
                self.x
                    .chunks_exact(D)
                    .zip(self.x_ref.chunks_exact(D))
                    .any(|(a, b)| {
                        let d: [f64; D] = std::array::from_fn(|k| a[k] - b[k]);
                        norm2::<D>(&d) > lim
                    });
        }
        if self.needs_rebuild {
            self.rebuild();
        }
    }

    /// Forces into `f` (length D·N) and energy.
    pub(super) fn eval(&mut self, f: &mut [f64]) -> Eval {
        self.maybe_rebuild();
        f.iter_mut().for_each(|v| *v = 0.0);
        let x = &self.x;
        let mut energy = 0.0;
        let mut fsum = 0.0;
        let mut count = 0usize;
        for p in &self.pairs {
            let (i, j, s) = (p.i as usize, p.j as usize, p.sigma);
            let d: [f64; D] = std::array::from_fn(|a| x[D * j + a] - x[D * i + a] + p.shift[a]);
            let d2 = norm2::<D>(&d);
            if d2 < s * s {
                let dist = d2.sqrt();
                let h = 1.0 - dist * p.inv_sigma;
                energy += 0.5 * h * h;
                let fm = h * p.inv_sigma;
                fsum += fm;
                count += 1;
                let u: [f64; D] = std::array::from_fn(|a| d[a] / dist);
                for a in 0..D {
                    f[D * j + a] += fm * u[a];
                }
                for a in 0..D {
                    f[D * i + a] -= fm * u[a];
                }
            }
        }
        let max2 = f.chunks_exact(D).map(norm2::<D>).fold(0.0, f64::max);
        Eval {
            energy,
            max_force: max2.sqrt(),
            mean_contact_force: if count > 0 { fsum / count as f64 } else { 0.0 },
        }
    }
}

/// Total area (D = 2) or volume (D = 3) of particles of radii `r`.
fn particle_volume<const D: usize>(r: &[f64]) -> f64 {
    if D == 2 {
        std::f64::consts::PI * r.iter().map(|x| x * x).sum::<f64>()
    } else {
        4.0 / 3.0 * std::f64::consts::PI * r.iter().map(|x| x * x * x).sum::<f64>()
    }
}

/// Area (D = 2) or volume (D = 3) of the box of side `l`.
pub(super) fn box_volume<const D: usize>(l: f64) -> f64 {
    if D == 2 {
        l * l
    } else {
        l * l * l
    }
}

/// Side of the box in which particles of radii `r` fill the fraction `phi`.
pub(super) fn box_length<const D: usize>(r: &[f64], phi: f64) -> f64 {
    let v = particle_volume::<D>(r) / phi;
    if D == 2 {
        v.sqrt()
    } else {
        cube_root(v)
    }
}

/// Cube root of `v > 0` by Newton's method with arithmetic and `sqrt` only (the same bits on
/// every IEEE platform, unlike the library `cbrt`): start above the root and iterate while
/// the iterate decreases (Newton from above is monotone for y³ − v).
pub(super) fn cube_root(v: f64) -> f64 {
    // Start above the root: max(v, 1) ≥ v^(1/3).
    let mut y = v.max(1.0);
    for _ in 0..2000 {
        let next = y - (y * y * y - v) / (3.0 * y * y);
        if next >= y {
            break;
        }
        y = next;
    }
    y
}
