//! What the fuzzer fuzzes: one packaged FMU, loaded, and its variables as the model
//! description declares them (read with evsim's model-description reader).

use crate::oracle::Phase;
use fmi_import::md::{self, Causality, Kind};
use fmi_import::Library;
use std::sync::Arc;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Base {
    Real,
    Integer,
    Boolean,
    String,
}

pub(crate) const BASES: [Base; 4] = [Base::Real, Base::Integer, Base::Boolean, Base::String];

impl Base {
    pub(crate) fn index(self) -> usize {
        self as usize
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    R(f64),
    I(i32),
    B(bool),
    S(String),
}

impl Val {
    pub(crate) fn same(&self, other: &Val) -> bool {
        match (self, other) {
            // Bit for bit: a master compares what it set with what it reads (NaN is never
            // stored, and -0.0 set must read back as -0.0).
            (Val::R(a), Val::R(b)) => a.to_bits() == b.to_bits(),
            (a, b) => a == b,
        }
    }
}

#[derive(Clone, Debug)]
pub struct Var {
    pub name: String,
    pub base: Base,
    pub vr: u32,
    pub causality: Causality,
    pub start: Option<Val>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    /// Items of an enumeration (values 1..=n), accessed as Integer.
    pub enum_items: Option<usize>,
}

impl Var {
    pub(crate) fn is_input(&self) -> bool {
        self.causality == Causality::Input
    }
    pub(crate) fn is_parameter(&self) -> bool {
        self.causality == Causality::Parameter
    }
    /// Whether instance.rs lets fmi2Set* write this variable in `phase`.
    pub(crate) fn settable_in(&self, phase: Phase) -> bool {
        match phase {
            Phase::Instantiated | Phase::Init => self.is_input() || self.is_parameter(),
            Phase::StepComplete => self.is_input(),
            _ => false,
        }
    }
    pub(crate) fn tracked(&self) -> bool {
        self.is_input() || self.is_parameter()
    }
}

/// One packaged FMU, loaded.
pub struct Target {
    pub id: String,
    pub lib: Arc<Library>,
    pub guid: String,
    pub resource_uri: String,
    pub vars: Vec<Var>,
    /// One past the largest value reference of each base type: a reference at or above it is
    /// another type's or unknown, and that type's get and set refuse it either way.
    pub table_len: [u32; 4],
    pub max_step_var: Option<usize>,
    pub default_step: f64,
}

/// A start value as the fuzzer's value (enumerations are Integers through the C ABI).
fn start_value(v: &md::Value) -> Val {
    match v {
        md::Value::Real(x) => Val::R(*x),
        md::Value::Integer(i) | md::Value::Enumeration(i) => Val::I(*i),
        md::Value::Boolean(b) => Val::B(*b),
        md::Value::String(s) => Val::S(s.clone()),
    }
}

impl Target {
    /// `xml` is the archive's modelDescription.xml; `resource_uri` the file: URI of resources/.
    pub fn new(lib: Arc<Library>, xml: &str, resource_uri: &str) -> Result<Target, String> {
        let md = md::parse(xml)?;
        let mut vars = Vec::new();
        let mut table_len = [0u32; 4];
        for v in &md.variables {
            let base = match v.kind {
                Kind::Real => Base::Real,
                Kind::Integer | Kind::Enumeration => Base::Integer,
                Kind::Boolean => Base::Boolean,
                Kind::String => Base::String,
            };
            let enum_items = if v.kind == Kind::Enumeration {
                let t = v.declared_type.as_deref().unwrap_or_default();
                Some(md.enumeration_items(t).map_or(0, |i| i.len()))
            } else {
                None
            };
            let slot = &mut table_len[base.index()];
            *slot = (*slot).max(v.value_reference + 1);
            vars.push(Var {
                name: v.name.clone(),
                base,
                vr: v.value_reference,
                causality: v.causality,
                start: v.start.as_ref().map(start_value),
                min: v.min_f64(),
                max: v.max_f64(),
                enum_items,
            });
        }
        let max_step_var = vars
            .iter()
            .position(|v| v.name == "solver.max_step" && v.base == Base::Real);
        Ok(Target {
            id: md.model_identifier.clone(),
            lib,
            guid: md.guid.clone(),
            resource_uri: resource_uri.to_string(),
            vars,
            table_len,
            max_step_var,
            default_step: md.default_step.unwrap_or(0.1),
        })
    }

    pub(crate) fn vars_of(&self, base: Base) -> Vec<usize> {
        (0..self.vars.len())
            .filter(|&i| self.vars[i].base == base)
            .collect()
    }

    pub(crate) fn start_values(&self) -> Vec<Option<Val>> {
        self.vars
            .iter()
            .map(|v| if v.tracked() { v.start.clone() } else { None })
            .collect()
    }
}

// ---- the model of one instance -------------------------------------------------------------
