use super::energy::siblings;
use super::*;

#[test]
fn definition_json_has_the_contract_format() {
    let v: serde_json::Value = serde_json::from_str(&definition_json()).unwrap();
    assert_eq!(v["format"], "evsim-study/1");
    assert_eq!(v["default_step_s"], DEFAULT_STEP);
    assert_eq!(v["trace_rate_hz"], 1);
    assert_eq!(v["finished_variable"], "driver.finished");
    assert_eq!(v["supply"]["nominal"], "battery.E_nom");
    assert_eq!(v["supply"]["ocv"], "battery.E_ocv");
    for key in ["procedures", "stop_reasons"] {
        for item in v[key].as_array().unwrap() {
            assert!(item["name"].is_string() && item["description"].is_string());
        }
    }
    let columns = v["trace_columns"].as_array().unwrap();
    assert_eq!(columns[0]["name"], "time");
    assert!(columns[0]["variable"].is_null());
    for c in columns {
        assert!(c["unit"].is_string() && c["description"].is_string(), "{c}");
    }
    let terms = |list: &serde_json::Value| {
        for t in list.as_array().unwrap() {
            assert!(t["variable"].as_str().unwrap().contains('.'));
            assert!(t["sign"] == 1 || t["sign"] == -1);
            assert!(t["required"].is_boolean());
        }
    };
    for g in v["energy_groups"].as_array().unwrap() {
        assert!(g["key"].is_string() && g["label"].is_string());
        assert!(g["kind"] == "loss" || g["kind"] == "other");
        assert!(g["in_balance"].is_boolean());
        terms(&g["terms"]);
    }
    terms(&v["stored_terms"]);
    let unused = &v["energy_groups"][9];
    assert_eq!(
        (
            &unused["key"],
            &unused["in_balance"],
            &unused["terms"][1]["sign"]
        ),
        (&"unused".into(), &false.into(), &(-1).into())
    );
    for f in v["summary_fields"].as_array().unwrap() {
        assert!(f["name"].is_string() && f["unit"].is_string());
    }
}

#[test]
fn stop_reasons_are_the_enum() {
    let all = [
        StopReason::Depleted,
        StopReason::BreakOff,
        StopReason::EndOfProcedure,
        StopReason::MaxTime,
    ];
    let names: Vec<&str> = DEFINITION.stop_reasons.iter().map(|r| r.name).collect();
    assert_eq!(names, all.map(StopReason::as_str));
    for r in all {
        assert_eq!(serde_json::to_value(r).unwrap(), r.as_str());
    }
}

#[test]
fn sibling_terms_are_summed_first() {
    assert!(siblings("motor_1.E_loss_cable", "motor_2.E_loss_cable"));
    assert!(!siblings("battery.E_loss_cable", "motor_1.E_loss_cable"));
    assert!(!siblings(
        "motor_1.E_loss_copper",
        "motor_1.E_loss_friction"
    ));
}
