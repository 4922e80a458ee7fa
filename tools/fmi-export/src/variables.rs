//! The variable table: each FMU declares its variables once, here, and the value references,
//! modelDescription.xml, the documentation and the get/set dispatch all come from that table.

use fmi_schema::{format_real, Initial, Value};
pub use fmi_schema::{Causality, Kind, Variability};

/// One end of the allowed range of a Real. FMI's `min`/`max` are inclusive; an exclusive bound
/// is written as the same number in the XML and enforced strictly by the runtime.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bound {
    None,
    Inclusive(f64),
    Exclusive(f64),
}

impl Bound {
    pub fn value(self) -> Option<f64> {
        match self {
            Bound::None => None,
            Bound::Inclusive(v) | Bound::Exclusive(v) => Some(v),
        }
    }
}

/// How a variable is read and written, by base type. The getters read the model value; the
/// setters (absent for outputs and calculated parameters) write it.
pub enum Access<M> {
    Real {
        get: fn(&M) -> f64,
        set: Option<fn(&mut M, f64)>,
        unit: &'static str,
        display_unit: Option<&'static str>,
        min: Bound,
        max: Bound,
    },
    Integer {
        get: fn(&M) -> i32,
        set: Option<fn(&mut M, i32)>,
        min: Option<i32>,
        max: Option<i32>,
    },
    Boolean {
        get: fn(&M) -> bool,
        set: Option<fn(&mut M, bool)>,
    },
    String {
        get: fn(&M) -> &str,
        set: Option<fn(&mut M, &str)>,
    },
    /// Accessed through fmi2Get/SetInteger; `items` are (name, description), values 1-based.
    Enumeration {
        type_name: &'static str,
        items: &'static [(&'static str, &'static str)],
        get: fn(&M) -> i32,
        set: Option<fn(&mut M, i32)>,
    },
}

/// One declared variable.
pub struct Variable<M> {
    pub name: &'static str,
    pub description: &'static str,
    pub causality: Causality,
    pub variability: Variability,
    pub access: Access<M>,
    /// For outputs: the names of the inputs it depends on directly (direct feedthrough: an
    /// input set at a communication point shows without a step). Empty means the output
    /// depends only on the state. The XML's `Outputs` dependencies.
    pub depends_on: &'static [&'static str],
    /// For outputs and calculated parameters: the inputs and parameters it depends on in
    /// initialization mode (set there, they show in it before fmi2ExitInitializationMode).
    /// The XML's `InitialUnknowns` dependencies; empty means none.
    pub initial_depends_on: &'static [&'static str],
    /// For outputs: computed by `Model::update_derived_outputs`, only when one of them is read
    /// (outputs a master seldom reads and that cost a solve; the XML does not change).
    pub derived: bool,
}

impl<M> Variable<M> {
    /// A continuous Real output; refine with the builder methods.
    pub const fn real(
        name: &'static str,
        unit: &'static str,
        description: &'static str,
        get: fn(&M) -> f64,
    ) -> Self {
        Variable {
            name,
            description,
            causality: Causality::Output,
            variability: Variability::Continuous,
            access: Access::Real {
                get,
                set: None,
                unit,
                display_unit: None,
                min: Bound::None,
                max: Bound::None,
            },
            depends_on: &[],
            initial_depends_on: &[],
            derived: false,
        }
    }

    pub const fn integer(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> i32,
    ) -> Self {
        Variable {
            name,
            description,
            causality: Causality::Output,
            variability: Variability::Discrete,
            access: Access::Integer {
                get,
                set: None,
                min: None,
                max: None,
            },
            depends_on: &[],
            initial_depends_on: &[],
            derived: false,
        }
    }

    pub const fn boolean(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> bool,
    ) -> Self {
        Variable {
            name,
            description,
            causality: Causality::Output,
            variability: Variability::Discrete,
            access: Access::Boolean { get, set: None },
            depends_on: &[],
            initial_depends_on: &[],
            derived: false,
        }
    }

    pub const fn string(
        name: &'static str,
        description: &'static str,
        get: fn(&M) -> &str,
    ) -> Self {
        Variable {
            name,
            description,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            access: Access::String { get, set: None },
            depends_on: &[],
            initial_depends_on: &[],
            derived: false,
        }
    }

    pub const fn enumeration(
        name: &'static str,
        type_name: &'static str,
        items: &'static [(&'static str, &'static str)],
        description: &'static str,
        get: fn(&M) -> i32,
    ) -> Self {
        Variable {
            name,
            description,
            causality: Causality::Parameter,
            variability: Variability::Fixed,
            access: Access::Enumeration {
                type_name,
                items,
                get,
                set: None,
            },
            depends_on: &[],
            initial_depends_on: &[],
            derived: false,
        }
    }

