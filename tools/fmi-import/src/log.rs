//! What an FMU logs through the importer's logger.

use std::sync::Mutex;

/// One message an FMU logged.
#[derive(Clone, Debug)]
pub struct LogLine {
    pub instance: String,
    pub status: u32,
    pub category: String,
    pub message: String,
}

/// Where an instance's log lines go; `echo` also prints them to stderr.
#[derive(Default)]
pub struct LogCapture {
    pub lines: Mutex<Vec<LogLine>>,
    pub echo: bool,
}
