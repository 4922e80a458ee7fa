//! What the matcher reads of a vendor FMU: its variables as it declares them ([`describe`])
//! and how it behaves ([`run`]): the role's experiment (behaviour.rs) driven through the C
//! ABI with one hypothesis of which vendor inputs are the contract's, every output and
//! parameter recorded at the start (inputs set) and end of each step, in SI through the
//! declared unit (raw where none is declared).

use crate::behaviour::Experiment;
use crate::check::Vendor;
use crate::contract::{FmuUnits, Role};
use crate::matcher::{Observations, Series, VendorUnit, VendorVariable};
use fmi_import::md::{Causality, Kind};
use std::collections::BTreeMap;

/// The vendor's variables as the matcher reads them.
pub fn describe(vendor: &Vendor) -> Vec<VendorVariable> {
    describe_md(&vendor.md, &vendor.units)
}

pub fn describe_md(md: &fmi_import::md::ModelDescription, units: &FmuUnits) -> Vec<VendorVariable> {
    md.variables
        .iter()
        .map(|v| {
            let unit = match units.variable_units.get(&v.name) {
                None => VendorUnit::Undeclared,
                Some(name) => match units.definitions.get(name) {
                    Some(d) => VendorUnit::Defined {
                        name: name.clone(),
                        dimension: d.dimension,
                        factor: d.factor,
                        offset: d.offset,
                    },
                    None => VendorUnit::Undefined(name.clone()),
                },
            };
            let items = v
                .declared_type
                .as_deref()
                .and_then(|t| md.enumeration_items(t))
                .map(|items| items.iter().map(|i| i.name.clone()).collect())
                .unwrap_or_default();
            VendorVariable {
                name: v.name.clone(),
                causality: v.causality,
                variability: v.variability,
                kind: v.kind,
                unit,
                quantity: v.quantity.clone(),
                description: v.description.clone().filter(|d| !d.trim().is_empty()),
                items,
            }
        })
        .collect()
}

/// SI value = factor * value + offset for a declared unit; identity otherwise.
fn to_si(v: &VendorVariable) -> (f64, f64) {
    match v.unit {
        VendorUnit::Defined { factor, offset, .. } => (factor, offset),
        _ => (1.0, 0.0),
    }
}

/// Runs `role`'s experiment on the vendor FMU with `inputs` (contract input -> vendor
/// index). A step the FMU refuses ends the run early: what was recorded until then is
/// returned with the reason.
pub fn run(
    vendor: &Vendor,
    role: &'static Role,
    vars: &[VendorVariable],
    inputs: &BTreeMap<String, usize>,
) -> Result<(Observations, Option<String>), String> {
    let exp: &Experiment = &role.behaviour.experiment;
    let inst = vendor.instance()?;
    let ok = |what: &str, r: Result<u32, fmi_import::CallError>| match r {
        Ok(s) if s == fmi_import::OK || s == fmi_import::WARNING => Ok(()),
        Ok(s) => Err(format!("{what} returned {}", fmi_import::status_name(s))),
        Err(e) => Err(format!("{what}: {e}")),
    };
    ok("fmi2SetupExperiment", inst.setup_experiment(0.0, None))?;
    ok(
        "fmi2EnterInitializationMode",
        inst.enter_initialization_mode(),
    )?;
    let mut held: BTreeMap<String, f64> = BTreeMap::new();
    let set = |name: &str, value: f64, held: &mut BTreeMap<String, f64>| -> Result<(), String> {
        let j = *inputs
            .get(name)
            .ok_or_else(|| format!("no vendor input for the experiment's {name}"))?;
        let v = &vars[j];
        let vr = vendor.md.vr(&v.name)?;
        match v.kind {
            Kind::Boolean => inst
                .set_boolean(&[vr], &[value != 0.0])
                .map_err(|e| format!("fmi2SetBoolean({}): {e}", v.name))?,
            _ => {
                let (f, o) = to_si(v);
                inst.set_real(&[vr], &[(value - o) / f])
                    .map_err(|e| format!("fmi2SetReal({}): {e}", v.name))?
            }
        };
        if v.kind == Kind::Real {
            held.insert(name.to_string(), value);
        }
        Ok(())
    };
    for (name, value) in exp.initial {
        set(name, *value, &mut held)?;
    }
    ok(
        "fmi2ExitInitializationMode",
        inst.exit_initialization_mode(),
    )?;

    // every Real the FMU shows besides its inputs
    let recorded: Vec<usize> = (0..vars.len())
        .filter(|&j| {
            vars[j].kind == Kind::Real
                && matches!(
                    vars[j].causality,
                    Causality::Output | Causality::Parameter | Causality::CalculatedParameter
                )
        })
        .collect();
    let vrs: Vec<u32> = recorded
        .iter()
        .map(|&j| vendor.md.vr(&vars[j].name))
        .collect::<Result<_, _>>()?;
    let read = |out: &mut Vec<f64>| {
        out.clear();
        out.resize(vrs.len(), f64::NAN);
        if inst.get_real(&vrs, out).is_err() {
            for (k, vr) in vrs.iter().enumerate() {
                let mut one = [f64::NAN];
                out[k] = inst.get_real(&[*vr], &mut one).map_or(f64::NAN, |_| one[0]);
            }
        }
        for (k, &j) in recorded.iter().enumerate() {
            let (f, o) = to_si(&vars[j]);
            out[k] = f * out[k] + o;
        }
    };
    let h = crate::study::DEFAULT_STEP;
    let mut obs = Observations {
        step: h,
        inputs: inputs
            .iter()
            .map(|(c, &j)| (c.clone(), vars[j].name.clone()))
            .collect(),
        ..Default::default()
    };
    let mut series: Vec<Series> = vec![Series::default(); recorded.len()];
    let mut held_cols: BTreeMap<String, Vec<f64>> = BTreeMap::new();
    let mut values = Vec::new();
    let mut t = 0.0;
    let mut k: u64 = 0;
    let mut stopped = None;
    let mut since_change = 0.0;
    'phases: for phase in exp.phases {
        let mut changed = false;
        for (name, value) in phase.inputs {
            if held.get(*name) != Some(value) {
                changed = true;
            }
            set(name, *value, &mut held)?;
        }
        if changed {
            since_change = 0.0;
        }
        let steps = (phase.seconds / h).round() as usize;
        for _ in 0..steps {
            read(&mut values);
            for (s, x) in series.iter_mut().zip(&values) {
                s.start.push(*x);
            }
            let status = inst.do_step(t, h);
            let refused = match status {
                Ok(s) if s == fmi_import::OK || s == fmi_import::WARNING => None,
                Ok(s) => Some(format!(
                    "fmi2DoStep at t = {t} s returned {}",
                    fmi_import::status_name(s)
                )),
                Err(e) => Some(format!("fmi2DoStep at t = {t} s: {e}")),
            };
            if let Some(why) = refused {
                for s in series.iter_mut() {
                    s.start.pop();
                }
                stopped = Some(why);
                break 'phases;
            }
            k += 1;
            t = k as f64 * h;
            read(&mut values);
            for (s, x) in series.iter_mut().zip(&values) {
                s.end.push(*x);
            }
            for (name, value) in &held {
                held_cols.entry(name.clone()).or_default().push(*value);
            }
            obs.settled.push(since_change >= exp.settle_s - 1e-9);
            since_change += h;
        }
    }
    let _ = inst.terminate();
    obs.held = held_cols;
    for (s, &j) in series.into_iter().zip(&recorded) {
        obs.series.insert(vars[j].name.clone(), s);
    }
    Ok((obs, stopped))
}
