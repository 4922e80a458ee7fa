//! Helpers shared by the C-ABI tests of the packaged FMUs: find dist/<Model>.fmu (env
//! EVSIM_DIST or <workspace>/dist), extract it, load binaries/<platform>/<Model>.<so|dll>, instantiate
//! with a capturing logger, look variables up by name in the extracted modelDescription.xml,
//! and check what the FMU logged.
#![allow(dead_code)]

pub use fmi_import::md::Causality;
use fmi_import::md::{self, Kind, ModelDescription, ScalarVariable};
use fmi_import::{Instance, Library, LogCapture, LogLine};
use fmi_sys::fmi2::*;
use std::ffi::{c_void, CStr};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

pub fn workspace_root() -> PathBuf {
    packaging::workspace_root()
}

/// Where the packaged FMUs and Mamba.ssp are: $EVSIM_DIST (relative paths from the workspace
/// root), else target/test-dist, built and packaged from the current sources once per test
/// run (`packaging::dist::test_dist_with`, the SSP written by `evsim::package::write_ssp`).
pub fn dist_dir() -> PathBuf {
    packaging::dist::test_dist_with(&packaging::dist::Extra {
        files: &["Mamba.ssp"],
        write: |dir| evsim::package::write_ssp(dir).map(|_| ()),
    })
}

/// <dist>/<id>.fmu.
pub fn fmu_path(id: &str) -> PathBuf {
    let path = dist_dir().join(format!("{id}.fmu"));
    assert!(path.is_file(), "{} does not exist", path.display());
    path
}

/// Extracts the .fmu archive into a directory of the shared cache named by its content hash.
fn extracted_dir(fmu: &Path) -> PathBuf {
    packaging::dist::extract_cached(fmu, &packaging::dist::cache_dir())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A packaged FMU, extracted and loaded once per test process.
pub struct Fmu {
    pub id: String,
    /// The .fmu archive.
    pub path: PathBuf,
    /// Where it was extracted.
    pub dir: PathBuf,
    pub so: PathBuf,
    pub lib: Arc<Library>,
    pub md: ModelDescription,
    /// The modelDescription.xml text of the archive.
    pub xml: String,
    /// file: URI of resources/ (passed even if the FMU has none).
    pub resource_uri: String,
}

/// The FMU `id` from dist/, extracted and loaded (cached for the process).
pub fn fmu(id: &str) -> &'static Fmu {
    static CACHE: OnceLock<Mutex<Vec<&'static Fmu>>> = OnceLock::new();
    let mut cache = CACHE
        .get_or_init(|| Mutex::new(Vec::new()))
        .lock()
        .unwrap_or_else(|p| p.into_inner());
    if let Some(f) = cache.iter().find(|f| f.id == id) {
        return f;
    }
    let path = fmu_path(id);
    let dir = extracted_dir(&path);
    let xml = std::fs::read_to_string(dir.join("modelDescription.xml")).unwrap_or_else(|e| {
        panic!(
            "{}: no modelDescription.xml at the archive root: {e}",
            path.display()
        )
    });
    let md = md::parse(&xml).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert_eq!(
        md.model_identifier,
        id,
        "{}: modelIdentifier",
        path.display()
    );
    let so = fmi_import::binary_path(&dir, id);
    assert!(
        so.is_file(),
        "{}: no binaries/{}/{id}.{}",
        path.display(),
        fmi_import::PLATFORM,
        fmi_import::LIBRARY_EXTENSION
    );
    let lib = Library::load(&so).unwrap_or_else(|e| panic!("{e}"));
    let resource_uri = fmi_import::file_uri(&dir.join("resources"));
    let f: &'static Fmu = Box::leak(Box::new(Fmu {
        id: id.to_string(),
        path,
        dir,
        so,
        lib,
        md,
        xml,
        resource_uri,
    }));
    cache.push(f);
    f
}

/// A value of any base type, for setting variables by name.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
}

impl Value {
    /// The bit pattern, for bitwise comparisons (a Real's -0.0 and NaN as they are).
    pub fn bits(self) -> u64 {
        match self {
            Value::Real(v) => v.to_bits(),
            Value::Integer(v) => v as u32 as u64,
            Value::Boolean(v) => u64::from(v),
        }
    }
}

impl Fmu {
    pub fn var(&self, name: &str) -> &ScalarVariable {
        self.md
            .variable(name)
            .unwrap_or_else(|| panic!("{} has no variable '{name}'", self.id))
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.var(name).value_reference
    }

    pub fn vrs(&self, names: &[&str]) -> Vec<u32> {
        names.iter().map(|n| self.vr(n)).collect()
    }

    /// Names of the variables of a causality (and optionally a base type), in XML order.
    pub fn names(&self, causality: Causality, kind: Option<Kind>) -> Vec<&str> {
        self.md
            .variables
            .iter()
            .filter(|v| v.causality == causality && (kind.is_none() || kind == Some(v.kind)))
            .map(|v| v.name.as_str())
            .collect()
    }

