//! Complex arithmetic the closed forms need beyond nalgebra's `Complex`.

use nalgebra::Complex;

pub(crate) type C = Complex<f64>;

pub(super) fn cj() -> C {
    C::new(0.0, 1.0)
}

/// -j z.
pub(super) fn mul_neg_j(z: C) -> C {
    C::new(z.im, -z.re)
}

/// Principal square root.
pub(super) fn csqrt(z: C) -> C {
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
pub(super) fn cabs(z: C) -> f64 {
    z.norm_sqr().sqrt()
}
