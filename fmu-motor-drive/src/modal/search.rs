//! The certified search for the first guard failure in a segment.

use super::complex::C;
use super::guard::{Guard, Verdict};
use super::traj::{point, Pt, MAX_MODES};

/// Guards per segment (two of the mode, the threshold and its band).
const MAX_ACTIVE: usize = 4;
/// Intervals examined per segment before the step is handed to the general propagator.
const MAX_INTERVALS: usize = 64;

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
