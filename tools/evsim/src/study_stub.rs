//! STUB, to be replaced at merge by the study branch's `crate::study::definition_json()`
//! (delete this file, and in cli.rs and list.rs use `crate::study::definition_json`).
//!
//! Until then `evsim study`, the procedures in `--help` and `evsim list` read this
//! subset of the study definition's JSON (format "evsim-study/1", keys as in the shared
//! contract). Only `format`, `default_step_s`, `trace_rate_hz`, `procedures`,
//! `stop_reasons`, `finished_variable` and `trace_columns` are filled; the rest of the
//! definition (energy groups, stored terms, summary fields) is the study branch's.

use serde_json::json;

pub fn definition_json() -> String {
    let columns: Vec<_> = crate::runner::TRACE_COLUMNS
        .iter()
        .map(|(name, variable)| {
            json!({
                "name": name,
                "variable": if variable.is_empty() { None } else { Some(variable) },
            })
        })
        .collect();
    let item = |name: &str, description: &str| json!({"name": name, "description": description});
    serde_json::to_string_pretty(&json!({
        "format": "evsim-study/1",
        "default_step_s": crate::runner::DEFAULT_STEP,
        "trace_rate_hz": 1,
        "procedures": [
            item("wltc", "One WLTC (three or four phases, see driver.extra_high), then finished"),
            item("city", "The city cycle (low + medium phases) repeated until the end condition"),
            item("consecutive", "WLTC followed by a city cycle, repeated until the end condition"),
            item("stp", "Shortened test procedure: DS1, CSS_M, DS2, CSS_E (each DS = WLTC + city)"),
            item("custom", "The speed trace of driver.cycle_file, once or repeated"),
        ],
        "stop_reasons": [
            item("depleted", "the battery reached its end of discharge"),
            item("break_off", "the WLTP break-off criterion"),
            item("end_of_procedure", "the procedure ended"),
            item("max_time", "--max-time was reached"),
        ],
        "finished_variable": "driver.finished",
        "trace_columns": columns,
    }))
    .expect("a JSON value serializes")
}
