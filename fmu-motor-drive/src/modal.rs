//! Closed-form (modal) propagation of the linear modes of the `seed` limit, with a sound
//! test for mode switches. Used for every step whose parameters allow it (`seed`,
//! kp > 0, ki > 0, constant switching loss); everything else, and any case this module
//! cannot decide, goes to the general propagator (`expm`, sampled guards).
//!
//! Inside (no limit) the dq model and the PI are one complex 2-state system in
//! i = i_d + j i_q, z = z_d + j z_q:
//!     i' = a i + (ki/L) z + (kp i* - j w_e psi)/L,   a = -(kp + R)/L - j w_e,   z' = i* - i,
//! with eigenvalues s^2 - a s + ki/L = 0 (the ~1 us current loop and the ~80 ms integral
//! tail), from the quadratic formula. On the `seed` clamp v_q is fixed and z_q does not act
//! back: (i_d, i_q, z_d) is a real 3-state system whose characteristic polynomial
//!     s^3 + (alpha + beta) s^2 + (alpha beta + w_e^2 + gamma) s + gamma beta,
//!     alpha = (kp + R)/L, beta = R/L, gamma = ki/L,
//! is solved by a bracketed Newton iteration for its real root, deflation and a polish of
//! every root on the cubic itself; eigenvectors are cross products of rows (columns for
//! the left ones) of A - s I. z_q then follows in closed form (frozen: constant; integrating:
//! an integral of i_q; sliding: z_q - z_q0 = (kp/ki)(i_q - i_q0), which keeps v_q* on the
//! clamp exactly).
//!
//! Every quantity is then x(t) = x0 + x_l t + sum_k Re(W_k (e^{s_k t} - 1)) (e^{st} - 1 from
//! expm1 and half-angle sines, so nothing cancels at short times), and so is every guard
//! of the mode (they are affine in the state); |i|^2 (the idle inverter's threshold) is a
//! sum over pairs of modes. Energies are integrals of products of two such sums: exact
//! closed forms (e^{mu T} - 1)/mu, mu = s_k + s_l or s_k + conj(s_l).
//!
//! Mode switches (`search`): a guard g holds while g >= 0. First a crude bound,
//! |e^{mu t} - 1| <= min(2, |mu| t), drops every guard that cannot fail in the segment
//! (most steps end there). The others are examined on intervals [a, b], left to right: g
//! is bounded below by its chord, less sup g'' times s (h - s) / 2, over the modes that
//! change little on the interval (|mu| h <= 2), plus the smallest value of each faster
//! mode (its magnitude range times the range of the cosine over the arc it turns
//! through); the threshold guard on |i| uses the box the current stays in. A bound that
//! holds clears the interval; if g is concave or monotone there it has at most one root;
//! otherwise the interval is split (at the fastest mode's time scale from a, growing
//! geometrically, or in half). Every root located (safeguarded two-sided Newton, to a
//! few ulps) becomes the candidate switch and clips the intervals after it; it stands
//! once everything before it is clear. So the first switch is never missed, however short
//! the excursion. After 64 intervals the segment goes to the general propagator (never
//! seen in a WLTC or in the tests).

#![allow(clippy::needless_range_loop)]

use nalgebra::Complex;

use crate::drive::{Drive, Mode};
use crate::types::V4;

pub(crate) type C = Complex<f64>;

/// Half modes of a trajectory (one per real eigenvalue or complex-conjugate pair, or per
/// eigenvalue of the complex Inside system).
pub(crate) const MAX_MODES: usize = 3;
/// Terms of |i|^2 over 3 modes: 3 single + 6 sums + 6 conjugate sums.
const MAX_TERMS: usize = 15;
/// Guards per segment (two of the mode, the threshold and its band).
const MAX_ACTIVE: usize = 4;
/// Intervals examined per segment before the step is handed to the general propagator.
const MAX_INTERVALS: usize = 64;

fn cj() -> C {
    C::new(0.0, 1.0)
}

/// -j z.
fn mul_neg_j(z: C) -> C {
    C::new(z.im, -z.re)
}

/// Principal square root.
fn csqrt(z: C) -> C {
    if z.im == 0.0 {
        return if z.re >= 0.0 {
            C::new(z.re.sqrt(), z.im)
        } else {
            C::new(0.0, (-z.re).sqrt().copysign(z.im))
        };
    }
    let r = cabs(z);
    let re = (0.5 * (r + z.re.abs())).sqrt();
    if z.re >= 0.0 {
        C::new(re, 0.5 * z.im / re)
    } else {
        C::new(0.5 * z.im.abs() / re, re.copysign(z.im))
    }
}

/// |z| (no overflow guard needed: every magnitude here is far inside the range).
fn cabs(z: C) -> f64 {
    z.norm_sqr().sqrt()
}

/// e^{s_k t} of every mode at one instant: e^{sigma t} - 1, cos(omega t) - 1, sin(omega t).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Pt {
    pub t: f64,
    em1: [f64; MAX_MODES],
    cm1: [f64; MAX_MODES],
    sn: [f64; MAX_MODES],
}

impl Pt {
    fn zero() -> Pt {
        Pt::default()
    }

    /// |e^{s_k t}|.
    fn m(&self, k: usize) -> f64 {
        1.0 + self.em1[k]
    }

    /// e^{j omega_k t}.
    fn r(&self, k: usize) -> C {
        C::new(1.0 + self.cm1[k], self.sn[k])
    }

    /// e^{s_k t} - 1, accurate to rounding relative to itself.
    fn f(&self, k: usize) -> C {
        let m = self.m(k);
        C::new(self.em1[k] + m * self.cm1[k], m * self.sn[k])
    }
}

/// The modes' exponentials at t.
pub(crate) fn point(lam: &[C; MAX_MODES], n: usize, t: f64) -> Pt {
    let mut p = Pt { t, ..Pt::default() };
    for k in 0..n {
        p.em1[k] = (lam[k].re * t).exp_m1();
        if lam[k].im != 0.0 {
            let (s, c) = (0.5 * lam[k].im * t).sin_cos();
            p.cm1[k] = -2.0 * s * s;
            p.sn[k] = 2.0 * s * c;
        }
    }
    p
}

/// State and applied voltage of one linear mode from a start state, in closed form:
/// x(t) = x0 + xl t + sum_k Re(w_k (e^{lam_k t} - 1)), v(t) likewise (no linear term).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Traj {
    pub n: usize,
    pub lam: [C; MAX_MODES],
    x0: [f64; 4],
    xl: [f64; 4],
    w: [[C; 4]; MAX_MODES],
    v0: [f64; 2],
    vw: [[C; 2]; MAX_MODES],
    /// The Inside form: i = i_d + j i_q and v = v_d + j v_q are complex sums of the modes
    /// (w[k] = [a_k, -j a_k, ..], vw[k] = [b_k, -j b_k]), so the power integrals need only
    /// the e^{(s_k + conj s_l) t} terms.
    complex: bool,
}