    /// A fixed parameter written by `set` (Real).
    pub const fn parameter(mut self, set: fn(&mut M, f64)) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        if let Access::Real { set: s, .. } = &mut self.access {
            *s = Some(set);
        }
        self
    }

    /// A continuous Real input written by `set`.
    pub const fn input(mut self, set: fn(&mut M, f64)) -> Self {
        self.causality = Causality::Input;
        self.variability = Variability::Continuous;
        if let Access::Real { set: s, .. } = &mut self.access {
            *s = Some(set);
        }
        self
    }

    /// A fixed parameter of a non-Real type.
    pub const fn parameter_integer(mut self, set: fn(&mut M, i32)) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        match &mut self.access {
            Access::Integer { set: s, .. } | Access::Enumeration { set: s, .. } => *s = Some(set),
            _ => {}
        }
        self
    }

    pub const fn parameter_boolean(mut self, set: fn(&mut M, bool)) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        if let Access::Boolean { set: s, .. } = &mut self.access {
            *s = Some(set);
        }
        self
    }

    pub const fn parameter_string(mut self, set: fn(&mut M, &str)) -> Self {
        self.causality = Causality::Parameter;
        self.variability = Variability::Fixed;
        if let Access::String { set: s, .. } = &mut self.access {
            *s = Some(set);
        }
        self
    }

    /// A discrete Boolean input.
    pub const fn input_boolean(mut self, set: fn(&mut M, bool)) -> Self {
        self.causality = Causality::Input;
        self.variability = Variability::Discrete;
        if let Access::Boolean { set: s, .. } = &mut self.access {
            *s = Some(set);
        }
        self
    }

    /// A parameter computed from the others (fixed).
    pub const fn calculated_parameter(mut self) -> Self {
        self.causality = Causality::CalculatedParameter;
        self.variability = Variability::Fixed;
        self
    }

    /// A local (internal) variable exposed for diagnostics.
    pub const fn local(mut self) -> Self {
        self.causality = Causality::Local;
        self
    }

    /// A discrete output (an Enumeration is a parameter when built; this makes it an
    /// output that changes only at events, e.g. the driver's segment kind).
    pub const fn output_discrete(mut self) -> Self {
        self.causality = Causality::Output;
        self.variability = Variability::Discrete;
        self
    }

    /// An output that is piecewise constant between communication points.
    pub const fn discrete(mut self) -> Self {
        self.variability = Variability::Discrete;
        self
    }

    /// Inputs this output depends on directly.
    /// Computed by `Model::update_derived_outputs`, on demand (see the field).
    pub const fn derived(mut self) -> Self {
        self.derived = true;
        self
    }

    pub const fn depends_on(mut self, inputs: &'static [&'static str]) -> Self {
        self.depends_on = inputs;
        self
    }

    /// Inputs and parameters this output or calculated parameter depends on directly in
    /// initialization mode.
    pub const fn initially_depends_on(mut self, knowns: &'static [&'static str]) -> Self {
        self.initial_depends_on = knowns;
        self
    }

    pub const fn display(mut self, unit: &'static str) -> Self {
        if let Access::Real { display_unit, .. } = &mut self.access {
            *display_unit = Some(unit);
        }
        self
    }

    // A bound set twice (`.min(a).max(b).min(a)`) fails the table's compilation: each
    // range is declared once.

    /// Lower bound, inclusive.
    pub const fn min(mut self, value: f64) -> Self {
        if let Access::Real { min, .. } = &mut self.access {
            assert!(matches!(*min, Bound::None), "a lower bound declared twice");
            *min = Bound::Inclusive(value);
        }
        self
    }

    /// Lower bound, exclusive (value must be greater).
    pub const fn above(mut self, value: f64) -> Self {
        if let Access::Real { min, .. } = &mut self.access {
            assert!(matches!(*min, Bound::None), "a lower bound declared twice");
            *min = Bound::Exclusive(value);
        }
        self
    }

    /// Upper bound, inclusive.
    pub const fn max(mut self, value: f64) -> Self {
        if let Access::Real { max, .. } = &mut self.access {
            assert!(matches!(*max, Bound::None), "a upper bound declared twice");
            *max = Bound::Inclusive(value);
        }
        self
    }

    /// Upper bound, exclusive.
    pub const fn below(mut self, value: f64) -> Self {
        if let Access::Real { max, .. } = &mut self.access {
            assert!(matches!(*max, Bound::None), "a upper bound declared twice");
            *max = Bound::Exclusive(value);
        }
        self
    }

    /// Integer range, inclusive.
    pub const fn range(mut self, lo: i32, hi: Option<i32>) -> Self {
        if let Access::Integer { min, max, .. } = &mut self.access {
            *min = Some(lo);
            *max = hi;
        }
        self
    }

    /// The element the XML declares it with.
    pub const fn kind(&self) -> Kind {
        match self.access {
            Access::Real { .. } => Kind::Real,
            Access::Integer { .. } => Kind::Integer,
            Access::Enumeration { .. } => Kind::Enumeration,
            Access::Boolean { .. } => Kind::Boolean,
            Access::String { .. } => Kind::String,
        }
    }

    /// The kind of fmi2Get/fmi2Set it is accessed with (an Enumeration through Integer).
    pub const fn base_type(&self) -> Kind {
        self.kind().access()
    }

    pub const fn is_settable(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }

    /// The FMI `initial` attribute implied by causality (None where it must be omitted).
    pub const fn initial(&self) -> Option<Initial> {
        match self.causality {
            Causality::Parameter => Some(Initial::Exact),
            Causality::CalculatedParameter | Causality::Output | Causality::Local => {
                Some(Initial::Calculated)
            }
            Causality::Input | Causality::Independent => None,
        }
    }

    /// Whether the XML carries a start value (parameters and inputs).
    pub const fn has_start(&self) -> bool {
        self.is_settable()
    }

    /// The variable's value in `model`, typed as the XML writes it.
    pub fn value(&self, model: &M) -> Value {
        match &self.access {
            Access::Real { get, .. } => Value::Real(get(model)),
            Access::Integer { get, .. } => Value::Integer(get(model)),
            Access::Enumeration { get, .. } => Value::Enumeration(get(model)),
            Access::Boolean { get, .. } => Value::Boolean(get(model)),
            Access::String { get, .. } => Value::String(get(model).to_string()),
        }
    }

    /// Whether the value in `model` lies in the declared range (an Enumeration: is one of its
    /// items); the message names the variable, its range and the value. What every set checks,
    /// and initialization and a restored FMU state check for every parameter and input.
    pub fn check_range(&self, model: &M) -> Result<(), String> {
        match &self.access {
            Access::Real {
                get,
                min,
                max,
                unit,
                ..
            } => check_real_range(self.name, get(model), *min, *max, unit),
            Access::Integer { get, min, max, .. } => {
                check_integer_range(self.name, get(model), *min, *max)
            }
            Access::Enumeration {
                get,
                items,
                type_name,
                ..
            } => check_item(self.name, get(model), type_name, items),
            Access::Boolean { .. } | Access::String { .. } => Ok(()),
        }
    }
}

