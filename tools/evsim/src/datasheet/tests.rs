use super::derive::{self, ParamValue};
use super::*;

/// The committed modelDescription files, by modelIdentifier.
fn models() -> BTreeMap<String, fmi_import::md::ModelDescription> {
    [
        include_str!("../../../../modelDescription/Vehicle.xml"),
        include_str!("../../../../modelDescription/MotorDrive.xml"),
        include_str!("../../../../modelDescription/Battery.xml"),
        include_str!("../../../../modelDescription/Driver.xml"),
        include_str!("../../../../modelDescription/Cabin.xml"),
    ]
    .iter()
    .map(|t| {
        let md = fmi_import::md::parse(t).expect("committed model description");
        (md.model_identifier.clone(), md)
    })
    .collect()
}

/// The unit definitions of the committed modelDescription files (what `--set` accepts).
fn units() -> Units {
    let models = models();
    Units::from_models(models.values().map(|m| &m.schema))
}

const PRESETS: &[(&str, &str)] = &[
    (
        "bolt-ev-2022",
        include_str!("../../../../vehicles/bolt-ev-2022.toml"),
    ),
    (
        "i4-edrive40-2022-18in",
        include_str!("../../../../vehicles/i4-edrive40-2022-18in.toml"),
    ),
    (
        "leaf-2022-40kwh",
        include_str!("../../../../vehicles/leaf-2022-40kwh.toml"),
    ),
    (
        "model3-rwd-2022",
        include_str!("../../../../vehicles/model3-rwd-2022.toml"),
    ),
];

/// Every derived value is a parameter of its instance's FMU, of that type, an item of its
/// enumeration, and within the declared range: what the master would otherwise refuse at
/// load. For every preset, a two-motor car and a physical road load.
#[test]
fn every_derived_value_is_a_parameter_its_fmu_accepts() {
    let models = models();
    let mut sheets: Vec<String> = PRESETS.iter().map(|p| p.1.to_string()).collect();
    sheets.push(with(
        LEAF,
        "driven_axle = \"front\"",
        "driven_axle = \"both\"",
    ));
    sheets.push(with(
        LEAF,
        "road_load = { A = \"25.89 lbf\", B = \"0.3449 lbf/mph\", C = \"0.01945 lbf/mph2\" }",
        "drag_area = \"0.71 m2\"\nrolling_resistance = 0.0085",
    ));
    for text in &sheets {
        let d = parse(text).unwrap();
        let x = derive::derive(&d);
        for a in x.values.iter().chain(x.climate_values.iter().flatten()) {
            let (instance, var) = a.name.split_once('.').unwrap();
            let id = x
                .instances
                .iter()
                .find(|i| i.0 == instance)
                .expect(instance)
                .1;
            let md = &models[id];
            let sv = md
                .variable(var)
                .unwrap_or_else(|| panic!("{}: {id} has no {var}", d.name));
            assert_eq!(
                sv.causality,
                fmi_import::md::Causality::Parameter,
                "{}",
                a.name
            );
            let within = |x: f64| {
                let num = |v: &Option<fmi_import::md::Value>| match v {
                    Some(fmi_import::md::Value::Real(r)) => Some(*r),
                    Some(fmi_import::md::Value::Integer(i)) => Some(f64::from(*i)),
                    _ => None,
                };
                num(&sv.min).is_none_or(|m| x >= m) && num(&sv.max).is_none_or(|m| x <= m)
            };
            match &a.value {
                ParamValue::Real(r) => {
                    assert_eq!(sv.kind, fmi_import::md::Kind::Real, "{}", a.name);
                    assert!(r.is_finite() && within(*r), "{} {} = {r}", d.name, a.name);
                }
                ParamValue::Integer(i) => {
                    assert_eq!(sv.kind, fmi_import::md::Kind::Integer, "{}", a.name);
                    assert!(within(f64::from(*i)), "{} = {i}", a.name);
                }
                ParamValue::Boolean(_) => assert_eq!(sv.kind, fmi_import::md::Kind::Boolean),
                ParamValue::Enumeration(item) => {
                    let ty = sv.declared_type.as_deref().expect("a declared type");
                    let names = md.enumeration_names(ty).unwrap();
                    assert!(names.contains(item), "{}: {item} not in {names:?}", a.name);
                }
            }
        }
    }
}

/// The machine meets its three conditions: the peak torque at I_max, the voltage limit at
/// the base speed, psi_f / L_d = I_max (closed form, so to rounding).
#[test]
fn the_machine_meets_its_datasheet() {
    let d = parse(PRESETS[3].1).unwrap();
    let m = derive::Machine::of(&d);
    let n = f64::from(derive::POLE_PAIRS);
    assert!((1.5 * n * m.psi_f * m.i_max - d.peak_torque).abs() < 1e-9 * d.peak_torque);
    let w_base = d.peak_power / d.peak_torque;
    let flux = (m.psi_f.powi(2) + (m.inductance * m.i_max).powi(2)).sqrt();
    let v = 0.95 * d.nominal_voltage / 3f64.sqrt();
    assert!((n * w_base * flux - v).abs() < 1e-9 * v);
    assert!((m.psi_f / m.inductance - m.i_max).abs() < 1e-9 * m.i_max);
}

