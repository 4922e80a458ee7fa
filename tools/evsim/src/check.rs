//! `evsim check VENDOR.fmu --role R`: a vendor FMU against the role's contract
//! (contract.rs), variable by variable, with a proposed name mapping, what each missing
//! optional output costs the study, and behaviour probes through the C ABI.
//!
//! Exit codes: 0 compatible (warnings allowed), 2 compatible once the proposed mapping is
//! confirmed (`--map contract=vendor ...`), 1 refused.

use crate::contract::{self, Conversion, Entry, FmuUnits, Need, Role, UnitMatch};
use crate::fmu::{self, Instance, Library};
use crate::md::{self, Causality, Kind, ModelDescription};
use crate::ssp;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// contract name -> vendor name.
pub type NameMap = BTreeMap<String, String>;

/// `--map` values: `contract=vendor` pairs, or files of such lines (`#` starts a comment).
pub fn parse_maps(values: &[String]) -> Result<NameMap, String> {
    let mut map = NameMap::new();
    let mut add = |pair: &str, origin: &str| -> Result<(), String> {
        let (a, b) = pair
            .split_once('=')
            .ok_or_else(|| format!("{origin}: '{pair}' is not contract_name=vendor_name"))?;
        let (a, b) = (a.trim(), b.trim());
        if a.is_empty() || b.is_empty() {
            return Err(format!("{origin}: '{pair}' has an empty side"));
        }
        if let Some(old) = map.insert(a.to_string(), b.to_string()) {
            if old != b {
                return Err(format!("{origin}: {a} is mapped to both {old} and {b}"));
            }
        }
        Ok(())
    };
    for v in values {
        if v.contains('=') {
            add(v, "--map")?;
        } else {
            let text = std::fs::read_to_string(v).map_err(|e| format!("--map {v}: {e}"))?;
            for (k, line) in text.lines().enumerate() {
                let line = line.split('#').next().unwrap_or("").trim();
                if !line.is_empty() {
                    add(line, &format!("{v}:{}", k + 1))?;
                }
            }
        }
    }
    Ok(map)
}

/// A vendor FMU, unpacked.
pub struct Vendor {
    pub path: PathBuf,
    pub md: ModelDescription,
    pub units: FmuUnits,
    pub dir: tempfile::TempDir,
}

impl Vendor {
    pub fn open(path: &Path) -> Result<Vendor, String> {
        let dir = tempfile::Builder::new()
            .prefix("evsim-check-")
            .tempdir()
            .map_err(|e| format!("a temporary directory: {e}"))?;
        ssp::extract(path, dir.path())?;
        let xml = std::fs::read_to_string(dir.path().join("modelDescription.xml"))
            .map_err(|e| format!("{}: no modelDescription.xml: {e}", path.display()))?;
        let units = contract::read_units(&xml).map_err(|e| format!("{}: {e}", path.display()))?;
        if !units.co_simulation {
            return Err(format!(
                "{}: {} (no <CoSimulation> element): the system needs an FMI 2.0 co-simulation FMU, one that steps itself with fmi2DoStep",
                path.display(),
                if units.model_exchange {
                    "is a Model Exchange FMU only"
                } else {
                    "declares neither co-simulation nor model exchange"
                }
            ));
        }
        let md = md::parse(&xml).map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Vendor {
            path: path.to_path_buf(),
            md,
            units,
            dir,
        })
    }

    pub fn binary(&self) -> PathBuf {
        self.dir
            .path()
            .join("binaries/linux64")
            .join(format!("{}.so", self.md.model_identifier))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Ok,
    Info,
    Warning,
    Error,
}

impl Severity {
    fn label(self) -> &'static str {
        match self {
            Severity::Ok => "ok",
            Severity::Info => "info",
            Severity::Warning => "warning",
            Severity::Error => "error",
        }
    }
}

/// How a contract variable was found in the vendor FMU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Found {
    ByName,
    Mapped,
    Proposed,
    Missing,
}

/// One contract variable's verdict.
#[derive(Clone, Debug)]
pub struct Line {
    pub entry: &'static Entry,
    pub vendor: Option<String>,
    pub found: Found,
    /// vendor unit -> contract unit, for Real variables that convert.
    pub conversion: Conversion,
    pub vendor_unit: Option<String>,
    pub severity: Severity,
    pub message: String,
}