/// A modal scalar a(t) = a_c + sum_k Re(a_k e^{lam_k t}) (absolute form, for products).
struct Scalar {
    c: f64,
    k: [C; MAX_MODES],
}

/// int_0^T e^{mu t} dt for the exponents of one trajectory at T.
struct Integrals {
    t: f64,
    one: [C; MAX_MODES],
    sum: [[C; MAX_MODES]; MAX_MODES],
    conj: [[C; MAX_MODES]; MAX_MODES],
}

fn int_exp(f: C, mu: C, t: f64) -> C {
    if mu.re == 0.0 && mu.im == 0.0 {
        C::new(t, 0.0)
    } else {
        f / mu
    }
}

impl Integrals {
    fn new(lam: &[C; MAX_MODES], n: usize, p: &Pt) -> Integrals {
        let mut s = Integrals {
            t: p.t,
            one: [C::default(); MAX_MODES],
            sum: [[C::default(); MAX_MODES]; MAX_MODES],
            conj: [[C::default(); MAX_MODES]; MAX_MODES],
        };
        for k in 0..n {
            let fk = p.f(k);
            s.one[k] = int_exp(fk, lam[k], p.t);
            for l in k..n {
                let fl = p.f(l);
                s.sum[k][l] = int_exp(fk + fl + fk * fl, lam[k] + lam[l], p.t);
                s.conj[k][l] =
                    int_exp(fk + fl.conj() + fk * fl.conj(), lam[k] + lam[l].conj(), p.t);
            }
        }
        s
    }

    /// int_0^T a b dt.
    fn product(&self, n: usize, a: &Scalar, b: &Scalar) -> f64 {
        let mut acc = a.c * b.c * self.t;
        for k in 0..n {
            acc += ((b.k[k] * a.c + a.k[k] * b.c) * self.one[k]).re;
            for l in k..n {
                let (s, c) = if k == l {
                    (a.k[k] * b.k[k], a.k[k] * b.k[k].conj())
                } else {
                    (
                        a.k[k] * b.k[l] + a.k[l] * b.k[k],
                        a.k[k] * b.k[l].conj() + a.k[l].conj() * b.k[k],
                    )
                };
                acc += 0.5 * ((s * self.sum[k][l]).re + (c * self.conj[k][l]).re);
            }
        }
        acc
    }

    /// int_0^T a dt.
    fn single(&self, n: usize, a: &Scalar) -> f64 {
        let mut acc = a.c * self.t;
        for k in 0..n {
            acc += (a.k[k] * self.one[k]).re;
        }
        acc
    }
}

impl Traj {
    pub fn state(&self, p: &Pt) -> V4 {
        let mut x = V4::zeros();
        for j in 0..4 {
            let mut v = self.x0[j] + self.xl[j] * p.t;
            for k in 0..self.n {
                v += (self.w[k][j] * p.f(k)).re;
            }
            x[j] = v;
        }
        x
    }

    fn scalar_state(&self, j: usize) -> Scalar {
        let mut s = Scalar {
            c: self.x0[j],
            k: [C::default(); MAX_MODES],
        };
        for k in 0..self.n {
            s.k[k] = self.w[k][j];
            s.c -= self.w[k][j].re;
        }
        s
    }

    fn scalar_voltage(&self, j: usize) -> Scalar {
        let mut s = Scalar {
            c: self.v0[j],
            k: [C::default(); MAX_MODES],
        };
        for k in 0..self.n {
            s.k[k] = self.vw[k][j];
            s.c -= self.vw[k][j].re;
        }
        s
    }

    /// (int |i|^2, int v.i, int i_q) over [0, p.t], in closed form.
    pub fn integrals(&self, p: &Pt) -> (f64, f64, f64) {
        if self.complex {
            return self.complex_integrals(p);
        }
        let n = self.n;
        let ints = Integrals::new(&self.lam, n, p);
        let id = self.scalar_state(0);
        let iq = self.scalar_state(1);
        let vd = self.scalar_voltage(0);
        let vq = self.scalar_voltage(1);
        let i2 = ints.product(n, &id, &id) + ints.product(n, &iq, &iq);
        let vi = ints.product(n, &vd, &id) + ints.product(n, &vq, &iq);
        (i2, vi, ints.single(n, &iq))
    }
}

impl Traj {
    /// [`Self::integrals`] of the Inside form, i(t) = alpha + sum a_k e^{s_k t} and
    /// v(t) = beta + sum b_k e^{s_k t} (complex): |i|^2 = i conj(i), v.i = Re(v conj(i)), so
    /// with I_k = int e^{s_k t} and J_kl = int e^{(s_k + conj s_l) t} (J_lk = conj J_kl)
    ///     int |i|^2 = |alpha|^2 T + 2 Re(conj(alpha) sum a_k I_k) + sum_kl a_k conj(a_l) J_kl,
    ///     int v.i   = Re(beta conj(alpha) T + beta conj(sum a_k I_k)
    ///                    + conj(alpha) sum b_k I_k + sum_kl b_k conj(a_l) J_kl),
    ///     int i_q   = Im(alpha T + sum a_k I_k).
    /// Three exponents instead of the real form's eight, and no products of real sums.
    fn complex_integrals(&self, p: &Pt) -> (f64, f64, f64) {
        let t = p.t;
        let a = [self.w[0][0], self.w[1][0]];
        let b = [self.vw[0][0], self.vw[1][0]];
        let alpha = C::new(self.x0[0], self.x0[1]) - a[0] - a[1];
        let beta = C::new(self.v0[0], self.v0[1]) - b[0] - b[1];
        let f = [p.f(0), p.f(1)];
        let one = [int_exp(f[0], self.lam[0], t), int_exp(f[1], self.lam[1], t)];
        let cross = |k: usize, l: usize| {
            let fl = f[l].conj();
            int_exp(f[k] + fl + f[k] * fl, self.lam[k] + self.lam[l].conj(), t)
        };
        let (j00, j11, j01) = (cross(0, 0), cross(1, 1), cross(0, 1));
        let ai = a[0] * one[0] + a[1] * one[1];
        let bi = b[0] * one[0] + b[1] * one[1];
        let i2 = alpha.norm_sqr() * t
            + 2.0 * (alpha.conj() * ai).re
            + a[0].norm_sqr() * j00.re
            + a[1].norm_sqr() * j11.re
            + 2.0 * (a[0] * a[1].conj() * j01).re;
        let pairs = b[0] * a[0].conj() * j00
            + b[1] * a[1].conj() * j11
            + b[0] * a[1].conj() * j01
            + b[1] * a[0].conj() * j01.conj();
        let vi = (beta * alpha.conj() * t + beta * ai.conj() + alpha.conj() * bi + pairs).re;
        (i2, vi, (alpha * t + ai).im)
    }
}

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

