//! The energy accounting: each group's terms summed over a system's cumulative outputs, the
//! supply, and the balance's residual.

use super::*;
use crate::system::System;

impl EnergyGroup {
    /// The group's value in J.
    pub fn value(&self, system: &System) -> Result<f64, String> {
        Terms(self.terms).sum(system)
    }
}

/// A list of terms and its summation rule.
struct Terms(&'static [Term]);

impl Terms {
    /// Sums the terms in order, except that a run of the same variable over sibling
    /// instances (`motor_1`, `motor_2`) is summed first: (m1.copper + m2.copper) +
    /// (m1.friction + m2.friction), the association the numbers have always had.
    fn sum(&self, system: &System) -> Result<f64, String> {
        let read = |t: &Term| -> Result<f64, String> {
            let v = if t.required {
                system.real(t.variable)?
            } else {
                system.real_or_zero(t.variable)
            };
            Ok(if t.sign < 0 { -v } else { v })
        };
        let mut total: Option<f64> = None;
        let mut k = 0;
        while k < self.0.len() {
            let mut partial = read(&self.0[k])?;
            let mut j = k + 1;
            while j < self.0.len() && siblings(self.0[k].variable, self.0[j].variable) {
                partial += read(&self.0[j])?;
                j += 1;
            }
            total = Some(total.map_or(partial, |t| t + partial));
            k = j;
        }
        Ok(total.unwrap_or(0.0))
    }
}

/// The same variable of two instances of one family (`motor_1.x`, `motor_2.x`).
pub(super) fn siblings(a: &str, b: &str) -> bool {
    fn family(q: &str) -> Option<(&str, &str)> {
        q.split_once('.').map(|(inst, var)| {
            let stem = inst.trim_end_matches(|c: char| c.is_ascii_digit());
            (stem.strip_suffix('_').unwrap_or(stem), var)
        })
    }
    family(a).is_some() && family(a) == family(b)
}

/// Energy groups in J, in [`DEFINITION`]'s order, by key.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Energies(pub Vec<(&'static str, f64)>);

impl Energies {
    pub fn groups(&self) -> &[(&'static str, f64)] {
        &self.0
    }

    /// The group `key` (0 if the definition has no such group).
    pub fn get(&self, key: &str) -> f64 {
        self.0.iter().find(|(k, _)| *k == key).map_or(0.0, |g| g.1)
    }
}

/// The supply and how well the groups account for it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balance {
    pub e_nom: f64,
    pub e_ocv: f64,
    /// (e_ocv - in-balance groups - stored terms) / e_ocv.
    pub residual: f64,
}

/// Energy groups and the balance from the instances' cumulative outputs.
pub fn energies(system: &System) -> Result<(Energies, Balance), String> {
    let d = &DEFINITION;
    let e_nom = system.real(d.supply.nominal)?;
    let e_ocv = system.real(d.supply.ocv)?;
    let mut groups = Vec::with_capacity(d.energy_groups.len());
    let mut accounted: Option<f64> = None;
    for g in d.energy_groups {
        let v = g.value(system)?;
        if g.in_balance {
            accounted = Some(accounted.map_or(v, |a| a + v));
        }
        groups.push((g.key, v));
    }
    let accounted = accounted.unwrap_or(0.0) + Terms(d.stored_terms).sum(system)?;
    let residual = if e_ocv != 0.0 {
        (e_ocv - accounted) / e_ocv
    } else {
        0.0
    };
    Ok((
        Energies(groups),
        Balance {
            e_nom,
            e_ocv,
            residual,
        },
    ))
}
