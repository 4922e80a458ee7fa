//! The native co-simulation master: reads Mamba.ssp, loads each FMU binary through the C ABI
//! (libloading; the FMU crates are not linked) and steps the system at a fixed
//! communication step.
//!
//! Master algorithm (also in the README): Gauss-Seidel in the order of the SSD's Elements
//! (driver, motor_1, motor_2, vehicle, battery). For each component in turn: its inputs are
//! set from the latest outputs of their sources (at t + h for the components already
//! stepped, at t for the others), it steps from t to t + h, and its outputs are read. So the
//! motors act on the driver's request of this step, the vehicle on the torque the motors
//! produce during it, and the battery on the current they draw during it; only the
//! battery's bus voltage and the vehicle's speed reach the others one step late. At
//! initialization every connection is transferred once in initialization mode (all outputs
//! read, then all inputs set), before fmi2ExitInitializationMode.
//!
//! Why not Jacobi: with every input one step late, the motors' shaft torque reaches the
//! vehicle a full step after the motors produce it, and that lag alone leaves a 0.8 %
//! hole in the energy balance of a WLTC at 0.1 s steps; in this order it is gone.

use crate::contract::Conversion;
use crate::fmu::{self, Instance, Library};
use crate::md::{Causality, Kind, ModelDescription};
use crate::ssp::{self, Value};
use crate::verdict;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// A temporary directory removed on drop.
pub struct TempDir(pub PathBuf);