    /// The start value of a Real, Integer or Boolean variable from the modelDescription.
    pub fn start(&self, name: &str) -> Value {
        let v = self.var(name);
        match v
            .start
            .as_ref()
            .unwrap_or_else(|| panic!("{name} has no start value"))
        {
            md::Value::Real(x) => Value::Real(*x),
            md::Value::Integer(i) | md::Value::Enumeration(i) => Value::Integer(*i),
            md::Value::Boolean(b) => Value::Boolean(*b),
            md::Value::String(_) => panic!("{name}: String start values are not a Value"),
        }
    }

    pub fn start_real(&self, name: &str) -> f64 {
        match self.start(name) {
            Value::Real(v) => v,
            Value::Integer(v) => f64::from(v),
            Value::Boolean(b) => f64::from(u8::from(b)),
        }
    }

    /// Instantiates with the capturing logger (loggingOn false, no echo).
    pub fn instantiate(&self, name: &str) -> Instance {
        self.instantiate_with(name, false)
    }

    pub fn instantiate_with(&self, name: &str, logging_on: bool) -> Instance {
        Instance::instantiate(
            &self.lib,
            name,
            &self.md.guid,
            Some(&self.resource_uri),
            logging_on,
            false,
        )
        .unwrap_or_else(|e| panic!("{e}"))
    }

    /// Instantiate, SetupExperiment(start, stop), set `values`, Enter/ExitInitializationMode.
    pub fn start_instance(
        &self,
        name: &str,
        stop: Option<f64>,
        values: &[(&str, Value)],
    ) -> Instance {
        let inst = self.instantiate(name);
        inst.setup_experiment(0.0, stop)
            .unwrap_or_else(|e| panic!("{e}"));
        for (n, v) in values {
            self.set(&inst, n, *v);
        }
        inst.enter_initialization_mode()
            .unwrap_or_else(|e| panic!("{e}"));
        inst.exit_initialization_mode()
            .unwrap_or_else(|e| panic!("{e}"));
        inst
    }

    /// Sets one variable, panicking with the FMU's messages on a refusal.
    pub fn set(&self, inst: &Instance, name: &str, value: Value) {
        self.try_set(inst, name, value)
            .unwrap_or_else(|e| panic!("setting {name} = {value:?}: {e}"));
    }

    /// Sets one variable; a refusal is returned with the FMU's messages.
    pub fn try_set(
        &self,
        inst: &Instance,
        name: &str,
        value: Value,
    ) -> Result<u32, fmi_import::CallError> {
        let vr = [self.vr(name)];
        match value {
            Value::Real(v) => inst.set_real(&vr, &[v]),
            Value::Integer(v) => inst.set_integer(&vr, &[v]),
            Value::Boolean(v) => inst.set_boolean(&vr, &[v]),
        }
    }

    /// The current value of a Real, Integer (or Enumeration) or Boolean variable.
    pub fn value(&self, inst: &Instance, name: &str) -> Value {
        match self.var(name).kind {
            Kind::Real => Value::Real(self.real(inst, name)),
            Kind::Integer | Kind::Enumeration => Value::Integer(self.integer(inst, name)),
            Kind::Boolean => Value::Boolean(self.boolean(inst, name)),
            Kind::String => panic!("{name}: String values are not a Value"),
        }
    }

    pub fn set_real(&self, inst: &Instance, name: &str, value: f64) {
        self.set(inst, name, Value::Real(value));
    }

    pub fn real(&self, inst: &Instance, name: &str) -> f64 {
        let mut out = [0.0];
        inst.get_real(&[self.vr(name)], &mut out)
            .unwrap_or_else(|e| panic!("reading {name}: {e}"));
        out[0]
    }

    pub fn reals(&self, inst: &Instance, vrs: &[u32]) -> Vec<f64> {
        let mut out = vec![0.0; vrs.len()];
        inst.get_real(vrs, &mut out)
            .unwrap_or_else(|e| panic!("reading {vrs:?}: {e}"));
        out
    }

    pub fn integer(&self, inst: &Instance, name: &str) -> i32 {
        let mut out = [0];
        inst.get_integer(&[self.vr(name)], &mut out)
            .unwrap_or_else(|e| panic!("reading {name}: {e}"));
        out[0]
    }

    pub fn boolean(&self, inst: &Instance, name: &str) -> bool {
        let mut out = [false];
        inst.get_boolean(&[self.vr(name)], &mut out)
            .unwrap_or_else(|e| panic!("reading {name}: {e}"));
        out[0]
    }

