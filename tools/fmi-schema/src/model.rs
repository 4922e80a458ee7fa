//! The elements of modelDescription.xml as plain values, in the XSD's order. Optional
//! attributes are `Option`s (written only when present); attributes with an XSD default are
//! plain fields holding that default when absent.

use crate::types::{
    Causality, DependencyKind, Initial, Kind, NamingConvention, Value, Variability,
};

/// `<fmiModelDescription>`.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelDescription {
    pub fmi_version: String,
    pub model_name: String,
    pub guid: String,
    pub description: Option<String>,
    pub author: Option<String>,
    pub version: Option<String>,
    pub copyright: Option<String>,
    pub license: Option<String>,
    pub generation_tool: Option<String>,
    pub generation_date_and_time: Option<String>,
    pub variable_naming_convention: Option<NamingConvention>,
    pub number_of_event_indicators: Option<u32>,
    /// Only its modelIdentifier: this crate describes co-simulation FMUs, and an importer
    /// needs to know a model-exchange interface is there.
    pub model_exchange: Option<String>,
    pub co_simulation: Option<CoSimulation>,
    pub unit_definitions: Vec<Unit>,
    pub type_definitions: Vec<SimpleType>,
    pub log_categories: Vec<LogCategory>,
    pub default_experiment: Option<DefaultExperiment>,
    /// ModelVariables: a ScalarVariable's index in ModelStructure is its position here + 1.
    pub variables: Vec<ScalarVariable>,
    pub model_structure: ModelStructure,
}

/// `<CoSimulation>`: the capability flags default to false.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CoSimulation {
    pub model_identifier: String,
    pub needs_execution_tool: bool,
    pub can_handle_variable_communication_step_size: bool,
    pub can_interpolate_inputs: bool,
    pub max_output_derivative_order: u32,
    /// The standard's spelling ("Asynchronuously").
    pub can_run_asynchronuously: bool,
    pub can_be_instantiated_only_once_per_process: bool,
    pub can_not_use_memory_management_functions: bool,
    pub can_get_and_set_fmu_state: bool,
    pub can_serialize_fmu_state: bool,
    pub provides_directional_derivative: bool,
}

/// `<Unit>` of UnitDefinitions.
#[derive(Clone, Debug, PartialEq)]
pub struct Unit {
    pub name: String,
    pub base_unit: Option<BaseUnit>,
    pub display_units: Vec<DisplayUnit>,
}

/// `<BaseUnit>`: SI exponents (default 0), value in SI = factor * value + offset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseUnit {
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    pub a: i32,
    pub k: i32,
    pub mol: i32,
    pub cd: i32,
    pub rad: i32,
    pub factor: f64,
    pub offset: f64,
}

impl Default for BaseUnit {
    fn default() -> Self {
        BaseUnit {
            kg: 0,
            m: 0,
            s: 0,
            a: 0,
            k: 0,
            mol: 0,
            cd: 0,
            rad: 0,
            factor: 1.0,
            offset: 0.0,
        }
    }
}

impl BaseUnit {
    /// The exponents by attribute name, in the XSD's order.
    pub fn exponents(&self) -> [(&'static str, i32); 8] {
        [
            ("kg", self.kg),
            ("m", self.m),
            ("s", self.s),
            ("A", self.a),
            ("K", self.k),
            ("mol", self.mol),
            ("cd", self.cd),
            ("rad", self.rad),
        ]
    }

    /// The attributes as written: the non-zero exponents, then factor and offset where they
    /// differ from their defaults (the form an SSP's `ssc:BaseUnit` copies).
    pub fn attributes(&self) -> Vec<(&'static str, String)> {
        let mut out: Vec<(&'static str, String)> = self
            .exponents()
            .into_iter()
            .filter(|(_, e)| *e != 0)
            .map(|(k, e)| (k, e.to_string()))
            .collect();
        if self.factor != 1.0 {
            out.push(("factor", crate::format_real(self.factor)));
        }
        if self.offset != 0.0 {
            out.push(("offset", crate::format_real(self.offset)));
        }
        out
    }
}

/// `<DisplayUnit>`: display value = factor * value + offset.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplayUnit {
    pub name: String,
    pub factor: f64,
    pub offset: f64,
}

/// `<SimpleType>` of TypeDefinitions.
#[derive(Clone, Debug, PartialEq)]
pub struct SimpleType {
    pub name: String,
    pub description: Option<String>,
    pub kind: SimpleTypeKind,
}

#[derive(Clone, Debug, PartialEq)]
pub enum SimpleTypeKind {
    Real {
        quantity: Option<String>,
        unit: Option<String>,
        display_unit: Option<String>,
        min: Option<f64>,
        max: Option<f64>,
    },
    Integer {
        quantity: Option<String>,
        min: Option<i32>,
        max: Option<i32>,
    },
    Boolean,
    String,
    Enumeration {
        quantity: Option<String>,
        items: Vec<Item>,
    },
}

/// `<Item>` of an Enumeration type.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    pub name: String,
    pub value: i32,
    pub description: Option<String>,
}

