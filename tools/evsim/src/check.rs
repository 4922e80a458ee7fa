//! `evsim check VENDOR.fmu --role R`: a vendor FMU against the role's contract
//! (contract.rs), variable by variable, with a proposed name mapping, what each missing
//! optional output costs the study, and behaviour probes through the C ABI.
//!
//! Exit codes: 0 compatible (warnings allowed), 2 compatible once the proposed mapping is
//! confirmed (`--map contract=vendor ...`), 1 refused.

use crate::contract::{self, Conversion, Entry, FmuUnits, Need, Role};
use crate::ssp;
use fmi_import::md::{self, ModelDescription};
use fmi_import::Instance;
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
    /// One instance for every run of a check, reset between runs: PythonFMU 0.7.0 releases
    /// a reference it does not own at each fmi2Instantiate (docs/swapping.md), so a second
    /// instantiation in the same process can crash it.
    session: std::cell::OnceCell<Instance>,
    used: std::cell::Cell<bool>,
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
            session: Default::default(),
            used: Default::default(),
        })
    }

    /// The FMU's one instance, instantiated at the first call and reset (fmi2Reset) at
    /// every later one, so each caller starts from the instantiated state.
    pub fn instance(&self) -> Result<&Instance, String> {
        if let Some(inst) = self.session.get() {
            if self.used.replace(true) {
                match inst.reset() {
                    Ok(s) if s == fmi_import::OK || s == fmi_import::WARNING => {}
                    Ok(s) => {
                        return Err(format!("fmi2Reset returned {}", fmi_import::status_name(s)))
                    }
                    Err(e) => return Err(format!("fmi2Reset: {e}")),
                }
            }
            return Ok(inst);
        }
        let lib = crate::importer::load(&self.binary())?;
        let resources = fmi_import::file_uri(&self.dir.path().join("resources"));
        let inst =
            Instance::instantiate(&lib, "check", &self.md.guid, Some(&resources), false, false)?;
        self.used.set(true);
        Ok(self.session.get_or_init(|| inst))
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
    /// The evidence cannot separate two vendor variables: none is proposed.
    Ambiguous,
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
    /// Why the vendor variable was proposed (what its name, unit and behaviour say).
    pub evidence: Vec<String>,
    /// For a missing or ambiguous variable: the best candidates and why.
    pub candidates: Vec<String>,
}

/// A behaviour probe's outcome.
#[derive(Clone, Debug)]
pub struct Probe {
    pub name: String,
    pub passed: bool,
    pub detail: String,
    /// false: the probe could not judge (an ambiguous variable it needs); passed stays true.
    pub judged: bool,
}

pub struct Report {
    pub fmu: PathBuf,
    pub model_identifier: String,
    pub role: &'static Role,
    pub lines: Vec<Line>,
    pub probes: Vec<Probe>,
    /// Problems outside the table (unmapped --map names, probes that could not run).
    pub notes: Vec<(Severity, String)>,
    /// The vendor's variables no contract variable maps to: name, causality, type, unit.
    pub unmapped: Vec<(String, String, String, String)>,
    /// What the matcher's experiment did (or why it did not run).
    pub experiment: Option<String>,
    /// The role's balances judged on the proposal.
    pub balances: Vec<String>,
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
            .filter(|l| matches!(l.found, Found::Proposed | Found::Ambiguous))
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
                (_, Found::Ambiguous) => "(ambiguous)".into(),
                _ => "-".into(),
            };
            s.push_str(&format!(
                "  {:<8} {:<18} {:<26} {}\n",
                l.severity.label(),
                l.entry.name,
                vendor,
                l.message
            ));
            if !l.evidence.is_empty() {
                let shown: Vec<&str> = l.evidence.iter().take(4).map(String::as_str).collect();
                s.push_str(&format!("{:>48}why: {}\n", "", shown.join("; ")));
            }
            for c in &l.candidates {
                s.push_str(&format!("{:>48}candidate: {c}\n", ""));
            }
        }
        for (sev, n) in &self.notes {
            s.push_str(&format!("  {:<8} {n}\n", sev.label()));
        }
        if let Some(e) = &self.experiment {
            s.push_str(&format!("behaviour: {e}\n"));
        }
        for b in &self.balances {
            s.push_str(&format!("  balance  {b}\n"));
        }
        if !self.unmapped.is_empty() {
            s.push_str(&format!(
                "the FMU's variables no contract variable maps to ({}):\n",
                self.unmapped.len()
            ));
            for (name, causality, kind, unit) in &self.unmapped {
                s.push_str(&format!("  {name:<26} {causality:<20} {kind:<12} {unit}\n"));
            }
        }
        if !self.probes.is_empty() {
            s.push_str("probes (through the C ABI, at the study's default step):\n");
            for p in &self.probes {
                s.push_str(&format!(
                    "  {:<8} {}: {}\n",
                    if !p.judged {
                        "skip"
                    } else if p.passed {
                        "pass"
                    } else {
                        "FAIL"
                    },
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
            evidence: &'a [String],
            candidates: &'a [String],
        }
        #[derive(serde::Serialize)]
        struct Unmapped<'a> {
            name: &'a str,
            causality: &'a str,
            #[serde(rename = "type")]
            kind: &'a str,
            unit: &'a str,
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
            judged: bool,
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
            unmapped: Vec<Unmapped<'a>>,
            experiment: Option<&'a str>,
            balances: &'a [String],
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
                        Need::Report | Need::Given(_) => "required",
                        Need::Optional(_) => "optional",
                    },
                    vendor: l.vendor.as_deref(),
                    found: format!("{:?}", l.found).to_lowercase(),
                    vendor_unit: l.vendor_unit.as_deref(),
                    factor: l.conversion.factor,
                    offset: l.conversion.offset,
                    severity: l.severity.label(),
                    message: &l.message,
                    evidence: &l.evidence,
                    candidates: &l.candidates,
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
                    judged: p.judged,
                    detail: &p.detail,
                })
                .collect(),
            unmapped: self
                .unmapped
                .iter()
                .map(|(name, causality, kind, unit)| Unmapped {
                    name,
                    causality,
                    kind,
                    unit,
                })
                .collect(),
            experiment: self.experiment.as_deref(),
            balances: &self.balances,
        };
        let mut text = serde_json::to_string_pretty(&json).expect("a report serializes");
        text.push('\n');
        text
    }
}