impl TempDir {
    pub fn new(prefix: &str) -> Result<TempDir, String> {
        use std::sync::atomic::{AtomicUsize, Ordering};
        static COUNTER: AtomicUsize = AtomicUsize::new(0);
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.subsec_nanos())
            .unwrap_or(0);
        let dir = std::env::temp_dir().join(format!("{prefix}-{}-{n}-{nanos}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        Ok(TempDir(dir))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub ssp: PathBuf,
    pub parameter_set: String,
    pub procedure: Option<String>,
    pub step: f64,
    /// `instance.parameter=value` overrides, applied after the parameter set.
    pub sets: Vec<(String, String)>,
    pub progress: bool,
    /// Safety net: stop after this much simulated time even if nothing ended the run.
    pub max_time: f64,
}

impl RunOptions {
    pub fn new(ssp: &Path, parameter_set: &str) -> RunOptions {
        RunOptions {
            ssp: ssp.to_path_buf(),
            parameter_set: parameter_set.to_string(),
            procedure: None,
            step: DEFAULT_STEP,
            sets: Vec::new(),
            progress: false,
            max_time: 1e6,
        }
    }
}

/// The default communication step, chosen from the convergence study in the README.
pub const DEFAULT_STEP: f64 = 0.1;

struct Component {
    name: String,
    md: Arc<ModelDescription>,
    fmu: Instance,
    /// Values read from this instance at each exchange.
    real_out: Vec<u32>,
    real_out_values: Vec<f64>,
    bool_out: Vec<u32>,
    bool_out_values: Vec<bool>,
    /// Values set on this instance at each exchange.
    real_in: Vec<u32>,
    real_in_values: Vec<f64>,
    bool_in: Vec<u32>,
    bool_in_values: Vec<bool>,
    /// The Boolean inputs as last set (None: unknown, after a state restore). Flags change a
    /// few times per run, so an unchanged set is skipped: the instance keeps its inputs.
    bool_in_sent: Option<Vec<bool>>,
}

/// A Boolean variable resolved to its component and value reference.
pub struct BooleanProbe {
    component: usize,
    vr: u32,
    name: String,
}

/// The trace's Real columns resolved once, grouped by component: a sample is one fmi2GetReal
/// per component instead of a name lookup and a call per column. A column whose variable the
/// component does not have (a vendor FMU without it) reads 0.
pub struct TraceProbe {
    /// (component, value references, their columns).
    reads: Vec<(usize, Vec<u32>, Vec<usize>)>,
    columns: usize,
    /// Columns read through a system connector's transformation.
    transforms: Vec<(usize, Conversion)>,
}

/// A connection resolved to buffer slots: (from component, from slot, to component, to slot).
#[derive(Clone, Copy)]
struct Link {
    from: usize,
    from_slot: usize,
    to: usize,
    to_slot: usize,
    boolean: bool,
    /// The SSD's transformation (identity for a plain link).
    transform: Conversion,
}

/// A system connector of the SSD (an observable such as `battery.E_ocv`) resolved to the
/// component variable that feeds it.
struct Observable {
    name: String,
    component: usize,
    vr: u32,
    kind: Kind,
    transform: Conversion,
}

/// The loaded, parameterized system, ready to step.
pub struct System {
    components: Vec<Component>,
    /// The connections into each component, by component index (set before each of its steps).
    links_to: Vec<Vec<Link>>,
    observables: Vec<Observable>,
    pub time: f64,
    _dir: TempDir,
}

fn parse_value(kind: Kind, var: &str, text: &str) -> Result<Value, String> {
    let text = text.trim();
    let bad = |what: &str| format!("{var} = '{text}' is not {what}");
    Ok(match kind {
        Kind::Real => Value::Real(text.parse().map_err(|_| bad("a number"))?),
        Kind::Integer => Value::Integer(text.parse().map_err(|_| bad("an integer"))?),
        Kind::Boolean => Value::Boolean(match text {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => return Err(bad("true or false")),
        }),
        Kind::String => Value::String(text.to_string()),
        Kind::Enumeration => Value::Enumeration(text.to_string()),
    })
}

impl Component {
    fn set_value(&self, var: &str, value: &Value) -> Result<(), String> {
        let sv = self.md.variable(var).ok_or_else(|| {
            format!(
                "{}: no variable '{var}' in {}.fmu",
                self.name, self.md.model_identifier
            )
        })?;
        if !matches!(sv.causality, Causality::Parameter | Causality::Input) {
            return Err(format!(
                "{}.{var} is a variable of causality '{}', not a parameter",
                self.name, sv.causality
            ));
        }
        let vr = sv.value_reference;
        let culprit = |e: fmu::CallError| format!("{}.{var}: {e}", self.name);
        match (sv.kind, value) {
            (Kind::Real, Value::Real(x)) => self.fmu.set_real(&[vr], &[*x]).map_err(culprit)?,
            (Kind::Real, Value::Integer(i)) => {
                self.fmu.set_real(&[vr], &[*i as f64]).map_err(culprit)?
            }
            (Kind::Integer, Value::Integer(i)) => {
                self.fmu.set_integer(&[vr], &[*i]).map_err(culprit)?
            }
            (Kind::Boolean, Value::Boolean(b)) => {
                self.fmu.set_boolean(&[vr], &[*b]).map_err(culprit)?
            }
            (Kind::String, Value::String(s)) => self.fmu.set_string(vr, s).map_err(culprit)?,
            (Kind::Enumeration, Value::Enumeration(item)) => {
                let items = sv
                    .declared_type
                    .as_deref()
                    .and_then(|t| self.md.enumeration_items(t))
                    .unwrap_or(&[]);
                let index = match items.iter().find(|i| i.name == *item) {
                    Some(i) => i.value,
                    None => item.parse::<i32>().map_err(|_| {
                        let names: Vec<&str> = items.iter().map(|i| i.name.as_str()).collect();
                        format!(
                            "{}.{var} = '{item}' is not one of {}",
                            self.name,
                            names.join(", ")
                        )
                    })?,
                };
                self.fmu.set_integer(&[vr], &[index]).map_err(culprit)?
            }
            (Kind::Enumeration, Value::Integer(i)) => {
                self.fmu.set_integer(&[vr], &[*i]).map_err(culprit)?
            }
            (kind, value) => {
                return Err(format!(
                    "{}.{var} is {kind:?}, the value {value:?} does not fit",
                    self.name
                ))
            }
        };
        Ok(())
    }

    fn real(&self, var: &str) -> Result<f64, String> {
        let vr = self.md.vr(var)?;
        let mut out = [0.0];
        self.fmu
            .get_real(&[vr], &mut out)
            .map_err(|e| format!("{}.{var}: {e}", self.name))?;
        Ok(out[0])
    }
}

/// The position of the instance `name` among the components.
fn index_of(components: &[Component], name: &str) -> Option<usize> {
    components.iter().position(|c| c.name == name)
}

/// Splits `instance.variable` at the first dot.
fn split_name(qualified: &str) -> Result<(&str, &str), String> {
    qualified
        .split_once('.')
        .ok_or_else(|| format!("'{qualified}' is not of the form instance.variable"))
}

impl System {
    /// Loads the SSP, instantiates, applies the parameter set and the overrides, and
    /// initializes. Every problem is reported here, before anything is simulated.
    pub fn load(opts: &RunOptions) -> Result<System, String> {
        let dir = TempDir::new("evsim")?;
        ssp::extract(&opts.ssp, &dir.0)?;
        let ssd_path = dir.0.join("SystemStructure.ssd");
        let ssd_text = std::fs::read_to_string(&ssd_path)
            .map_err(|e| format!("{}: no SystemStructure.ssd: {e}", opts.ssp.display()))?;
        let ssd = ssp::parse_ssd(&ssd_text)?;

        // Parameter set by name, among the SSD's bindings (see ssp::named_parameter_sets).
        let sets = ssp::named_parameter_sets(&ssd, |source| {
            std::fs::read_to_string(dir.0.join(source)).map_err(|e| e.to_string())
        })?;
        let set = sets
            .iter()
            .find(|s| s.name == opts.parameter_set)
            .ok_or_else(|| {
                let names: Vec<&str> = sets.iter().map(|s| s.name.as_str()).collect();
                format!(
                    "no parameter set '{}' in {}; it has: {}",
                    opts.parameter_set,
                    opts.ssp.display(),
                    names.join(", ")
                )
            })?;

        // One library per FMU file, shared by its instances.
        let mut libraries: BTreeMap<String, (Arc<Library>, Arc<ModelDescription>, String)> =
            BTreeMap::new();
        let mut components = Vec::new();
        for (index, (name, source)) in ssd.components.iter().enumerate() {
            if !libraries.contains_key(source) {
                let fmu_path = dir.0.join(source);
                if !fmu_path.is_file() {
                    return Err(format!(
                        "component {name}: FMU {source} is missing from {}",
                        opts.ssp.display()
                    ));
                }
                let unpacked = dir.0.join(format!("fmu-{index}"));
                ssp::extract(&fmu_path, &unpacked).map_err(|e| format!("component {name}: {e}"))?;
                let xml = std::fs::read_to_string(unpacked.join("modelDescription.xml")).map_err(
                    |e| format!("component {name}: {source} has no modelDescription.xml: {e}"),
                )?;
                let md = crate::md::parse(&xml).map_err(|e| format!("component {name}: {e}"))?;
                let binary = fmu::binary_path(&unpacked, &md.model_identifier);
                let lib = Library::load(&binary).map_err(|e| format!("component {name}: {e}"))?;
                let resources = fmu::file_uri(&unpacked.join("resources"));
                libraries.insert(source.clone(), (lib, Arc::new(md), resources));
            }
            let (lib, md, resources) = &libraries[source];
            let instance =
                Instance::instantiate(lib, name, &md.guid, Some(resources), false, false)
                    .map_err(|e| format!("component {name}: {e}"))?;
            components.push(Component {
                name: name.clone(),
                md: md.clone(),
                fmu: instance,
                real_out: Vec::new(),
                real_out_values: Vec::new(),
                bool_out: Vec::new(),
                bool_out_values: Vec::new(),
                real_in: Vec::new(),
                real_in_values: Vec::new(),
                bool_in: Vec::new(),
                bool_in_values: Vec::new(),
                bool_in_sent: None,
            });
        }

        // Connections, checked against the model descriptions.
        let mut links = Vec::new();
        for ((from, out, to, inp), &transform) in ssd.connections.iter().zip(&ssd.transforms) {
            let what = format!("connection {from}.{out} -> {to}.{inp}");
            let fi = index_of(&components, from)
                .ok_or_else(|| format!("{what}: no instance '{from}'"))?;
            let ti =
                index_of(&components, to).ok_or_else(|| format!("{what}: no instance '{to}'"))?;
            let source = components[fi].md.variable(out).cloned().ok_or_else(|| {
                format!(
                    "{what}: {from} ({}.fmu) has no variable '{out}'",
                    components[fi].md.model_identifier
                )
            })?;
            let target = components[ti].md.variable(inp).cloned().ok_or_else(|| {
                format!(
                    "{what}: {to} ({}.fmu) has no variable '{inp}'",
                    components[ti].md.model_identifier
                )
            })?;
            if source.causality != Causality::Output {
                return Err(format!(
                    "{what}: {from}.{out} is not an output (causality {})",
                    source.causality
                ));
            }
            if target.causality != Causality::Input {
                return Err(format!(
                    "{what}: {to}.{inp} is not an input (causality {})",
                    target.causality
                ));
            }
            if source.kind != target.kind {
                return Err(format!(
                    "{what}: type {:?} does not match {:?}",
                    source.kind, target.kind
                ));
            }
            let boolean = match source.kind {
                Kind::Real => false,
                Kind::Boolean => true,
                k => return Err(format!("{what}: {k:?} connections are not supported")),
            };
            if boolean && !transform.is_identity() {
                return Err(format!(
                    "{what}: a LinearTransformation on a Boolean connection"
                ));
            }
            let slot = |list: &mut Vec<u32>, vr: u32| {
                list.iter().position(|&x| x == vr).unwrap_or_else(|| {
                    list.push(vr);
                    list.len() - 1
                })
            };
            let (from_slot, to_slot) = if boolean {
                (
                    slot(&mut components[fi].bool_out, source.value_reference),
                    slot(&mut components[ti].bool_in, target.value_reference),
                )
            } else {
                (
                    slot(&mut components[fi].real_out, source.value_reference),
                    slot(&mut components[ti].real_in, target.value_reference),
                )
            };
            links.push(Link {
                from: fi,
                from_slot,
                to: ti,
                to_slot,
                boolean,
                transform,
            });
        }
        let mut observables = Vec::new();
        for (name, from, out, transform) in &ssd.observables {
            let what = format!("system connector {name} (from {from}.{out})");
            let component = index_of(&components, from)
                .ok_or_else(|| format!("{what}: no instance '{from}'"))?;
            let md = &components[component].md;
            let v = md.variable(out).ok_or_else(|| {
                format!(
                    "{what}: {from} ({}.fmu) has no variable '{out}'",
                    md.model_identifier
                )
            })?;
            if !matches!(
                v.causality,
                Causality::Output | Causality::CalculatedParameter | Causality::Parameter
            ) {
                return Err(format!(
                    "{what}: {from}.{out} is not an output (causality {})",
                    v.causality
                ));
            }
            if v.kind != Kind::Real && !(v.kind == Kind::Boolean && transform.is_identity()) {
                return Err(format!(
                    "{what}: only Real (and untransformed Boolean) observables are supported"
                ));
            }
            observables.push(Observable {
                name: name.clone(),
                component,
                vr: v.value_reference,
                kind: v.kind,
                transform: *transform,
            });
        }
        for c in &mut components {
            c.real_out_values = vec![0.0; c.real_out.len()];
            c.bool_out_values = vec![false; c.bool_out.len()];
            c.real_in_values = vec![0.0; c.real_in.len()];
            c.bool_in_values = vec![false; c.bool_in.len()];
        }

        // Parameters: the set, then --procedure, then the overrides.
        let mut assignments: Vec<(String, Value)> = set.values.clone();
        if let Some(procedure) = &opts.procedure {
            assignments.push((
                "driver.procedure".into(),
                Value::Enumeration(procedure.clone()),
            ));
        }
        for (qualified, text) in &opts.sets {
            let (inst, var) =
                split_name(qualified).map_err(|e| format!("--set {qualified}={text}: {e}"))?;
            let ci = index_of(&components, inst).ok_or_else(|| {
                let names: Vec<&str> = components.iter().map(|c| c.name.as_str()).collect();
                format!(
                    "--set {qualified}={text}: no instance '{inst}' (instances: {})",
                    names.join(", ")
                )
            })?;
            let md = &components[ci].md;
            let sv = md.variable(var).ok_or_else(|| {
                format!(
                    "--set {qualified}={text}: {inst} ({}.fmu) has no parameter '{var}'",
                    md.model_identifier
                )
            })?;
            if sv.causality != Causality::Parameter {
                return Err(format!(
                    "--set {qualified}={text}: '{var}' is not a parameter (causality {})",
                    sv.causality
                ));
            }
            let value = parse_value(sv.kind, qualified, text).map_err(|e| format!("--set {e}"))?;
            assignments.push((qualified.clone(), value));
        }
        for c in &components {
            c.fmu
                .setup_experiment(0.0, None)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        for (qualified, value) in &assignments {
            let (inst, var) = split_name(qualified)?;
            let ci = index_of(&components, inst).ok_or_else(|| {
                format!(
                    "parameter {qualified} of set '{}': no instance '{inst}'",
                    set.name
                )
            })?;
            components[ci].set_value(var, value)?;
        }
        for c in &components {
            c.fmu
                .enter_initialization_mode()
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        let n_components = components.len();
        let mut system = System {
            components,
            links_to: (0..n_components)
                .map(|i| links.iter().copied().filter(|l| l.to == i).collect())
                .collect(),
            observables,
            time: 0.0,
            _dir: dir,
        };
        system.exchange()?;
        for c in &system.components {
            c.fmu
                .exit_initialization_mode()
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        system.exchange()?;
        Ok(system)
    }

    /// Reads the outputs of component `i` that feed connections.
    fn read_outputs(&mut self, i: usize) -> Result<(), String> {
        let c = &mut self.components[i];
        if !c.real_out.is_empty() {
            c.fmu
                .get_real(&c.real_out, &mut c.real_out_values)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        if !c.bool_out.is_empty() {
            c.fmu
                .get_boolean(&c.bool_out, &mut c.bool_out_values)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        Ok(())
    }

    /// Sets the inputs of component `i` from the outputs last read from their sources.
    fn write_inputs(&mut self, i: usize) -> Result<(), String> {
        for link in &self.links_to[i] {
            if link.boolean {
                let v = self.components[link.from].bool_out_values[link.from_slot];
                self.components[i].bool_in_values[link.to_slot] = v;
            } else {
                let v = self.components[link.from].real_out_values[link.from_slot];
                self.components[i].real_in_values[link.to_slot] = link.transform.apply(v);
            }
        }
        let c = &mut self.components[i];
        if !c.real_in.is_empty() {
            c.fmu
                .set_real(&c.real_in, &c.real_in_values)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        if !c.bool_in.is_empty() && c.bool_in_sent.as_ref() != Some(&c.bool_in_values) {
            c.fmu
                .set_boolean(&c.bool_in, &c.bool_in_values)
                .map_err(|e| format!("{}: {e}", c.name))?;
            c.bool_in_sent = Some(c.bool_in_values.clone());
        }
        Ok(())
    }

    /// Transfers every connection at once: all outputs read, then all inputs set.
    pub fn exchange(&mut self) -> Result<(), String> {
        for i in 0..self.components.len() {
            self.read_outputs(i)?;
        }
        for i in 0..self.components.len() {
            self.write_inputs(i)?;
        }
        Ok(())
    }

    /// One Gauss-Seidel communication step from `time` by `h` (see the module notes).
    /// Returns the stop time if an FMU ended early.
    pub fn step(&mut self, h: f64) -> Result<Option<f64>, String> {
        let mut stop: Option<f64> = None;
        for i in 0..self.components.len() {
            self.write_inputs(i)?;
            let c = &self.components[i];
            let status = c
                .fmu
                .do_step(self.time, h)
                .map_err(|e| format!("{} at t = {} s: {e}", c.name, self.time))?;
            if status == fmu::DISCARD && c.fmu.terminated().unwrap_or(false) {
                let t = c.fmu.last_successful_time().unwrap_or(self.time + h);
                stop = Some(stop.map_or(t, |s: f64| s.min(t)));
            }
            self.read_outputs(i)?;
        }
        self.time += h;
        Ok(stop)
    }

    fn component_index(&self, name: &str) -> Result<usize, String> {
        index_of(&self.components, name)
            .ok_or_else(|| format!("the system has no instance '{name}'"))
    }

    fn component(&self, name: &str) -> Result<&Component, String> {
        Ok(&self.components[self.component_index(name)?])
    }

    /// The system connector `qualified` (an observable), if the SSD declares one.
    fn observable(&self, qualified: &str) -> Option<&Observable> {
        self.observables.iter().find(|o| o.name == qualified)
    }

    /// Reads `instance.variable` (Real): the system connector of that name if the SSD has
    /// one (through its connection's transformation), else the component's variable.
    pub fn real(&self, qualified: &str) -> Result<f64, String> {
        if let Some(o) = self.observable(qualified).filter(|o| o.kind == Kind::Real) {
            let mut out = [0.0];
            self.components[o.component]
                .fmu
                .get_real(&[o.vr], &mut out)
                .map_err(|e| format!("{qualified}: {e}"))?;
            return Ok(o.transform.apply(out[0]));
        }
        let (inst, var) = split_name(qualified)?;
        self.component(inst)?.real(var)
    }

    /// Reads `instance.variable` if it exists, else 0 (for optional diagnostics of vendor FMUs).
    pub fn real_or_zero(&self, qualified: &str) -> f64 {
        self.real(qualified).unwrap_or(0.0)
    }

    /// The unit of the parameter `instance.parameter` (an error if there is no such
    /// parameter, so that a sweep can refuse a misspelt name before it runs).
    pub fn parameter_unit(&self, qualified: &str) -> Result<Option<String>, String> {
        let (inst, var) = split_name(qualified)?;
        let c = self.component(inst)?;
        let sv = c.md.variable(var).ok_or_else(|| {
            format!(
                "{inst} ({}.fmu) has no parameter '{var}'",
                c.md.model_identifier
            )
        })?;
        if sv.causality != Causality::Parameter {
            return Err(format!(
                "{qualified} is not a parameter (causality {})",
                sv.causality
            ));
        }
        Ok(sv.unit.clone())
    }

    /// The item name of an enumeration variable, if it is one and can be read.
    pub fn enumeration_item(&self, qualified: &str) -> Option<String> {
        let (inst, var) = split_name(qualified).ok()?;
        let c = self.component(inst).ok()?;
        let sv = c.md.variable(var)?;
        let items = c.md.enumeration_items(sv.declared_type.as_deref()?)?;
        let mut k = [0];
        c.fmu.get_integer(&[sv.value_reference], &mut k).ok()?;
        items
            .iter()
            .find(|i| i.value == k[0])
            .map(|i| i.name.clone())
    }

    pub fn boolean(&self, qualified: &str) -> Result<bool, String> {
        self.read_boolean(&self.boolean_probe(qualified)?)
    }

    /// Resolves `instance.variable` (Boolean) once, for a value read at every step.
    pub fn boolean_probe(&self, qualified: &str) -> Result<BooleanProbe, String> {
        if let Some(o) = self
            .observable(qualified)
            .filter(|o| o.kind == Kind::Boolean)
        {
            return Ok(BooleanProbe {
                component: o.component,
                vr: o.vr,
                name: qualified.to_string(),
            });
        }
        let (inst, var) = split_name(qualified)?;
        let component = self.component_index(inst)?;
        let vr = self.components[component].md.vr(var)?;
        Ok(BooleanProbe {
            component,
            vr,
            name: qualified.to_string(),
        })
    }

    /// Resolves `instance.variable` names (Real) for [`Self::sample`].
    pub fn trace_probe(&self, qualified: &[&str]) -> TraceProbe {
        let mut reads: Vec<(usize, Vec<u32>, Vec<usize>)> = Vec::new();
        let mut transforms = Vec::new();
        for (column, q) in qualified.iter().enumerate() {
            let (i, vr) = if let Some(o) = self.observable(q).filter(|o| o.kind == Kind::Real) {
                if !o.transform.is_identity() {
                    transforms.push((column, o.transform));
                }
                (o.component, o.vr)
            } else {
                let Ok((inst, var)) = split_name(q) else {
                    continue;
                };
                let Some(i) = index_of(&self.components, inst) else {
                    continue;
                };
                let Ok(vr) = self.components[i].md.vr(var) else {
                    continue;
                };
                (i, vr)
            };
            match reads.iter_mut().find(|r| r.0 == i) {
                Some(r) => {
                    r.1.push(vr);
                    r.2.push(column);
                }
                None => reads.push((i, vec![vr], vec![column])),
            }
        }
        TraceProbe {
            reads,
            columns: qualified.len(),
            transforms,
        }
    }

    /// The probe's values now, in its column order; 0 where a value cannot be read.
    pub fn sample(&self, probe: &TraceProbe, row: &mut Vec<f64>) {
        let start = row.len();
        row.resize(start + probe.columns, 0.0);
        let mut values = Vec::new();
        for (i, vrs, columns) in &probe.reads {
            values.clear();
            values.resize(vrs.len(), 0.0);
            let fmu = &self.components[*i].fmu;
            if fmu.get_real(vrs, &mut values).is_err() {
                // One by one, so that one unreadable variable costs only its own column.
                for (vr, v) in vrs.iter().zip(values.iter_mut()) {
                    let mut one = [0.0];
                    *v = fmu.get_real(&[*vr], &mut one).map_or(0.0, |_| one[0]);
                }
            }
            for (&column, &v) in columns.iter().zip(&values) {
                row[start + column] = v;
            }
        }
        for (column, t) in &probe.transforms {
            row[start + column] = t.apply(row[start + column]);
        }
    }

    pub fn read_boolean(&self, probe: &BooleanProbe) -> Result<bool, String> {
        let mut out = [false];
        self.components[probe.component]
            .fmu
            .get_boolean(&[probe.vr], &mut out)
            .map_err(|e| format!("{}: {e}", probe.name))?;
        Ok(out[0])
    }

    pub fn instance_names(&self) -> Vec<String> {
        self.components.iter().map(|c| c.name.clone()).collect()
    }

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
    fmu: fmu::FmuState,
    real_out: Vec<f64>,
    bool_out: Vec<bool>,
}

/// Columns of trace.csv (1 Hz).
pub const TRACE_COLUMNS: &[(&str, &str)] = &[
    ("time", ""),
    ("v", "vehicle.v"),
    ("v_ref", "driver.v_ref"),
    ("s", "vehicle.s"),
    ("soc", "battery.soc"),
    ("v_bus", "battery.v_bus"),
    ("v_terminal", "battery.v_terminal"),
    ("i_batt", "battery.i_batt"),
    ("T_ref", "driver.T_ref"),
    ("T_brake", "driver.T_brake"),
    ("T_shaft_1", "motor_1.T_shaft"),
    ("T_shaft_2", "motor_2.T_shaft"),
    ("P_wheel", "vehicle.P_wheel"),
];

/// Energy groups of model.md section 5, in J.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Energies {
    pub rolling_resistance: f64,
    pub aerodynamic_drag: f64,
    pub motor: f64,
    pub drivetrain: f64,
    pub braking: f64,
    pub inverter: f64,
    pub hv_cable: f64,
    pub auxiliary: f64,
    pub battery: f64,
    pub unused: f64,
    pub kinetic_final: f64,
    pub grade: f64,
}

impl Energies {
    pub fn groups(&self) -> [(&'static str, f64); 12] {
        [
            ("rolling_resistance", self.rolling_resistance),
            ("aerodynamic_drag", self.aerodynamic_drag),
            ("motor", self.motor),
            ("drivetrain", self.drivetrain),
            ("braking", self.braking),
            ("inverter", self.inverter),
            ("hv_cable", self.hv_cable),
            ("auxiliary", self.auxiliary),
            ("battery", self.battery),
            ("unused", self.unused),
            ("kinetic_final", self.kinetic_final),
            ("grade", self.grade),
        ]
    }
}

/// The result of one run.
#[derive(Clone, Debug)]
pub struct Summary {
    pub procedure: String,
    pub parameter_set: String,
    pub stop_reason: String,
    pub range_km: f64,
    pub driving_time_s: f64,
    pub macro_step_s: f64,
    pub wall_time_s: f64,
    pub nominal_energy_j: f64,
    pub ocv_energy_j: f64,
    pub energy_balance_residual: f64,
    pub break_off: Option<(f64, f64)>,
    pub depleted: Option<(f64, f64)>,
    pub energies: Energies,
    pub simulated_time_s: f64,
    /// What the run measured for the checks (SOC range, speed error, trace statistics).
    pub observations: verdict::Observations,
    /// The checks' findings (`verdict::check`); empty for a trusted result.
    pub warnings: Vec<verdict::Warning>,
}

fn mark(t: f64, s: f64) -> Option<(f64, f64)> {
    (t >= 0.0).then_some((t, s / 1000.0))
}

fn json_number(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else {
        "null".into()
    }
}

impl Summary {
    /// "trusted", "warnings" or "untrusted" (see [`verdict`]).
    pub fn verdict(&self) -> &'static str {
        verdict::verdict(&self.warnings)
    }

    pub fn to_json(&self) -> String {
        let kwh = |j: f64| j / 3.6e6;
        let m = |x: Option<(f64, f64)>| match x {
            Some((t, s)) => format!(
                "{{\"time_s\": {}, \"distance_km\": {}}}",
                json_number(t),
                json_number(s)
            ),
            None => "null".into(),
        };
        let energies: Vec<String> = self
            .energies
            .groups()
            .iter()
            .map(|(k, v)| format!("    \"{k}\": {}", json_number(kwh(*v))))
            .collect();
        let average = if self.driving_time_s > 0.0 {
            self.range_km / (self.driving_time_s / 3600.0)
        } else {
            0.0
        };
        let consumption = if self.range_km > 0.0 {
            kwh(self.ocv_energy_j) * 1000.0 / self.range_km
        } else {
            0.0
        };
        format!(
            "{{\n  \"procedure\": \"{}\",\n  \"parameter_set\": \"{}\",\n  \"stop_reason\": \"{}\",\n  \"range_km\": {},\n  \"driving_time_s\": {},\n  \"average_speed_kmh\": {},\n  \"consumption_wh_per_km\": {},\n  \"macro_step_s\": {},\n  \"wall_time_s\": {},\n  \"simulated_time_s\": {},\n  \"nominal_energy_kwh\": {},\n  \"ocv_energy_kwh\": {},\n  \"energy_balance_residual\": {},\n  \"break_off\": {},\n  \"depleted\": {},\n  \"energy_kwh\": {{\n{}\n  }},\n  \"soc_min\": {},\n  \"soc_max\": {},\n  \"speed_error_rms_mps\": {},\n  \"trace_acceleration_max_mps2\": {},\n  \"verdict\": \"{}\",\n  \"warnings\": {}\n}}\n",
            self.procedure,
            self.parameter_set,
            self.stop_reason,
            json_number(self.range_km),
            json_number(self.driving_time_s),
            json_number(average),
            json_number(consumption),
            json_number(self.macro_step_s),
            json_number(self.wall_time_s),
            json_number(self.simulated_time_s),
            json_number(kwh(self.nominal_energy_j)),
            json_number(kwh(self.ocv_energy_j)),
            json_number(self.energy_balance_residual),
            m(self.break_off),
            m(self.depleted),
            energies.join(",\n"),
            json_number(self.observations.soc_min),
            json_number(self.observations.soc_max),
            json_number(self.observations.speed_error_rms),
            self.observations
                .trace_acceleration_max
                .map_or("null".into(), json_number),
            self.verdict(),
            verdict::to_json(&self.warnings),
        )
    }
}

/// Energy groups and the balance residual from the instances' cumulative outputs.
pub fn energies(system: &System) -> Result<(Energies, f64, f64, f64), String> {
    let r = |q: &str| system.real(q);
    let o = |q: &str| system.real_or_zero(q);
    let motors = ["motor_1", "motor_2"];
    let sum = |var: &str| motors.iter().map(|m| o(&format!("{m}.{var}"))).sum::<f64>();
    let e_nom = r("battery.E_nom")?;
    let e_ocv = r("battery.E_ocv")?;
    let e = Energies {
        rolling_resistance: r("vehicle.E_rr")?,
        aerodynamic_drag: r("vehicle.E_aero")?,
        motor: sum("E_loss_copper") + sum("E_loss_friction"),
        drivetrain: r("vehicle.E_drivetrain")?,
        braking: r("vehicle.E_brake")?,
        inverter: sum("E_loss_conduction") + sum("E_loss_switching"),
        hv_cable: r("battery.E_loss_cable")? + sum("E_loss_cable"),
        auxiliary: r("battery.E_aux")?,
        battery: r("battery.E_loss_internal")?,
        unused: e_nom - e_ocv,
        kinetic_final: r("vehicle.E_kinetic")?,
        grade: r("vehicle.E_grade")?,
    };
    // Small stored terms: RC capacitors and the motors' inductors.
    let stored = o("battery.E_rc_stored") + sum("E_magnetic");
    let accounted = e.rolling_resistance
        + e.aerodynamic_drag
        + e.motor
        + e.drivetrain
        + e.braking
        + e.inverter
        + e.hv_cable
        + e.auxiliary
        + e.battery
        + e.kinetic_final
        + e.grade
        + stored;
    let residual = if e_ocv != 0.0 {
        (e_ocv - accounted) / e_ocv
    } else {
        0.0
    };
    Ok((e, e_nom, e_ocv, residual))
}

/// Refuses a step or a time limit that cannot make a run (before anything is loaded).
pub fn validate(opts: &RunOptions) -> Result<(), String> {
    if !(opts.step > 0.0 && opts.step.is_finite()) {
        return Err(format!(
            "--step {} must be a positive number of seconds (the default is {DEFAULT_STEP} s; \
             the results are accurate up to {} s)",
            opts.step,
            verdict::STEP_ACCURACY_LIMIT_S
        ));
    }
    if opts.max_time.is_nan() || opts.max_time <= 0.0 {
        return Err(format!(
            "--max-time {} must be a positive number of seconds of simulated time \
             (leave it out to run until the procedure ends)",
            opts.max_time
        ));
    }
    Ok(())
}

/// The time of a trace row: the communication point's time rounded to the nanosecond, so
/// that k h reads as the decimal it stands for (30 * 0.1 s as 3, not 3.0000000000000004).
fn row_time(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// Runs until the driver finishes (or an FMU terminates, or `max_time`); returns the
/// summary and the trace rows: one per whole second of simulated time (the first
/// communication point at or after it, to half a step), or one per communication point if
/// the step is longer; each row holds its own simulated time.
pub fn run(opts: &RunOptions) -> Result<(Summary, Vec<Vec<f64>>), String> {
    validate(opts)?;
    let started = Instant::now();
    let mut system = System::load(opts)?;
    let h = opts.step;
    let mut rows = Vec::new();
    let mut next_sample = 0.0;
    let mut last_progress = Instant::now();
    let terminal = opts.progress && std::io::stderr().is_terminal();
    let finished = system.boolean_probe("driver.finished")?;
    let trace_names: Vec<&str> = TRACE_COLUMNS[1..].iter().map(|(_, q)| *q).collect();
    let trace = system.trace_probe(&trace_names);
    let mut fmu_stop = None;
    let mut stopped_by_max_time = false;
    let mut tracking = Tracking::new();
    let mut k: u64 = 0;
    loop {
        if system.time + 0.5 * h >= next_sample {
            let mut row = Vec::with_capacity(TRACE_COLUMNS.len());
            row.push(row_time(system.time));
            system.sample(&trace, &mut row);
            tracking.add(&row);
            rows.push(row);
            next_sample = (system.time + 0.5 * h).floor() + 1.0;
        }
        if system.read_boolean(&finished)? {
            break;
        }
        if system.time >= opts.max_time {
            stopped_by_max_time = true;
            break;
        }
        if let Some(t) = system.step(h).map_err(|e| step_hint(e, h))? {
            fmu_stop = Some(t);
            break;
        }
        k += 1;
        system.time = k as f64 * h;
        if terminal && last_progress.elapsed().as_millis() > 200 {
            last_progress = Instant::now();
            eprint!(
                "\r  t = {:>8.0} s  s = {:>7.2} km  soc = {:>5.3}",
                system.time,
                system.real_or_zero("vehicle.s") / 1000.0,
                system.real_or_zero("battery.soc")
            );
            let _ = std::io::stderr().flush();
        }
    }
    if terminal {
        eprintln!();
    }
    let (energies, e_nom, e_ocv, residual) = energies(&system)?;
    // The driver's marks are extras of our Driver.fmu; a vendor driver without them still runs.
    let optional_mark = |t: &str, s: &str| {
        mark(
            system.real(t).unwrap_or(-1.0),
            system.real(s).unwrap_or(-1.0),
        )
    };
    let depleted = optional_mark("driver.t_depleted", "driver.s_depleted");
    let break_off = optional_mark("driver.t_break_off", "driver.s_break_off");
    let finished = optional_mark("driver.t_finished", "driver.s_finished");
    let here = (system.time, system.real("vehicle.s")? / 1000.0);
    let (stop_reason, end) = if let Some(t) = fmu_stop {
        // The others stepped to the end of the step: take the distance back to the stop.
        let s_stop = system.real("vehicle.s")? - system.real("vehicle.v")? * (system.time - t);
        ("depleted", (t, s_stop / 1000.0))
    } else {
        match (finished, depleted, break_off) {
            (Some(f), Some(d), _) if (f.0 - d.0).abs() < 1e-9 => ("depleted", d),
            (Some(f), _, Some(b)) if (f.0 - b.0).abs() < 1e-9 => ("break_off", b),
            _ if stopped_by_max_time => ("max_time", here),
            (Some(f), _, _) => ("end_of_procedure", f),
            (None, _, _) => ("end_of_procedure", here),
        }
    };
    if let Ok(soc) = system.real("battery.soc") {
        tracking.soc(soc);
    }
    let observations = verdict::Observations {
        trace_acceleration_max: system
            .real("driver.a_trace_max")
            .ok()
            .filter(|a| a.is_finite()),
        ..tracking.observations()
    };
    let (driving_time_s, range_km) = end;
    let summary = Summary {
        procedure: system
            .enumeration_item("driver.procedure")
            .unwrap_or_else(|| "unknown".into()),
        parameter_set: opts.parameter_set.clone(),
        stop_reason: stop_reason.into(),
        range_km,
        driving_time_s,
        macro_step_s: h,
        wall_time_s: started.elapsed().as_secs_f64(),
        nominal_energy_j: e_nom,
        ocv_energy_j: e_ocv,
        energy_balance_residual: residual,
        break_off,
        depleted,
        energies,
        simulated_time_s: system.time,
        observations,
        warnings: Vec::new(),
    };
    let warnings = verdict::check(&summary, &summary.observations);
    Ok((
        Summary {
            warnings,
            ..summary
        },
        rows,
    ))
}

/// An FMU's step failure at a step beyond the stability limit names the likely cause.
fn step_hint(e: String, h: f64) -> String {
    if h >= verdict::STEP_STABILITY_LIMIT_S {
        format!(
            "{e}\n(the step {h} s is beyond the speed loop's stability limit of {} s: \
             use a smaller --step; the default is {DEFAULT_STEP} s)",
            verdict::STEP_STABILITY_LIMIT_S
        )
    } else {
        e
    }
}

/// SOC range and speed error over the trace rows (columns of [`TRACE_COLUMNS`]).
struct Tracking {
    soc_min: f64,
    soc_max: f64,
    speed_error_squared: f64,
    samples: usize,
}

impl Tracking {
    const V: usize = 1;
    const V_REF: usize = 2;
    const SOC: usize = 4;

    fn new() -> Tracking {
        Tracking {
            soc_min: f64::INFINITY,
            soc_max: f64::NEG_INFINITY,
            speed_error_squared: 0.0,
            samples: 0,
        }
    }

    fn soc(&mut self, soc: f64) {
        // NaN must fail the range check: keep it.
        self.soc_min = if soc.is_nan() {
            soc
        } else {
            self.soc_min.min(soc)
        };
        self.soc_max = if soc.is_nan() {
            soc
        } else {
            self.soc_max.max(soc)
        };
    }

    fn add(&mut self, row: &[f64]) {
        self.soc(row[Self::SOC]);
        let e = row[Self::V] - row[Self::V_REF];
        self.speed_error_squared += e * e;
        self.samples += 1;
    }

    fn observations(&self) -> verdict::Observations {
        verdict::Observations {
            soc_min: self.soc_min,
            soc_max: self.soc_max,
            speed_error_rms: (self.speed_error_squared / self.samples.max(1) as f64).sqrt(),
            trace_acceleration_max: None,
        }
    }
}

/// Creates OUT (a directory) and checks that files can be written in it, so that a bad
/// --out is refused before the run rather than after it.
pub fn prepare_output_dir(out: &Path) -> Result<(), String> {
    let hint = "choose a writable directory with --out";
    if out.exists() && !out.is_dir() {
        return Err(format!(
            "--out {}: exists and is not a directory; {hint}",
            out.display()
        ));
    }
    std::fs::create_dir_all(out)
        .map_err(|e| format!("--out {}: cannot create it: {e}; {hint}", out.display()))?;
    let probe = out.join(".evsim-write-check");
    std::fs::write(&probe, b"")
        .map_err(|e| format!("--out {}: cannot write in it: {e}; {hint}", out.display()))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Writes OUT/summary.json and OUT/trace.csv.
pub fn write_outputs(out: &Path, summary: &Summary, rows: &[Vec<f64>]) -> Result<(), String> {
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    std::fs::write(out.join("summary.json"), summary.to_json())
        .map_err(|e| format!("{}: {e}", out.display()))?;
    let mut csv = TRACE_COLUMNS
        .iter()
        .map(|(n, _)| *n)
        .collect::<Vec<_>>()
        .join(",");
    csv.push('\n');
    // Straight into one buffer: a city run is 56,000 rows of 13 numbers.
    for row in rows {
        for (k, v) in row.iter().enumerate() {
            if k > 0 {
                csv.push(',');
            }
            let _ = write!(csv, "{v}");
        }
        csv.push('\n');
    }
    std::fs::write(out.join("trace.csv"), csv).map_err(|e| format!("{}: {e}", out.display()))?;
    Ok(())
}