impl CoreEig {
    pub fn new(d: &Drive) -> Option<CoreEig> {
        let (l, w) = (d.l, d.w_e);
        let alpha = (d.kp + d.r) / l;
        let beta = d.r / l;
        let gamma = d.ki / l;
        let a2 = alpha + beta;
        let a1 = alpha * beta + w * w + gamma;
        let a0 = gamma * beta;
        let p = |s: C| ((s + C::new(a2, 0.0)) * s + C::new(a1, 0.0)) * s + C::new(a0, 0.0);
        let dp = |s: C| (s * 3.0 + C::new(2.0 * a2, 0.0)) * s + C::new(a1, 0.0);
        // A real root in (-a2, 0): p(-a2) = a0 - a1 a2 < 0 < p(0) = a0 (Routh-Hurwitz).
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
        let r1 = s;
        // s^3 + a2 s^2 + a1 s + a0 = (s - r1)(s^2 + b1 s + b0).
        let b1 = a2 + r1;
        let b0 = -a0 / r1;
        let disc = b1 * b1 - 4.0 * b0;
        let mut e = CoreEig::default();
        let mut roots = [C::new(r1, 0.0), C::default(), C::default()];
        if disc >= 0.0 {
            let q = -0.5 * (b1 + disc.sqrt().copysign(b1));
            roots[1] = C::new(q, 0.0);
            roots[2] = C::new(b0 / q, 0.0);
            e.n = 3;
        } else {
            // One half mode for the pair (the root with positive imaginary part).
            roots[1] = C::new(-0.5 * b1, 0.5 * (-disc).sqrt());
            e.n = 2;
        }
        // Polish on the cubic itself (deflation may have lost digits of the small roots).
        for root in roots.iter_mut().take(e.n) {
            for _ in 0..3 {
                let f = p(*root);
                let df = dp(*root);
                if f.norm_sqr() == 0.0 || df.norm_sqr() == 0.0 {
                    break;
                }
                let next = *root - f / df;
                let next = if root.im == 0.0 {
                    C::new(next.re, 0.0)
                } else {
                    next
                };
                if p(next).norm_sqr() < f.norm_sqr() {
                    *root = next;
                } else {
                    break;
                }
            }
        }
        let scale = roots.iter().take(e.n).map(|z| cabs(*z)).fold(0.0, f64::max);
        for k in 0..e.n {
            if !(roots[k].re < 0.0 && roots[k].re.is_finite() && roots[k].im.is_finite()) {
                return None;
            }
            for j in 0..k {
                if cabs(roots[k] - roots[j]) <= 1e-6 * scale {
                    return None;
                }
            }
        }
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

#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Term {
    /// Modes and kind: 0 e^{s_k t}, 1 e^{(s_k + s_l) t}, 2 e^{(s_k + conj s_l) t}.
    k: u8,
    l: u8,
    kind: u8,
    g: C,
    gm: C,
    gmm: C,
    mu: C,
    mu2: f64,
}

impl Term {
    fn new(k: usize, l: usize, kind: u8, g: C, mu: C) -> Term {
        let (gm, gmm) = (g * mu, g * mu * mu);
        Term {
            k: k as u8,
            l: l as u8,
            kind,
            g,
            gm,
            gmm,
            mu,
            mu2: mu.norm_sqr(),
        }
    }

    /// (|e^{mu t}|, e^{j Im(mu) t}, e^{mu t} - 1).
    fn at(&self, p: &Pt) -> (f64, C, C) {
        let (k, l) = (self.k as usize, self.l as usize);
        match self.kind {
            0 => (p.m(k), p.r(k), p.f(k)),
            1 => {
                let (fk, fl) = (p.f(k), p.f(l));
                (p.m(k) * p.m(l), p.r(k) * p.r(l), fk + fl + fk * fl)
            }
            _ => {
                let (fk, fl) = (p.f(k), p.f(l).conj());
                (p.m(k) * p.m(l), p.r(k) * p.r(l).conj(), fk + fl + fk * fl)
            }
        }
    }
}

/// Lower and upper bound of Re(x e^{mu t}) over [a, b] from its magnitude at the ends
/// (monotone: Re mu <= 0) and the range of the cosine over the arc it turns through.
fn box_re(x: C, ma: f64, ra: C, mb: f64, rb: C, arc: f64) -> (f64, f64) {
    let (m_hi, m_lo) = if ma >= mb { (ma, mb) } else { (mb, ma) };
    let (cmin, cmax) = if arc >= std::f64::consts::FRAC_PI_2 {
        let ax = cabs(x);
        (-ax, ax)
    } else {
        let pa = x * ra;
        let pb = x * rb;
        let straddle = pa.im * pb.im <= 0.0;
        let sum = pa.re + pb.re;
        let cmax = if straddle && sum > 0.0 {
            cabs(x)
        } else {
            pa.re.max(pb.re)
        };
        let cmin = if straddle && sum < 0.0 {
            -cabs(x)
        } else {
            pa.re.min(pb.re)
        };
        (cmin, cmax)
    };
    let lb = if cmin >= 0.0 {
        m_lo * cmin
    } else {
        m_hi * cmin
    };
    let ub = if cmax >= 0.0 {
        m_hi * cmax
    } else {
        m_lo * cmax
    };
    (lb, ub)
}

/// min over s in [0, h] of sa + s (sb - sa)/h - s (h - s) u / 2.
fn parabola_min(sa: f64, sb: f64, h: f64, u: f64) -> f64 {
    let ends = sa.min(sb);
    if u > 0.0 && h > 0.0 {
        let delta = (sb - sa) / h;
        let s = 0.5 * h - delta / u;
        if s > 0.0 && s < h {
            return (sa - 0.5 * u * s * s).min(ends);
        }
    }
    ends
}

/// A sum g(t) = g0 + c1 t + sum Re(G (e^{mu t} - 1)) of up to N terms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Sum<const N: usize> {
    g0: f64,
    c1: f64,
    n: usize,
    terms: [Term; N],
}

/// Bounds of a sum over [a, b].
struct Bounds {
    /// g >= lo and g <= hi on [a, b].
    lo: f64,
    hi: f64,
    /// sup g'' and inf/sup g' on [a, b].
    curv_hi: f64,
    slope_lo: f64,
    slope_hi: f64,
    /// Squared rate of the fastest term bounded by its range (0: none).
    fastest: f64,
}

impl<const N: usize> Sum<N> {
    fn empty() -> Self {
        Sum {
            g0: 0.0,
            c1: 0.0,
            n: 0,
            terms: [Term::default(); N],
        }
    }