/// Whether `value` is one of the (1-based) items of Enumeration `type_name`; the message
/// lists them.
pub fn check_item(
    name: &str,
    value: i32,
    type_name: &str,
    items: &[(&str, &str)],
) -> Result<(), String> {
    if value >= 1 && value as usize <= items.len() {
        return Ok(());
    }
    let names: Vec<String> = items
        .iter()
        .enumerate()
        .map(|(k, it)| format!("{} = {}", k + 1, it.0))
        .collect();
    Err(format!(
        "{name} = {value} is not an item of {type_name}: must be one of {}",
        names.join(", ")
    ))
}

/// Whether `value` is finite and within its bounds (the test every fmi2SetReal makes).
#[inline]
pub fn real_in_range(value: f64, min: Bound, max: Bound) -> bool {
    let low_ok = match min {
        Bound::None => true,
        Bound::Inclusive(lo) => value >= lo,
        Bound::Exclusive(lo) => value > lo,
    };
    let high_ok = match max {
        Bound::None => true,
        Bound::Inclusive(hi) => value <= hi,
        Bound::Exclusive(hi) => value < hi,
    };
    value.is_finite() && low_ok && high_ok
}

/// Checks a Real against its declared range; the message names the variable, the value and
/// the allowed range.
/// Inlined into every fmi2SetReal: the test only; the message is built out of line.
#[inline]
pub fn check_real_range(
    name: &str,
    value: f64,
    min: Bound,
    max: Bound,
    unit: &str,
) -> Result<(), String> {
    if real_in_range(value, min, max) {
        Ok(())
    } else {
        Err(real_range_message(name, value, min, max, unit))
    }
}