/// A behaviour probe's outcome.
#[derive(Clone, Debug)]
pub struct Probe {
    pub name: String,
    pub passed: bool,
    pub detail: String,
}

pub struct Report {
    pub fmu: PathBuf,
    pub model_identifier: String,
    pub role: &'static Role,
    pub lines: Vec<Line>,
    pub probes: Vec<Probe>,
    /// Problems outside the table (unmapped --map names, probes that could not run).
    pub notes: Vec<(Severity, String)>,
}

impl Report {
    pub fn errors(&self) -> usize {
        self.lines
            .iter()
            .filter(|l| l.severity == Severity::Error)
            .count()
            + self.probes.iter().filter(|p| !p.passed).count()
            + self
                .notes
                .iter()
                .filter(|(s, _)| *s == Severity::Error)
                .count()
    }

    pub fn unconfirmed(&self) -> usize {
        self.lines
            .iter()
            .filter(|l| l.found == Found::Proposed)
            .count()
    }

    /// (verdict, exit code).
    pub fn verdict(&self) -> (&'static str, u8) {
        if self.errors() > 0 {
            ("refused", 1)
        } else if self.unconfirmed() > 0 {
            ("compatible once the proposed mapping is confirmed", 2)
        } else {
            ("compatible", 0)
        }
    }

    /// The mapping to use: confirmed and proposed, contract name -> vendor name (only where
    /// the names differ).
    pub fn mapping(&self) -> NameMap {
        self.lines
            .iter()
            .filter_map(|l| {
                let v = l.vendor.as_ref()?;
                (v != l.entry.name).then(|| (l.entry.name.to_string(), v.clone()))
            })
            .collect()
    }

    pub fn text(&self) -> String {
        let mut s = format!(
            "{} ({}) against the {} contract:\n",
            self.fmu.display(),
            self.model_identifier,
            self.role.name
        );
        for l in &self.lines {
            let vendor = match (&l.vendor, l.found) {
                (Some(v), Found::ByName) => v.clone(),
                (Some(v), Found::Mapped) => format!("{v} (mapped)"),
                (Some(v), Found::Proposed) => format!("{v} (proposed)"),
                _ => "-".into(),
            };
            s.push_str(&format!(
                "  {:<8} {:<18} {:<26} {}\n",
                l.severity.label(),
                l.entry.name,
                vendor,
                l.message
            ));
        }
        for (sev, n) in &self.notes {
            s.push_str(&format!("  {:<8} {n}\n", sev.label()));
        }
        if !self.probes.is_empty() {
            s.push_str("probes (through the C ABI, at the study's default step):\n");
            for p in &self.probes {
                s.push_str(&format!(
                    "  {:<8} {}: {}\n",
                    if p.passed { "pass" } else { "FAIL" },
                    p.name,
                    p.detail
                ));
            }
        }
        let proposed: Vec<String> = self
            .lines
            .iter()
            .filter(|l| l.found == Found::Proposed)
            .filter_map(|l| Some(format!("--map {}={}", l.entry.name, l.vendor.as_ref()?)))
            .collect();
        if !proposed.is_empty() {
            s.push_str(&format!(
                "proposed mapping (confirm it): {}\n",
                proposed.join(" ")
            ));
        }
        let (verdict, code) = self.verdict();
        s.push_str(&format!(
            "verdict: {verdict} ({} errors; exit {code})\n",
            self.errors()
        ));
        s
    }