    fn push(&mut self, t: Term) {
        if let Some(slot) = self.terms.get_mut(self.n) {
            *slot = t;
            self.n += 1;
        }
    }

    fn value(&self, p: &Pt) -> f64 {
        let mut v = self.g0 + self.c1 * p.t;
        for term in &self.terms[..self.n] {
            let (_, _, f) = term.at(p);
            v += (term.g * f).re;
        }
        v
    }

    fn value_and_slope(&self, p: &Pt) -> (f64, f64) {
        let mut v = self.g0 + self.c1 * p.t;
        let mut d = self.c1;
        for term in &self.terms[..self.n] {
            let (m, r, f) = term.at(p);
            v += (term.g * f).re;
            d += (term.gm * r).re * m;
        }
        (v, d)
    }

    /// The terms that change little over the interval (|mu| h <= 2) are bounded by their
    /// chord and the curvature; the faster ones by their range. The slope and curvature
    /// bounds (`Bounds::curv_hi`, `slope_*`) only with `derivatives`.
    fn bounds(&self, a: &Pt, b: &Pt, upper: bool, derivatives: bool) -> Bounds {
        let h = b.t - a.t;
        let mut sa = self.g0 + self.c1 * a.t;
        let mut sb = self.g0 + self.c1 * b.t;
        let (mut u_slow_hi, mut u_slow_lo) = (0.0, 0.0);
        let (mut box_lo, mut box_hi) = (0.0, 0.0);
        let mut curv_hi = 0.0;
        let (mut slope_lo, mut slope_hi) = (self.c1, self.c1);
        let mut fastest: f64 = 0.0;
        for term in &self.terms[..self.n] {
            let (ma, ra, fa) = term.at(a);
            let (mb, rb, fb) = term.at(b);
            let arc = term.mu.im.abs() * h;
            let slow = term.mu2 * h * h <= 4.0;
            if slow || derivatives {
                let (lb2, ub2) = box_re(term.gmm, ma, ra, mb, rb, arc);
                curv_hi += ub2;
                if slow {
                    u_slow_hi += ub2;
                    u_slow_lo += lb2;
                }
            }
            if derivatives {
                let (lb1, ub1) = box_re(term.gm, ma, ra, mb, rb, arc);
                slope_lo += lb1;
                slope_hi += ub1;
            }
            if slow {
                sa += (term.g * fa).re;
                sb += (term.g * fb).re;
            } else {
                let (lb, ub) = box_re(term.g, ma, ra, mb, rb, arc);
                box_lo += lb - term.g.re;
                box_hi += ub - term.g.re;
                fastest = fastest.max(term.mu2);
            }
        }
        let lo = parabola_min(sa, sb, h, u_slow_hi) + box_lo;
        let hi = if upper {
            -parabola_min(-sa, -sb, h, -u_slow_lo) + box_hi
        } else {
            f64::INFINITY
        };
        Bounds {
            lo,
            hi,
            curv_hi,
            slope_lo,
            slope_hi,
            fastest,
        }
    }
}

/// A guard as a function of time; it holds while >= 0.
// Both variants live in a reused Vec (no allocation per step); boxing would add one.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Guard {
    /// Affine in the state: one term per mode.
    Linear(Sum<MAX_MODES>),
    /// sign (|i|^2 - r2) (the idle inverter's threshold).
    Current(CurrentGuard),
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct CurrentGuard {
    sign: f64,
    r2: f64,
    /// i_d and i_q: values and slopes (accurate to rounding of |i|) and their ranges.
    comps: [Sum<MAX_MODES>; 2],
}

impl CurrentGuard {
    /// sign (|i|^2 - r2) expanded over pairs of modes (its curvature certifies a single
    /// root), and a bound on the terms left out. Terms below 1e-14 of the scale of |i|^2
    /// are left out: for the Inside mode, whose current is a complex sum of the modes, the
    /// e^{(s_k + s_l) t} terms vanish.
    fn expanded(&self) -> (Sum<MAX_TERMS>, f64) {
        let [cd, cq] = &self.comps;
        let sign = self.sign;
        let mut s: Sum<MAX_TERMS> = Sum::empty();
        s.g0 = sign * (cd.g0 * cd.g0 + cq.g0 * cq.g0 - self.r2);
        let n = cd.n;
        let a = |k: usize| cd.terms[k].g;
        let b = |k: usize| cq.terms[k].g;
        let lam = |k: usize| cd.terms[k].mu;
        let mut ac = cd.g0;
        let mut bc = cq.g0;
        let mut size = 0.0;
        for k in 0..n {
            ac -= a(k).re;
            bc -= b(k).re;
            size += (a(k).norm_sqr() + b(k).norm_sqr()).sqrt();
        }
        size += (ac * ac + bc * bc).sqrt();
        let negligible = 1e-14 * size * size;
        let mut slack = 0.0;
        let mut push = |s: &mut Sum<MAX_TERMS>, t: Term| {
            let size = cabs(t.g);
            if size > negligible {
                s.push(t);
            } else {
                slack += 2.0 * size;
            }
        };
        for k in 0..n {
            let g = (a(k) * ac + b(k) * bc) * (2.0 * sign);
            push(&mut s, Term::new(k, k, 0, g, lam(k)));
            for l in k..n {
                let half = if k == l { 0.5 } else { 1.0 } * sign;
                let gs = (a(k) * a(l) + b(k) * b(l)) * half;
                let gc = (a(k) * a(l).conj() + b(k) * b(l).conj()) * half;
                if lam(l).im == 0.0 {
                    // e^{(s_k + s_l) t} and e^{(s_k + conj s_l) t} coincide.
                    push(&mut s, Term::new(k, l, 1, gs + gc, lam(k) + lam(l)));
                } else {
                    push(&mut s, Term::new(k, l, 1, gs, lam(k) + lam(l)));
                    push(&mut s, Term::new(k, l, 2, gc, lam(k) + lam(l).conj()));
                }
            }
        }
        (s, slack)
    }
}

enum Verdict {
    Clear,
    /// One root in the interval.
    Root,
    /// Undecided; the squared rate of the fastest mode bounded by its range (0: none).
    Split(f64),
}

fn interval_product(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
    let p = [a.0 * b.0, a.0 * b.1, a.1 * b.0, a.1 * b.1];
    (
        p.iter().copied().fold(f64::INFINITY, f64::min),
        p.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    )
}

impl Guard {
    /// f.x + f0 along a trajectory.
    pub fn linear(traj: &Traj, f: [f64; 4], f0: f64) -> Guard {
        Guard::Linear(Self::linear_sum(traj, f, f0))
    }

