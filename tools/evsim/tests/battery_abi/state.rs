//! fmi2Reset and FMU states: restored, serialized and deserialized, each a bitwise equal
//! continuation; bad blobs refused.

use super::*;

/// fmi2Reset from the error state (a load beyond what the pack can deliver) restores every
/// start value; fmi2SetFMUstate brings an instance back from that state. (Reset from the other
/// states: abi_conformance.rs.)
#[test]
fn reset_from_the_error_state_restores_every_start_value() {
    let f = battery();
    let fresh_values = {
        let fresh = f.instantiate("fresh");
        fresh.enter_initialization_mode().unwrap();
        f.all_values(&fresh)
    };
    let changed: Vec<(&str, Value)> = vec![
        ("N_p", Value::Integer(24)),
        ("soc_0", Value::Real(0.6)),
        ("aux.P_LV", Value::Real(400.0)),
        ("i_load_1", Value::Real(150.0)),
    ];
    let inst = f.start_instance("reset", Some(50.0), &changed);
    for j in 0..100 {
        inst.do_step(j as f64 * 0.1, 0.1).unwrap();
    }
    let before = inst.get_fmu_state().unwrap();
    let soc = f.real(&inst, "soc");
    f.set_real(&inst, "i_load_1", 1e5);
    expect_error(
        inst.do_step(100.0 * 0.1, 0.1),
        &[
            "fmi2DoStep",
            "integration failed",
            "beyond the deliverable power",
        ],
    );
    expect_error(
        inst.do_step(100.0 * 0.1, 0.1),
        &["not allowed in state 'error'"],
    );
    expect_error(inst.terminate(), &["'error'"]);
    // fmi2SetFMUstate is allowed in the error state and brings the instance back.
    assert_status(
        inst.set_fmu_state(&before).unwrap(),
        OK,
        "fmi2SetFMUstate in the error state",
    );
    assert_eq!(f.real(&inst, "soc"), soc);
    assert_status(
        inst.do_step(100.0 * 0.1, 0.1).unwrap(),
        OK,
        "stepping after the rollback",
    );
    f.set_real(&inst, "i_load_1", 1e5);
    expect_error(inst.do_step(101.0 * 0.1, 0.1), &["integration failed"]);
    inst.free_fmu_state(before).unwrap();

    assert_status(inst.reset().unwrap(), OK, "fmi2Reset");
    expect_error(inst.do_step(0.0, 0.1), &["'instantiated'"]);
    inst.enter_initialization_mode().unwrap();
    for ((name, a), (_, b)) in f.all_values(&inst).iter().zip(&fresh_values) {
        assert_eq!(
            a, b,
            "from error: {name} after fmi2Reset differs from a fresh instance"
        );
    }
    inst.exit_initialization_mode().unwrap();
    let fresh = f.start_instance("fresh", None, &[]);
    assert!(
        run_profile(&inst, 0, 1.0, 60) == run_profile(&fresh, 0, 1.0, 60),
        "from error: run after reset"
    );
}

/// The outputs after each of `n` steps of 0.1 s from communication point `k1` with the load profile.
fn continue_from(inst: &Instance, k1: usize, n: usize) -> Vec<Vec<u64>> {
    run_profile(inst, k1, 0.1, n)
}

