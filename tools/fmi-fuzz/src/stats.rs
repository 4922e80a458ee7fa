//! What a run did: calls by function and by result, and observations that are not failures.

use std::collections::BTreeMap;

#[derive(Default)]
pub struct Stats {
    pub sequences: u64,
    pub calls: u64,
    pub by_status: [u64; 5],
    pub by_function: BTreeMap<&'static str, u64>,
    /// Results by function and status ("fmi2DoStep OK").
    pub by_result: BTreeMap<String, u64>,
    /// Observations that are not failures (counted by kind).
    pub notes: BTreeMap<String, u64>,
}

impl Stats {
    pub fn merge(&mut self, other: &Stats) {
        self.sequences += other.sequences;
        self.calls += other.calls;
        for i in 0..5 {
            self.by_status[i] += other.by_status[i];
        }
        for (k, v) in &other.by_function {
            *self.by_function.entry(k).or_default() += v;
        }
        for (k, v) in &other.by_result {
            *self.by_result.entry(k.clone()).or_default() += v;
        }
        for (k, v) in &other.notes {
            *self.notes.entry(k.clone()).or_default() += v;
        }
    }
    pub fn summary(&self) -> String {
        let mut s = format!(
            "{} sequences, {} calls; results: OK {}, Warning {}, Discard {}, Error {}, Fatal {}",
            self.sequences,
            self.calls,
            self.by_status[0],
            self.by_status[1],
            self.by_status[2],
            self.by_status[3],
            self.by_status[4]
        );
        if !self.notes.is_empty() {
            s.push_str("\n  notes:");
            for (k, v) in &self.notes {
                s.push_str(&format!("\n    {v} x {k}"));
            }
        }
        s
    }
}

// ---- watchdog ----------------------------------------------------------------------------------