    fn linear_sum(traj: &Traj, f: [f64; 4], f0: f64) -> Sum<MAX_MODES> {
        let mut s = Sum::empty();
        s.g0 = f0;
        for ((fj, x0), xl) in f.iter().zip(&traj.x0).zip(&traj.xl) {
            s.g0 += fj * x0;
            s.c1 += fj * xl;
        }
        for k in 0..traj.n {
            let g = traj.w[k]
                .iter()
                .zip(&f)
                .fold(C::default(), |g, (w, fj)| g + w * *fj);
            s.push(Term::new(k, k, 0, g, traj.lam[k]));
        }
        s
    }

    /// sign (|i|^2 - r2) along a trajectory.
    pub fn current_squared(traj: &Traj, sign: f64, r2: f64) -> Guard {
        let unit = |j: usize| {
            let mut f = [0.0; 4];
            f[j] = 1.0;
            f
        };
        Guard::Current(CurrentGuard {
            sign,
            r2,
            comps: [
                Self::linear_sum(traj, unit(0), 0.0),
                Self::linear_sum(traj, unit(1), 0.0),
            ],
        })
    }

    /// Whether a crude bound rules out a failure anywhere in [0, T]:
    /// |e^{mu t} - 1| <= min(2, |mu| t) for every term (|i| likewise, by the triangle
    /// inequality).
    fn clear_throughout(&self, t_end: f64) -> bool {
        fn reach<const N: usize>(s: &Sum<N>, t_end: f64) -> f64 {
            let mut r = (s.c1 * t_end).abs();
            for term in &s.terms[..s.n] {
                r += cabs(term.g) * (term.mu2.sqrt() * t_end).min(2.0);
            }
            r
        }
        match self {
            Guard::Linear(s) => s.g0 - reach(s, t_end) >= 0.0,
            Guard::Current(c) => {
                let [cd, cq] = &c.comps;
                let i0 = (cd.g0 * cd.g0 + cq.g0 * cq.g0).sqrt();
                let mut r = 0.0;
                for k in 0..cd.n {
                    let w = (cd.terms[k].g.norm_sqr() + cq.terms[k].g.norm_sqr()).sqrt();
                    r += w * (cd.terms[k].mu2.sqrt() * t_end).min(2.0);
                }
                let thr = c.r2.sqrt();
                if c.sign > 0.0 {
                    i0 - r >= thr
                } else {
                    i0 + r <= thr
                }
            }
        }
    }

    fn start(&self) -> f64 {
        match self {
            Guard::Linear(s) => s.g0,
            Guard::Current(c) => {
                let (id, iq) = (c.comps[0].g0, c.comps[1].g0);
                c.sign * (id * id + iq * iq - c.r2)
            }
        }
    }

    pub fn value(&self, p: &Pt) -> f64 {
        match self {
            Guard::Linear(s) => s.value(p),
            Guard::Current(c) => {
                let (id, iq) = (c.comps[0].value(p), c.comps[1].value(p));
                c.sign * (id * id + iq * iq - c.r2)
            }
        }
    }

    fn value_and_slope(&self, p: &Pt) -> (f64, f64) {
        match self {
            Guard::Linear(s) => s.value_and_slope(p),
            Guard::Current(c) => {
                let (id, did) = c.comps[0].value_and_slope(p);
                let (iq, diq) = c.comps[1].value_and_slope(p);
                (
                    c.sign * (id * id + iq * iq - c.r2),
                    2.0 * c.sign * (id * did + iq * diq),
                )
            }
        }
    }

    fn judge(&self, a: &Pt, b: &Pt, gb: f64) -> Verdict {
        let certified = |gb: f64| {
            if gb >= 0.0 {
                Verdict::Clear
            } else {
                Verdict::Root
            }
        };
        match self {
            Guard::Linear(s) => {
                if s.bounds(a, b, false, false).lo >= 0.0 {
                    return Verdict::Clear;
                }
                let bd = s.bounds(a, b, false, true);
                if bd.curv_hi <= 0.0 || bd.slope_hi <= 0.0 {
                    certified(gb)
                } else {
                    Verdict::Split(bd.fastest)
                }
            }
            Guard::Current(c) => {
                // The box the current stays in: |i| between its distance and its far corner.
                let d = c.comps[0].bounds(a, b, true, true);
                let q = c.comps[1].bounds(a, b, true, true);
                let dist = |lo: f64, hi: f64| {
                    if lo > 0.0 {
                        lo
                    } else if hi < 0.0 {
                        -hi
                    } else {
                        0.0
                    }
                };
                let (dd, dq) = (dist(d.lo, d.hi), dist(q.lo, q.hi));
                let near2 = dd * dd + dq * dq;
                let far2 = d.lo.abs().max(d.hi.abs()).powi(2) + q.lo.abs().max(q.hi.abs()).powi(2);
                if (c.sign > 0.0 && near2 >= c.r2) || (c.sign < 0.0 && far2 <= c.r2) {
                    return Verdict::Clear;
                }
                // d|i|^2/dt = 2 (i_d i_d' + i_q i_q') of one sign: a single crossing.
                let pd = interval_product((d.lo, d.hi), (d.slope_lo, d.slope_hi));
                let pq = interval_product((q.lo, q.hi), (q.slope_lo, q.slope_hi));
                let rate_hi = if c.sign > 0.0 {
                    pd.1 + pq.1
                } else {
                    -(pd.0 + pq.0)
                };
                if rate_hi <= 0.0 {
                    return certified(gb);
                }
                let (expanded, slack) = c.expanded();
                let e = expanded.bounds(a, b, false, true);
                if e.lo - slack >= 0.0 {
                    Verdict::Clear
                } else if slack == 0.0 && (e.curv_hi <= 0.0 || e.slope_hi <= 0.0) {
                    certified(gb)
                } else {
                    Verdict::Split(d.fastest.max(q.fastest).max(e.fastest))
                }
            }
        }
    }