const LEAF: &str = include_str!("../../../../vehicles/leaf-2022-40kwh.toml");

fn parse(text: &str) -> Result<Datasheet, String> {
    Datasheet::parse(text, &units()).map_err(|e| e.to_string())
}

#[test]
fn a_preset_parses_with_units_as_set_takes_them() {
    let d = parse(LEAF).unwrap();
    assert_eq!(d.name, "2022 Nissan Leaf 40 kWh");
    // 3875 lb, exactly as --set vehicle.m=3875lb gives it.
    assert!((d.test_mass - 3875.0 * 0.453_592_37).abs() < 1e-9);
    let Resistance::Measured(rl) = d.resistance else {
        panic!("a measured road load")
    };
    assert!((rl.a - 25.89 * 4.448_221_615_260_5).abs() < 1e-9);
    assert!((rl.b - 0.3449 * 4.448_221_615_260_5 / 0.44704).abs() < 1e-9);
    assert!((rl.c - 0.01945 * 4.448_221_615_260_5 / (0.44704 * 0.44704)).abs() < 1e-12);
    assert!((d.peak_power - 110e3).abs() < 1e-6);
    assert!((d.max_speed - 10390.0 * std::f64::consts::PI / 30.0).abs() < 1e-9);
    assert!((d.energy - 40.0 * 3.6e6).abs() < 1e-3);
    assert_eq!(d.motors, 1);
    assert_eq!(d.charging_efficiency, DEFAULT_CHARGING_EFFICIENCY);
    assert_eq!(d.aux_power, derive::DEFAULT_AUX_POWER);
    // 205/55R16: unloaded 0.31595 m, rolling 3.05/pi of it.
    assert!((d.rolling_radius - 0.31595 * 3.05 / std::f64::consts::PI).abs() < 1e-12);
}

fn with(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    text.replacen(from, to, 1)
}

#[test]
fn unknown_keys_and_sections_are_refused_with_a_suggestion() {
    let e = parse(&with(LEAF, "peak_power", "peak_powr")).unwrap_err();
    assert_eq!(
        e,
        "unknown key 'peak_powr' in [motor]; did you mean 'peak_power'?"
    );
    let e = parse(&with(LEAF, "[battery]", "[batery]")).unwrap_err();
    assert_eq!(e, "unknown section [batery]; did you mean 'battery'?");
    let e = parse(&with(LEAF, "name = ", "test_mass = \"1 kg\"\nname = ")).unwrap_err();
    assert!(e.ends_with("it belongs in [vehicle]"), "{e}");
    let e = parse(&with(LEAF, "B = \"0.3449 lbf/mph\"", "b = 1")).unwrap_err();
    assert!(
        e.starts_with("unknown key 'b' in [vehicle.road_load]"),
        "{e}"
    );
}

#[test]
fn values_are_checked_against_their_kind_and_unit() {
    let e = parse(&with(LEAF, "\"3875 lb\"", "\"3875 lbs\"")).unwrap_err();
    assert!(
        e.starts_with("vehicle.test_mass: '3875 lbs': the unit 'lbs' is not accepted"),
        "{e}"
    );
    assert!(e.contains("did you mean 'lb'?"), "{e}");
    let e = parse(&with(LEAF, "\"NMC\"", "\"NMX\"")).unwrap_err();
    assert_eq!(
        e,
        "battery.chemistry: \"NMX\" is not one of NMC, LFP, NCA; did you mean 'NMC'?"
    );
    let e = parse(&with(LEAF, "gear_ratio = 8.193", "gear_ratio = \"8\"")).unwrap_err();
    assert_eq!(e, "drivetrain.gear_ratio: string is not a number");
    // a bare number is in the FMU's unit (SI)
    let d = parse(&with(LEAF, "\"3875 lb\"", "1757.7")).unwrap();
    assert_eq!(d.test_mass, 1757.7);
}

