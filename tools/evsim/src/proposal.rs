//! From a vendor FMU and the user's `--map` to `check`'s table: the given pairs (the map,
//! the same names), the matcher's proposal for the rest (crate::matcher), with the role's
//! experiment run for each hypothesis of its inputs (crate::experiment), and one report
//! line per contract variable with its evidence, its candidates or its ambiguity.

use crate::check::{Found, Line, NameMap, Severity, Vendor};
use crate::contract::{self, Conversion, Need, Role, UnitMatch};
use crate::experiment;
use crate::matcher::{self, Choice, Observations, Proposal, Reason, VendorVariable};
use fmi_import::md::Kind;
use std::collections::BTreeMap;

/// The matcher's outcome for one FMU and role.
pub struct Matched {
    pub vars: Vec<VendorVariable>,
    pub proposal: Proposal,
    /// How the given pairs were given (contract name -> Mapped or ByName).
    pub given: BTreeMap<&'static str, Found>,
    pub notes: Vec<(Severity, String)>,
    /// What the experiment did, or why it did not run.
    pub experiment: Option<String>,
    pub observations: Option<Observations>,
}

/// The pairs the user gave (`--map`) and the names the FMU has as they are, with the
/// problems of the map, each said once.
fn given(
    vars: &[VendorVariable],
    role: &'static Role,
    map: &NameMap,
) -> (
    matcher::Given,
    BTreeMap<&'static str, Found>,
    Vec<(Severity, String)>,
) {
    let index = |n: &str| vars.iter().position(|v| v.name == n);
    let mut fixed = BTreeMap::new();
    let mut how = BTreeMap::new();
    let mut notes = Vec::new();
    let foreign: Vec<&String> = map
        .keys()
        .filter(|k| !role.entries.iter().any(|e| e.name == k.as_str()))
        .collect();
    if !foreign.is_empty() {
        notes.push((
            Severity::Error,
            format!(
                "--map names {} variable{} the {} contract does not have: {}",
                foreign.len(),
                if foreign.len() == 1 { "" } else { "s" },
                role.name,
                foreign
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    let mapped_to: Vec<&String> = map.values().collect();
    for e in role.entries {
        match map.get(e.name) {
            Some(theirs) => {
                // mapped to a name the FMU lacks: that line says so, nothing is proposed
                let j = index(theirs);
                fixed.insert(e.name.to_string(), j);
                if j.is_some() {
                    how.insert(e.name, Found::Mapped);
                }
            }
            None => {
                if let Some(j) =
                    index(e.name).filter(|_| !mapped_to.iter().any(|m| m.as_str() == e.name))
                {
                    fixed.insert(e.name.to_string(), Some(j));
                    how.insert(e.name, Found::ByName);
                }
            }
        }
    }
    (fixed, how, notes)
}

/// The proposal for `vendor` as `role`: static only (`probe` false, as `swap` needs it), or
/// with the role's experiment run on each worthwhile hypothesis of its inputs.
pub fn match_fmu(vendor: &Vendor, role: &'static Role, map: &NameMap, probe: bool) -> Matched {
    let vars = experiment::describe(vendor);
    let (fixed, how, notes) = given(&vars, role, map);
    let mut m = Matched {
        proposal: matcher::propose(role, &vars, None, &fixed),
        vars,
        given: how,
        notes,
        experiment: None,
        observations: None,
    };
    if !probe {
        return m;
    }
    let hypotheses = matcher::input_hypotheses(role, &m.vars, &fixed, 3);
    if hypotheses.is_empty() {
        m.experiment = Some(format!(
            "behaviour not probed: the {} experiment needs {} as inputs, and the FMU has no input that fits each",
            role.name,
            role.behaviour.experiment.initial.iter().map(|x| x.0).collect::<Vec<_>>().join(", ")
        ));
        return m;
    }
    // per hypothesis: the proposal, what the run observed, its inputs, why it stopped early
    type Run = (
        Proposal,
        Observations,
        BTreeMap<String, usize>,
        Option<String>,
    );
    let mut runs: Vec<Run> = Vec::new();
    let mut failures = Vec::new();
    for h in hypotheses {
        match experiment::run(vendor, role, &m.vars, &h) {
            Ok((obs, stopped)) => {
                let p = matcher::propose(role, &m.vars, Some(&obs), &fixed);
                runs.push((p, obs, h, stopped));
            }
            Err(e) => failures.push(e),
        }
    }
    if runs.is_empty() {
        m.experiment = Some(format!("behaviour not probed: {}", failures.join("; ")));
        return m;
    }
    runs.sort_by(|a, b| b.0.score.total_cmp(&a.0.score));
    let (mut best, obs, inputs, stopped) = runs.remove(0);
    // another hypothesis of the inputs that does as well: those inputs are ambiguous
    for (other, _, h, _) in &runs {
        if best.score - other.score < matcher::AMBIGUITY_MARGIN {
            for p in best.pairings.iter_mut() {
                let (Some(a), Some(b)) = (inputs.get(p.entry.name), h.get(p.entry.name)) else {
                    continue;
                };
                if a != b && !fixed.contains_key(p.entry.name) {
                    p.choice = Choice::Ambiguous(vec![*a, *b]);
                }
            }
        }
    }
    // the inputs the experiment drove are proposals, unless given
    for p in best.pairings.iter_mut() {
        if let Choice::Fixed(j) = p.choice {
            if !fixed.contains_key(p.entry.name) {
                p.choice = Choice::Proposed(j);
            }
        }
    }
    let seconds: f64 = role
        .behaviour
        .experiment
        .phases
        .iter()
        .map(|p| p.seconds)
        .sum();
    let drove: Vec<String> = inputs
        .iter()
        .map(|(c, &j)| format!("{} as {c}", m.vars[j].name))
        .collect();
    m.experiment = Some(format!(
        "the {} experiment ({seconds} s at {} s steps) driving {}{}",
        role.name,
        crate::study::DEFAULT_STEP,
        drove.join(", "),
        stopped
            .map(|s| format!("; it stopped early: {s}"))
            .unwrap_or_default()
    ));
    if !failures.is_empty() {
        m.notes.push((
            Severity::Info,
            format!(
                "another input hypothesis could not be probed: {}",
                failures.join("; ")
            ),
        ));
    }
    m.proposal = best;
    m.observations = Some(obs);
    m
}

/// The strongest reasons, for one line: "name: 'cable' (cable); unit Wh ...".
fn why(reasons: &[Reason], n: usize) -> String {
    let mut r: Vec<&Reason> = reasons
        .iter()
        .filter(|r| r.weight.abs() >= 0.5 && r.text != matcher::score::BASELINE_TEXT)
        .collect();
    r.sort_by(|a, b| b.weight.abs().total_cmp(&a.weight.abs()));
    r.iter()
        .take(n)
        .map(|r| {
            if r.weight < 0.0 {
                format!("against: {}", r.text)
            } else {
                r.text.clone()
            }
        })
        .collect::<Vec<_>>()
        .join("; ")
}

fn unit_text(v: &VendorVariable) -> String {
    v.unit
        .name()
        .map_or_else(|| "no unit".to_string(), |u| format!("unit {u}"))
}

/// One line per contract variable.
pub fn lines(vendor: &Vendor, map: &NameMap, m: &Matched) -> Vec<Line> {
    let mut out = Vec::new();
    for p in &m.proposal.pairings {
        let e = p.entry;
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
        let mut line = Line {
            entry: e,
            vendor: None,
            found: Found::Missing,
            conversion: Conversion::IDENTITY,
            vendor_unit: None,
            severity: Severity::Ok,
            message: String::new(),
            evidence: Vec::new(),
            candidates: p
                .candidates
                .iter()
                .map(|c| {
                    let v = &m.vars[c.vendor];
                    match &c.excluded {
                        Some(x) => format!(
                            "{} ({} {:?}, {}): its name fits ({}), but {x}",
                            v.name,
                            v.causality,
                            v.kind,
                            unit_text(v),
                            why(&c.reasons, 2)
                        ),
                        None => format!(
                            "{} ({} {:?}, {}; score {:.1}): {}",
                            v.name,
                            v.causality,
                            v.kind,
                            unit_text(v),
                            c.score,
                            why(&c.reasons, 3)
                        ),
                    }
                })
                .collect(),
        };
        let chosen = match &p.choice {
            Choice::Fixed(j) | Choice::Proposed(j) => Some(*j),
            Choice::Ambiguous(js) => {
                let names: Vec<&str> = js.iter().map(|&j| m.vars[j].name.as_str()).collect();
                line.found = Found::Ambiguous;
                line.severity = if matches!(e.need, Need::Optional(_)) {
                    Severity::Warning
                } else {
                    Severity::Error
                };
                line.message = if p.rivals.is_empty() {
                    format!(
                        "ambiguous: {} fit equally well (the FMU gives no way to tell them apart); choose with --map {}={}",
                        names.join(" or "),
                        e.name,
                        names[0]
                    )
                } else {
                    format!(
                        "ambiguous: {} fits {} as well as {} (the FMU gives no way to tell which); map it to one with --map {}={}",
                        names[0],
                        e.name,
                        p.rivals.join(", "),
                        e.name,
                        names[0]
                    )
                };
                line.candidates = js
                    .iter()
                    .map(|&j| {
                        let v = &m.vars[j];
                        let reasons = p
                            .candidates
                            .iter()
                            .find(|c| c.vendor == j)
                            .map(|c| &c.reasons)
                            .unwrap_or(&p.reasons);
                        format!("{} ({}): {}", v.name, unit_text(v), why(reasons, 3))
                    })
                    .collect();
                out.push(line);
                continue;
            }
            Choice::Open => None,
        };
        let Some(j) = chosen else {
            if let Some(v) = map.get(e.name) {
                line.severity = Severity::Error;
                line.message = format!("mapped to '{v}', which the FMU does not have");
            } else {
                let hint = if line.candidates.is_empty() {
                    format!("no variable of the FMU fits ({expected})")
                } else {
                    "none fits well enough (the candidates below)".to_string()
                };
                match e.need {
                    Need::Optional(lost) => {
                        line.severity = Severity::Warning;
                        line.message = format!("missing (optional): {lost}");
                    }
                    Need::Connection => {
                        line.severity = Severity::Error;
                        line.message = format!("missing: the SSD connects it ({expected}); {hint}; map it with --map {}=VENDOR_NAME", e.name);
                    }
                    Need::Report => {
                        line.severity = Severity::Error;
                        line.message = format!("missing: evsim range reads it for the summary ({expected}); {hint}; map it with --map {}=VENDOR_NAME", e.name);
                    }
                    Need::Given(option) => {
                        // a datasheet figure: the user gives it when the FMU has none
                        line.severity = Severity::Warning;
                        line.message = format!("missing: evsim range reads it for the summary ({expected}); {hint}; map it with --map {}=VENDOR_NAME, or if the FMU has none give it on evsim swap: {option} VALUE (e.g. 55.4kWh)", e.name);
                    }
                }
            }
            out.push(line);
            continue;
        };
        let v = &m.vars[j];
        let vn = v.name.clone();
        line.vendor = Some(vn.clone());
        line.found = m.given.get(e.name).copied().unwrap_or(Found::Proposed);
        line.candidates.clear();
        if line.found == Found::Proposed {
            let mut strongest: Vec<&Reason> = p.reasons.iter().filter(|r| r.weight > 0.0).collect();
            strongest.sort_by(|a, b| b.weight.total_cmp(&a.weight));
            line.evidence = strongest.iter().map(|r| r.text.clone()).collect();
        }
        if !matcher::score::causality_fits(e.causality, v.causality) {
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
            if let Some((g, text)) = &p.unit_error {
                if line.severity < Severity::Error {
                    line.severity = Severity::Error;
                    line.message = format!(
                        "likely a unit error: it behaves as if SI = {} * its value ({text}) where {}",
                        crate::matcher::relation::factor_text(*g),
                        match &line.vendor_unit {
                            Some(u) => format!("it declares {u}; correct its UnitDefinitions"),
                            None => "it declares no unit: declare the unit it uses in its UnitDefinitions".to_string(),
                        }
                    );
                }
            }
        } else {
            line.message = format!("{} {:?}", e.causality, e.kind);
        }
        if line.found == Found::Proposed && line.severity < Severity::Warning {
            line.severity = Severity::Warning;
            line.message = format!("proposed ({vn}): {}", line.message);
        }
        out.push(line);
    }
    out
}

/// The vendor variables no contract variable maps to: (name, causality, type, unit).
pub fn unmapped(m: &Matched) -> Vec<(String, String, String, String)> {
    m.proposal
        .unmapped(&m.vars)
        .into_iter()
        .map(|j| &m.vars[j])
        .filter(|v| {
            !matches!(
                v.causality,
                fmi_schema::Causality::Local | fmi_schema::Causality::Independent
            )
        })
        .map(|v| {
            (
                v.name.clone(),
                v.causality.to_string(),
                format!("{:?}", v.kind),
                v.unit.name().unwrap_or("").to_string(),
            )
        })
        .collect()
}

/// If the FMU fits another role clearly better than `role` by what it says: which, and how well.
pub fn better_role(m: &Matched, role: &'static Role) -> Option<String> {
    let (found, of, _) = matcher::role_fit(role, &m.vars);
    let mine = found as f64 / of.max(1) as f64;
    let mut best: Option<(&Role, usize, usize, f64)> = None;
    for other in contract::ROLES.iter().filter(|r| r.name != role.name) {
        let (f, n, _) = matcher::role_fit(other, &m.vars);
        let r = f as f64 / n.max(1) as f64;
        if r >= 0.6 && r > mine + 0.25 && best.is_none_or(|b| r > b.3) {
            best = Some((other, f, n, r));
        }
    }
    best.map(|(other, f, n, _)| {
        format!(
            "this FMU looks like a {} (--role {}): it has {f} of the {n} variables a {} needs, against {found} of {of} for a {}",
            other.reference, other.name, other.name, role.name
        )
    })
}