/// The contract table of `role` against the vendor FMU, with `map` applied, by what the
/// FMU says alone (no probe run): what `swap` checks before it rewrites anything.
pub fn compare(
    vendor: &Vendor,
    role: &'static Role,
    map: &NameMap,
) -> (Vec<Line>, Vec<(Severity, String)>) {
    let m = crate::proposal::match_fmu(vendor, role, map, false);
    (crate::proposal::lines(vendor, map, &m), m.notes)
}

/// Runs the whole check: the given pairs, the role's experiment and the matcher's proposal
/// for the rest, then the behaviour probes on the mapping.
pub fn check(fmu_path: &Path, role: &'static Role, map: &NameMap) -> Result<Report, String> {
    let vendor = Vendor::open(fmu_path)?;
    let m = crate::proposal::match_fmu(&vendor, role, map, true);
    let lines = crate::proposal::lines(&vendor, map, &m);
    let mut notes = m.notes.clone();
    let needed_open = lines
        .iter()
        .any(|l| l.vendor.is_none() && !matches!(l.entry.need, Need::Optional(_)));
    if needed_open || notes.iter().any(|(s, _)| *s == Severity::Error) {
        if let Some(hint) = crate::proposal::better_role(&m, role) {
            notes.push((Severity::Info, hint));
        }
    }
    if m.proposal.truncated {
        notes.push((
            Severity::Info,
            "the matcher's search was cut short (too many combinations): confirm the proposal with care".into(),
        ));
    }
    let mut report = Report {
        fmu: fmu_path.to_path_buf(),
        model_identifier: vendor.md.model_identifier.clone(),
        role,
        lines,
        probes: Vec::new(),
        notes,
        unmapped: crate::proposal::unmapped(&m),
        experiment: m.experiment.clone(),
        balances: m
            .proposal
            .balances
            .iter()
            .filter(|b| b.fit.outcome != crate::matcher::Outcome::Silent)
            .map(|b| format!("{}: {}", b.relation.says, b.fit.text(&b.relation)))
            .collect(),
    };
    let ambiguous_needed = report
        .lines
        .iter()
        .any(|l| l.found == Found::Ambiguous && !matches!(l.entry.need, Need::Optional(_)));
    if report.errors() == 0 && !ambiguous_needed {
        match probes(&vendor, &report) {
            Ok(p) => report.probes = p,
            Err(e) => report
                .notes
                .push((Severity::Error, format!("probes could not run: {e}"))),
        }
    } else if report.errors() == 0 {
        report.notes.push((
            Severity::Info,
            "the probes need a choice for every ambiguous variable the system connects or the summary reads: confirm it with --map".into(),
        ));
    }
    Ok(report)
}

// ---------------------------------------------------------------------------------------
// Behaviour probes: the vendor FMU alone, inputs set and outputs read in the contract's
// names and units through the mapping.

const PROBE_STEP: f64 = crate::study::DEFAULT_STEP;

struct Probed<'a> {
    fmu: &'a Instance,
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
        Ok(self.md.vr(l.vendor.as_ref().expect("found"))?)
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
        if status != fmi_import::OK && status != fmi_import::WARNING {
            return Err(format!(
                "fmi2DoStep at t = {t} s, h = {PROBE_STEP} s returned {}",
                fmi_import::status_name(status)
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
        judged: true,
    }
}

fn start<'a>(
    vendor: &'a Vendor,
    lines: &'a [Line],
    inputs: &[(&str, f64)],
) -> Result<(Probed<'a>, Vec<Probe>), String> {
    let md = &vendor.md;
    let inst = vendor.instance()?;
    let p = Probed {
        fmu: inst,
        lines,
        md,
    };
    let mut out = Vec::new();
    let mut machine = Vec::new();
    let call = |what: &str, r: Result<u32, fmi_import::CallError>| match r {
        Ok(s) if s == fmi_import::OK || s == fmi_import::WARNING => Ok(()),
        Ok(s) => Err(format!("{what} returned {}", fmi_import::status_name(s))),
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
    let ok = matches!(t, Ok(s) if s == fmi_import::OK || s == fmi_import::WARNING);
    out.push(probe(
        "fmi2Terminate",
        ok,
        match t {
            Ok(s) => fmi_import::status_name(s).to_string(),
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
        let ambiguous: Vec<&str> = lines
            .iter()
            .filter(|l| l.found == Found::Ambiguous)
            .map(|l| l.entry.name)
            .collect();
        if !ambiguous.is_empty() {
            out.push(Probe {
                judged: false,
                ..probe(
                    "E_dc = E_shaft + losses",
                    true,
                    format!(
                        "not judged: {} ambiguous (map them, then check again)",
                        ambiguous.join(", ")
                    ),
                )
            });
        } else {
            out.push(probe(
                "E_dc = E_shaft + losses",
                rel(fd, fs + losses) <= BALANCE_TOL,
                format!("E_dc {fd:.1} J, E_shaft + losses {:.1} J", fs + losses),
            ));
        }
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