    /// The report as JSON (`evsim check --json`).
    pub fn json(&self) -> String {
        #[derive(serde::Serialize)]
        struct Variable<'a> {
            name: &'a str,
            causality: &'a str,
            #[serde(rename = "type")]
            kind: String,
            unit: &'a str,
            need: &'a str,
            vendor: Option<&'a str>,
            found: String,
            vendor_unit: Option<&'a str>,
            factor: f64,
            offset: f64,
            severity: &'a str,
            message: &'a str,
        }
        #[derive(serde::Serialize)]
        struct Note<'a> {
            severity: &'a str,
            message: &'a str,
        }
        #[derive(serde::Serialize)]
        struct ProbeJson<'a> {
            name: &'a str,
            passed: bool,
            detail: &'a str,
        }
        #[derive(serde::Serialize)]
        struct Json<'a> {
            fmu: String,
            model_identifier: &'a str,
            role: &'a str,
            verdict: &'a str,
            exit_code: u8,
            errors: usize,
            mapping: NameMap,
            variables: Vec<Variable<'a>>,
            notes: Vec<Note<'a>>,
            probes: Vec<ProbeJson<'a>>,
        }
        let (verdict, exit_code) = self.verdict();
        let json = Json {
            fmu: self.fmu.display().to_string(),
            model_identifier: &self.model_identifier,
            role: self.role.name,
            verdict,
            exit_code,
            errors: self.errors(),
            mapping: self.mapping(),
            variables: self
                .lines
                .iter()
                .map(|l| Variable {
                    name: l.entry.name,
                    causality: l.entry.causality,
                    kind: format!("{:?}", l.entry.kind),
                    unit: l.entry.unit,
                    need: match l.entry.need {
                        Need::Connection => "connection",
                        Need::Report => "required",
                        Need::Optional(_) => "optional",
                    },
                    vendor: l.vendor.as_deref(),
                    found: format!("{:?}", l.found).to_lowercase(),
                    vendor_unit: l.vendor_unit.as_deref(),
                    factor: l.conversion.factor,
                    offset: l.conversion.offset,
                    severity: l.severity.label(),
                    message: &l.message,
                })
                .collect(),
            notes: self
                .notes
                .iter()
                .map(|(s, n)| Note {
                    severity: s.label(),
                    message: n,
                })
                .collect(),
            probes: self
                .probes
                .iter()
                .map(|p| ProbeJson {
                    name: &p.name,
                    passed: p.passed,
                    detail: &p.detail,
                })
                .collect(),
        };
        let mut text = serde_json::to_string_pretty(&json).expect("a report serializes");
        text.push('\n');
        text
    }
}

/// Whether a vendor variable of causality `have` can be the contract's `want` (a word of the
/// contract table).
fn causality_fits(want: &str, have: Causality) -> bool {
    want == have.as_str() || (want == "calculatedParameter" && have == Causality::Parameter)
}

fn words(s: &str) -> Vec<String> {
    // snake_case, dotted and camelCase names and free text alike
    let mut spaced = String::new();
    let mut prev_lower = false;
    for c in s.chars() {
        if c.is_uppercase() && prev_lower {
            spaced.push(' ');
        }
        prev_lower = c.is_lowercase();
        spaced.push(if c.is_alphanumeric() { c } else { ' ' });
    }
    spaced
        .split_whitespace()
        .map(str::to_lowercase)
        .filter(|w| {
            (w.len() >= 2 || w.chars().all(|c| c.is_ascii_digit()))
                && !matches!(w.as_str(), "the" | "of" | "in" | "at" | "to" | "by" | "and")
        })
        .collect()
}

/// How well vendor variable `v` fits contract entry `e` (None: it cannot be the one).
/// Returns (score, shared words).
fn score(e: &Entry, v: &md::ScalarVariable, units: &FmuUnits) -> Option<(u32, u32)> {
    if v.kind != e.kind || !causality_fits(e.causality, v.causality) {
        return None;
    }
    let mut s = 0;
    if e.kind == Kind::Real {
        match contract::match_unit(units, &v.name, e.unit) {
            UnitMatch::Same | UnitMatch::Convertible(..) => s += 4,
            UnitMatch::Undeclared => s += 1,
            UnitMatch::Incompatible(_) => return None,
        }
    }
    let theirs: Vec<String> = words(&format!("{} {}", v.name, v.description()));
    let ours: Vec<String> = words(&format!("{} {}", e.name, e.description));
    let shared = ours.iter().filter(|w| theirs.contains(w)).count() as u32;
    Some((s + shared, shared))
}

