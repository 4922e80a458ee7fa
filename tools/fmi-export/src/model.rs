//! The small model API an FMU implements; the runtime turns it into the FMI 2.0 C ABI.

use crate::variables::Variable;
use serde::{de::DeserializeOwned, Serialize};
use std::path::Path;

/// Static facts about an FMU, written into modelDescription.xml.
pub struct ModelInfo {
    /// modelIdentifier: the name of the shared library and of the FMU.
    pub identifier: &'static str,
    pub name: &'static str,
    /// Compiled into the binary; fmi2Instantiate refuses any other.
    pub guid: &'static str,
    pub description: &'static str,
    pub version: &'static str,
    /// DefaultExperiment stepSize (FMPy uses it as the communication step).
    pub default_step: f64,
    pub default_stop: f64,
    /// An HTML fragment for documentation/index.html: equations, choices, provenance.
    pub documentation: &'static str,
}

/// What one internal step ended with.
#[derive(Clone, Debug, PartialEq)]
pub enum StepOutcome {
    /// The step was integrated completely.
    Continue,
    /// The model stops at `time` (inside or at the start of the step): the runtime returns
    /// fmi2Discard and reports fmi2Terminated with this last successful time.
    Stop { time: f64, reason: String },
    /// The integration failed; the instance goes to the error state.
    Fail(String),
}

/// Where the model may report events; the runtime forwards them to the importer's logger
/// under the logEvents category.
pub trait EventLog {
    fn event(&mut self, message: &str);

    /// Something is not quite right but the simulation goes on (FMI's fmi2Warning): the
    /// runtime logs it under logStatusWarning and the fmi2DoStep returns fmi2Warning. A
    /// model says it once per occurrence, not at every step.
    fn warning(&mut self, message: &str) {
        self.event(message);
    }
}

/// What initialization may use from the environment.
pub struct InitContext<'a> {
    pub start_time: f64,
    /// The FMU's resources/ directory, if the importer gave a usable location.
    pub resource_dir: Option<&'a Path>,
}

/// A model is a plain value: parameters, inputs, state and the last computed outputs, all in
/// one cloneable, serializable struct. FMU state get/set is a clone, serialization is bincode.
pub trait Model: Clone + Serialize + DeserializeOwned + 'static {
    const INFO: ModelInfo;

    /// The variable table; a value reference is a position in it.
    fn variables() -> &'static [Variable<Self>];

    /// A model with every start value in place.
    fn new() -> Self;

    /// Checks the parameters together and (re)builds the initial state from them and the
    /// inputs. Called on the first read in initialization mode after a parameter or (in
    /// initialization mode) an input changed, and at fmi2ExitInitializationMode; must be
    /// idempotent.
    fn initialize(&mut self, ctx: &InitContext, log: &mut dyn EventLog) -> Result<(), String>;

    /// Upper bound of one internal step, seconds (a parameter of the model).
    fn max_step(&self) -> f64;

    /// Called once at the start of each fmi2DoStep, before its internal steps, with the
    /// communication point and step size (for models that treat their inputs as samples).
    fn begin_communication_step(&mut self, _t: f64, _h: f64) {}

    /// Advances the state from time `t` by `dt` (<= max_step) with the inputs held.
    fn step(&mut self, t: f64, dt: f64, log: &mut dyn EventLog) -> StepOutcome;

    /// Recomputes the outputs from the state and the inputs (the runtime calls it before a read
    /// when an input or the state has changed since the last computation).
    fn update_outputs(&mut self) -> Result<(), String>;

    /// The model's own invariants of a restored FMU state (fmi2DeSerializeFMUstate), beyond
    /// what the runtime checks for every model (every number finite, every parameter and input
    /// within its declared range): states within their physical bounds, parameters that
    /// agree with each other once `initialized` (the parameters were checked together and the
    /// state built from them). The message names the field and says what is wrong.
    fn validate_restored(&self, _initialized: bool) -> Result<(), String> {
        Ok(())
    }

    /// Recomputes the outputs declared `derived` (after `update_outputs`), called only before
    /// one of them is read when an input or the state has changed since. Models that
    /// declare none keep this default.
    fn update_derived_outputs(&mut self) -> Result<(), String> {
        Ok(())
    }
}

/// What setting `name` = `value` on a model with its start values meets: the variable's
/// declared range, as every fmi2Set and initialization check it (an Integer or Enumeration
/// takes `value as i32`). For tests of a table's ranges without an instance.
pub fn check_set<M: Model>(name: &str, value: f64) -> Result<(), String> {
    use crate::variables::Access;
    let var = M::variables()
        .iter()
        .find(|v| v.name == name)
        .ok_or_else(|| format!("no variable '{name}'"))?;
    let mut model = M::new();
    match var.access {
        Access::Real { set: Some(set), .. } => set(&mut model, value),
        Access::Integer { set: Some(set), .. } | Access::Enumeration { set: Some(set), .. } => {
            set(&mut model, value as i32)
        }
        _ => return Err(format!("'{name}' is not a settable number")),
    }
    var.check_range(&model)
}