#[test]
fn fmu_state_get_set_gives_bitwise_equal_continuations() {
    let f = battery();
    let inst = f.start_instance("state", None, &[("soc_0", Value::Real(0.9))]);
    run_profile(&inst, 0, 0.1, 300);
    let (k1, k2) = (300, 600);
    let state = inst.get_fmu_state().unwrap();
    let first = continue_from(&inst, k1, 300);
    assert_status(inst.set_fmu_state(&state).unwrap(), OK, "fmi2SetFMUstate");
    // Time went back to t1 = 30 s with the state.
    expect_error(
        inst.do_step(k2 as f64 * 0.1, 0.1),
        &[
            "currentCommunicationPoint = 60",
            "previous step, which ended at 30",
        ],
    );
    let second = continue_from(&inst, k1, 300);
    assert!(
        first == second,
        "continuation after fmi2SetFMUstate differs"
    );
    // Overwriting a state in place (fmi2GetFMUstate with *FMUstate != NULL).
    let mut handle = state.as_raw();
    let c = inst.raw();
    // SAFETY: a handle of this instance.
    unsafe {
        assert_status(
            (f.lib.api.get_fmu_state)(c, &mut handle),
            OK,
            "GetFMUstate into an existing state",
        )
    };
    assert_eq!(handle, state.as_raw(), "the existing state is reused");
    inst.set_fmu_state(&state).unwrap();
    // Accepted at t2 only if the overwritten state is the one at t2.
    let third = continue_from(&inst, k2, 50);
    assert_eq!(third.len(), 50);

    // A state of another instance is refused.
    let other = f.start_instance("other", None, &[]);
    expect_error(
        other.set_fmu_state(&state),
        &["fmi2SetFMUstate", "not created by this instance"],
    );
    assert_status(inst.free_fmu_state(state).unwrap(), OK, "fmi2FreeFMUstate");
    // SAFETY: NULL and a pointer to NULL are no-ops.
    unsafe {
        assert_status(
            (f.lib.api.free_fmu_state)(c, std::ptr::null_mut()),
            OK,
            "FreeFMUstate(NULL)",
        );
        let mut null_state: fmi2FMUstate = std::ptr::null_mut();
        assert_status(
            (f.lib.api.free_fmu_state)(c, &mut null_state),
            OK,
            "FreeFMUstate(&NULL)",
        );
        (f.lib.api.free_instance)(std::ptr::null_mut());
    }
    assert_status(
        inst.do_step((k2 + 50) as f64 * 0.1, 0.1).unwrap(),
        OK,
        "still stepping",
    );
}