#[test]
fn required_keys_and_the_rules_between_keys() {
    let e = parse(&with(LEAF, "peak_torque = \"320 N.m\"\n", "")).unwrap_err();
    assert_eq!(e, "motor.peak_torque: is required");
    // driven_axle = both defaults to two motors; a count that contradicts it is refused.
    let both = with(LEAF, "driven_axle = \"front\"", "driven_axle = \"both\"");
    assert_eq!(parse(&both).unwrap().motors, 2);
    let e = parse(&with(&both, "[motor]\n", "[motor]\ncount = 1\n")).unwrap_err();
    assert!(e.contains("count = 1 for front or rear, 2 for both"), "{e}");
    let e = parse(&with(LEAF, "[motor]\n", "[motor]\ncount = 2\n")).unwrap_err();
    assert!(e.starts_with("motor.count:"), "{e}");
    let e = parse(&with(
        LEAF,
        "gear_ratio = 8.193",
        "gear_ratio = 8.193\nnv_ratio = 112.5",
    ))
    .unwrap_err();
    assert!(e.contains("not both"), "{e}");
    // N/V gives the ratio with the rolling radius: EPA's 112.5 rpm/mph is 8.08 on 205/55R16's
    // ETRTO radius (Nissan's 8.193 would need a 1.4 % larger radius).
    let d = parse(&with(LEAF, "gear_ratio = 8.193", "nv_ratio = 112.5")).unwrap();
    let want = 112.5 * d.rolling_radius * 2.0 * std::f64::consts::PI / (60.0 * 0.44704);
    assert!((d.gear_ratio - want).abs() < 1e-12 && (d.gear_ratio - 8.08).abs() < 0.01);
    let e = parse(&with(LEAF, "\"10390 rpm\"", "\"3000 rpm\"")).unwrap_err();
    assert!(
        e.starts_with("motor.max_speed:") && e.contains("base speed"),
        "{e}"
    );
    let physical = with(
        LEAF,
        "road_load = { A = \"25.89 lbf\", B = \"0.3449 lbf/mph\", C = \"0.01945 lbf/mph2\" }",
        "drag_area = \"0.71 m2\"\nrolling_resistance = 0.0085",
    );
    let d = parse(&physical).unwrap();
    assert_eq!(
        d.resistance,
        Resistance::Physical {
            drag_area: 0.71,
            rolling_resistance: 0.0085
        }
    );
}

#[test]
fn tyre_sizes() {
    let r = derive::rolling_radius("235/45R18").unwrap();
    assert!((r - (0.2286 + 0.10575) * 3.05 / std::f64::consts::PI).abs() < 1e-12);
    assert_eq!(derive::rolling_radius("235/45 ZR18 94W").unwrap(), r);
    assert!(derive::rolling_radius("235-45-18")
        .unwrap_err()
        .contains("not a tyre size"));
}

#[test]
fn the_derivation_builds_the_system_the_car_has() {
    let d = parse(LEAF).unwrap();
    let x = derive::derive(&d);
    let names: Vec<_> = x.instances.iter().map(|i| i.0).collect();
    assert_eq!(names, ["driver", "motor_1", "vehicle", "battery", "cabin"]);
    assert!(x
        .connections
        .iter()
        .all(|c| c.0 != "motor_2" && c.2 != "motor_2"));
    let get = |n: &str| {
        x.values
            .iter()
            .find(|a| a.name == n)
            .unwrap_or_else(|| panic!("{n} derived"))
            .value
            .clone()
    };
    assert_eq!(
        get("vehicle.road_load"),
        ParamValue::Enumeration("coastdown")
    );
    assert_eq!(get("vehicle.n_paths"), ParamValue::Integer(1));
    // 350 V of NMC cells at 3.722 V: 94 in series, the usable energy as the capacity.
    assert_eq!(get("battery.N_s"), ParamValue::Integer(94));
    let ParamValue::Real(q) = get("battery.cell.capacity") else {
        panic!()
    };
    assert!((94.0 * q * cells::cell("NMC").v_nom - 40.0 * 3.6e6).abs() < 1e-3);
    // Every value has its rule, and no name is set twice.
    let mut seen = std::collections::BTreeSet::new();
    for a in &x.values {
        assert!(!a.rule.is_empty(), "{}", a.name);
        assert!(seen.insert(a.name.clone()), "{} twice", a.name);
    }
    let dual = with(LEAF, "driven_axle = \"front\"", "driven_axle = \"both\"");
    let d2 = parse(&with(&dual, "[motor]\n", "[motor]\ncount = 2\n")).unwrap();
    let x2 = derive::derive(&d2);
    assert_eq!(x2.instances.len(), 6);
    assert_eq!(x2.connections.len(), 15 + climate::CONNECTIONS.len());
}

