//! Why a modelDescription.xml was refused: the line, the element and what is wrong with it.

use std::fmt;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    /// 1-based line of the element in the document (of the fault, for syntax errors).
    pub line: usize,
    /// The element, e.g. `ScalarVariable 'v'` or `fmiModelDescription`.
    pub element: String,
    pub kind: ErrorKind,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// Not well-formed XML (quick-xml's message).
    Syntax(String),
    /// The root element is not fmiModelDescription.
    NotAModelDescription {
        root: String,
    },
    /// fmiVersion is not 2.0.
    UnsupportedVersion {
        version: String,
    },
    MissingElement {
        name: &'static str,
    },
    /// An element that may appear once appears again.
    DuplicateElement {
        name: String,
    },
    MissingAttribute {
        name: &'static str,
    },
    InvalidAttribute {
        name: &'static str,
        value: String,
        reason: String,
    },
    /// A ScalarVariable without one of Real, Integer, Boolean, String, Enumeration.
    MissingTypeElement,
    /// An Enumeration variable without declaredType.
    MissingDeclaredType,
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "modelDescription.xml line {}: ", self.line)?;
        if !self.element.is_empty() {
            write!(f, "<{}>: ", self.element)?;
        }
        match &self.kind {
            ErrorKind::Syntax(m) => write!(f, "not well-formed XML: {m}"),
            ErrorKind::NotAModelDescription { root } => {
                write!(f, "the root element is <{root}>, not <fmiModelDescription>")
            }
            ErrorKind::UnsupportedVersion { version } => {
                write!(f, "fmiVersion is '{version}'; only FMI 2.0 is read")
            }
            ErrorKind::MissingElement { name } => write!(f, "lacks the element <{name}>"),
            ErrorKind::DuplicateElement { name } => {
                write!(f, "has more than one <{name}>")
            }
            ErrorKind::MissingAttribute { name } => write!(f, "lacks the attribute {name}"),
            ErrorKind::InvalidAttribute {
                name,
                value,
                reason,
            } => write!(f, "{name}=\"{value}\": {reason}"),
            ErrorKind::MissingTypeElement => write!(
                f,
                "has no type element (Real, Integer, Boolean, String or Enumeration)"
            ),
            ErrorKind::MissingDeclaredType => {
                write!(f, "an Enumeration needs declaredType")
            }
        }
    }
}

impl std::error::Error for Error {}