/// The blob with its GUID replaced (and the checksum made valid again), per the layout in
/// fmi-export/src/blob.rs: magic(8) | format u32 | guid len u16 | guid | payload len u64 |
/// payload | FNV-1a 64.
fn with_guid(blob: &[u8], guid: &str) -> Vec<u8> {
    assert_eq!(&blob[..8], b"EVSIMFMU");
    let glen = u16::from_le_bytes([blob[12], blob[13]]) as usize;
    let mut out = blob[..12].to_vec();
    out.extend_from_slice(&(guid.len() as u16).to_le_bytes());
    out.extend_from_slice(guid.as_bytes());
    out.extend_from_slice(&blob[14 + glen..blob.len() - 8]);
    let sum = packaging::dist::fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

#[test]
fn serialized_fmu_state_round_trips_and_bad_blobs_are_refused() {
    let f = battery();
    let inst = f.start_instance(
        "ser",
        None,
        &[("soc_0", Value::Real(0.95)), ("N_p", Value::Integer(40))],
    );
    run_profile(&inst, 0, 0.1, 200);
    let k1 = 200;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    assert_eq!(
        bytes,
        inst.serialize_fmu_state(&state).unwrap(),
        "serialization is deterministic"
    );
    let reference = continue_from(&inst, k1, 200);

    // Into the same instance.
    let back = inst.deserialize_fmu_state(&bytes).unwrap();
    inst.set_fmu_state(&back).unwrap();
    assert!(
        continue_from(&inst, k1, 200) == reference,
        "deserialized into the same instance"
    );

    // Into a fresh instance (instantiated only, default parameters): the state carries all.
    let fresh = f.instantiate("fresh");
    let s = fresh.deserialize_fmu_state(&bytes).unwrap();
    assert_status(
        fresh.set_fmu_state(&s).unwrap(),
        OK,
        "fmi2SetFMUstate into a fresh instance",
    );
    assert_eq!(f.integer(&fresh, "N_p"), 40);
    assert!(
        continue_from(&fresh, k1, 200) == reference,
        "deserialized into a fresh instance"
    );

    // Bad blobs, refused with a message; the instance stays usable.
    let other = f.start_instance("other", None, &[]);
    expect_error(
        other.deserialize_fmu_state(&bytes[..bytes.len() - 1]),
        &["fmi2DeSerializeFMUstate", "truncated"],
    );
    expect_error(other.deserialize_fmu_state(&bytes[..20]), &["truncated"]);
    expect_error(other.deserialize_fmu_state(&[]), &["truncated"]);
    let mut corrupted = bytes.clone();
    let mid = bytes.len() / 2;
    corrupted[mid] ^= 0x5a;
    expect_error(
        other.deserialize_fmu_state(&corrupted),
        &["fmi2DeSerializeFMUstate", "checksum"],
    );
    expect_error(
        other.deserialize_fmu_state(b"not an FMU state at all, just bytes"),
        &["header"],
    );
    let mut longer = bytes.clone();
    longer.push(0);
    expect_error(other.deserialize_fmu_state(&longer), &["trailing"]);
    let foreign = "{00000000-1111-2222-3333-444444444444}";
    let msg = expect_error(
        other.deserialize_fmu_state(&with_guid(&bytes, foreign)),
        &["fmi2DeSerializeFMUstate", foreign, &f.md.guid],
    );
    assert!(msg.contains("GUID"), "{msg}");
    assert!(
        with_guid(&bytes, &f.md.guid) == bytes,
        "the test's reading of the blob layout"
    );
    assert_status(
        other.do_step(0.0, 0.1).unwrap(),
        OK,
        "usable after refused blobs",
    );

    // Serialize with a wrong size.
    let c = inst.raw();
    let mut small = vec![0u8; 4];
    // SAFETY: a valid state handle and a buffer of the size given.
    unsafe {
        assert_status(
            (f.lib.api.serialize_fmu_state)(
                c,
                state.as_raw(),
                small.as_mut_ptr() as *mut fmi2Byte,
                small.len(),
            ),
            ERROR,
            "Serialize into 4 bytes",
        );
    }
    expect_log(
        &inst,
        ERROR,
        &[
            "fmi2SerializeFMUstate",
            "size = 4",
            &format!("{} bytes", bytes.len()),
        ],
    );
    inst.free_fmu_state(state).unwrap();
    fresh.free_fmu_state(s).unwrap();
}

/// fmi2DeSerializeFMUstate with *FMUstate already set: a new state comes back with fmi2OK; a
/// handle that is not this instance's is no reason for an error line.
#[test]
fn deserialize_over_an_existing_handle() {
    let f = battery();
    let inst = f.start_instance("deser", None, &[("soc_0", Value::Real(0.95))]);
    run_profile(&inst, 0, 0.1, 100);
    let k1 = 100;
    let state = inst.get_fmu_state().unwrap();
    let bytes = inst.serialize_fmu_state(&state).unwrap();
    let reference = continue_from(&inst, k1, 100);
    let c = inst.raw();

    // Over one of this instance's handles: that state is replaced.
    let mut handle = state.as_raw();
    // SAFETY: a valid blob and a pointer to a handle of this instance.
    let status = unsafe {
        (f.lib.api.deserialize_fmu_state)(
            c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut handle,
        )
    };
    assert_status(status, OK, "fmi2DeSerializeFMUstate over an own handle");
    assert!(inst.take_log().is_empty());
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.set_fmu_state(&unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();
    assert!(continue_from(&inst, k1, 100) == reference);
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.free_fmu_state(unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();

    // Over a handle of another instance.
    let other = f.start_instance("other", None, &[]);
    let foreign_handle = other.get_fmu_state().unwrap();
    let mut handle = foreign_handle.as_raw();
    // SAFETY: a valid blob and a pointer to a (foreign) handle, which must not be touched.
    let status = unsafe {
        (f.lib.api.deserialize_fmu_state)(
            c,
            bytes.as_ptr() as *const fmi2Byte,
            bytes.len(),
            &mut handle,
        )
    };
    assert_status(status, OK, "fmi2DeSerializeFMUstate with *FMUstate != NULL");
    assert_ne!(handle, foreign_handle.as_raw());
    // SAFETY: the handle fmi2DeSerializeFMUstate just wrote for this instance.
    inst.set_fmu_state(&unsafe { fmi_import::FmuState::from_raw(handle) })
        .unwrap();
    assert!(
        continue_from(&inst, k1, 100) == reference,
        "the state deserialized over a foreign handle"
    );
    assert_status(
        other.set_fmu_state(&foreign_handle).unwrap(),
        OK,
        "the other instance's state is intact",
    );
    let spurious: Vec<_> = inst
        .take_log()
        .into_iter()
        .filter(|l| l.status == ERROR)
        .collect();
    assert!(
        spurious.is_empty(),
        "fmi2DeSerializeFMUstate returned fmi2OK but logged errors: {spurious:?}"
    );
}
