//! The energy a segment adds to each account of the state, from its power integrals.

use crate::drive::Drive;
use crate::params::State;
use crate::types::N_POWERS;

/// Energy increments of one step, added to the state only if the step succeeds.
#[derive(Clone, Debug, Default)]
pub(crate) struct Energies {
    dc: f64,
    shaft: f64,
    copper: f64,
    friction: f64,
    conduction: f64,
    switching: f64,
    cable: f64,
}

impl Energies {
    /// Add one segment of length tau given int |i|^2, int v.i, int i_q, int |i|.
    pub(crate) fn add(&mut self, d: &Drive, modulating: bool, tau: f64, q: [f64; N_POWERS]) {
        let [i2, vi, iq, iabs] = q;
        let conduction = 1.5 * d.r_on * i2;
        let switching = if modulating {
            match d.sw_per_amp {
                Some(k) => k * iabs,
                None => d.p_sw * tau,
            }
        } else {
            0.0
        };
        self.copper += 1.5 * d.r_s * i2;
        self.cable += 1.5 * d.r_cable * i2;
        self.conduction += conduction;
        self.switching += switching;
        self.friction += d.b_m * d.w_m * d.w_m * tau;
        self.shaft += d.w_m * (d.k_t * iq - d.b_m * d.w_m * tau);
        self.dc += 1.5 * vi + conduction + switching;
    }

    pub(crate) fn is_finite(&self) -> bool {
        [
            self.dc,
            self.shaft,
            self.copper,
            self.friction,
            self.conduction,
            self.switching,
            self.cable,
        ]
        .iter()
        .all(|v| v.is_finite())
    }

    pub(crate) fn add_to(&self, s: &mut State) {
        s.e_dc += self.dc;
        s.e_shaft += self.shaft;
        s.e_loss_copper += self.copper;
        s.e_loss_friction += self.friction;
        s.e_loss_conduction += self.conduction;
        s.e_loss_switching += self.switching;
        s.e_loss_cable += self.cable;
    }
}
