//! Snapshots of a whole system (fmi2GetFMUstate of every instance plus the master's
//! buffers and time), and their bytes.

use crate::system::System;

impl System {
    /// Snapshot of the whole system between two steps: fmi2GetFMUstate of every instance,
    /// the connection outputs the master last read from it, and `time`. (The input buffers
    /// are not state: each component's inputs are rewritten from those outputs before it
    /// steps.) Free it with `free_state`.
    pub fn get_state(&self) -> Result<SystemState, String> {
        let mut state = SystemState {
            time: self.time,
            components: Vec::new(),
        };
        for c in &self.components {
            match c.fmu.get_fmu_state() {
                Ok(s) => state.components.push(ComponentState {
                    fmu: s,
                    real_out: c.real_out_values.clone(),
                    bool_out: c.bool_out_values.clone(),
                }),
                Err(e) => {
                    self.free_state(state);
                    return Err(format!("{}: {e}", c.name));
                }
            }
        }
        Ok(state)
    }

    /// Restores a state taken from (or deserialized into) this system; it stays valid.
    pub fn set_state(&mut self, state: &SystemState) -> Result<(), String> {
        if state.components.len() != self.components.len() {
            return Err("the state belongs to another system".into());
        }
        for (c, s) in self.components.iter_mut().zip(&state.components) {
            c.fmu
                .set_fmu_state(&s.fmu)
                .map_err(|e| format!("{}: {e}", c.name))?;
            c.real_out_values.clone_from(&s.real_out);
            c.bool_out_values.clone_from(&s.bool_out);
            c.bool_in_sent = None;
        }
        self.time = state.time;
        Ok(())
    }

    /// Frees the FMU states (fmi2FreeFMUstate).
    pub fn free_state(&self, state: SystemState) {
        for (c, s) in self.components.iter().zip(state.components) {
            let _ = c.fmu.free_fmu_state(s.fmu);
        }
    }

    /// The state as bytes (fmi2SerializeFMUstate of each instance, with the master's time
    /// and buffers): little-endian `time`, then per instance `len, bytes, n_real, reals,
    /// n_bool, bools` (lengths u64, reals f64, bools u8).
    pub fn serialize_state(&self, state: &SystemState) -> Result<Vec<u8>, String> {
        let mut out = state.time.to_le_bytes().to_vec();
        for (c, s) in self.components.iter().zip(&state.components) {
            let bytes = c
                .fmu
                .serialize_fmu_state(&s.fmu)
                .map_err(|e| format!("{}: {e}", c.name))?;
            out.extend((bytes.len() as u64).to_le_bytes());
            out.extend(bytes);
            out.extend((s.real_out.len() as u64).to_le_bytes());
            s.real_out.iter().for_each(|x| out.extend(x.to_le_bytes()));
            out.extend((s.bool_out.len() as u64).to_le_bytes());
            out.extend(s.bool_out.iter().map(|&b| b as u8));
        }
        Ok(out)
    }

    /// Rebuilds a state from `serialize_state` bytes of this system or of another one
    /// loaded from the same SSP (fmi2DeSerializeFMUstate); restore it with `set_state`.
    pub fn deserialize_state(&self, bytes: &[u8]) -> Result<SystemState, String> {
        let mut rest = bytes;
        let mut take = |n: usize| -> Result<&[u8], String> {
            if rest.len() < n {
                return Err("truncated system state".into());
            }
            let (head, tail) = rest.split_at(n);
            rest = tail;
            Ok(head)
        };
        let word = |b: &[u8]| u64::from_le_bytes(b.try_into().expect("8 bytes"));
        let time = f64::from_bits(word(take(8)?));
        let mut state = SystemState {
            time,
            components: Vec::new(),
        };
        for c in &self.components {
            let parsed = (|| {
                let n = word(take(8)?) as usize;
                let fmu_bytes = take(n)?;
                let n = word(take(8)?) as usize;
                let real_out: Vec<f64> = take(n.saturating_mul(8))?
                    .chunks_exact(8)
                    .map(|b| f64::from_bits(word(b)))
                    .collect();
                let n = word(take(8)?) as usize;
                let bool_out: Vec<bool> = take(n)?.iter().map(|&b| b != 0).collect();
                if real_out.len() != c.real_out.len() || bool_out.len() != c.bool_out.len() {
                    return Err("its buffers do not fit this system".to_string());
                }
                let fmu = c
                    .fmu
                    .deserialize_fmu_state(fmu_bytes)
                    .map_err(|e| e.to_string())?;
                Ok(ComponentState {
                    fmu,
                    real_out,
                    bool_out,
                })
            })();
            match parsed {
                Ok(s) => state.components.push(s),
                Err(e) => {
                    self.free_state(state);
                    return Err(format!("{}: {e}", c.name));
                }
            }
        }
        Ok(state)
    }
}

/// A snapshot of a whole system (`System::get_state`). The FMU states belong to the
/// instances of the system that made them: restore it there, and free it with
/// `System::free_state` (dropped, they stay allocated inside the FMUs).
pub struct SystemState {
    pub time: f64,
    components: Vec<ComponentState>,
}

struct ComponentState {
    fmu: fmi_import::FmuState,
    real_out: Vec<f64>,
    bool_out: Vec<bool>,
}