/// The contract table of `role` against the vendor FMU, with `map` applied.
pub fn compare(
    vendor: &Vendor,
    role: &'static Role,
    map: &NameMap,
) -> (Vec<Line>, Vec<(Severity, String)>) {
    let md = &vendor.md;
    let mut notes = Vec::new();
    for (ours, theirs) in map {
        if !role.entries.iter().any(|e| e.name == ours) {
            notes.push((
                Severity::Error,
                format!(
                    "--map {ours}={theirs}: '{ours}' is not a variable of the {} contract",
                    role.name
                ),
            ));
        }
        if md.variable(theirs).is_none() {
            notes.push((
                Severity::Error,
                format!(
                    "--map {ours}={theirs}: {} has no variable '{theirs}'",
                    md.model_identifier
                ),
            ));
        }
    }
    // Names taken: by an explicit mapping, or by a contract name present as it is.
    let mut found: Vec<(Option<String>, Found)> = role
        .entries
        .iter()
        .map(|e| match map.get(e.name) {
            Some(v) if md.variable(v).is_some() => (Some(v.clone()), Found::Mapped),
            Some(_) => (None, Found::Missing),
            None if md.variable(e.name).is_some() => (Some(e.name.to_string()), Found::ByName),
            None => (None, Found::Missing),
        })
        .collect();
    let mut taken: Vec<String> = found.iter().filter_map(|(v, _)| v.clone()).collect();
    // Proposals for the rest: the best-scoring pairs first, each vendor variable once.
    let mut candidates = Vec::new();
    for (k, e) in role.entries.iter().enumerate() {
        if found[k].1 != Found::Missing || map.contains_key(e.name) {
            continue;
        }
        for v in &md.variables {
            if taken.contains(&v.name) {
                continue;
            }
            if let Some((s, shared)) = score(e, v, &vendor.units) {
                candidates.push((s, shared, k, v.name.clone()));
            }
        }
    }
    candidates.sort_by(|a, b| b.0.cmp(&a.0).then(a.2.cmp(&b.2)));
    for (_, shared, k, name) in candidates {
        // A proposal needs more than a type and a dimension: two shared words at least.
        if shared < 2 || found[k].1 != Found::Missing || taken.contains(&name) {
            continue;
        }
        found[k] = (Some(name.clone()), Found::Proposed);
        taken.push(name);
    }

    let mut lines = Vec::new();
    for (e, (vendor_name, how)) in role.entries.iter().zip(found) {
        let mut line = Line {
            entry: e,
            vendor: vendor_name.clone(),
            found: how,
            conversion: Conversion::IDENTITY,
            vendor_unit: None,
            severity: Severity::Ok,
            message: String::new(),
        };
        let expected = format!(
            "expected {} {:?}{}",
            e.causality,
            e.kind,
            if e.unit.is_empty() {
                String::new()
            } else {
                format!(" in {}", e.unit)
            }
        );
        let Some(vn) = vendor_name else {
            if let Some(v) = map.get(e.name) {
                line.severity = Severity::Error;
                line.message = format!("mapped to '{v}', which the FMU does not have");
            } else {
                match e.need {
                    Need::Optional(lost) => {
                        line.severity = Severity::Warning;
                        line.message = format!("missing (optional): {lost}");
                    }
                    Need::Connection => {
                        line.severity = Severity::Error;
                        line.message = format!("missing: the SSD connects it ({expected}); map it with --map {}=VENDOR_NAME", e.name);
                    }
                    Need::Report => {
                        line.severity = Severity::Error;
                        line.message = format!("missing: evsim range reads it for the summary ({expected}); map it with --map {}=VENDOR_NAME", e.name);
                    }
                }
            }
            lines.push(line);
            continue;
        };
        let v = md.variable(&vn).expect("a found variable exists");
        if !causality_fits(e.causality, v.causality) {
            line.severity = Severity::Error;
            line.message = format!("{vn} has causality {}: {expected}", v.causality);
        } else if v.kind != e.kind {
            line.severity = Severity::Error;
            line.message = format!("{vn} is {:?}: {expected}", v.kind);
        } else if e.kind == Kind::Real {
            line.vendor_unit = vendor.units.variable_units.get(&vn).cloned();
            match contract::match_unit(&vendor.units, &vn, e.unit) {
                UnitMatch::Same => line.message = format!("{} {}", e.causality, e.unit),
                UnitMatch::Convertible(u, c) => {
                    line.severity = Severity::Info;
                    line.conversion = c;
                    line.message = format!(
                        "unit {u} converts: value in {} = {} * value in {u}{}",
                        e.unit,
                        c.factor,
                        if c.offset != 0.0 {
                            format!(" + {}", c.offset)
                        } else {
                            String::new()
                        }
                    );
                }
                UnitMatch::Undeclared => {
                    line.severity = Severity::Warning;
                    line.message = format!("no unit declared: taken as {}", e.unit);
                }
                UnitMatch::Incompatible(why) => {
                    line.severity = Severity::Error;
                    line.message = format!("{vn}: {why}; {expected}");
                }
            }
        } else {
            line.message = format!("{} {:?}", e.causality, e.kind);
        }
        if how == Found::Proposed && line.severity < Severity::Warning {
            line.severity = Severity::Warning;
            line.message = format!("proposed ({}): {}", vn, line.message);
        }
        lines.push(line);
    }
    (lines, notes)
}

