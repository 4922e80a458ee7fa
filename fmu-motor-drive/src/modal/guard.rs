//! Guards as functions of time along a trajectory, and the bounds that clear an interval
//! of them or certify a single root there.

use super::complex::{cabs, C};
use super::traj::{point, Pt, Traj, MAX_MODES};
use crate::drive::{Drive, Mode};

/// Terms of |i|^2 over 3 modes: 3 single + 6 sums + 6 conjugate sums.
const MAX_TERMS: usize = 15;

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

pub(super) enum Verdict {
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
    pub(super) fn clear_throughout(&self, t_end: f64) -> bool {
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

    pub(super) fn start(&self) -> f64 {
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

    pub(super) fn judge(&self, a: &Pt, b: &Pt, gb: f64) -> Verdict {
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
    pub(super) fn root(&self, lam: &[C; MAX_MODES], n: usize, a: &Pt, b: &Pt) -> f64 {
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