/// `<Category>` of LogCategories.
#[derive(Clone, Debug, PartialEq)]
pub struct LogCategory {
    pub name: String,
    pub description: Option<String>,
}

/// `<DefaultExperiment>`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DefaultExperiment {
    pub start_time: Option<f64>,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
    pub step_size: Option<f64>,
}

/// `<ScalarVariable>` with its one type element (`kind` and the attributes below).
#[derive(Clone, Debug, PartialEq)]
pub struct ScalarVariable {
    pub name: String,
    pub value_reference: u32,
    pub description: Option<String>,
    pub causality: Causality,
    pub variability: Variability,
    pub initial: Option<Initial>,
    pub can_handle_multiple_set_per_time_instant: Option<bool>,
    pub kind: Kind,
    /// A SimpleType's name (required for Enumeration).
    pub declared_type: Option<String>,
    pub quantity: Option<String>,
    pub unit: Option<String>,
    pub display_unit: Option<String>,
    pub relative_quantity: Option<bool>,
    /// Inclusive, as FMI defines them; of the variable's kind (Real, Integer, Enumeration).
    pub min: Option<Value>,
    pub max: Option<Value>,
    pub nominal: Option<f64>,
    pub unbounded: Option<bool>,
    /// Of the variable's kind.
    pub start: Option<Value>,
    /// Real: the index (1-based) of the state this is the derivative of.
    pub derivative: Option<u32>,
    pub reinit: Option<bool>,
}

impl ScalarVariable {
    /// A variable with the XSD's defaults (local, continuous) and no type attributes.
    pub fn new(name: impl Into<String>, value_reference: u32, kind: Kind) -> Self {
        ScalarVariable {
            name: name.into(),
            value_reference,
            description: None,
            causality: Causality::Local,
            variability: Variability::Continuous,
            initial: None,
            can_handle_multiple_set_per_time_instant: None,
            kind,
            declared_type: None,
            quantity: None,
            unit: None,
            display_unit: None,
            relative_quantity: None,
            min: None,
            max: None,
            nominal: None,
            unbounded: None,
            start: None,
            derivative: None,
            reinit: None,
        }
    }

    /// The description, or "" without one.
    pub fn description(&self) -> &str {
        self.description.as_deref().unwrap_or("")
    }

    /// min as a number (Real, Integer, Enumeration).
    pub fn min_f64(&self) -> Option<f64> {
        self.min.as_ref().and_then(Value::as_f64)
    }

    pub fn max_f64(&self) -> Option<f64> {
        self.max.as_ref().and_then(Value::as_f64)
    }
}

/// `<ModelStructure>`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelStructure {
    pub outputs: Vec<Unknown>,
    pub derivatives: Vec<Unknown>,
    pub initial_unknowns: Vec<Unknown>,
}

/// `<Unknown>`: `index` and `dependencies` are 1-based positions in ModelVariables.
#[derive(Clone, Debug, PartialEq)]
pub struct Unknown {
    pub index: u32,
    /// `None`: the attribute is absent, which FMI reads as "depends on every known".
    pub dependencies: Option<Vec<u32>>,
    pub dependencies_kind: Option<Vec<DependencyKind>>,
}

impl ModelDescription {
    /// The co-simulation modelIdentifier ("" for a model-exchange-only FMU).
    pub fn model_identifier(&self) -> &str {
        self.co_simulation
            .as_ref()
            .map_or("", |cs| cs.model_identifier.as_str())
    }

    pub fn default_step(&self) -> Option<f64> {
        self.default_experiment.as_ref().and_then(|d| d.step_size)
    }

    pub fn variable(&self, name: &str) -> Option<&ScalarVariable> {
        self.variables.iter().find(|v| v.name == name)
    }

    pub fn unit(&self, name: &str) -> Option<&Unit> {
        self.unit_definitions.iter().find(|u| u.name == name)
    }

    pub fn simple_type(&self, name: &str) -> Option<&SimpleType> {
        self.type_definitions.iter().find(|t| t.name == name)
    }

    /// The items of Enumeration type `type_name`, in declaration order.
    pub fn enumeration_items(&self, type_name: &str) -> Option<&[Item]> {
        match &self.simple_type(type_name)?.kind {
            SimpleTypeKind::Enumeration { items, .. } => Some(items),
            _ => None,
        }
    }
}