/// Runs the whole check.
pub fn check(fmu_path: &Path, role: &'static Role, map: &NameMap) -> Result<Report, String> {
    let vendor = Vendor::open(fmu_path)?;
    let (lines, notes) = compare(&vendor, role, map);
    let mut report = Report {
        fmu: fmu_path.to_path_buf(),
        model_identifier: vendor.md.model_identifier.clone(),
        role,
        lines,
        probes: Vec::new(),
        notes,
    };
    if report.errors() == 0 {
        match probes(&vendor, &report) {
            Ok(p) => report.probes = p,
            Err(e) => report
                .notes
                .push((Severity::Error, format!("probes could not run: {e}"))),
        }
    }
    Ok(report)
}

// ---------------------------------------------------------------------------------------
// Behaviour probes: the vendor FMU alone, inputs set and outputs read in the contract's
// names and units through the mapping.

const PROBE_STEP: f64 = crate::study::DEFAULT_STEP;

struct Probed<'a> {
    fmu: Instance,
    lines: &'a [Line],
    md: &'a ModelDescription,
}

impl Probed<'_> {
    fn line(&self, name: &str) -> Option<&Line> {
        self.lines
            .iter()
            .find(|l| l.entry.name == name && l.vendor.is_some())
    }

    fn has(&self, name: &str) -> bool {
        self.line(name).is_some()
    }

    fn vr(&self, name: &str) -> Result<u32, String> {
        let l = self
            .line(name)
            .ok_or_else(|| format!("the FMU has no {name}"))?;
        self.md.vr(l.vendor.as_ref().expect("found"))
    }

    /// Reads a contract Real in the contract's unit.
    fn get(&self, name: &str) -> Result<f64, String> {
        let mut out = [0.0];
        self.fmu
            .get_real(&[self.vr(name)?], &mut out)
            .map_err(|e| format!("fmi2GetReal({name}): {e}"))?;
        Ok(self.line(name).expect("found").conversion.apply(out[0]))
    }

    fn get_bool(&self, name: &str) -> Result<bool, String> {
        let mut out = [false];
        self.fmu
            .get_boolean(&[self.vr(name)?], &mut out)
            .map_err(|e| format!("fmi2GetBoolean({name}): {e}"))?;
        Ok(out[0])
    }

    /// Sets a contract Real given in the contract's unit.
    fn set(&self, name: &str, value: f64) -> Result<(), String> {
        let c = self.line(name).expect("found").conversion.inverse();
        self.fmu
            .set_real(&[self.vr(name)?], &[c.apply(value)])
            .map_err(|e| format!("fmi2SetReal({name}): {e}"))?;
        Ok(())
    }

    fn step(&self, t: f64) -> Result<(), String> {
        let status = self
            .fmu
            .do_step(t, PROBE_STEP)
            .map_err(|e| format!("fmi2DoStep at t = {t} s, h = {PROBE_STEP} s: {e}"))?;
        if status != fmu::OK && status != fmu::WARNING {
            return Err(format!(
                "fmi2DoStep at t = {t} s, h = {PROBE_STEP} s returned {}",
                fmu::status_name(status)
            ));
        }
        Ok(())
    }

    /// Steps n times from t0, calling `each(t)` after every step; returns the end time.
    fn run(
        &self,
        t0: f64,
        n: usize,
        mut each: impl FnMut(&Self, f64) -> Result<(), String>,
    ) -> Result<f64, String> {
        let mut t = t0;
        for k in 0..n {
            self.step(t)?;
            t = t0 + (k + 1) as f64 * PROBE_STEP;
            each(self, t)?;
        }
        Ok(t)
    }
}

