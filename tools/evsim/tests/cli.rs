//! The evsim command line as a user meets it, through the built binary: `--help` of every
//! command, `--version`, usage errors, `evsim list` (text and JSON) of the packaged
//! dist/Mamba.ssp, "did you mean", values with units (read back from the FMU), grids.
//! The SSP is $EVSIM_DIST/Mamba.ssp or <workspace>/dist/Mamba.ssp (`evsim package` first).

use std::path::PathBuf;
use std::process::{Command, Output};

const PROCEDURES: [&str; 10] = [
    "wltc",
    "city",
    "consecutive",
    "stp",
    "custom",
    "udds",
    "hwfet",
    "us06",
    "ftp75",
    "mct",
];

fn evsim(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(args)
        .output()
        .expect("the evsim binary runs")
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn ssp() -> String {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let dist = match std::env::var_os("EVSIM_DIST") {
        Some(d) if !d.is_empty() => root.join(d),
        _ => root.join("dist"),
    };
    let path = dist.join("Mamba.ssp");
    assert!(
        path.is_file(),
        "{} does not exist: cargo run --release -p evsim -- package --out dist",
        path.display()
    );
    path.display().to_string()
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("evsim-cli-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// Each command's options, as the hand parsers had them (tests/*.py and tools use them).
const OPTIONS: &[(&str, &[&str])] = &[
    ("package", &["--out", "--no-build", "--platforms"]),
    (
        "range",
        &[
            "--ssp",
            "--parameter-set",
            "--procedure",
            "--out",
            "--step",
            "--max-time",
            "--set",
            "--ambient",
            "--accept-untrusted",
        ],
    ),
    (
        "sweep",
        &[
            "--ssp",
            "--parameter-set",
            "--procedure",
            "--step",
            "--max-time",
            "--set",
            "--ambient",
            "--grid",
            "--list",
            "--jobs",
            "--out",
            "--resume",
            "--accept-untrusted",
            "--dry-run",
        ],
    ),
    (
        "trip",
        &[
            "--out",
            "--time",
            "--speed",
            "--speed-unit",
            "--grade",
            "--grade-unit",
            "--window",
            "--rate",
            "--stop-below",
        ],
    ),
    ("check", &["--role", "--map", "--json"]),
    (
        "swap",
        &["--ssp", "--replace", "--map", "--no-observables", "--out"],
    ),
    ("study", &[]),
    ("list", &["--ssp", "--instance", "--json"]),
];

#[test]
fn every_command_has_help_with_its_options() {
    for (command, options) in OPTIONS {
        let out = evsim(&[command, "--help"]);
        let help = text(&out.stdout);
        assert!(
            out.status.success(),
            "{command} --help: {}",
            text(&out.stderr)
        );
        assert!(help.contains(&format!("Usage: evsim {command}")), "{help}");
        for option in *options {
            assert!(
                help.contains(option),
                "evsim {command} --help lacks {option}:\n{help}"
            );
        }
        if !matches!(*command, "study") {
            assert!(
                help.contains("Example"),
                "evsim {command} --help has no example:\n{help}"
            );
        }
    }
    // the run commands name every procedure with its line
    for command in ["range", "sweep"] {
        let help = text(&evsim(&[command, "--help"]).stdout);
        for p in PROCEDURES {
            let line = help
                .lines()
                .find(|l| l.trim_start().starts_with(&format!("{p} ")))
                .unwrap_or_else(|| panic!("evsim {command} --help: no line for {p}:\n{help}"));
            assert!(line.split_whitespace().count() > 3, "{line}");
        }
        assert!(help.contains("[default: 0.1]"), "{help}");
    }
    let main = evsim(&["--help"]);
    assert!(main.status.success());
    let help = text(&main.stdout);
    for (command, _) in OPTIONS {
        assert!(
            help.contains(&format!("  {command} ")),
            "evsim --help lacks {command}:\n{help}"
        );
    }
}

/// The `name` of each element of a JSON array.
fn names_of(list: &serde_json::Value) -> Vec<&str> {
    list.as_array()
        .expect("an array")
        .iter()
        .map(|e| e["name"].as_str().expect("a name"))
        .collect()
}

/// Runs evsim, which must exit 1 with `want` in its stderr.
fn refused<S: AsRef<std::ffi::OsStr> + std::fmt::Debug>(args: &[S], want: &str) {
    let p = Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args(args)
        .output()
        .expect("the evsim binary runs");
    assert_eq!(p.status.code(), Some(1), "{args:?}");
    let e = text(&p.stderr);
    assert!(e.contains(want), "{args:?}: {e}");
}

#[test]
fn version_and_usage_errors() {
    let v = evsim(&["--version"]);
    assert!(v.status.success());
    let version = text(&v.stdout);
    assert!(
        version.starts_with(&format!("evsim {}", env!("CARGO_PKG_VERSION"))),
        "{version}"
    );
    // usage errors are status 1 (2 means an untrusted result); what stderr says
    let range = |extra: &[&str]| -> Vec<String> {
        let base = [
            "range",
            "--ssp",
            "x.ssp",
            "--parameter-set",
            "s",
            "--out",
            "o",
        ];
        base.iter().chain(extra).map(|a| a.to_string()).collect()
    };
    refused(
        &range(&["--sett", "a=1"]),
        "a similar argument exists: '--set'",
    );
    refused::<&str>(&[], "Usage: evsim <COMMAND>");
    refused(&["frobnicate"], "unrecognized subcommand 'frobnicate'");
    refused(&["range", "--ssp", "x.ssp"], "--parameter-set");
    let sweep = [
        "sweep",
        "--ssp",
        "x",
        "--parameter-set",
        "s",
        "--out",
        "o",
        "--jobs",
        "0",
    ];
    refused(&sweep, "0 is not a positive integer");
    // negative numbers are values (refused by the run's own check, not as unknown options)
    refused(
        &range(&["--max-time", "-5"]),
        "--max-time -5 must be a positive number",
    );
    // a directory for --ssp is named as such
    let dir = evsim(&["range", "--ssp", ".", "--parameter-set", "s", "--out", "o"]);
    assert!(
        text(&dir.stderr).contains("is a directory; give the .ssp file"),
        "{}",
        text(&dir.stderr)
    );
}

#[test]
fn study_prints_the_definition() {
    let out = evsim(&["study"]);
    assert!(out.status.success());
    let d: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON");
    assert_eq!(d["format"], "evsim-study/1");
    let names: Vec<&str> = names_of(&d["procedures"]);
    assert_eq!(names, PROCEDURES);
}

#[test]
fn list_as_text_and_json() {
    let ssp = ssp();
    let out = evsim(&["list", "--ssp", &ssp]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let listing = text(&out.stdout);
    for want in [
        "mamba-seed",
        "mamba-wltp",
        "driver (Driver.fmu",
        "vehicle (Vehicle.fmu",
        "battery (Battery.fmu",
    ] {
        assert!(listing.contains(want), "no {want} in:\n{listing}");
    }
    for p in PROCEDURES {
        assert!(
            listing
                .lines()
                .any(|l| l.trim_start().starts_with(&format!("{p} "))),
            "{p}"
        );
    }
    // name, unit, start, range, description
    let m = listing
        .lines()
        .find(|l| l.trim_start().starts_with("m "))
        .expect("vehicle.m");
    for cell in ["kg", "657", "[1, 100000]", "Vehicle mass"] {
        assert!(m.contains(cell), "{m}");
    }
    let css = listing.lines().find(|l| l.contains("css_speed ")).unwrap();
    assert!(
        css.contains("m/s (km/h, mph)") && css.contains("(100 km/h)"),
        "{css}"
    );
    assert!(css.contains("mamba-seed: 22.22222222222222"), "{css}");

    let one = text(&evsim(&["list", "--ssp", &ssp, "--instance", "vehicle"]).stdout);
    assert!(
        one.contains("vehicle (Vehicle.fmu") && !one.contains("driver (Driver.fmu"),
        "{one}"
    );
    let typo = evsim(&["list", "--ssp", &ssp, "--instance", "vehicel"]);
    assert_eq!(typo.status.code(), Some(1));
    assert!(
        text(&typo.stderr).contains("did you mean 'vehicle'?"),
        "{}",
        text(&typo.stderr)
    );

    let json = evsim(&["list", "--ssp", &ssp, "--json"]);
    let c: serde_json::Value = serde_json::from_slice(&json.stdout).expect("JSON");
    let sets: Vec<&str> = names_of(&c["parameter_sets"]);
    assert_eq!(sets, ["mamba-seed", "mamba-wltp"]);
    let procedures: Vec<&str> = names_of(&c["procedures"]);
    assert_eq!(procedures, PROCEDURES);
    let instances = c["instances"].as_array().unwrap();
    let names: Vec<&str> = instances
        .iter()
        .map(|i| i["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        ["driver", "motor_1", "motor_2", "vehicle", "battery"]
    );
    let parameter = |inst: &str, name: &str| -> serde_json::Value {
        let i = instances.iter().find(|i| i["name"] == inst).unwrap();
        i["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap_or_else(|| panic!("{inst}.{name}"))
            .clone()
    };
    let m = parameter("vehicle", "m");
    assert_eq!(
        (m["type"].as_str(), m["unit"].as_str()),
        (Some("Real"), Some("kg"))
    );
    assert_eq!(
        (m["start"].as_str(), m["min"].as_str(), m["max"].as_str()),
        (Some("657"), Some("1"), Some("100000"))
    );
    assert_eq!(m["description"], "Vehicle mass (including driver)");
    let p = parameter("vehicle", "tyre.pressure");
    assert_eq!(p["accepted_units"], serde_json::json!(["Pa", "bar", "kPa"]));
    let procedure = parameter("driver", "procedure");
    assert_eq!(procedure["items"], serde_json::json!(PROCEDURES));
    assert_eq!(procedure["start"], "city");
    // only parameters are listed
    assert!(instances.iter().all(|i| i["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["name"] != "v")));
    let vehicle_only: serde_json::Value = serde_json::from_slice(
        &evsim(&["list", "--ssp", &ssp, "--instance", "vehicle", "--json"]).stdout,
    )
    .unwrap();
    assert_eq!(vehicle_only["name"], "vehicle");
}

#[test]
fn misspelt_names_get_a_suggestion_before_anything_runs() {
    let ssp = ssp();
    let out = tmp("dym");
    let o = out.display().to_string();
    let base = [
        "range",
        "--ssp",
        &ssp,
        "--parameter-set",
        "mamba-seed",
        "--out",
        &o,
    ];
    for (extra, want) in [
        (&["--set", "vehicle.mass=900"][..], "has no parameter 'mass'; did you mean 'm'?"),
        (&["--set", "vehicle.M=900"][..], "has no parameter 'M'; did you mean 'm'?"),
        (&["--set", "vehicl.m=900"][..], "no instance 'vehicl' (instances: driver, motor_1, motor_2, vehicle, battery); did you mean 'vehicle'?"),
        (&["--set", "vehicle.pressure=2bar"][..], "did you mean 'tyre.pressure'?"),
        (&["--procedure", "citty"][..], "is not one of wltc, city, consecutive, stp, custom, udds, hwfet, us06, ftp75, mct; did you mean 'city'?"),
        (&["--procedure", "WLTC"][..], "did you mean 'wltc'?"),
        (&["--set", "driver.stop_on=depletoin"][..], "did you mean 'depletion'?"),
    ] {
        let args: Vec<&str> = base.iter().copied().chain(extra.iter().copied()).collect();
        let p = evsim(&args);
        assert_eq!(p.status.code(), Some(1), "{extra:?}");
        assert!(text(&p.stderr).contains(want), "{extra:?}: {}", text(&p.stderr));
        assert!(!out.join("summary.json").exists(), "{extra:?} ran");
    }
    let p = evsim(&[
        "range",
        "--ssp",
        &ssp,
        "--parameter-set",
        "mamba-sed",
        "--out",
        &o,
    ]);
    assert!(
        text(&p.stderr).contains("it has: mamba-seed, mamba-wltp; did you mean 'mamba-seed'?"),
        "{}",
        text(&p.stderr)
    );
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn units_are_converted_to_the_declared_unit_and_read_back_so() {
    let ssp = PathBuf::from(ssp());
    let read_back = |sets: &[(&str, &str)], variable: &str| -> f64 {
        let mut opts = evsim::study::RunOptions::new(&ssp, "mamba-seed");
        opts.sets = sets
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        let system = evsim::system::System::load(&opts).unwrap();
        system.real(variable).unwrap()
    };
    let m = read_back(&[("vehicle.m", "900kg")], "vehicle.m");
    assert_eq!(
        m.to_bits(),
        read_back(&[("vehicle.m", "900")], "vehicle.m").to_bits()
    );
    assert_eq!(m, 900.0);
    // km/h is a display unit of m/s (factor 3.6): 100 km/h is 100 / 3.6, bitwise, as the
    // mamba-wltp set writes it
    let css = read_back(&[("driver.css_speed", "100km/h")], "driver.css_speed");
    assert_eq!(css.to_bits(), (100.0f64 / 3.6).to_bits());
    assert_eq!(css, 27.77777777777778);
    let p = read_back(
        &[("vehicle.tyre.pressure", "2.5 bar")],
        "vehicle.tyre.pressure",
    );
    assert_eq!(p, 250000.0);
    let soc = read_back(&[("battery.soc_0", "90%")], "battery.soc_0");
    assert_eq!(soc, 0.9);

    // a unit the FMU does not declare is refused, naming the accepted ones
    let ssp = ssp.display().to_string();
    let o = tmp("units").display().to_string();
    for (set, want) in [
        (
            "vehicle.m=900g",
            "the unit 'g' is not accepted; vehicle.m takes kg",
        ),
        (
            "driver.css_speed=100kmh",
            "driver.css_speed takes m/s, km/h or mph; did you mean 'km/h'?",
        ),
        (
            "vehicle.tyre.pressure=2.5psi",
            "vehicle.tyre.pressure takes Pa, bar or kPa",
        ),
        ("vehicle.m=1,200", "'1,200' is not a number (a number in kg"),
    ] {
        let p = evsim(&[
            "range",
            "--ssp",
            &ssp,
            "--parameter-set",
            "mamba-seed",
            "--out",
            &o,
            "--set",
            set,
        ]);
        assert_eq!(p.status.code(), Some(1), "{set}");
        assert!(text(&p.stderr).contains(want), "{set}: {}", text(&p.stderr));
    }
}

#[test]
fn grids_as_a_shell_user_types_them() {
    let ssp = ssp();
    let dry = |grids: &[&str]| -> Output {
        let mut args = vec![
            "sweep",
            "--ssp",
            &ssp,
            "--parameter-set",
            "mamba-seed",
            "--procedure",
            "wltc",
        ];
        for g in grids {
            args.extend(["--grid", g]);
        }
        args.extend(["--out", "unused.csv", "--dry-run"]);
        evsim(&args)
    };
    let ok = dry(&["vehicle.m=600:900:100", "driver.css_speed=80,100km/h"]);
    assert!(ok.status.success(), "{}", text(&ok.stderr));
    let plan: serde_json::Value = serde_json::from_slice(&ok.stdout).unwrap();
    // the variants as the sweep runs them: the range expanded, km/h in m/s
    assert_eq!(
        plan["names"],
        serde_json::json!(["vehicle.m", "driver.css_speed"])
    );
    let rows = plan["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    assert_eq!(rows[0], serde_json::json!(["600", "22.22222222222222"]));
    assert_eq!(rows[7], serde_json::json!(["900", "27.77777777777778"]));
    assert!(
        plan["header"]
            .as_str()
            .unwrap()
            .contains("vehicle.m [kg],driver.css_speed [m/s]"),
        "{plan}"
    );
    // `600 700` (a space instead of a comma) is refused with the right form
    let spaced = evsim(&[
        "sweep",
        "--ssp",
        &ssp,
        "--parameter-set",
        "mamba-seed",
        "--grid",
        "vehicle.m=600",
        "700",
        "--out",
        "unused.csv",
    ]);
    assert_eq!(spaced.status.code(), Some(1));
    let e = text(&spaced.stderr);
    assert!(
        e.contains("separated by commas") && e.contains("--grid vehicle.m=600,700"),
        "{e}"
    );
    let bad = dry(&["vehicle.m=600:900"]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(
        text(&bad.stderr).contains("START:STOP:STEP"),
        "{}",
        text(&bad.stderr)
    );
    let unit = dry(&["vehicle.m=600:900:100g"]);
    assert!(
        text(&unit.stderr).contains("the unit 'g' is not accepted"),
        "{}",
        text(&unit.stderr)
    );
    let name = dry(&["vehicle.mass=600,700"]);
    assert!(
        text(&name.stderr).contains("has no parameter 'mass'; did you mean 'm'?"),
        "{}",
        text(&name.stderr)
    );

    // a real (short) sweep: the range's values, and values with units in the declared unit
    let csv = tmp("grid.csv");
    let out = evsim(&[
        "sweep",
        "--ssp",
        &ssp,
        "--parameter-set",
        "mamba-seed",
        "--procedure",
        "wltc",
        "--max-time",
        "5",
        "--grid",
        "vehicle.m=600:800:100",
        "--grid",
        "driver.css_speed=100km/h",
        "--jobs",
        "1",
        "--out",
        &csv.display().to_string(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let table = std::fs::read_to_string(&csv).unwrap();
    let _ = std::fs::remove_file(&csv);
    let rows: Vec<Vec<&str>> = table.lines().map(|l| l.split(',').collect()).collect();
    let column = |name: &str| rows[0].iter().position(|c| *c == name).unwrap();
    let (m, v) = (column("vehicle.m [kg]"), column("driver.css_speed [m/s]"));
    let values: Vec<(&str, &str)> = rows[1..].iter().map(|r| (r[m], r[v])).collect();
    assert_eq!(
        values,
        [
            ("600", "27.77777777777778"),
            ("700", "27.77777777777778"),
            ("800", "27.77777777777778")
        ]
    );
}

/// A CSV line's fields but the `wall_time_s` at `wall`.
fn fields_but_wall(line: &str, wall: usize) -> Vec<String> {
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let record = reader.records().next().expect("a record").expect("CSV");
    let mut fields: Vec<String> = record.iter().map(String::from).collect();
    fields.remove(wall);
    fields
}

#[test]
fn the_sweep_worker_writes_the_rows_of_evsim_sweep() {
    // The Dask sweep's worker process (tests/test_sweep.py drives it through Dask): its rows
    // for variants read on stdin are `evsim sweep`'s but for the wall time; a bad value fails
    // its variant only, a line that is no request gets an error, the end of stdin ends it.
    use std::io::Write;
    use std::process::Stdio;
    let ssp = ssp();
    let dir = tmp("sweep-worker");
    std::fs::create_dir_all(&dir).unwrap();
    let csv_path = dir.join("s.csv");
    let system = [
        "--ssp",
        &ssp,
        "--parameter-set",
        "mamba-seed",
        "--procedure",
        "wltc",
        "--max-time",
        "30",
    ];
    let out = csv_path.to_str().unwrap();
    let sweep_args = [
        "sweep",
        "--jobs",
        "1",
        "--grid",
        "vehicle.m=600,abc",
        "--out",
        out,
    ];
    let sweep = evsim(&[&sweep_args[..], &system[..]].concat());
    assert_eq!(sweep.status.code(), Some(1), "{}", text(&sweep.stderr));
    let table = std::fs::read_to_string(&csv_path).unwrap();
    let lines: Vec<&str> = table.lines().collect();
    let header: Vec<&str> = lines[0].split(',').collect();
    let wall = header.iter().position(|c| *c == "wall_time_s").unwrap();

    let mut child = Command::new(env!("CARGO_BIN_EXE_evsim"))
        .args([&["sweep-worker"][..], &system[..]].concat())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let requests = "{\"variant\": 1, \"values\": [[\"vehicle.m\", \"600\"]]}\nno request\n\
                    {\"variant\": 2, \"values\": [[\"vehicle.m\", \"abc\"]]}\n";
    child
        .stdin
        .take()
        .unwrap()
        .write_all(requests.as_bytes())
        .unwrap();
    let done = child.wait_with_output().unwrap();
    assert!(done.status.success(), "{}", text(&done.stderr));
    let replies: Vec<serde_json::Value> = text(&done.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(replies.len(), 4, "{replies:?}");
    assert_eq!(replies[0]["ready"], true);
    assert_eq!(replies[0]["procedure"], "wltc");
    let columns: Vec<&str> = replies[0]["columns"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c.as_str().unwrap())
        .collect();
    assert_eq!(columns, header[5..]); // after the provenance and vehicle.m
    assert!(replies[2]["error"]
        .as_str()
        .unwrap()
        .contains("not a request"));
    for (reply, row) in [(&replies[1], lines[1]), (&replies[3], lines[2])] {
        let line = reply["line"].as_str().unwrap();
        assert_eq!(fields_but_wall(line, wall), fields_but_wall(row, wall));
        assert_eq!(
            reply["fields"].as_array().unwrap().len(),
            columns.len(),
            "{reply}"
        );
    }
    assert!(replies[3]["fields"][columns.len() - 1]
        .as_str()
        .unwrap()
        .starts_with("the variant's vehicle.m = 'abc' is not a number"));
    let _ = std::fs::remove_dir_all(&dir);
}
