//! What the runtime logs and with which status: FMI's status values, the log categories that
//! modelDescription.xml declares, and the sink the lines go to. Data only, at the bottom of
//! the crate (the XML writer and the instance both read the categories).

/// FMI status, in increasing severity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

/// The log categories declared in modelDescription.xml.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Category {
    Events,
    Warning,
    Discard,
    Error,
    Fatal,
    All,
}

pub const CATEGORIES: &[(Category, &str, &str)] = &[
    (
        Category::Events,
        "logEvents",
        "Model events: depletion, segment changes, stops",
    ),
    (
        Category::Warning,
        "logStatusWarning",
        "Calls that return fmi2Warning",
    ),
    (
        Category::Discard,
        "logStatusDiscard",
        "Calls that return fmi2Discard",
    ),
    (
        Category::Error,
        "logStatusError",
        "Calls that return fmi2Error: what was wrong",
    ),
    (
        Category::Fatal,
        "logStatusFatal",
        "Calls that return fmi2Fatal",
    ),
    (Category::All, "logAll", "Every FMI call with its arguments"),
];

impl Category {
    pub fn name(self) -> &'static str {
        CATEGORIES
            .iter()
            .find(|c| c.0 == self)
            .map_or("logAll", |c| c.1)
    }
    /// The category's bit in the enabled/disabled masks: its position in CATEGORIES (a
    /// test checks the two agree). A match, because every fmi2DoStep asks twice.
    pub(crate) const fn bit(self) -> u8 {
        1 << match self {
            Category::Events => 0,
            Category::Warning => 1,
            Category::Discard => 2,
            Category::Error => 3,
            Category::Fatal => 4,
            Category::All => 5,
        }
    }
    /// Status categories are on unless disabled by name; debug ones need loggingOn.
    pub(crate) fn is_debug(self) -> bool {
        matches!(self, Category::Events | Category::All)
    }
}

/// Where log lines go: the importer's logger callback, or a test's buffer.
pub trait LogSink {
    fn emit(&self, status: Status, category: Category, message: &str);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The mask bits the log filter uses are the categories' positions in CATEGORIES, the
    /// order modelDescription.xml declares them in.
    #[test]
    fn category_bits_are_their_positions() {
        for (k, (category, _, _)) in CATEGORIES.iter().enumerate() {
            assert_eq!(category.bit(), 1 << k, "{}", category.name());
        }
    }
}
