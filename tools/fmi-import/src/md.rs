//! The importer's modelDescription.xml: the typed FMI 2.0 schema (fmi-schema, the one reader
//! and writer of the project), read once per FMU, with what a co-simulation import resolves
//! up front (the modelIdentifier) and looks up by name (value references).

use crate::error::Error;
use std::ops::Deref;

pub use fmi_schema::{
    Causality, Initial, Item, Kind, ScalarVariable, SimpleTypeKind, Unit, Value, Variability,
};

/// A co-simulation FMU's description: every element of the schema (through `Deref`), and
/// the CoSimulation modelIdentifier, which [`parse`] requires.
#[derive(Clone, Debug)]
pub struct ModelDescription {
    pub schema: fmi_schema::ModelDescription,
    pub model_identifier: String,
    /// DefaultExperiment stepSize.
    pub default_step: Option<f64>,
}

impl Deref for ModelDescription {
    type Target = fmi_schema::ModelDescription;
    fn deref(&self) -> &Self::Target {
        &self.schema
    }
}

impl ModelDescription {
    /// The value reference of `name`, or an error naming the FMU and the variable.
    pub fn vr(&self, name: &str) -> Result<u32, Error> {
        self.variable(name)
            .map(|v| v.value_reference)
            .ok_or_else(|| Error::NoVariable {
                model: self.model_identifier.clone(),
                name: name.to_string(),
            })
    }

    /// The names of Enumeration type `type_name`'s items, in declaration order.
    pub fn enumeration_names(&self, type_name: &str) -> Option<Vec<&str>> {
        self.enumeration_items(type_name)
            .map(|items| items.iter().map(|i| i.name.as_str()).collect())
    }

    /// The BaseUnit attributes of unit `name` as the XML writes them (the form an SSP's
    /// `ssc:BaseUnit` copies); `None` when the FMU does not define the unit.
    pub fn base_unit_attributes(&self, name: &str) -> Option<Vec<(String, String)>> {
        let unit = self.unit(name)?;
        Some(
            unit.base_unit
                .map(|b| {
                    b.attributes()
                        .into_iter()
                        .map(|(k, v)| (k.to_string(), v))
                        .collect()
                })
                .unwrap_or_default(),
        )
    }
}

/// Reads a co-simulation FMU's modelDescription.xml.
pub fn parse(xml: &str) -> Result<ModelDescription, Error> {
    let schema = fmi_schema::parse(xml)?;
    let model_identifier = schema.model_identifier().to_string();
    if schema.guid.is_empty() || model_identifier.is_empty() {
        return Err(Error::NotCoSimulation);
    }
    Ok(ModelDescription {
        default_step: schema.default_step(),
        model_identifier,
        schema,
    })
}
