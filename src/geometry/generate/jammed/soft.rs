//! Harmonic soft disks in a periodic square box: energy, forces and the Verlet neighbour
//! list (built with a cell list). Energy unit 1, lengths in small diameters.

/// Soft disks in a periodic square box with a Verlet neighbour list.
pub(super) struct SoftDisks {
    /// Side of the square box.
    pub(super) l: f64,
    /// Radii.
    pub(super) r: Vec<f64>,
    /// Centres, `[x0, y0, x1, y1, ...]`, wrapped into [0, l) at every list rebuild.
    pub(super) x: Vec<f64>,
    /// Verlet skin: pairs closer than σ + skin are listed.
    pub(super) skin: f64,
    /// Pairs closer than σ + skin at the last rebuild.
    pub(super) pairs: Vec<Pair>,
    /// Centres at the last rebuild.
    x_ref: Vec<f64>,
    /// Whether the list must be rebuilt before the next evaluation.
    needs_rebuild: bool,
}

/// A neighbour pair: `x_j − x_i + shift` is the minimum-image vector from i to j until the
/// next rebuild (the shift is a multiple of the box length, fixed at the rebuild).
#[derive(Debug, Clone, Copy)]
pub(super) struct Pair {
    /// First disk.
    pub(super) i: u32,
    /// Second disk.
    pub(super) j: u32,
    /// Contact distance r_i + r_j.
    pub(super) sigma: f64,
    /// 1 / sigma.
    inv_sigma: f64,
    /// Image offset of j (multiples of the box length per axis).
    shift: [f64; 2],
}

/// Energy and forces at one configuration.
pub(super) struct Eval {
    /// Total soft energy.
    pub(super) energy: f64,
    /// Largest net force on a disk.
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

impl SoftDisks {
    /// Disks of radii `r` at centres `x` in a box of side `l`; skin 0.3 × the smallest radius.
    pub(super) fn new(l: f64, r: Vec<f64>, x: Vec<f64>) -> Self {
        let rmin = r.iter().cloned().fold(f64::INFINITY, f64::min);
        let n = r.len();
        SoftDisks {
            l,
            r,
            x,
            skin: 0.3 * rmin,
            pairs: Vec::new(),
            x_ref: vec![0.0; 2 * n],
            needs_rebuild: true,
        }
    }

    /// Number of disks.
    pub(super) fn n(&self) -> usize {
        self.r.len()
    }

    /// Affine rescale of box and positions to the packing fraction `phi`.
    pub(super) fn set_phi(&mut self, phi: f64) {
        let l_new = box_length(&self.r, phi);
        let s = l_new / self.l;
        for v in &mut self.x {
            *v *= s;
        }
        self.l = l_new;
        self.needs_rebuild = true;
    }

    /// Go back to `x`, centres saved at packing fraction `phi` (box resized, list rebuilt).
    pub(super) fn restore(&mut self, phi: f64, x: Vec<f64>) {
        let l = box_length(&self.r, phi);
        self.x = x;
        self.l = l;
        self.needs_rebuild = true;
    }

    /// Packing fraction: disk area / box area.
    pub(super) fn phi(&self) -> f64 {
        disk_area(&self.r) / (self.l * self.l)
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
        let test = |i: usize, j: usize, pairs: &mut Vec<Pair>| {
            let (dx, dy) = (x[2 * j] - x[2 * i], x[2 * j + 1] - x[2 * i + 1]);
            let shift = [-l * (dx / l).round(), -l * (dy / l).round()];
            let (dx, dy) = (dx + shift[0], dy + shift[1]);
            let s = r[i] + r[j];
            let c = s + skin;
            if dx * dx + dy * dy < c * c {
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
            let cells: Vec<usize> = (0..n)
                .map(|i| cell_of(x[2 * i]) * nc + cell_of(x[2 * i + 1]))
                .collect();
            // CSR bins in particle order.
            let mut start = vec![0usize; nc * nc + 1];
            for &c in &cells {
                start[c + 1] += 1;
            }
            for c in 0..nc * nc {
                start[c + 1] += start[c];
            }
            let mut fill = start.clone();
            let mut members = vec![0usize; n];
            for (i, &c) in cells.iter().enumerate() {
                members[fill[c]] = i;
                fill[c] += 1;
            }
            for (i, &ci) in cells.iter().enumerate() {
                let (cx, cy) = (ci / nc, ci % nc);
                for ox in [nc - 1, 0, 1] {
                    for oy in [nc - 1, 0, 1] {
                        let c = ((cx + ox) % nc) * nc + (cy + oy) % nc;
                        for &j in &members[start[c]..start[c + 1]] {
                            if j > i {
                                test(i, j, &mut self.pairs);
                            }
                        }
                    }
                }
            }
        }
        self.needs_rebuild = false;
    }

    /// Rebuild the list if some disk moved more than skin/2 since the last rebuild.
    fn maybe_rebuild(&mut self) {
        if !self.needs_rebuild {
            let lim = 0.25 * self.skin * self.skin;
            self.needs_rebuild =
                self.x
                    .chunks_exact(2)
                    .zip(self.x_ref.chunks_exact(2))
                    .any(|(a, b)| {
                        let (dx, dy) = (a[0] - b[0], a[1] - b[1]);
                        dx * dx + dy * dy > lim
                    });
        }
        if self.needs_rebuild {
            self.rebuild();
        }
    }

    /// Forces into `f` (length 2N) and energy.
    pub(super) fn eval(&mut self, f: &mut [f64]) -> Eval {
        self.maybe_rebuild();
        f.iter_mut().for_each(|v| *v = 0.0);
        let x = &self.x;
        let mut energy = 0.0;
        let mut fsum = 0.0;
        let mut count = 0usize;
        for p in &self.pairs {
            let (i, j, s) = (p.i as usize, p.j as usize, p.sigma);
            let dx = x[2 * j] - x[2 * i] + p.shift[0];
            let dy = x[2 * j + 1] - x[2 * i + 1] + p.shift[1];
            let d2 = dx * dx + dy * dy;
            if d2 < s * s {
                let d = d2.sqrt();
                let h = 1.0 - d * p.inv_sigma;
                energy += 0.5 * h * h;
                let fm = h * p.inv_sigma;
                fsum += fm;
                count += 1;
                let (ux, uy) = (dx / d, dy / d);
                f[2 * j] += fm * ux;
                f[2 * j + 1] += fm * uy;
                f[2 * i] -= fm * ux;
                f[2 * i + 1] -= fm * uy;
            }
        }
        let max2 = f
            .chunks_exact(2)
            .map(|v| v[0] * v[0] + v[1] * v[1])
            .fold(0.0, f64::max);
        Eval {
            energy,
            max_force: max2.sqrt(),
            mean_contact_force: if count > 0 { fsum / count as f64 } else { 0.0 },
        }
    }
}

/// Total area of disks of radii `r`.
fn disk_area(r: &[f64]) -> f64 {
    std::f64::consts::PI * r.iter().map(|x| x * x).sum::<f64>()
}

/// Side of the square box in which disks of radii `r` fill the fraction `phi`.
pub(super) fn box_length(r: &[f64], phi: f64) -> f64 {
    (disk_area(r) / phi).sqrt()
}