    /// A root in [a, b] (g(a) >= 0 > g(b)) to a few ulps: Newton from whichever end of the
    /// bracket gives the shorter step inside it (an exponential sum is nearly linear on
    /// one side of its root or the other), else bisection (geometric across decades).
    fn root(&self, lam: &[C; MAX_MODES], n: usize, a: &Pt, b: &Pt) -> f64 {
        let (mut lo, mut hi) = (a.t, b.t);
        let (g_lo, mut d_lo) = self.value_and_slope(a);
        let (g_hi, mut d_hi) = self.value_and_slope(b);
        let (mut g_lo, mut g_hi) = (g_lo.max(0.0), g_hi);
        if g_lo == 0.0 {
            return lo;
        }
        for _ in 0..100 {
            let ulp = f64::EPSILON * hi.abs().max(f64::MIN_POSITIVE);
            if hi - lo <= 4.0 * ulp {
                break;
            }
            let from_lo = lo - g_lo / d_lo;
            let from_hi = hi - g_hi / d_hi;
            let inside = |x: f64| x > lo && x < hi;
            let x = match (inside(from_lo), inside(from_hi)) {
                (true, true) => {
                    if from_lo - lo <= hi - from_hi {
                        from_lo
                    } else {
                        from_hi
                    }
                }
                (true, false) => from_lo,
                (false, true) => from_hi,
                (false, false) => {
                    if lo > 0.0 && hi > 16.0 * lo {
                        (lo * hi).sqrt()
                    } else {
                        0.5 * (lo + hi)
                    }
                }
            };
            let p = point(lam, n, x);
            let (g, dg) = self.value_and_slope(&p);
            if g == 0.0 {
                return x;
            }
            // Converged when the step that led here is at rounding level.
            let step = (x - lo).min(hi - x);
            if g > 0.0 {
                lo = x;
                g_lo = g;
                d_lo = dg;
            } else {
                hi = x;
                g_hi = g;
                d_hi = dg;
            }
            if step <= 2.0 * ulp || (g / dg).abs() <= 2.0 * ulp {
                return x;
            }
        }
        hi
    }
}

/// What a segment search found.
pub(crate) enum Found {
    /// No guard fails over the whole segment.
    Clear,
    /// The first guard failure: time and guard index.
    Event(f64, usize),
    /// Not decided within the interval budget.
    Undecided,
}

/// Scratch storage for the search (kept in the cache, so no allocation per step).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Scratch {
    pts: Vec<Pt>,
    stack: Vec<(usize, usize)>,
    /// The guards of the current segment.
    pub guards: Vec<Guard>,
}

/// The first instant in (0, T] where one of `guards` fails, T = p_end.t.
///
/// Intervals are examined left to right. Any root located (a certified single root, or a
/// root of a sign change) becomes the candidate event and clips everything after it; the
/// candidate stands once every interval before it is clear.
pub(crate) fn search(lam: &[C; MAX_MODES], n: usize, p_end: &Pt, scratch: &mut Scratch) -> Found {
    let guards = &scratch.guards;
    let mut active = [false; MAX_ACTIVE];
    let mut any = false;
    for (i, g) in guards.iter().enumerate() {
        let start = g.start();
        if start.is_nan() || start < 0.0 {
            return Found::Event(0.0, i);
        }
        let on = !g.clear_throughout(p_end.t);
        match active.get_mut(i) {
            Some(a) => *a = on,
            None => return Found::Undecided,
        }
        any |= on;
    }
    if !any {
        return Found::Clear;
    }
    let pts = &mut scratch.pts;
    let stack = &mut scratch.stack;
    pts.clear();
    stack.clear();
    pts.push(Pt::zero());
    pts.push(*p_end);
    stack.push((0, 1));
    // (point index, guard) of the earliest root located so far.
    let mut candidate: Option<(usize, usize)> = None;
    let mut examined = 0;
    while let Some((ia, mut ib)) = stack.pop() {
        if let Some((ic, _)) = candidate {
            if pts[ia].t >= pts[ic].t {
                continue;
            }
            if pts[ib].t > pts[ic].t {
                ib = ic;
            }
        }
        examined += 1;
        if examined > MAX_INTERVALS {
            return Found::Undecided;
        }
        let (a, b) = (pts[ia], pts[ib]);
        let h = b.t - a.t;
        let tiny = h <= 16.0 * f64::EPSILON * b.t.abs();
        let mut split: Option<f64> = None;
        let mut earliest: Option<(f64, usize)> = None;
        for (i, g) in guards.iter().enumerate() {
            if !active[i] {
                continue;
            }
            let gb = g.value(&b);
            match g.judge(&a, &b, gb) {
                Verdict::Clear => continue,
                Verdict::Root => {}
                Verdict::Split(rate) => {
                    split = Some(split.map_or(rate, |s: f64| s.max(rate)));
                    if gb >= 0.0 {
                        continue;
                    }
                    // A sign change: some root lies in (a, b]; it may not be the first.
                }
            }
            let t = g.root(lam, n, &a, &b);
            if !matches!(earliest, Some((te, _)) if te <= t) {
                earliest = Some((t, i));
            }
        }
        if let Some((t, i)) = earliest {
            let better = match candidate {
                Some((ic, _)) => t < pts[ic].t,
                None => true,
            };
            if better {
                let ic = pts.len();
                pts.push(if t == b.t { b } else { point(lam, n, t) });
                candidate = Some((ic, i));
            }
        }
        let Some(rate) = split else {
            // Every guard is clear on [a, b] or has its single root there.
            continue;
        };
        if tiny {
            continue;
        }
        if let Some((ic, _)) = candidate {
            let tc = pts[ic].t;
            if tc < b.t {
                // Look again at the part before the candidate.
                if tc > a.t {
                    stack.push((ia, ic));
                }
                continue;
            }
        }
        // At the fastest range-bounded mode's scale from a (then growing geometrically),
        // so that its transient gets chord intervals; or in half.
        let mut c = if rate > 0.0 {
            a.t + (2.0 / rate.sqrt()).max(8.0 * a.t)
        } else {
            a.t + 0.5 * h
        };
        if c.is_nan() || c >= a.t + 0.5 * h {
            c = a.t + 0.5 * h;
        }
        let ic = pts.len();
        pts.push(point(lam, n, c));
        stack.push((ic, ib));
        stack.push((ia, ic));
    }
    match candidate {
        Some((ic, i)) => Found::Event(pts[ic].t, i),
        None => Found::Clear,
    }
}