/// `[climate]` adds the cabin and a second set over exactly the same parameters (a variant
/// replaces the other's values only where both bind one); its defaults are documented ones;
/// without the section there is no cabin and one set.
#[test]
fn the_climate_section_adds_a_cabin_and_a_set_over_the_same_parameters() {
    let d = parse(LEAF).unwrap();
    let c = d.climate.clone().expect("the Leaf preset has [climate]");
    assert_eq!(
        c,
        Climate {
            hvac: "resistive".into(),
            heater_power: 5000.0,
            set_point: 295.15,
            wheelbase: 2.7,
            width: 1.791,
            battery_heater: "none".into(),
        }
    );
    let x = derive::derive(&d);
    let warm = x.climate_values.as_ref().unwrap();
    let names = |v: &[derive::Assignment]| {
        let mut n: Vec<String> = v.iter().map(|a| a.name.clone()).collect();
        n.sort();
        n
    };
    assert_eq!(names(&x.values), names(warm));
    let value =
        |v: &[derive::Assignment], n: &str| v.iter().find(|a| a.name == n).unwrap().value.clone();
    assert_eq!(
        value(&x.values, "cabin.hvac.mode"),
        ParamValue::Enumeration("off")
    );
    assert_eq!(
        value(warm, "cabin.hvac.mode"),
        ParamValue::Enumeration("auto")
    );
    assert_eq!(
        value(warm, "battery.thermal.model"),
        ParamValue::Enumeration("lumped")
    );
    let ParamValue::Real(heat_capacity) = value(warm, "battery.thermal.C") else {
        panic!()
    };
    // FASTSim's Bolt pack, 193.5 kJ/K at 66 kWh, scaled to the Leaf's 40 kWh.
    assert!((heat_capacity - 193_522.101_650_110_4 * 40.0 / 66.0).abs() < 1e-9 * heat_capacity);
    let system = system::system(&d, &x);
    let sets: Vec<&str> = system.sets.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        sets,
        ["2022-nissan-leaf-40-kwh", "2022-nissan-leaf-40-kwh-climate"]
    );
    system.check().unwrap();

    let bare = with(LEAF, "[climate]\n", "[unused]\n");
    let bare = &bare[..bare.find("[unused]").unwrap()];
    let d0 = parse(bare).unwrap();
    assert_eq!(d0.climate, None);
    let x0 = derive::derive(&d0);
    assert!(x0.climate_values.is_none());
    assert!(x0.instances.iter().all(|i| i.1 != "Cabin"));
    assert_eq!(system::system(&d0, &x0).sets.len(), 1);

    let heat_pump = with(
        LEAF,
        "hvac = \"resistive\"",
        "hvac = \"heat_pump\"\nset_point = \"20 degC\"",
    );
    let c = parse(&heat_pump).unwrap().climate.unwrap();
    assert_eq!(c.hvac, "heat_pump");
    assert!((c.set_point - 293.15).abs() < 1e-9);
    for (text, message) in [
        ("battery_heater = \"none\"", "climate.hvac: is required"),
        (
            "hvac = \"resistive\"\nset_point = \"60 degC\"",
            "outside 250 to 320 K",
        ),
        ("hvac = \"gas\"", "is not one of resistive, heat_pump"),
    ] {
        let text = with(
            LEAF,
            "hvac = \"resistive\"\nbattery_heater = \"none\"",
            text,
        );
        let e = parse(&text).unwrap_err().to_string();
        assert!(e.contains(message), "{e}");
    }
}

/// Every key of the format is in docs/datasheet.md's table, as KEYS says.
#[test]
fn the_documented_format_is_the_table() {
    let doc = include_str!("../../../../docs/datasheet.md");
    for k in KEYS {
        let row = format!("| `{}` |", qualified(k.section, k.name));
        assert!(doc.contains(&row), "docs/datasheet.md lacks {row}");
    }
}

/// The reference cabin the datasheet scales is Cabin.fmu's own start values (FASTSim's Bolt):
/// one source, checked here against the committed modelDescription.
#[test]
fn the_reference_cabin_is_the_cabins_start_values() {
    let models = models();
    let cabin = &models["Cabin"];
    let start = |name: &str| match cabin.variable(name).and_then(|v| v.start.clone()) {
        Some(fmi_import::md::Value::Real(x)) => x,
        other => panic!("Cabin {name}: start {other:?}"),
    };
    let r = &climate::BOLT;
    for (name, x) in [
        ("cabin.length", r.length),
        ("cabin.width", r.width),
        ("cabin.h_shell", r.h_shell),
        ("cabin.h_stopped", r.h_stopped),
        ("cabin.C", r.heat_capacity),
        ("hvac.Kp", r.kp),
        ("hvac.Ki", r.ki),
        ("hvac.Kd", r.kd),
    ] {
        assert_eq!(start(name), x, "{name}");
    }
    // The Bolt preset is the reference car: its cabin is Cabin.fmu's, unscaled.
    let bolt = parse(PRESETS[0].1).unwrap();
    let x = derive::derive(&bolt);
    for a in x
        .values
        .iter()
        .filter(|a| a.name.starts_with("cabin.cabin."))
    {
        let ParamValue::Real(v) = a.value else {
            panic!()
        };
        let want = start(a.name.strip_prefix("cabin.").unwrap());
        assert!(
            (v - want).abs() <= 1e-12 * want,
            "{}: {v} against {want}",
            a.name
        );
    }
}
