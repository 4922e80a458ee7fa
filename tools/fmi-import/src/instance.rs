//! One FMU instance as the master uses it: every call returns `Result`, a failure carrying
//! what the FMU logged during it.

use crate::error::Error;
use crate::ffi::{Component, FmuState, Library};
use crate::log::{LogCapture, LogLine};
use crate::status::{status_name, DISCARD, ERROR, WARNING};
use fmi_sys::fmi2::{
    fmi2Component, fmi2StatusKind_fmi2LastSuccessfulTime, fmi2StatusKind_fmi2Terminated,
};
use std::ffi::{c_int, CString};
use std::sync::Arc;

/// An error from an FMI call, with what the FMU logged during it.
#[derive(Debug, Clone)]
pub struct CallError {
    pub call: &'static str,
    pub status: u32,
    pub messages: Vec<String>,
}

impl std::fmt::Display for CallError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} returned {}", self.call, status_name(self.status))?;
        if !self.messages.is_empty() {
            write!(f, ": {}", self.messages.join("; "))?;
        }
        Ok(())
    }
}

impl std::error::Error for CallError {}

/// For callers whose own errors are still text.
impl From<CallError> for String {
    fn from(e: CallError) -> String {
        e.to_string()
    }
}

/// One FMU instance; freed on drop.
pub struct Instance {
    component: Component,
    pub name: String,
}

impl Instance {
    /// `resource_uri` is the `file:` URI of the extracted resources/ folder, if any.
    pub fn instantiate(
        lib: &Arc<Library>,
        name: &str,
        guid: &str,
        resource_uri: Option<&str>,
        logging_on: bool,
        echo: bool,
    ) -> Result<Instance, Error> {
        let c_name = CString::new(name).map_err(|_| Error::Nul("instance name"))?;
        let c_guid = CString::new(guid).map_err(|_| Error::Nul("GUID"))?;
        let c_res = resource_uri
            .map(CString::new)
            .transpose()
            .map_err(|_| Error::Nul("resource URI"))?;
        let component =
            Component::instantiate(lib, &c_name, &c_guid, c_res.as_deref(), logging_on, echo)
                .map_err(|lines| Error::Instantiate {
                    name: name.to_string(),
                    path: lib.path.clone(),
                    messages: lines.into_iter().map(|l| l.message).collect(),
                })?;
        Ok(Instance {
            component,
            name: name.to_string(),
        })
    }

    /// The library the instance was made from (its raw [`Api`](crate::Api) included).
    pub fn library(&self) -> &Arc<Library> {
        self.component.library()
    }

    /// The fmi2Component, for calls through the raw [`Api`](crate::Api).
    pub fn raw(&self) -> fmi2Component {
        self.component.raw()
    }

    /// Where the instance's log lines go.
    pub fn log(&self) -> &LogCapture {
        self.component.log()
    }

    /// Log lines captured so far (and clears them).
    pub fn take_log(&self) -> Vec<LogLine> {
        self.log()
            .lines
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default()
    }

    /// Every call's status goes through here; the failure, with its log, is built out of line.
    #[inline]
    fn check(&self, call: &'static str, status: u32) -> Result<u32, CallError> {
        if status <= WARNING {
            Ok(status)
        } else {
            Err(self.failure(call, status))
        }
    }

    #[cold]
    #[inline(never)]
    fn failure(&self, call: &'static str, status: u32) -> CallError {
        CallError {
            call,
            status,
            messages: self.take_log().into_iter().map(|l| l.message).collect(),
        }
    }

    pub fn setup_experiment(&self, start: f64, stop: Option<f64>) -> Result<u32, CallError> {
        let s = self.component.setup_experiment(start, stop);
        self.check("fmi2SetupExperiment", s)
    }

    pub fn enter_initialization_mode(&self) -> Result<u32, CallError> {
        let s = self.component.enter_initialization_mode();
        self.check("fmi2EnterInitializationMode", s)
    }

    pub fn exit_initialization_mode(&self) -> Result<u32, CallError> {
        let s = self.component.exit_initialization_mode();
        self.check("fmi2ExitInitializationMode", s)
    }

    pub fn terminate(&self) -> Result<u32, CallError> {
        let s = self.component.terminate();
        self.check("fmi2Terminate", s)
    }

    pub fn reset(&self) -> Result<u32, CallError> {
        let s = self.component.reset();
        self.check("fmi2Reset", s)
    }

    /// Status of a step: Ok(OK), Ok(DISCARD) when the FMU stopped early, Err otherwise.
    #[inline]
    pub fn do_step(&self, t: f64, h: f64) -> Result<u32, CallError> {
        let s = self.component.do_step(t, h);
        if s == DISCARD {
            return Ok(s);
        }
        self.check("fmi2DoStep", s)
    }