/// Guards of a Seed linear mode as affine functions of the state (the same functions as
/// `Drive::mode_margin`, written out), up to two.
pub(crate) fn mode_guards(d: &Drive, mode: Mode) -> ([([f64; 4], f64); 2], usize) {
    let (kp, ki) = (d.kp, d.ki);
    let iq_ref = d.i_ref[1];
    // v_q* = kp (i_q* - i_q) + ki z_q.
    let fv = [0.0, -kp, 0.0, ki];
    let fv0 = kp * iq_ref;
    let neg = |f: [f64; 4]| [-f[0], -f[1], -f[2], -f[3]];
    let scale = |f: [f64; 4], s: f64| [f[0] * s, f[1] * s, f[2] * s, f[3] * s];
    let none = ([0.0; 4], 0.0);
    match mode {
        Mode::Inside => (
            [
                (neg(fv), d.v_lim + d.eps_v - fv0),
                (fv, d.v_lim + d.eps_v + fv0),
            ],
            2,
        ),
        Mode::Outside { upper, frozen } => {
            let u = if upper { 1.0 } else { -1.0 };
            let radial = (scale(fv, u), u * fv0 - d.v_lim + d.eps_v);
            if d.aw {
                // e.u = u (i_q* - i_q).
                let s = if frozen { 1.0 } else { -1.0 };
                let aw = ([0.0, -u * s, 0.0, 0.0], u * s * iq_ref + d.eps_i);
                ([radial, aw], 2)
            } else {
                ([radial, none], 1)
            }
        }
        Mode::Sliding { upper } => {
            let u = if upper { 1.0 } else { -1.0 };
            // ga = u di_q/dt with v_q = u v_lim.
            let fa = [-u * d.w_e, -u * d.r / d.l, 0.0, 0.0];
            let fa0 = (d.v_lim - u * d.w_e * d.psi) / d.l;
            // gb = ki u (i_q* - i_q) - kp ga.
            let fb = [-kp * fa[0], -ki * u - kp * fa[1], 0.0, 0.0];
            let fb0 = ki * u * iq_ref - kp * fa0;
            ([(fa, fa0 + d.eps_a), (fb, fb0 + d.eps_b)], 2)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::expm::{expm, Segment};
    use crate::params::{Inputs, Params};
    use crate::types::{M5, V5};

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    const CLAMP_MODES: [Mode; 6] = [
        Mode::Outside {
            upper: true,
            frozen: false,
        },
        Mode::Outside {
            upper: true,
            frozen: true,
        },
        Mode::Outside {
            upper: false,
            frozen: false,
        },
        Mode::Outside {
            upper: false,
            frozen: true,
        },
        Mode::Sliding { upper: true },
        Mode::Sliding { upper: false },
    ];

    fn traj_of(d: &Drive, mode: Mode, x: &V4) -> Traj {
        match mode {
            Mode::Inside => InsideEig::new(d).unwrap().traj(d, x),
            _ => CoreEig::new(d).unwrap().traj(d, mode, x),
        }
    }

    /// (T_ref, w_rotor, v_dc): standstill, low and high speed, regeneration, idle, deep clamp.
    const CASES: [(f64, f64, f64); 6] = [
        (250.0, 180.0, 300.0),
        (100.0, 0.0, 300.0),
        (-400.0, 110.0, 160.0),
        (0.0, 50.0, 150.0),
        (400.0, 300.0, 20.0),
        (37.0, -90.0, 175.0),
    ];

    /// The closed forms against the matrix exponential of the augmented system (an
    /// independent method): state and the three power integrals, every linear Seed mode,
    /// from microseconds to a second.
    #[test]
    fn closed_forms_match_the_matrix_exponential() {
        let p = Params::default();
        let mut seed = 7;
        let mut q_i2 = M5::zeros();
        q_i2[(0, 0)] = 1.0;
        q_i2[(1, 1)] = 1.0;
        let mut worst: f64 = 0.0;
        for (t_ref, w, v_dc) in CASES {
            let inputs = Inputs {
                t_ref,
                w_rotor: w,
                v_dc,
            };
            for _ in 0..4 {
                let x = V4::new(
                    300.0 * (lcg(&mut seed) - 0.5),
                    300.0 * (lcg(&mut seed) - 0.5),
                    0.2 * (lcg(&mut seed) - 0.5),
                    0.2 * (lcg(&mut seed) - 0.5),
                );
                let d = Drive::new(&p, &inputs, &x);
                for mode in std::iter::once(Mode::Inside).chain(CLAMP_MODES) {
                    let traj = traj_of(&d, mode, &x);
                    let (m, q_vi) = d.linear_system(mode);
                    let y0 = V5::new(x[0], x[1], x[2], x[3], 1.0);
                    for t in [3e-7, 4e-6, 1e-4, 3e-3, 0.1, 1.0] {
                        let pt = point(&traj.lam, traj.n, t);
                        let got = traj.state(&pt);
                        let want = expm(&m, t).unwrap() * y0;
                        let scale =
                            1.0 + x.norm() + V4::new(want[0], want[1], want[2], want[3]).norm();
                        for k in 0..4 {
                            let e = (got[k] - want[k]).abs() / scale;
                            worst = worst.max(e);
                            assert!(
                                e < 1e-10,
                                "{mode:?} t = {t}: x[{k}] {} vs {}",
                                got[k],
                                want[k]
                            );
                        }
                        let mut seg = Segment::empty();
                        seg.build(&m, &q_i2, &q_vi, t).unwrap();
                        let (i2, vi, iq) = traj.integrals(&pt);
                        let (i2e, vie, iqe) = seg.integrals(&y0);
                        let scale_i = (1.0 + x[0].hypot(x[1]) + want[0].hypot(want[1])).powi(2) * t;
                        let scale_v = scale_i * (1.0 + v_dc + p.kp * 300.0);
                        for (a, b, s) in [
                            (i2, i2e, scale_i),
                            (vi, vie, scale_v),
                            (iq, iqe, scale_i.sqrt() * t.sqrt()),
                        ] {
                            assert!((a - b).abs() <= 1e-10 * s, "{mode:?} t = {t}: {a} vs {b}");
                        }
                    }
                }
            }
        }
        println!("largest state difference {worst:.1e}");
    }

    /// The guards written out for the closed forms are Drive::mode_margin.
    #[test]
    fn guards_are_the_mode_margins() {
        let p = Params::default();
        let mut seed = 11;
        for (t_ref, w, v_dc) in CASES {
            let inputs = Inputs {
                t_ref,
                w_rotor: w,
                v_dc,
            };
            for _ in 0..8 {
                let x = V4::new(
                    300.0 * (lcg(&mut seed) - 0.5),
                    300.0 * (lcg(&mut seed) - 0.5),
                    0.4 * (lcg(&mut seed) - 0.5),
                    0.4 * (lcg(&mut seed) - 0.5),
                );
                let d = Drive::new(&p, &inputs, &x);
                for mode in std::iter::once(Mode::Inside).chain(CLAMP_MODES) {
                    let traj = traj_of(&d, mode, &x);
                    let (lin, n) = mode_guards(&d, mode);
                    let margin = lin[..n]
                        .iter()
                        .map(|(f, f0)| Guard::linear(&traj, *f, *f0).value(&Pt::zero()))
                        .fold(f64::INFINITY, f64::min);
                    let want = d.mode_margin(mode, &x);
                    let scale = d.v_lim + d.kp * 300.0 + d.ki * 0.4 + (d.kp + d.ki) * d.v_lim / d.l;
                    assert!(
                        (margin - want).abs() <= 1e-13 * scale,
                        "{mode:?}: {margin} vs {want}"
                    );
                }
            }
        }
    }

    /// The search never misses a guard failure: against a dense sampling (log-spaced from
    /// 1e-10 s and uniform) of every guard, over random states near the limits, idle
    /// currents near the threshold, and segment lengths from 1 us to 1 s. The event it
    /// reports is a root of its guard.
    #[test]
    fn search_finds_the_first_switch_that_dense_sampling_sees() {
        let p = Params::default();
        let mut seed = 2024;
        let mut scratch = Scratch::default();
        let (mut events, mut undecided, mut total) = (0, 0, 0);
        let mut by_guard = [0; 3];
        let mut by_mode = [0; 7];
        for case in 0..600 {
            let (t_ref, w, v_dc) = CASES[case % CASES.len()];
            let (inputs, x) = if case % 2 == 0 {
                // Generic: random currents, integrators putting v* within +-20 % of the limit
                // (or an idle loop near rest, every fifth case).
                let t_ref = if case % 5 == 0 { 0.0 } else { t_ref };
                let inputs = Inputs {
                    t_ref,
                    w_rotor: w,
                    v_dc,
                };
                let idle = t_ref == 0.0;
                let i_amp = if idle { 0.4 } else { 300.0 };
                let mut x: V4 = V4::new(
                    i_amp * (lcg(&mut seed) - 0.5),
                    i_amp * (lcg(&mut seed) - 0.5),
                    0.0,
                    0.0,
                );
                let d0 = Drive::new(&p, &inputs, &x);
                let e = d0.error(&x);
                let sign = if lcg(&mut seed) < 0.5 { 1.0 } else { -1.0 };
                let target = d0.v_lim * (0.8 + 0.4 * lcg(&mut seed)) * sign;
                x[3] = (target - d0.kp * e[1]) / d0.ki;
                x[2] = (d0.v_lim * 0.3 * (lcg(&mut seed) - 0.5) - d0.kp * e[0]) / d0.ki;
                if idle {
                    x[2] *= 1e-3;
                    x[3] *= 1e-3;
                }
                (inputs, x)
            } else {
                // Near a converged clamp: the speed puts the back-EMF close to the bus, the
                // current's rate on the clamp is small (either sign), the request beyond it.
                let u = if lcg(&mut seed) < 0.5 { 1.0 } else { -1.0 };
                let n = f64::from(p.pole_pairs);
                let r = p.phase_resistance();
                let l = p.inductance;
                let i_q0 = u * 150.0 * lcg(&mut seed);
                let i_d = 2.0 * (lcg(&mut seed) - 0.5);
                let we = (u * v_dc - r * i_q0) / p.psi_f;
                let delta = 0.02 * (lcg(&mut seed) - 0.3);
                let i_q = i_q0 - u * delta - (we * l * i_d) / r;
                let rate = r * delta / l;
                let margin = 0.5 * (lcg(&mut seed) - 0.2);
                let iq_ref = i_q + u * (p.kp * rate.max(0.0) / p.ki + margin);
                let t_ref = iq_ref * p.torque_constant();
                let inputs = Inputs {
                    t_ref,
                    w_rotor: we / n,
                    v_dc,
                };
                let d0 = Drive::new(&p, &inputs, &V4::new(i_d, i_q, 0.0, 0.0));
                let e = d0.error(&V4::new(i_d, i_q, 0.0, 0.0));
                let vq = u * d0.v_lim * (1.0 + 1e-3 * (lcg(&mut seed) - 0.2));
                let z_q = (vq - d0.kp * e[1]) / d0.ki;
                let z_d = (0.5 * d0.v_lim * (lcg(&mut seed) - 0.5) - d0.kp * e[0]) / d0.ki;
                (inputs, V4::new(i_d, i_q, z_d, z_q))
            };
            let d = Drive::new(&p, &inputs, &x);
            // Every mode whose guards hold at x (the search does not care how x was reached).
            for mode in std::iter::once(Mode::Inside).chain(CLAMP_MODES) {
                let traj = traj_of(&d, mode, &x);
                let (lin, n) = mode_guards(&d, mode);
                scratch.guards.clear();
                for (f, f0) in &lin[..n] {
                    scratch.guards.push(Guard::linear(&traj, *f, *f0));
                }
                let modulating = d.modulating(&x);
                if !d.always_modulating {
                    let thr2 = d.i_threshold * d.i_threshold;
                    let sign = if modulating { 1.0 } else { -1.0 };
                    scratch
                        .guards
                        .push(Guard::current_squared(&traj, sign, thr2));
                }
                if scratch.guards.iter().any(|g| g.start() < 0.0) {
                    continue;
                }
                let t_end = [1e-6, 1e-3, 0.1, 1.0][(case / 2 + total) % 4];
                let p_end = point(&traj.lam, traj.n, t_end);
                let found = search(&traj.lam, traj.n, &p_end, &mut scratch);
                if let Some(c) = by_mode.get_mut(crate::drive::Drive::linear_index(mode)) {
                    *c += 1;
                }
                total += 1;
                let limit = match found {
                    Found::Undecided => {
                        undecided += 1;
                        continue;
                    }
                    Found::Clear => t_end,
                    Found::Event(t, i) => {
                        events += 1;
                        if let Some(c) = by_guard.get_mut(i) {
                            *c += 1;
                        }
                        let g = &scratch.guards[i];
                        let v = g.value(&point(&traj.lam, traj.n, t));
                        let scale = g.start().abs() + d.v_lim + 1e3;
                        assert!(
                            v.abs() <= 1e-6 * scale,
                            "case {case}: guard {i} = {v} at its event {t}"
                        );
                        t
                    }
                };
                // Dense sampling strictly before the reported instant.
                let n_log = 2000;
                let n_lin = 2000;
                for j in 0..n_log + n_lin {
                    let t = if j < n_log {
                        1e-10 * (limit / 1e-10).max(1.0).powf(j as f64 / n_log as f64)
                    } else {
                        limit * (j - n_log) as f64 / n_lin as f64
                    };
                    if t >= limit * (1.0 - 1e-9) {
                        continue;
                    }
                    let pt = point(&traj.lam, traj.n, t);
                    for (i, g) in scratch.guards.iter().enumerate() {
                        let v = g.value(&pt);
                        let tol = 1e-9 * (g.start().abs() + d.v_lim);
                        assert!(
                            v >= -tol,
                            "case {case} {mode:?}: guard {i} = {v} at t = {t} before the reported {limit} ({inputs:?}, {x:?})"
                        );
                    }
                }
            }
        }
        println!("{total} segments (by mode {by_mode:?}): {events} events (by guard {by_guard:?}), {undecided} undecided");
        assert!(undecided * 100 <= total, "{undecided} of {total} undecided");
        assert!(
            by_guard.iter().all(|&n| n >= 10),
            "every guard should fail: {by_guard:?}"
        );
        assert!(
            by_mode.iter().all(|&n| n >= 10),
            "every mode should be searched: {by_mode:?}"
        );
    }
}
