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
use crate::error::Error;
use crate::image::Image;
use crate::ssp::{ParameterSet, SystemStructure, Value};
use crate::study::RunOptions;
use fmi_import::md::{Causality, Kind, ModelDescription};
use fmi_import::Instance;
use std::sync::Arc;

pub(crate) struct Component {
    pub(crate) name: String,
    pub(crate) md: Arc<ModelDescription>,
    pub(crate) fmu: Instance,
    /// Values read from this instance at each exchange.
    pub(crate) real_out: Vec<u32>,
    pub(crate) real_out_values: Vec<f64>,
    pub(crate) bool_out: Vec<u32>,
    pub(crate) bool_out_values: Vec<bool>,
    /// Values set on this instance at each exchange.
    pub(crate) real_in: Vec<u32>,
    pub(crate) real_in_values: Vec<f64>,
    pub(crate) bool_in: Vec<u32>,
    pub(crate) bool_in_values: Vec<bool>,
    /// The Boolean inputs as last set (None: unknown, after a state restore). Flags change a
    /// few times per run, so an unchanged set is skipped: the instance keeps its inputs.
    pub(crate) bool_in_sent: Option<Vec<bool>>,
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
    pub(crate) components: Vec<Component>,
    /// The connections into each component, by component index (set before each of its steps).
    links_to: Vec<Vec<Link>>,
    observables: Vec<Observable>,
    /// Values the SSP gives for variables its FMUs lack (ssp::STUDY_ANNOTATION).
    given: Vec<crate::ssp::Given>,
    pub time: f64,
    // After the components: their libraries and resources live in it.
    image: Arc<Image>,
}

impl Component {
    fn new(name: &str, md: Arc<ModelDescription>, fmu: Instance) -> Component {
        Component {
            name: name.to_string(),
            md,
            fmu,
            real_out: Vec::new(),
            real_out_values: Vec::new(),
            bool_out: Vec::new(),
            bool_out_values: Vec::new(),
            real_in: Vec::new(),
            real_in_values: Vec::new(),
            bool_in: Vec::new(),
            bool_in_values: Vec::new(),
            bool_in_sent: None,
        }
    }

