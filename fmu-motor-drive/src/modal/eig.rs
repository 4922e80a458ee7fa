//! Eigen-structures of the Seed modes (Inside: a complex quadratic; the clamp core: a real
//! cubic) and the trajectories they give from a start state.

use super::complex::{cabs, cj, csqrt, mul_neg_j, C};
use super::traj::{Traj, MAX_MODES};
use crate::drive::{Drive, Mode};
use crate::types::V4;

/// Eigen-structure of the Inside mode (complex 2-state system) for one set of inputs.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct InsideEig {
    lam: [C; 2],
    inv_gap: C,
    i_eq: C,
    z_eq: C,
}

impl InsideEig {
    /// None when the loop is (nearly) critically damped or not strictly stable.
    pub fn new(d: &Drive) -> Option<InsideEig> {
        let a = C::new(-(d.kp + d.r) / d.l, -d.w_e);
        let b = d.ki / d.l;
        let sq = csqrt(a * a - C::new(4.0 * b, 0.0));
        // The root without cancellation first, the other from the product of the roots.
        let l1 = if (a.conj() * sq).re >= 0.0 {
            (a + sq) * 0.5
        } else {
            (a - sq) * 0.5
        };
        let l2 = C::new(b, 0.0) / l1;
        let gap = l1 - l2;
        if !(l1.re < 0.0 && l2.re < 0.0 && cabs(gap) > 1e-6 * cabs(l1)) {
            return None;
        }
        let i_eq = C::new(d.i_ref[0], d.i_ref[1]);
        // 0 = a i_eq + b z_eq + (kp i_eq - j w_e psi)/L.
        let z_eq = (i_eq * d.r + cj() * (i_eq * d.l + C::new(d.psi, 0.0)) * d.w_e) / d.ki;
        let e = InsideEig {
            lam: [l1, l2],
            inv_gap: C::new(1.0, 0.0) / gap,
            i_eq,
            z_eq,
        };
        let ok = [e.inv_gap, e.z_eq, l1, l2]
            .iter()
            .all(|z| z.re.is_finite() && z.im.is_finite());
        ok.then_some(e)
    }

    pub fn traj(&self, d: &Drive, x: &V4) -> Traj {
        let [l1, l2] = self.lam;
        let di = C::new(x[0], x[1]) - self.i_eq;
        let dz = C::new(x[2], x[3]) - self.z_eq;
        // z = z_eq + c1 e1 + c2 e2, i = i_eq - l1 c1 e1 - l2 c2 e2.
        let c = [
            (-di - l2 * dz) * self.inv_gap,
            (di + l1 * dz) * self.inv_gap,
        ];
        let mut t = Traj {
            n: 2,
            x0: [x[0], x[1], x[2], x[3]],
            complex: true,
            ..Traj::default()
        };
        let i_ref = C::new(d.i_ref[0], d.i_ref[1]);
        let v0 = (i_ref - C::new(x[0], x[1])) * d.kp + C::new(x[2], x[3]) * d.ki;
        t.v0 = [v0.re, v0.im];
        for k in 0..2 {
            t.lam[k] = self.lam[k];
            let ai = -(self.lam[k] * c[k]);
            t.w[k] = [ai, mul_neg_j(ai), c[k], mul_neg_j(c[k])];
            let vk = ai * (-d.kp) + c[k] * d.ki;
            t.vw[k] = [vk, mul_neg_j(vk)];
        }
        t
    }
}

/// Eigen-structure of the Seed clamp core (i_d, i_q, z_d), shared by every clamp mode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct CoreEig {
    n: usize,
    lam: [C; MAX_MODES],
    vec: [[C; 3]; MAX_MODES],
    /// Left eigenvectors scaled to u.v = 1 (bilinear), doubled for a conjugate pair.
    left: [[C; 3]; MAX_MODES],
}

