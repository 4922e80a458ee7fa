//! FMU states: the store of snapshots handed out by handle, their serialization, and the
//! checks a restored state gets before it is accepted.

use super::*;

impl<M: Model> Instance<M> {
    /// Stores a copy of the whole state; returns its handle (an address owned by the instance).
    /// With `into` naming an existing handle, that state is overwritten.
    pub fn get_fmu_state(&mut self, into: Option<usize>) -> Result<usize, Status> {
        self.check("fmi2GetFMUstate", GET_STATE)?;
        if let Some(handle) = into {
            match self.states.get_mut(&handle) {
                Some(state) => {
                    **state = self.s.clone();
                    // A blob measured by fmi2SerializedFMUstateSize is now stale.
                    self.serialized = None;
                    return Ok(handle);
                }
                None => {
                    return Err(self.error(&format!(
                        "fmi2GetFMUstate: *FMUstate = {handle:#x} is not a state of this instance (pass NULL for a new one)"
                    )))
                }
            }
        }
        Ok(self.adopt(Box::new(self.s.clone())))
    }

    pub(super) fn adopt(&mut self, state: Box<Snapshot<M>>) -> usize {
        let handle = &*state as *const Snapshot<M> as usize;
        self.states.insert(handle, state);
        handle
    }

    pub(super) fn state_of(&self, call: &str, handle: usize) -> Result<&Snapshot<M>, Status> {
        self.states.get(&handle).map(|b| &**b).ok_or_else(|| {
            self.error(&format!(
                "{call}: FMUstate {handle:#x} was not created by this instance or was freed"
            ))
        })
    }

    pub fn set_fmu_state(&mut self, handle: usize) -> Status {
        if let Err(s) = self.check("fmi2SetFMUstate", SET_STATE) {
            return s;
        }
        match self.state_of("fmi2SetFMUstate", handle) {
            Ok(state) => {
                self.s = state.clone();
                self.invalidate_outputs();
                Status::Ok
            }
            Err(s) => s,
        }
    }

    pub fn free_fmu_state(&mut self, handle: usize) -> Status {
        if let Err(s) = self.check("fmi2FreeFMUstate", ANY_BUT_FATAL) {
            return s;
        }
        if self.states.remove(&handle).is_none() {
            return self.error(&format!("fmi2FreeFMUstate: FMUstate {handle:#x} was not created by this instance or was freed"));
        }
        // A new state may get this address: never serve it the freed state's blob.
        self.serialized = None;
        Status::Ok
    }

    pub(super) fn encode_state(&self, call: &str, handle: usize) -> Result<Vec<u8>, Status> {
        let state = self.state_of(call, handle)?;
        blob::encode(M::INFO.guid, state).map_err(|msg| self.error(&format!("{call}: {msg}")))
    }

    pub fn serialized_size(&mut self, handle: usize) -> Result<usize, Status> {
        self.check("fmi2SerializedFMUstateSize", GET_STATE)?;
        let bytes = self.encode_state("fmi2SerializedFMUstateSize", handle)?;
        let len = bytes.len();
        self.serialized = Some((handle, bytes));
        Ok(len)
    }

    pub fn serialize(&mut self, handle: usize, out: &mut [u8]) -> Status {
        if let Err(s) = self.check("fmi2SerializeFMUstate", GET_STATE) {
            return s;
        }
        let bytes = match self.serialized.take() {
            Some((h, bytes)) if h == handle && self.states.contains_key(&handle) => bytes,
            _ => match self.encode_state("fmi2SerializeFMUstate", handle) {
                Ok(b) => b,
                Err(s) => return s,
            },
        };
        if out.len() != bytes.len() {
            return self.error(&format!(
                "fmi2SerializeFMUstate: size = {} but this state serializes to {} bytes (ask fmi2SerializedFMUstateSize)",
                out.len(),
                bytes.len()
            ));
        }
        out.copy_from_slice(&bytes);
        Status::Ok
    }

    /// Decodes a serialized state; with `into` naming a state of this instance, that state is
    /// overwritten (as fmi2GetFMUstate does), otherwise a new one is created.
    pub fn deserialize(&mut self, bytes: &[u8], into: Option<usize>) -> Result<usize, Status> {
        self.check("fmi2DeSerializeFMUstate", SET_STATE)?;
        let state = blob::decode::<Snapshot<M>>(M::INFO.guid, bytes)
            .and_then(|state| validate_restored(&state).map(|()| state))
            .map_err(|msg| self.error(&format!("fmi2DeSerializeFMUstate: {msg}")))?;
        if let Some(existing) = into.and_then(|h| self.states.get_mut(&h)) {
            **existing = state;
            self.serialized = None;
            return Ok(into.unwrap_or_default());
        }
        Ok(self.adopt(Box::new(state)))
    }
}

/// The checks a restored FMU state gets before it is accepted, the same a set value gets:
/// the runtime's own fields consistent, every number finite, every parameter and input within
/// its declared range (from the variable table), then the model's own invariants. A blob
/// edited by hand, written by another version or assembled by a tool passes the checksum;
/// this is what keeps it from breaking the model. The message names the field.
fn validate_restored<M: Model>(s: &Snapshot<M>) -> Result<(), String> {
    let refuse = |what: String| Err(format!("the FMU state is refused: {what}"));
    if !GET_STATE.contains(s.phase) {
        return refuse(format!(
            "its state '{}' is not one an FMU state can be taken in",
            s.phase.describe()
        ));
    }
    for (name, v) in [
        ("time", s.time),
        ("start_time", s.start_time),
        ("last_successful_time", s.last_successful_time),
    ] {
        if !v.is_finite() {
            return refuse(format!("{name} = {v} is not a finite number"));
        }
    }
    // As fmi2SetupExperiment checks it (an infinite stop time is allowed).
    if s.stop_time
        .is_some_and(|stop| stop.is_nan() || stop < s.start_time)
    {
        return refuse(format!(
            "stop_time = {:?} must be a number >= start_time = {}",
            s.stop_time, s.start_time
        ));
    }
    // (time itself may lie a rounding tolerance before start_time: fmi2DoStep accepts a
    // communication point that close to the previous end.)
    if s.last_successful_time > s.time {
        return refuse(format!(
            "last_successful_time = {} is after time = {}",
            s.last_successful_time, s.time
        ));
    }
    if let Some((path, v)) = crate::finite::first_non_finite(&s.model) {
        return refuse(format!("model.{path} = {v} is not a finite number"));
    }
    if s.terminated != (s.phase == Phase::StepFailed) && s.phase != Phase::Terminated {
        return refuse(format!(
            "terminated = {} does not go with the state '{}'",
            s.terminated,
            s.phase.describe()
        ));
    }
    let before_init = matches!(s.phase, Phase::Instantiated | Phase::InitializationMode);
    if !before_init && s.needs_init {
        return refuse(format!(
            "needs_init = true in the state '{}' (initialized states only)",
            s.phase.describe()
        ));
    }
    // Parameters and inputs only: outputs are recomputed after a restore, and a calculated
    // parameter (rho L / A) may overflow before initialization checks the parameters together.
    check_declared_ranges(&s.model).or_else(refuse)?;
    s.model.validate_restored(!s.needs_init).or_else(refuse)
}

/// Every parameter and input within its declared range (the variable table is the one
/// declaration of single-variable ranges; the models' own checks relate several).
pub(super) fn check_declared_ranges<M: Model>(model: &M) -> Result<(), String> {
    M::variables()
        .iter()
        .filter(|v| v.is_settable())
        .try_for_each(|v| v.check_range(model))
}
