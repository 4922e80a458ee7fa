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

//!
//! Symbols (short because they are the math's own):
//! - `C`: a complex number; `cj()` the imaginary unit j.
//! - `lam` (s_k in the math), `n`: a trajectory's eigenvalues, one per half mode (a real
//!   eigenvalue, a complex-conjugate pair, or an eigenvalue of the complex Inside system).
//! - `Pt`: every mode's exponential at one instant t: `m(k)` = |e^{s_k t}|, `r(k)` =
//!   e^{j omega_k t}, `f(k)` = e^{s_k t} - 1 (stored as e^{sigma t} - 1, cos - 1, sin so that
//!   nothing cancels at short times); `point` computes one.
//! - `Traj`: one linear mode from its start state in closed form, x(t) = x0 + xl t +
//!   sum_k Re(w_k (e^{s_k t} - 1)), v(t) likewise; `Integrals`: int e^{mu t} for its exponents.
//! - `InsideEig`, `CoreEig`: the eigen-structures (Inside; the clamp core (i_d, i_q, z_d)).
//! - `Term`, `Sum`: a guard g(t) = g0 + c1 t + sum Re(G (e^{mu t} - 1)); `Guard`: affine in
//!   the state (`Linear`) or |i|^2 against the threshold (`Current`), holding while >= 0.
//! - `search` -> `Found`: `Clear` over the segment, the first `Event(t, guard)`, or
//!   `Undecided` (the general propagator takes over).
//!
//! Modules, bottom up: `complex` -> `traj` -> `eig`, `guard` -> `search`.

#![allow(clippy::needless_range_loop)]

mod complex;
mod eig;
mod guard;
mod search;
#[cfg(test)]
mod tests;
mod traj;

pub(crate) use eig::{CoreEig, InsideEig};
pub(crate) use guard::{mode_guards, Guard};
pub(crate) use search::{search, Found, Scratch};
pub(crate) use traj::{point, Traj};
