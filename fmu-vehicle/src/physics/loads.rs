//! The rolling resistance's load term F_zf^beta + F_zr^beta as a polynomial in the acceleration
//! (the vehicle's hot spot), and the cache that builds it once per (parameters, grade).

use super::Params;

/// Where the weight transfer is within this fraction of each axle's static load, the load
/// term comes from its binomial series instead of `powf` (the vehicle's hot spot: the
/// implicit acceleration needs F_z^beta at every Newton iteration of every RK4 stage).
/// For the Mamba that covers |a| <= 1.4 m/s^2 on the flat.
const BINOMIAL_RANGE: f64 = 0.05;
/// Terms of the series: the first one left out is below |C(beta, 12)| 0.05^12 ~ 1e-18 of
/// the value, under rounding.
const BINOMIAL_TERMS: usize = 12;

/// c[0] + c[1] a + ... + c[11] a^11 by Estrin's scheme: pairs c[2i] + c[2i+1] a, then pairs
/// of those with a^2, then with a^4 and a^8. Four dependent multiply-adds where Horner's rule
/// chains twelve; the load term is evaluated at every Newton iteration of every RK4 stage,
/// and that chain's latency was the vehicle's largest single cost.
fn estrin(c: &[f64; BINOMIAL_TERMS], a: f64) -> f64 {
    let a2 = a * a;
    let a4 = a2 * a2;
    let pair = |i: usize| c[i] + c[i + 1] * a;
    let quad = |i: usize| pair(i) + pair(i + 2) * a2;
    (quad(0) + quad(4) * a4) + quad(8) * (a4 * a4)
}

/// The rolling resistance's load term F_zf^beta + F_zr^beta as a function of the
/// acceleration at one grade: the axle loads are linear in a (weight transfer), so around
/// the static loads F0 (a = 0) each term is F0^beta (1 + x)^beta with x = -/+ c a / F0, and
/// the sum is one polynomial in a. Built once per grade (see [`LoadsCache`]).
#[derive(Clone, Debug)]
pub struct AxleLoads {
    pub(super) grade: f64,
    /// Coefficients of the load term in powers of a, of its derivative, and the |a| up to
    /// which they hold.
    poly: [f64; BINOMIAL_TERMS],
    /// (the derivative's, padded with a zero)
    slope_poly: [f64; BINOMIAL_TERMS],
    a_max: f64,
    /// Weight transfer per unit acceleration, dF_zr/da = -dF_zf/da = m h / (f + r), kg.
    transfer: f64,
    /// P^alpha of the tyre pressure.
    pub(super) pressure_factor: f64,
    /// (F_zf, F_zr) at a = 0, N.
    static_loads: (f64, f64),
    /// m g sin(grade), N.
    pub(super) f_grade: f64,
    /// [`Params::m_eq`], kg (a division and the reflected inertias, per Newton solve else).
    pub(super) m_eq: f64,
}

impl AxleLoads {
    pub fn new(p: &Params, grade: f64) -> AxleLoads {
        let (f0, r0) = p.static_loads(grade);
        let transfer = p.m * p.h / (p.f + p.r);
        let mut poly = [0.0; BINOMIAL_TERMS];
        let a_max = if f0 > 0.0 && r0 > 0.0 && transfer > 0.0 {
            let (mut term_f, mut term_r) = (p.load_term(f0), p.load_term(r0));
            let (ratio_f, ratio_r) = (-transfer / f0, transfer / r0);
            let mut binomial = 1.0;
            for (n, q) in poly.iter_mut().enumerate() {
                *q = binomial * (term_f + term_r);
                binomial *= (p.rr_beta - n as f64) / (n + 1) as f64;
                term_f *= ratio_f;
                term_r *= ratio_r;
            }
            BINOMIAL_RANGE * f0.min(r0) / transfer
        } else {
            0.0 // wheel lift or no transfer: powf throughout
        };
        let mut slope_poly = [0.0; BINOMIAL_TERMS];
        for n in 0..BINOMIAL_TERMS - 1 {
            slope_poly[n] = (n + 1) as f64 * poly[n + 1];
        }
        AxleLoads {
            grade,
            poly,
            slope_poly,
            a_max,
            transfer,
            pressure_factor: p.pressure_factor(),
            static_loads: (f0, r0),
            f_grade: p.grade_force(grade),
            m_eq: p.m_eq(),
        }
    }

    /// [`Params::normal_loads`] at this grade, bitwise, without its sine and cosine.
    pub fn normal_loads(&self, p: &Params, a: f64) -> (f64, f64) {
        let transfer = p.weight_transfer(a);
        (
            self.static_loads.0 - transfer,
            self.static_loads.1 + transfer,
        )
    }

    /// The load term at a = 0.
    pub(super) fn static_load_term(&self, p: &Params) -> f64 {
        if self.a_max > 0.0 {
            self.poly[0]
        } else {
            self.load_terms(p, 0.0).0
        }
    }

    /// F_zf^beta + F_zr^beta at acceleration a, and its derivative with respect to a.
    pub fn load_terms(&self, p: &Params, a: f64) -> (f64, f64) {
        if a.abs() < self.a_max {
            return (estrin(&self.poly, a), estrin(&self.slope_poly, a));
        }
        let (f_zf, f_zr) = self.normal_loads(p, a);
        let (load_f, slope_f) = p.load_term_and_slope(f_zf);
        let (load_r, slope_r) = p.load_term_and_slope(f_zr);
        (load_f + load_r, self.transfer * (slope_r - slope_f))
    }
}

/// The [`AxleLoads`] of the last (parameters, grade) asked for: rebuilt only when either
/// changes (on a flat road, once per run), instead of at every step and every output
/// update. Holds no result of its own: a step or an output is the same with a fresh cache.
#[derive(Clone, Debug, Default)]
pub struct LoadsCache(Option<(Params, u64, AxleLoads)>);

impl LoadsCache {
    pub fn get(&mut self, p: &Params, grade: f64) -> &AxleLoads {
        if !matches!(&self.0, Some((q, g, _)) if *g == grade.to_bits() && q == p) {
            self.0 = None;
        }
        let (_, _, loads) = self
            .0
            .get_or_insert_with(|| (p.clone(), grade.to_bits(), AxleLoads::new(p, grade)));
        loads
    }
}