#[cold]
#[inline(never)]
fn real_range_message(name: &str, value: f64, min: Bound, max: Bound, unit: &str) -> String {
    if !value.is_finite() {
        return format!("{name} = {} is not a finite number", format_real(value));
    }
    let unit = if unit == "1" || unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    let lower = match min {
        Bound::None => None,
        Bound::Inclusive(lo) => Some(format!(">= {}{unit}", format_real(lo))),
        Bound::Exclusive(lo) => Some(format!("> {}{unit}", format_real(lo))),
    };
    let upper = match max {
        Bound::None => None,
        Bound::Inclusive(hi) => Some(format!("<= {}{unit}", format_real(hi))),
        Bound::Exclusive(hi) => Some(format!("< {}{unit}", format_real(hi))),
    };
    let range = match (lower, upper) {
        (Some(l), Some(u)) => format!("{l} and {u}"),
        (Some(l), None) => l,
        (None, Some(u)) => u,
        (None, None) => String::new(),
    };
    format!(
        "{name} = {}{unit} is out of range: must be {range}",
        format_real(value)
    )
}

pub fn check_integer_range(
    name: &str,
    value: i32,
    min: Option<i32>,
    max: Option<i32>,
) -> Result<(), String> {
    match (min, max) {
        (Some(lo), _) if value < lo => Err(match max {
            Some(hi) => format!("{name} = {value} is out of range: must be between {lo} and {hi}"),
            None => format!("{name} = {value} is out of range: must be >= {lo}"),
        }),
        (lo, Some(hi)) if value > hi => Err(match lo {
            Some(lo) => format!("{name} = {value} is out of range: must be between {lo} and {hi}"),
            None => format!("{name} = {value} is out of range: must be <= {hi}"),
        }),
        _ => Ok(()),
    }
}

/// The value reference of the variable at `table_index`: its position in the table. So value
/// references are unique across base types (FMI 2.0 allows them to repeat per type, FMI 3
/// forbids it, and a master that moves every value with fmi2GetReal/fmi2SetReal then hits an
/// error instead of another type's variable), and resolving one is an index.
pub const fn value_reference(table_index: usize) -> u32 {
    table_index as u32
}

/// Why value reference `vr` names no variable of `base`, for the refusal.
#[cold]
#[inline(never)]
pub fn wrong_value_reference<M>(vars: &[Variable<M>], base: Kind, vr: u32) -> String {
    match vars.get(vr as usize) {
        Some(v) => {
            let kind = match v.access {
                Access::Enumeration { .. } => "an Enumeration (accessed as Integer)",
                _ => match v.base_type() {
                    Kind::Real => "a Real",
                    Kind::Integer | Kind::Enumeration => "an Integer",
                    Kind::Boolean => "a Boolean",
                    Kind::String => "a String",
                },
            };
            format!(
                "value reference {vr} is '{}', {kind} variable, not a {}",
                v.name,
                base.as_str()
            )
        }
        None if !vars.iter().any(|v| v.base_type() == base) => format!(
            "unknown value reference {vr} (this FMU has no {} variables)",
            base.as_str()
        ),
        None => format!(
            "unknown value reference {vr} (value references are 0..{})",
            vars.len() - 1
        ),
    }
}

/// How one value is read, resolved once per instance for the per-step gets.
pub struct Read<M, T> {
    pub get: fn(&M) -> T,
    /// Computed by `Model::update_derived_outputs`.
    pub derived: bool,
}

impl<M, T> Clone for Read<M, T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<M, T> Copy for Read<M, T> {}

/// A Real value reference resolved once per instance: what the per-step fmi2GetReal and
/// fmi2SetReal need, without going through the variable table. Anything these cannot
/// decide alone (a parameter, a refused value, an unknown reference) takes the general path.
pub struct RealSlot<M> {
    pub read: Read<M, f64>,
    /// Only for inputs: the one causality that can be set in every phase that allows a set.
    pub set_input: Option<fn(&mut M, f64)>,
    pub min: Bound,
    pub max: Bound,
}

impl<M> RealSlot<M> {
    /// The slot of each variable by value reference: `None` where it is not a Real.
    pub fn table(vars: &[Variable<M>]) -> Vec<Option<RealSlot<M>>> {
        vars.iter()
            .map(|v| match v.access {
                Access::Real {
                    get, set, min, max, ..
                } => Some(RealSlot {
                    read: Read {
                        get,
                        derived: v.derived,
                    },
                    set_input: set.filter(|_| v.causality == Causality::Input),
                    min,
                    max,
                }),
                _ => None,
            })
            .collect()
    }
}

/// How each variable is read as a Boolean, by value reference: `None` where it is not one.
pub fn boolean_reads<M>(vars: &[Variable<M>]) -> Vec<Option<Read<M, bool>>> {
    vars.iter()
        .map(|v| match v.access {
            Access::Boolean { get, .. } => Some(Read {
                get,
                derived: v.derived,
            }),
            _ => None,
        })
        .collect()
}