fn probe(name: &str, passed: bool, detail: String) -> Probe {
    Probe {
        name: name.to_string(),
        passed,
        detail,
    }
}

fn start<'a>(
    vendor: &'a Vendor,
    lines: &'a [Line],
    inputs: &[(&str, f64)],
) -> Result<(Probed<'a>, Vec<Probe>), String> {
    let md = &vendor.md;
    let lib = Library::load(&vendor.binary())?;
    let resources = fmu::file_uri(&vendor.dir.path().join("resources"));
    let inst = Instance::instantiate(&lib, "probe", &md.guid, Some(&resources), false, false)?;
    let p = Probed {
        fmu: inst,
        lines,
        md,
    };
    let mut out = Vec::new();
    let mut machine = Vec::new();
    let call = |what: &str, r: Result<u32, fmu::CallError>| match r {
        Ok(s) if s == fmu::OK || s == fmu::WARNING => Ok(()),
        Ok(s) => Err(format!("{what} returned {}", fmu::status_name(s))),
        Err(e) => Err(e.to_string()),
    };
    call(
        "fmi2SetupExperiment(0, no stop time)",
        p.fmu.setup_experiment(0.0, None),
    )?;
    machine.push("fmi2SetupExperiment");
    call(
        "fmi2EnterInitializationMode",
        p.fmu.enter_initialization_mode(),
    )?;
    for (n, v) in inputs {
        p.set(n, *v)?;
    }
    machine.push("fmi2EnterInitializationMode, inputs set");
    call(
        "fmi2ExitInitializationMode",
        p.fmu.exit_initialization_mode(),
    )?;
    machine.push("fmi2ExitInitializationMode");
    out.push(probe(
        "state machine",
        true,
        format!("{} accepted", machine.join(", ")),
    ));
    Ok((p, out))
}