    fn set_value(&self, var: &str, value: &Value) -> Result<(), String> {
        let sv = self.md.variable(var).ok_or_else(|| {
            format!(
                "{}: no variable '{var}' in {}.fmu",
                self.name, self.md.model_identifier
            )
        })?;
        if !matches!(sv.causality.as_str(), "parameter" | "input") {
            return Err(format!(
                "{}.{var} is a variable of causality '{}', not a parameter",
                self.name, sv.causality
            ));
        }
        let vr = sv.value_reference;
        let culprit = |e: fmi_import::CallError| format!("{}.{var}: {e}", self.name);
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
                            "{}.{var} = '{item}' is not one of {}{}",
                            self.name,
                            names.join(", "),
                            crate::suggest::did_you_mean_name(item, names.iter().copied())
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

/// Instantiates every component of the SSD from the image's libraries (one library per FMU
/// file, shared by its instances).
fn instantiate_components(image: &Image) -> Result<Vec<Component>, String> {
    let mut components = Vec::new();
    for (name, source) in &image.ssd.components {
        let fmu = image.fmu(source);
        let instance = Instance::instantiate(
            &fmu.lib,
            name,
            &fmu.md.guid,
            Some(&fmu.resources),
            false,
            false,
        )
        .map_err(|e| format!("component {name}: {e}"))?;
        components.push(Component::new(name, fmu.md.clone(), instance));
    }
    Ok(components)
}

/// The slot of `vr` in an exchange list (added at the end if new).
fn slot(list: &mut Vec<u32>, vr: u32) -> usize {
    list.iter().position(|&x| x == vr).unwrap_or_else(|| {
        list.push(vr);
        list.len() - 1
    })
}

/// Whether a connection's ends fit (an output into an input of the same type, Real or
/// Boolean, a transformation only on Real): true for a Boolean connection.
/// `from` and `to` are the qualified names (`instance.variable`) of the ends.
fn check_connection(
    what: &str,
    (from, source): (&str, &fmi_import::md::ScalarVariable),
    (to, target): (&str, &fmi_import::md::ScalarVariable),
    transform: &Conversion,
) -> Result<bool, String> {
    if source.causality != Causality::Output {
        return Err(format!(
            "{what}: {from} is not an output (causality {})",
            source.causality
        ));
    }
    if target.causality != Causality::Input {
        return Err(format!(
            "{what}: {to} is not an input (causality {})",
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
    Ok(boolean)
}

/// The SSD's connections, checked against the model descriptions and resolved to buffer
/// slots (which this allocates in the components' exchange lists).
fn resolve_links(components: &mut [Component], ssd: &SystemStructure) -> Result<Vec<Link>, String> {
    let mut links = Vec::new();
    for ((from, out, to, inp), &transform) in ssd.connections.iter().zip(&ssd.transforms) {
        let what = format!("connection {from}.{out} -> {to}.{inp}");
        let fi =
            index_of(components, from).ok_or_else(|| format!("{what}: no instance '{from}'"))?;
        let ti = index_of(components, to).ok_or_else(|| format!("{what}: no instance '{to}'"))?;
        let variable = |c: &Component, inst: &str, var: &str| {
            c.md.variable(var).cloned().ok_or_else(|| {
                format!(
                    "{what}: {inst} ({}.fmu) has no variable '{var}'",
                    c.md.model_identifier
                )
            })
        };
        let source = variable(&components[fi], from, out)?;
        let target = variable(&components[ti], to, inp)?;
        let boolean = check_connection(
            &what,
            (&format!("{from}.{out}"), &source),
            (&format!("{to}.{inp}"), &target),
            &transform,
        )?;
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
    for c in components.iter_mut() {
        c.real_out_values = vec![0.0; c.real_out.len()];
        c.bool_out_values = vec![false; c.bool_out.len()];
        c.real_in_values = vec![0.0; c.real_in.len()];
        c.bool_in_values = vec![false; c.bool_in.len()];
    }
    Ok(links)
}

/// The SSD's system connectors (observables), resolved to the variables that feed them.
fn resolve_observables(
    components: &[Component],
    ssd: &SystemStructure,
) -> Result<Vec<Observable>, String> {
    let mut observables = Vec::new();
    for (name, from, out, transform) in &ssd.observables {
        let what = format!("system connector {name} (from {from}.{out})");
        let component =
            index_of(components, from).ok_or_else(|| format!("{what}: no instance '{from}'"))?;
        let md = &components[component].md;
        let v = md.variable(out).ok_or_else(|| {
            format!(
                "{what}: {from} ({}.fmu) has no variable '{out}'",
                md.model_identifier
            )
        })?;
        if !matches!(
            v.causality.as_str(),
            "output" | "calculatedParameter" | "parameter"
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
    Ok(observables)
}

/// The parameter values to set, in order: the set, then --procedure, then the overrides
/// (each `--set` checked to name a parameter and parsed by its type).
fn resolve_assignments(
    components: &[Component],
    set: &ParameterSet,
    opts: &RunOptions,
) -> Result<Vec<(String, Value)>, String> {
    let mut assignments: Vec<(String, Value)> = set.values.clone();
    if let Some(procedure) = &opts.procedure {
        assignments.push((
            "driver.procedure".into(),
            Value::Enumeration(procedure.clone()),
        ));
    }
    let fixed = opts.sets.iter().map(|s| ("--set", s));
    let variant = opts.variant.iter().map(|s| ("the variant's", s));
    for (origin, (qualified, text)) in fixed.chain(variant) {
        let (inst, var) =
            split_name(qualified).map_err(|e| format!("{origin} {qualified}={text}: {e}"))?;
        let ci = index_of(components, inst).ok_or_else(|| {
            let names: Vec<&str> = components.iter().map(|c| c.name.as_str()).collect();
            let hint = if qualified == crate::study::RUN.ambient {
                " (--ambient sets it: a system with a cabin has the weather, e.g. a datasheet \
                 car's with [climate])"
                    .to_string()
            } else {
                crate::suggest::did_you_mean_name(inst, names.iter().copied())
            };
            format!(
                "{origin} {qualified}={text}: no instance '{inst}' (instances: {}){hint}",
                names.join(", "),
            )
        })?;
        let md = &components[ci].md;
        let sv = md.variable(var).ok_or_else(|| {
            format!(
                "{origin} {qualified}={text}: {inst} ({}.fmu) has no parameter '{var}'{}",
                md.model_identifier,
                crate::suggest::did_you_mean(
                    var,
                    md.variables
                        .iter()
                        .filter(|v| v.causality == Causality::Parameter)
                        .map(|v| (v.name.as_str(), v.description()))
                )
            )
        })?;
        if sv.causality != Causality::Parameter {
            return Err(format!(
                "{origin} {qualified}={text}: '{var}' is not a parameter (causality {})",
                sv.causality
            ));
        }
        let value = crate::quantity::parse_value(md, sv, qualified, text)
            .map_err(|e| format!("{origin} {e}"))?;
        assignments.push((qualified.clone(), value));
    }
    Ok(assignments)
}

impl System {
    /// Loads the SSP, instantiates, applies the parameter set and the overrides, and
    /// initializes. Every problem is reported here, before anything is simulated.
    pub fn load(opts: &RunOptions) -> Result<System, Error> {
        System::load_steps(opts).map_err(Error::Load)
    }

    fn load_steps(opts: &RunOptions) -> Result<System, String> {
        let image = Image::open(&opts.ssp)?;
        System::instantiate_steps(&image, opts)
    }

    /// As [`Self::load`], from an SSP already read (`opts.ssp` is not read again): the
    /// systems of one image share its libraries and parsed model descriptions.
    pub fn from_image(image: &Arc<Image>, opts: &RunOptions) -> Result<System, Error> {
        System::instantiate_steps(image, opts).map_err(Error::Load)
    }

    fn instantiate_steps(image: &Arc<Image>, opts: &RunOptions) -> Result<System, String> {
        let set = image.parameter_set(&opts.parameter_set)?;
        let mut components = instantiate_components(image)?;
        let links = resolve_links(&mut components, &image.ssd)?;
        let observables = resolve_observables(&components, &image.ssd)?;
        let assignments = resolve_assignments(&components, set, opts)?;
        let n_components = components.len();
        let mut system = System {
            components,
            links_to: (0..n_components)
                .map(|i| links.iter().copied().filter(|l| l.to == i).collect())
                .collect(),
            observables,
            given: image.ssd.given.clone(),
            time: 0.0,
            image: image.clone(),
        };
        system.initialize(&assignments, &set.name)?;
        Ok(system)
    }

    /// The image this system was instantiated from.
    pub fn image(&self) -> &Arc<Image> {
        &self.image
    }

    /// Runs `opts` (the same SSP; another parameter set, procedure or values) on these
    /// instances: each is reset (fmi2Reset) and the system initialized again as
    /// [`Self::from_image`] initializes a new one, so the run that follows is the one a new
    /// system would make. An error before the reset (an FMU that refuses it) comes back as
    /// `Err(None)`: the instances cannot be trusted and a new system is needed. An error
    /// after it is the run's own (`Err(Some(_))`, as `from_image` would report it).
    pub fn restart(&mut self, opts: &RunOptions) -> Result<(), Option<Error>> {
        for c in &mut self.components {
            c.fmu.reset().map_err(|_| None)?;
            // What was logged before the reset belongs to the earlier run.
            c.fmu.take_log();
            c.bool_in_sent = None;
        }
        self.time = 0.0;
        let image = self.image.clone();
        let restart = |system: &mut System| -> Result<(), String> {
            let set = image.parameter_set(&opts.parameter_set)?;
            let assignments = resolve_assignments(&system.components, set, opts)?;
            system.initialize(&assignments, &set.name)
        };
        restart(self).map_err(|e| Some(Error::Load(e)))
    }

    /// The FMI initialization sequence: experiment set up, parameters assigned, every
    /// connection transferred once in initialization mode and once after it.
    fn initialize(&mut self, assignments: &[(String, Value)], set: &str) -> Result<(), String> {
        for c in &self.components {
            c.fmu
                .setup_experiment(0.0, None)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        for (qualified, value) in assignments {
            let (inst, var) = split_name(qualified)?;
            let ci = index_of(&self.components, inst).ok_or_else(|| {
                format!("parameter {qualified} of set '{set}': no instance '{inst}'")
            })?;
            self.components[ci].set_value(var, value)?;
        }
        for c in &self.components {
            c.fmu
                .enter_initialization_mode()
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        self.exchange()?;
        for c in &self.components {
            c.fmu
                .exit_initialization_mode()
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        self.exchange()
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
            if status == fmi_import::DISCARD && c.fmu.terminated().unwrap_or(false) {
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
        let c = self.component(inst)?;
        match c.real(var) {
            Err(_) if c.md.variable(var).is_none() => {
                if let Some(g) = self.given.iter().find(|g| g.name == qualified) {
                    return Ok(g.value);
                }
                let hint = if self.observables.is_empty() {
                    format!(", and the SSP has no observable {qualified}: an SSP swapped with --no-observables by an evsim without the {} annotation? Swap it again", crate::ssp::STUDY_ANNOTATION)
                } else {
                    String::new()
                };
                Err(format!(
                    "{inst} ({}.fmu) has no variable '{var}'{hint}",
                    c.md.model_identifier
                ))
            }
            r => r,
        }
    }

    /// The values the SSP gives for variables its FMUs lack, which the run reads.
    pub fn given(&self) -> &[crate::ssp::Given] {
        &self.given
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
}