    #[inline]
    pub fn get_real(&self, vrs: &[u32], out: &mut [f64]) -> Result<u32, CallError> {
        let s = self.component.get_real(vrs, out);
        self.check("fmi2GetReal", s)
    }

    #[inline]
    pub fn set_real(&self, vrs: &[u32], values: &[f64]) -> Result<u32, CallError> {
        let s = self.component.set_real(vrs, values);
        self.check("fmi2SetReal", s)
    }

    pub fn get_integer(&self, vrs: &[u32], out: &mut [i32]) -> Result<u32, CallError> {
        let s = self.component.get_integer(vrs, out);
        self.check("fmi2GetInteger", s)
    }

    pub fn set_integer(&self, vrs: &[u32], values: &[i32]) -> Result<u32, CallError> {
        let s = self.component.set_integer(vrs, values);
        self.check("fmi2SetInteger", s)
    }

    #[inline]
    pub fn get_boolean(&self, vrs: &[u32], out: &mut [bool]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), out.len());
        with_buffer(vrs.len(), |raw: &mut [c_int]| {
            let s = self.component.get_boolean(vrs, raw);
            let status = self.check("fmi2GetBoolean", s)?;
            for (o, r) in out.iter_mut().zip(raw.iter()) {
                *o = *r != 0;
            }
            Ok(status)
        })
    }

    /// One fmi2SetBoolean for all values, so the FMU takes all of them or none.
    #[inline]
    pub fn set_boolean(&self, vrs: &[u32], values: &[bool]) -> Result<u32, CallError> {
        assert_eq!(vrs.len(), values.len());
        with_buffer(vrs.len(), |raw: &mut [c_int]| {
            for (r, &b) in raw.iter_mut().zip(values) {
                *r = b as c_int;
            }
            let s = self.component.set_boolean(vrs, raw);
            self.check("fmi2SetBoolean", s)
        })
    }

    pub fn get_string(&self, vr: u32) -> Result<String, CallError> {
        let (s, text) = self.component.get_string(vr);
        self.check("fmi2GetString", s)?;
        Ok(text)
    }

    pub fn set_string(&self, vr: u32, value: &str) -> Result<u32, CallError> {
        let c = CString::new(value).map_err(|_| CallError {
            call: "fmi2SetString",
            status: ERROR,
            messages: vec!["NUL in string".into()],
        })?;
        let s = self.component.set_string(vr, &c);
        self.check("fmi2SetString", s)
    }

    pub fn terminated(&self) -> Result<bool, CallError> {
        let (s, v) = self.component.boolean_status(fmi2StatusKind_fmi2Terminated);
        self.check("fmi2GetBooleanStatus", s)?;
        Ok(v)
    }

    pub fn last_successful_time(&self) -> Result<f64, CallError> {
        let (s, v) = self
            .component
            .real_status(fmi2StatusKind_fmi2LastSuccessfulTime);
        self.check("fmi2GetRealStatus", s)?;
        Ok(v)
    }

    pub fn get_fmu_state(&self) -> Result<FmuState, CallError> {
        let (s, state) = self.component.get_fmu_state();
        self.check("fmi2GetFMUstate", s)?;
        Ok(state)
    }

    pub fn set_fmu_state(&self, state: &FmuState) -> Result<u32, CallError> {
        let s = self.component.set_fmu_state(state);
        self.check("fmi2SetFMUstate", s)
    }

    pub fn free_fmu_state(&self, state: FmuState) -> Result<u32, CallError> {
        let s = self.component.free_fmu_state(state);
        self.check("fmi2FreeFMUstate", s)
    }

    pub fn serialize_fmu_state(&self, state: &FmuState) -> Result<Vec<u8>, CallError> {
        let (s, size) = self.component.serialized_fmu_state_size(state);
        self.check("fmi2SerializedFMUstateSize", s)?;
        let mut bytes = vec![0u8; size];
        let s = self.component.serialize_fmu_state(state, &mut bytes);
        self.check("fmi2SerializeFMUstate", s)?;
        Ok(bytes)
    }

    pub fn deserialize_fmu_state(&self, bytes: &[u8]) -> Result<FmuState, CallError> {
        let (s, state) = self.component.deserialize_fmu_state(bytes);
        self.check("fmi2DeSerializeFMUstate", s)?;
        Ok(state)
    }
}

/// Runs `f` on a buffer of `n` default values: on the stack up to 16 (the Booleans exchanged
/// every step: no allocation), on the heap beyond.
fn with_buffer<T: Copy + Default, R>(n: usize, f: impl FnOnce(&mut [T]) -> R) -> R {
    let mut stack = [T::default(); 16];
    let mut heap = Vec::new();
    let buffer = match stack.get_mut(..n) {
        Some(buffer) => buffer,
        None => {
            heap.resize(n, T::default());
            &mut heap[..]
        }
    };
    f(buffer)
}