fn finish(p: Probed, mut out: Vec<Probe>) -> Vec<Probe> {
    let t = p.fmu.terminate();
    let ok = matches!(t, Ok(s) if s == fmu::OK || s == fmu::WARNING);
    out.push(probe(
        "fmi2Terminate",
        ok,
        match t {
            Ok(s) => fmu::status_name(s).to_string(),
            Err(e) => e.to_string(),
        },
    ));
    out
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// The tolerance for an FMU's own energies against the master's integral of the power it
/// exchanges: the master samples the power at the communication points (trapezoid) while
/// the FMU integrates inside its steps; over the probes' smooth inputs the two differ by
/// the in-step variation of the bus voltage or speed, well under 0.5 %.
const BALANCE_TOL: f64 = 5e-3;

fn probes(vendor: &Vendor, report: &Report) -> Result<Vec<Probe>, String> {
    match report.role.name {
        "battery" => battery_probes(vendor, &report.lines),
        "motor-drive" => motor_probes(vendor, &report.lines),
        "vehicle" => vehicle_probes(vendor, &report.lines),
        _ => driver_probes(vendor, &report.lines),
    }
}

fn battery_probes(vendor: &Vendor, lines: &[Line]) -> Result<Vec<Probe>, String> {
    let (p, mut out) = start(vendor, lines, &[("i_load_1", 0.0), ("i_load_2", 0.0)])?;
    let soc0 = p.get("soc")?;
    let i = 50.0;
    p.set("i_load_1", i)?;
    p.set("i_load_2", i)?;
    // the power the battery delivers to the loads, as the master sees it
    let mut e_master = 0.0;
    let mut v_prev = p.get("v_bus")?;
    let t = p.run(0.0, 600, |p, _| {
        let v = p.get("v_bus")?;
        e_master += 0.5 * (v + v_prev) * 2.0 * i * PROBE_STEP;
        v_prev = v;
        Ok(())
    })?;
    let soc1 = p.get("soc")?;
    out.push(probe(
        "discharge current positive makes SOC fall",
        soc1 < soc0,
        format!("2 x {i} A for {t} s: soc {soc0:.6} -> {soc1:.6}"),
    ));
    let e_ocv = p.get("E_ocv")?;
    let e_fmu = e_ocv
        - p.get("E_loss_internal")?
        - p.get("E_loss_cable")?
        - p.get("E_aux")?
        - if p.has("E_rc_stored") {
            p.get("E_rc_stored")?
        } else {
            0.0
        };
    out.push(probe(
        "own energies close against the power delivered at the bus",
        rel(e_fmu, e_master) <= BALANCE_TOL,
        format!(
            "E_ocv - losses - E_aux = {e_fmu:.1} J, master's integral of v_bus (i_load_1 + i_load_2) = {e_master:.1} J ({:.2e} relative, tolerance {BALANCE_TOL})",
            rel(e_fmu, e_master)
        ),
    ));
    p.set("i_load_1", -i)?;
    p.set("i_load_2", -i)?;
    let t2 = p.run(t, 100, |_, _| Ok(()))?;
    let soc2 = p.get("soc")?;
    out.push(probe(
        "charging (negative load current) makes SOC rise",
        soc2 > soc1,
        format!("2 x {} A for {} s: soc {soc1:.6} -> {soc2:.6}", -i, t2 - t),
    ));
    let depleted = p.get_bool("depleted")?;
    out.push(probe(
        "not depleted after a short discharge from the start SOC",
        !depleted,
        format!("depleted = {depleted} at soc {soc2:.4}"),
    ));
    Ok(finish(p, out))
}

fn motor_probes(vendor: &Vendor, lines: &[Line]) -> Result<Vec<Probe>, String> {
    // a city operating point: 100 rad/s (about 40 km/h through the Mamba's gearing) on the
    // pack's bus (42 cells in series, about 160 V), well inside the drive's base speed
    let (w, v_dc) = (100.0, 160.0);
    let (p, mut out) = start(
        vendor,
        lines,
        &[("T_ref", 0.0), ("w_rotor", w), ("v_dc", v_dc)],
    )?;
    p.set("T_ref", 50.0)?;
    // the current loop settles within the first steps; the master's samples cannot
    // resolve that rise, so the balance is taken over the 2 s after it
    let t0 = p.run(0.0, 5, |_, _| Ok(()))?;
    let has_energies = ["E_dc", "E_shaft"].iter().all(|n| p.has(n));
    let (fd0, fs0) = if has_energies {
        (p.get("E_dc")?, p.get("E_shaft")?)
    } else {
        (0.0, 0.0)
    };
    let (mut e_dc, mut e_shaft) = (0.0, 0.0);
    let (mut i_prev, mut t_prev) = (p.get("i_dc")?, p.get("T_shaft")?);
    let mut integrate = |p: &Probed, _t: f64| -> Result<(), String> {
        let (i, tq) = (p.get("i_dc")?, p.get("T_shaft")?);
        e_dc += 0.5 * (i + i_prev) * v_dc * PROBE_STEP;
        e_shaft += 0.5 * (tq + t_prev) * w * PROBE_STEP;
        (i_prev, t_prev) = (i, tq);
        Ok(())
    };
    let t = p.run(t0, 20, &mut integrate)?;
    let (tq, i) = (p.get("T_shaft")?, p.get("i_dc")?);
    out.push(probe(
        "positive torque request propels and draws current",
        tq > 0.0 && i > 0.0,
        format!(
            "T_ref 50 N.m at {w} rad/s, {v_dc} V, after {t} s: T_shaft {tq:.2} N.m, i_dc {i:.2} A"
        ),
    ));
    if has_energies {
        let (dd, ds) = (p.get("E_dc")? - fd0, p.get("E_shaft")? - fs0);
        out.push(probe(
            "own E_dc and E_shaft close against the power it exchanges",
            rel(dd, e_dc) <= BALANCE_TOL && rel(ds, e_shaft) <= BALANCE_TOL,
            format!("over {:.1} s: E_dc {dd:.1} J (master {e_dc:.1}), E_shaft {ds:.1} J (master {e_shaft:.1}), tolerance {BALANCE_TOL}", t - t0),
        ));
        let (fd, fs) = (p.get("E_dc")?, p.get("E_shaft")?);
        let losses: f64 = [
            "E_loss_copper",
            "E_loss_friction",
            "E_loss_conduction",
            "E_loss_switching",
            "E_loss_cable",
            "E_magnetic",
        ]
        .iter()
        .filter(|n| p.has(n))
        .map(|n| p.get(n))
        .sum::<Result<f64, String>>()?;
        out.push(probe(
            "E_dc = E_shaft + losses",
            rel(fd, fs + losses) <= BALANCE_TOL,
            format!("E_dc {fd:.1} J, E_shaft + losses {:.1} J", fs + losses),
        ));
    }
    p.set("T_ref", -50.0)?;
    let t2 = p.run(t, 20, |_, _| Ok(()))?;
    let (tq, i) = (p.get("T_shaft")?, p.get("i_dc")?);
    out.push(probe(
        "negative torque request brakes and regenerates",
        tq < 0.0 && i < 0.0,
        format!(
            "T_ref -50 N.m after {} s: T_shaft {tq:.2} N.m, i_dc {i:.2} A",
            t2 - t
        ),
    ));
    Ok(finish(p, out))
}

fn vehicle_probes(vendor: &Vendor, lines: &[Line]) -> Result<Vec<Probe>, String> {
    let inputs = [
        ("T_motor_1", 0.0),
        ("T_motor_2", 0.0),
        ("T_brake", 0.0),
        ("grade", 0.0),
    ];
    let (p, mut out) = start(vendor, lines, &inputs)?;
    let tq = 100.0;
    p.set("T_motor_1", tq)?;
    p.set("T_motor_2", tq)?;
    let mut e_master = 0.0;
    let mut p_prev = tq * (p.get("w_motor_1")? + p.get("w_motor_2")?);
    let t = p.run(0.0, 100, |p, _| {
        let pw = tq * (p.get("w_motor_1")? + p.get("w_motor_2")?);
        e_master += 0.5 * (pw + p_prev) * PROBE_STEP;
        p_prev = pw;
        Ok(())
    })?;
    let (v, s) = (p.get("v")?, p.get("s")?);
    out.push(probe(
        "positive torque propels",
        v > 0.0 && s > 0.0,
        format!("2 x {tq} N.m for {t} s: v {v:.3} m/s, s {s:.2} m"),
    ));
    let sinks: f64 = [
        "E_rr",
        "E_aero",
        "E_drivetrain",
        "E_brake",
        "E_kinetic",
        "E_grade",
    ]
    .iter()
    .map(|n| p.get(n))
    .sum::<Result<f64, String>>()?;
    out.push(probe(
        "own energies close against the shaft power it receives",
        rel(sinks, e_master) <= BALANCE_TOL,
        format!("E_rr + E_aero + E_drivetrain + E_brake + E_kinetic + E_grade = {sinks:.1} J, master's integral of T w = {e_master:.1} J"),
    ));
    Ok(finish(p, out))
}

fn driver_probes(vendor: &Vendor, lines: &[Line]) -> Result<Vec<Probe>, String> {
    let (p, mut out) = start(vendor, lines, &[("v", 0.0), ("soc", 1.0)])?;
    // the car stands still while the trace starts: the driver must ask for positive torque
    let mut max_t = f64::NEG_INFINITY;
    let t = p.run(0.0, 300, |p, _| {
        max_t = max_t.max(p.get("T_ref")?);
        Ok(())
    })?;
    let finished = p.get_bool("finished")?;
    out.push(probe(
        "a standing car behind the trace gets a positive torque request",
        max_t > 0.0,
        format!("v = 0 for {t} s: largest T_ref {max_t:.1} N.m"),
    ));
    out.push(probe(
        "not finished after the first 30 s",
        !finished,
        format!("finished = {finished}"),
    ));
    Ok(finish(p, out))
}