fn cross(a: &[C; 3], b: &[C; 3]) -> [C; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm2(a: &[C; 3]) -> f64 {
    a.iter().map(|z| z.norm_sqr()).sum()
}

fn dot3(a: &[C; 3], b: &[C; 3]) -> C {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The cross product of two of the three vectors with the largest norm (a null vector of
/// the rank-2 matrix they form).
fn null_vector(v: [[C; 3]; 3]) -> [C; 3] {
    let cands = [
        cross(&v[0], &v[1]),
        cross(&v[0], &v[2]),
        cross(&v[1], &v[2]),
    ];
    let mut best = cands[0];
    let mut best_n = norm2(&best);
    for c in &cands[1..] {
        let n = norm2(c);
        if n > best_n {
            best = *c;
            best_n = n;
        }
    }
    best
}

/// The clamp core's characteristic polynomial s^3 + a2 s^2 + a1 s + a0.
struct Cubic {
    a2: f64,
    a1: f64,
    a0: f64,
}

impl Cubic {
    fn at(&self, s: C) -> C {
        ((s + C::new(self.a2, 0.0)) * s + C::new(self.a1, 0.0)) * s + C::new(self.a0, 0.0)
    }

    fn slope(&self, s: C) -> C {
        (s * 3.0 + C::new(2.0 * self.a2, 0.0)) * s + C::new(self.a1, 0.0)
    }

    /// The real root in (-a2, 0), where p(-a2) = a0 - a1 a2 < 0 < p(0) = a0 (Routh-Hurwitz),
    /// by Newton's method kept inside the bracket by bisection; None if the bracket fails.
    fn real_root(&self) -> Option<f64> {
        let (a2, a1, a0) = (self.a2, self.a1, self.a0);
        let pr = |s: f64| ((s + a2) * s + a1) * s + a0;
        let (mut lo, mut hi) = (-a2, 0.0);
        if !(a0 > 0.0 && pr(lo) < 0.0 && a2.is_finite() && a1.is_finite()) {
            return None;
        }
        let mut s = lo;
        for _ in 0..200 {
            let f = pr(s);
            if f == 0.0 {
                break;
            }
            if f < 0.0 {
                lo = s;
            } else {
                hi = s;
            }
            let dfs = (3.0 * s + 2.0 * a2) * s + a1;
            let mut next = s - f / dfs;
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            let done = (next - s).abs() <= 4.0 * f64::EPSILON * s.abs()
                || hi - lo <= 4.0 * f64::EPSILON * lo.abs();
            s = next;
            if done {
                break;
            }
        }
        Some(s)
    }

    /// The roots from the real one by deflation, s^3 + a2 s^2 + a1 s + a0 =
    /// (s - r1)(s^2 + b1 s + b0), with the number of half modes: three real roots, or r1 and
    /// the root of the conjugate pair with positive imaginary part.
    fn deflate(&self, r1: f64) -> ([C; 3], usize) {
        let b1 = self.a2 + r1;
        let b0 = -self.a0 / r1;
        let disc = b1 * b1 - 4.0 * b0;
        let mut roots = [C::new(r1, 0.0), C::default(), C::default()];
        if disc >= 0.0 {
            let q = -0.5 * (b1 + disc.sqrt().copysign(b1));
            roots[1] = C::new(q, 0.0);
            roots[2] = C::new(b0 / q, 0.0);
            (roots, 3)
        } else {
            roots[1] = C::new(-0.5 * b1, 0.5 * (-disc).sqrt());
            (roots, 2)
        }
    }

    /// Newton on the cubic itself (deflation may have lost digits of the small roots), at
    /// most three steps per root, each kept only if it reduces |p|.
    fn polish(&self, roots: &mut [C; 3], n: usize) {
        for root in roots.iter_mut().take(n) {
            for _ in 0..3 {
                let f = self.at(*root);
                let df = self.slope(*root);
                if f.norm_sqr() == 0.0 || df.norm_sqr() == 0.0 {
                    break;
                }
                let next = *root - f / df;
                let next = if root.im == 0.0 {
                    C::new(next.re, 0.0)
                } else {
                    next
                };
                if self.at(next).norm_sqr() < f.norm_sqr() {
                    *root = next;
                } else {
                    break;
                }
            }
        }
    }
}

/// Every root finite and stable, and no two closer than 1e-6 of the largest (the modal
/// form needs distinct eigenvalues).
fn stable_and_distinct(roots: &[C; 3], n: usize) -> bool {
    let scale = roots.iter().take(n).map(|z| cabs(*z)).fold(0.0, f64::max);
    for k in 0..n {
        if !(roots[k].re < 0.0 && roots[k].re.is_finite() && roots[k].im.is_finite()) {
            return false;
        }
        for j in 0..k {
            if cabs(roots[k] - roots[j]) <= 1e-6 * scale {
                return false;
            }
        }
    }
    true
}

impl CoreEig {
    pub fn new(d: &Drive) -> Option<CoreEig> {
        let (l, w) = (d.l, d.w_e);
        let alpha = (d.kp + d.r) / l;
        let beta = d.r / l;
        let gamma = d.ki / l;
        let cubic = Cubic {
            a2: alpha + beta,
            a1: alpha * beta + w * w + gamma,
            a0: gamma * beta,
        };
        let r1 = cubic.real_root()?;
        let (mut roots, n) = cubic.deflate(r1);
        cubic.polish(&mut roots, n);
        if !stable_and_distinct(&roots, n) {
            return None;
        }
        Self::with_roots(alpha, beta, gamma, w, &roots, n)
    }

    /// The right and left eigenvectors of the core's A - s I at each root (cross products of
    /// its rows, and of its columns), the left ones scaled to u.v = 1 (doubled for a pair).
    /// None if the basis is ill-conditioned or not finite.
    fn with_roots(
        alpha: f64,
        beta: f64,
        gamma: f64,
        w: f64,
        roots: &[C; 3],
        n: usize,
    ) -> Option<CoreEig> {
        let mut e = CoreEig {
            n,
            ..CoreEig::default()
        };
        let one = C::new(1.0, 0.0);
        for k in 0..e.n {
            let s = roots[k];
            let re = |x: f64| C::new(x, 0.0);
            let rows = [
                [re(-alpha) - s, re(w), re(gamma)],
                [re(-w), re(-beta) - s, re(0.0)],
                [re(-1.0), re(0.0), -s],
            ];
            let cols = [
                [rows[0][0], rows[1][0], rows[2][0]],
                [rows[0][1], rows[1][1], rows[2][1]],
                [rows[0][2], rows[1][2], rows[2][2]],
            ];
            let v = null_vector(rows);
            let u = null_vector(cols);
            let uv = dot3(&u, &v);
            // Condition of the eigenvector basis (1e8 at most; NaN fails too).
            let conditioned = uv.norm_sqr() > 1e-16 * norm2(&u) * norm2(&v);
            if !conditioned {
                return None;
            }
            let factor = if s.im != 0.0 { 2.0 } else { 1.0 };
            let scale_u = one / uv * factor;
            e.lam[k] = s;
            e.vec[k] = v;
            e.left[k] = [u[0] * scale_u, u[1] * scale_u, u[2] * scale_u];
        }
        let finite = e
            .left
            .iter()
            .chain(e.vec.iter())
            .flatten()
            .all(|z| z.re.is_finite() && z.im.is_finite());
        finite.then_some(e)
    }

    /// The trajectory of a clamp mode (Seed Outside or Sliding) from x.
    pub fn traj(&self, d: &Drive, mode: Mode, x: &V4) -> Traj {
        let (upper, sliding, integrating) = match mode {
            Mode::Outside { upper, frozen } => (upper, false, !frozen),
            Mode::Sliding { upper } => (upper, true, false),
            Mode::Inside => (true, false, false),
        };
        let u = if upper { 1.0 } else { -1.0 };
        let vq = u * d.v_lim;
        let id_ref = d.i_ref[0];
        let iq_eq = (vq - d.w_e * d.l * id_ref - d.w_e * d.psi) / d.r;
        let zd_eq = (d.r * id_ref - d.w_e * d.l * iq_eq) / d.ki;
        let delta = [
            C::new(x[0] - id_ref, 0.0),
            C::new(x[1] - iq_eq, 0.0),
            C::new(x[2] - zd_eq, 0.0),
        ];
        let mut t = Traj {
            n: self.n,
            lam: self.lam,
            x0: [x[0], x[1], x[2], x[3]],
            ..Traj::default()
        };
        for k in 0..self.n {
            let c = dot3(&self.left[k], &delta);
            let v = &self.vec[k];
            let w = [c * v[0], c * v[1], c * v[2]];
            let wzq = if sliding {
                w[1] * (d.kp / d.ki)
            } else if integrating {
                -(w[1] / self.lam[k])
            } else {
                C::default()
            };
            t.w[k] = [w[0], w[1], w[2], wzq];
            t.vw[k] = [w[0] * (-d.kp) + w[2] * d.ki, C::default()];
        }
        if integrating {
            t.xl[3] = d.i_ref[1] - iq_eq;
        }
        t.v0 = [d.kp * (id_ref - x[0]) + d.ki * x[2], vq];
        t
    }
}