    /// Every Real, Integer and Boolean variable as (name, bits), for bitwise comparisons.
    pub fn all_values(&self, inst: &Instance) -> Vec<(String, u64)> {
        self.md
            .variables
            .iter()
            .filter(|v| v.kind != Kind::String)
            .map(|v| (v.name.clone(), self.value(inst, &v.name).bits()))
            .collect()
    }
}

/// Status check with the call named in the failure.
#[track_caller]
pub fn assert_status(got: u32, want: u32, what: &str) {
    assert!(
        got == want,
        "{what}: returned {} ({got}), expected {} ({want})",
        fmi_import::status_name(got),
        fmi_import::status_name(want)
    );
}

/// Takes the instance's log and returns the first line of `status` that contains every one of
/// `needles`; panics listing what was logged otherwise.
#[track_caller]
pub fn expect_log(inst: &Instance, status: u32, needles: &[&str]) -> LogLine {
    find_log(&inst.take_log(), status, needles)
}

#[track_caller]
pub fn find_log(lines: &[LogLine], status: u32, needles: &[&str]) -> LogLine {
    let found = lines
        .iter()
        .find(|l| l.status == status && needles.iter().all(|n| l.message.contains(n)));
    match found {
        Some(l) => {
            if status == fmi_import::ERROR {
                assert_eq!(
                    l.category, "logStatusError",
                    "error logged under the wrong category: {l:?}"
                );
            }
            l.clone()
        }
        None => panic!(
            "no {} log line containing {needles:?}; logged: {:#?}",
            fmi_import::status_name(status),
            lines
                .iter()
                .map(|l| format!(
                    "{} {} {}",
                    fmi_import::status_name(l.status),
                    l.category,
                    l.message
                ))
                .collect::<Vec<_>>()
        ),
    }
}

/// fmi2Instantiate with arbitrary (possibly NULL) arguments. Returns whether a component came
/// back (it is freed at once) and what was logged.
pub fn raw_instantiate(
    lib: &Library,
    name: Option<&CStr>,
    fmu_type: fmi2Type,
    guid: Option<&CStr>,
    resources: Option<&CStr>,
) -> (bool, Vec<LogLine>) {
    let log = Box::new(LogCapture::default());
    let callbacks = fmi2CallbackFunctions {
        logger: fmi_import::LOGGER,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: &*log as *const LogCapture as *mut c_void,
    };
    let ptr = |s: Option<&CStr>| s.map_or(std::ptr::null(), |s| s.as_ptr());
    // SAFETY: every pointer is NULL or valid for the call; the FMU copies what it keeps.
    let c = unsafe {
        (lib.api.instantiate)(
            ptr(name),
            fmu_type,
            ptr(guid),
            ptr(resources),
            &callbacks,
            0,
            0,
        )
    };
    let created = !c.is_null();
    if created {
        // SAFETY: a component just returned by this library.
        unsafe { (lib.api.free_instance)(c) };
    }
    let lines = log.lines.lock().map(|l| l.clone()).unwrap_or_default();
    (created, lines)
}

/// Relative closeness with a small absolute floor (for quantities that start at zero).
pub fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

/// Expects an fmi2Error whose log names every one of `needles`; returns that message.
#[track_caller]
pub fn expect_error<T>(result: Result<T, fmi_import::CallError>, needles: &[&str]) -> String {
    match result {
        Ok(_) => {
            panic!("expected fmi2Error with a message containing {needles:?}, the call succeeded")
        }
        Err(e) => {
            assert_eq!(e.status, fmi_import::ERROR, "{e}");
            e.messages
                .iter()
                .find(|m| needles.iter().all(|n| m.contains(n)))
                .cloned()
                .unwrap_or_else(|| panic!("fmi2Error, but no message contains {needles:?}: {e}"))
        }
    }
}

