//! The enumerated attributes of FMI 2.0 and the one typed value, each with `FromStr` and
//! `Display` in the XML's spelling.

use std::fmt;
use std::str::FromStr;

/// A number as FMI tools read it back bit for bit: the shortest round-trip form, in
/// exponent notation where the plain one would be long.
pub fn format_real(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e15).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A word that is not one of an enumerated attribute's values; the reader adds where.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownWord {
    pub word: String,
    /// The allowed spellings, for the message.
    pub expected: &'static [&'static str],
}

impl fmt::Display for UnknownWord {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(
            f,
            "'{}' is not one of {}",
            self.word,
            self.expected.join(", ")
        )
    }
}

impl std::error::Error for UnknownWord {}

/// An enum whose variants are XML words, with `as_str`, `Display`, `FromStr` and `ALL`.
macro_rules! xml_enum {
    ($(#[$doc:meta])* $name:ident { $($variant:ident = $word:literal),+ $(,)? }) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
        pub enum $name {
            $($variant),+
        }

        impl $name {
            pub const ALL: &'static [$name] = &[$($name::$variant),+];
            const WORDS: &'static [&'static str] = &[$($word),+];

            pub const fn as_str(self) -> &'static str {
                match self {
                    $($name::$variant => $word),+
                }
            }
        }

        impl fmt::Display for $name {
            fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(self.as_str())
            }
        }

        impl FromStr for $name {
            type Err = UnknownWord;
            fn from_str(s: &str) -> Result<Self, UnknownWord> {
                match s {
                    $($word => Ok($name::$variant),)+
                    _ => Err(UnknownWord { word: s.to_string(), expected: Self::WORDS }),
                }
            }
        }
    };
}

xml_enum! {
    /// FMI 2.0 causality (default `local`).
    Causality {
        Parameter = "parameter",
        CalculatedParameter = "calculatedParameter",
        Input = "input",
        Output = "output",
        Local = "local",
        Independent = "independent",
    }
}

xml_enum! {
    /// FMI 2.0 variability (default `continuous`).
    Variability {
        Constant = "constant",
        Fixed = "fixed",
        Tunable = "tunable",
        Discrete = "discrete",
        Continuous = "continuous",
    }
}

xml_enum! {
    /// FMI 2.0 `initial`.
    Initial {
        Exact = "exact",
        Approx = "approx",
        Calculated = "calculated",
    }
}

xml_enum! {
    /// The type element of a ScalarVariable. An Enumeration is read and written through the
    /// Integer functions of the C API ([`Kind::access`]).
    Kind {
        Real = "Real",
        Integer = "Integer",
        Boolean = "Boolean",
        String = "String",
        Enumeration = "Enumeration",
    }
}

impl Kind {
    /// The kind of fmi2Get/fmi2Set function the variable is accessed with.
    pub const fn access(self) -> Kind {
        match self {
            Kind::Enumeration => Kind::Integer,
            k => k,
        }
    }
}

xml_enum! {
    /// One entry of `dependenciesKind`.
    DependencyKind {
        Dependent = "dependent",
        Constant = "constant",
        Fixed = "fixed",
        Tunable = "tunable",
        Discrete = "discrete",
    }
}

xml_enum! {
    /// `variableNamingConvention`.
    NamingConvention {
        Flat = "flat",
        Structured = "structured",
    }
}

/// A start, min or max value, of the variable's kind.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    Real(f64),
    Integer(i32),
    Boolean(bool),
    String(String),
    /// The item's value (1-based in our FMUs; any integer in FMI).
    Enumeration(i32),
}

impl Value {
    /// Parses an attribute of a variable of `kind`.
    pub fn parse(kind: Kind, text: &str) -> Result<Value, String> {
        let bad = |what: &str| format!("'{text}' is not {what}");
        match kind {
            Kind::Real => text
                .trim()
                .parse()
                .map(Value::Real)
                .map_err(|_| bad("a real number")),
            Kind::Integer => text
                .trim()
                .parse()
                .map(Value::Integer)
                .map_err(|_| bad("an integer")),
            Kind::Enumeration => text
                .trim()
                .parse()
                .map(Value::Enumeration)
                .map_err(|_| bad("an integer")),
            // xs:boolean also allows 1 and 0.
            Kind::Boolean => match text.trim() {
                "true" | "1" => Ok(Value::Boolean(true)),
                "false" | "0" => Ok(Value::Boolean(false)),
                _ => Err(bad("a boolean (true or false)")),
            },
            Kind::String => Ok(Value::String(text.to_string())),
        }
    }

    pub const fn kind(&self) -> Kind {
        match self {
            Value::Real(_) => Kind::Real,
            Value::Integer(_) => Kind::Integer,
            Value::Boolean(_) => Kind::Boolean,
            Value::String(_) => Kind::String,
            Value::Enumeration(_) => Kind::Enumeration,
        }
    }

    /// The number, for Real, Integer and Enumeration values (bounds, sampling).
    pub fn as_f64(&self) -> Option<f64> {
        match *self {
            Value::Real(v) => Some(v),
            Value::Integer(v) | Value::Enumeration(v) => Some(f64::from(v)),
            Value::Boolean(_) | Value::String(_) => None,
        }
    }

    /// The integer, for Integer and Enumeration values.
    pub fn as_i32(&self) -> Option<i32> {
        match *self {
            Value::Integer(v) | Value::Enumeration(v) => Some(v),
            _ => None,
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match *self {
            Value::Boolean(b) => Some(b),
            _ => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match self {
            Value::String(s) => Some(s),
            _ => None,
        }
    }
}

/// The XML text of the value (Reals in [`format_real`]'s round-trip form).
impl fmt::Display for Value {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        match self {
            Value::Real(v) => f.write_str(&format_real(*v)),
            Value::Integer(v) | Value::Enumeration(v) => write!(f, "{v}"),
            Value::Boolean(b) => write!(f, "{b}"),
            Value::String(s) => f.write_str(s),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_round_trip_and_unknown_words_list_the_choices() {
        for c in Causality::ALL {
            assert_eq!(c.as_str().parse::<Causality>(), Ok(*c));
        }
        for k in Kind::ALL {
            assert_eq!(k.to_string().parse::<Kind>(), Ok(*k));
        }
        let err = "Output".parse::<Causality>().unwrap_err();
        assert_eq!(err.word, "Output");
        assert!(err.expected.contains(&"output"));
    }

    #[test]
    fn values_parse_by_kind_and_print_as_written() {
        assert_eq!(Value::parse(Kind::Real, "1e-5"), Ok(Value::Real(1e-5)));
        assert_eq!(Value::Real(1e-5).to_string(), "1e-5");
        assert_eq!(Value::Real(0.001).to_string(), "0.001");
        assert_eq!(Value::parse(Kind::Boolean, "1"), Ok(Value::Boolean(true)));
        assert!(Value::parse(Kind::Integer, "1.5").is_err());
        assert!(Value::parse(Kind::Real, "fast").is_err());
        assert_eq!(
            Value::parse(Kind::Enumeration, "2").unwrap().as_f64(),
            Some(2.0)
        );
    }
}