/// The FMI 2.0 co-simulation state machine of one FMU, through its C ABI: every call made in
/// a state that does not allow it returns fmi2Error with a message naming the call and the
/// state, and leaves the instance as it was, so the normal sequence then goes through. In
/// step complete every parameter (each base type), every output and every calculated
/// parameter is refused by name and value reference, and all values are bitwise unchanged
/// after the refusals. The variables come from the model description, so every FMU gets the
/// same sequence; `inputs` are set before the step that follows the refusals.
pub fn check_wrong_state_refusals(f: &Fmu, inputs: &[(&str, Value)]) {
    let output = f.names(Causality::Output, Some(Kind::Real))[0];
    let input = f.names(Causality::Input, Some(Kind::Real))[0];
    let strings = f.names(Causality::Parameter, Some(Kind::String));
    let inst = f.instantiate("sm");
    let output_vr = [f.vr(output)];
    let mut out = [0.0];

    // Instantiated.
    expect_error(
        inst.do_step(0.0, 0.1),
        &[
            "fmi2DoStep",
            "not allowed in state 'instantiated'",
            "step complete",
        ],
    );
    expect_error(
        inst.get_real(&output_vr, &mut out),
        &[
            "fmi2GetReal",
            "not allowed in state 'instantiated'",
            "initialization mode",
        ],
    );
    for s in &strings {
        expect_error(
            inst.get_string(f.vr(s)),
            &["fmi2GetString", "'instantiated'"],
        );
    }
    expect_error(
        inst.exit_initialization_mode(),
        &["fmi2ExitInitializationMode", "'instantiated'"],
    );
    expect_error(inst.terminate(), &["fmi2Terminate", "'instantiated'"]);
    expect_error(
        inst.terminated(),
        &["fmi2GetBooleanStatus", "'instantiated'"],
    );
    assert_status(
        inst.setup_experiment(0.0, None).unwrap(),
        fmi_import::OK,
        "fmi2SetupExperiment after refusals",
    );
    assert_status(
        inst.enter_initialization_mode().unwrap(),
        fmi_import::OK,
        "fmi2EnterInitializationMode",
    );

    // Initialization mode.
    expect_error(
        inst.enter_initialization_mode(),
        &["fmi2EnterInitializationMode", "'initialization mode'"],
    );
    expect_error(
        inst.setup_experiment(0.0, None),
        &["fmi2SetupExperiment", "'initialization mode'"],
    );
    expect_error(
        inst.do_step(0.0, 0.1),
        &["fmi2DoStep", "'initialization mode'"],
    );
    assert!(
        f.real(&inst, output).is_finite(),
        "{}: get is allowed in initialization mode",
        f.id
    );
    assert_status(
        inst.exit_initialization_mode().unwrap(),
        fmi_import::OK,
        "fmi2ExitInitializationMode",
    );

    // Step complete.
    expect_error(
        inst.exit_initialization_mode(),
        &[
            "fmi2ExitInitializationMode",
            "not allowed in state 'step complete'",
            "initialization mode",
        ],
    );
    let before = f.all_values(&inst);
    for name in f.names(Causality::Parameter, None) {
        let vr = f.vr(name);
        let (call, result) = match f.var(name).kind {
            Kind::Real => ("fmi2SetReal", inst.set_real(&[vr], &[f.start_real(name)])),
            Kind::Integer | Kind::Enumeration => (
                "fmi2SetInteger",
                inst.set_integer(&[vr], &[f.integer(&inst, name)]),
            ),
            Kind::Boolean => (
                "fmi2SetBoolean",
                inst.set_boolean(&[vr], &[f.boolean(&inst, name)]),
            ),
            Kind::String => ("fmi2SetString", inst.set_string(vr, "x.csv")),
        };
        let vr_text = format!("{name} (vr {vr})");
        expect_error(
            result,
            &[call, &vr_text, "fixed parameter", "'step complete'"],
        );
    }
    for causality in [Causality::Output, Causality::CalculatedParameter] {
        for name in f.names(causality, None) {
            let vr = f.vr(name);
            let result = match f.var(name).kind {
                Kind::Real => inst.set_real(&[vr], &[1.0]),
                Kind::Integer | Kind::Enumeration => inst.set_integer(&[vr], &[1]),
                Kind::Boolean => inst.set_boolean(&[vr], &[true]),
                Kind::String => inst.set_string(vr, "x"),
            };
            let what = format!("causality '{causality}'");
            expect_error(result, &[name, &what, "cannot be set"]);
        }
    }
    expect_error(
        inst.setup_experiment(0.0, None),
        &["fmi2SetupExperiment", "'step complete'"],
    );
    assert_eq!(
        f.all_values(&inst),
        before,
        "{}: a refused call changed a value",
        f.id
    );
    for (name, value) in inputs {
        f.set(&inst, name, *value);
    }
    assert_status(
        inst.do_step(0.0, 1.0).unwrap(),
        fmi_import::OK,
        "fmi2DoStep after refusals",
    );

    // Terminated.
    assert_status(inst.terminate().unwrap(), fmi_import::OK, "fmi2Terminate");
    expect_error(inst.do_step(1.0, 1.0), &["fmi2DoStep", "'terminated'"]);
    expect_error(
        inst.set_real(&[f.vr(input)], &[0.0]),
        &["fmi2SetReal", "'terminated'"],
    );
    expect_error(inst.terminate(), &["fmi2Terminate", "'terminated'"]);
    assert!(
        f.real(&inst, output).is_finite(),
        "{}: get works after fmi2Terminate",
        f.id
    );
    assert!(
        !inst.terminated().unwrap(),
        "fmi2Terminated is false without an early stop"
    );
    assert_status(
        inst.reset().unwrap(),
        fmi_import::OK,
        "fmi2Reset from terminated",
    );
    expect_error(
        inst.get_real(&output_vr, &mut out),
        &["fmi2GetReal", "'instantiated'"],
    );
}
