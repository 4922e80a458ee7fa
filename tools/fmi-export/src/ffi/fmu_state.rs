//! fmi2GetFMUstate and its relatives: handles checked, blobs copied in and out.

use super::*;

pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2GetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2GetFMUstate: FMUstate pointer is NULL");
        }
        let existing = (!(*state).is_null()).then(|| *state as usize);
        match inst.get_fmu_state(existing) {
            Ok(handle) => {
                *state = handle as fmi2FMUstate;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2SetFMUstate", |inst| {
        if state.is_null() {
            return inst.error("fmi2SetFMUstate: FMUstate is NULL");
        }
        inst.set_fmu_state(state as usize)
    })
}

pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    with::<M>(c, "fmi2FreeFMUstate", |inst| {
        // NULL, or a pointer to NULL, is a no-op (FMI 2.0.x).
        if state.is_null() || (*state).is_null() {
            return Status::Ok;
        }
        let status = inst.free_fmu_state(*state as usize);
        if status == Status::Ok {
            *state = std::ptr::null_mut();
        }
        status
    })
}

pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with::<M>(c, "fmi2SerializedFMUstateSize", |inst| {
        if size.is_null() || state.is_null() {
            return inst.error("fmi2SerializedFMUstateSize: NULL FMUstate or size pointer");
        }
        match inst.serialized_size(state as usize) {
            Ok(n) => {
                *size = n;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    bytes: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with::<M>(c, "fmi2SerializeFMUstate", |inst| {
        if state.is_null() || (bytes.is_null() && size > 0) {
            return inst.error("fmi2SerializeFMUstate: NULL FMUstate or buffer");
        }
        inst.serialize(state as usize, slice_mut(bytes as *mut u8, size))
    })
}

pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    bytes: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    with::<M>(c, "fmi2DeSerializeFMUstate", |inst| {
        if state.is_null() || (bytes.is_null() && size > 0) {
            return inst.error("fmi2DeSerializeFMUstate: NULL buffer or FMUstate pointer");
        }
        let into = (!(*state).is_null()).then(|| *state as usize);
        match inst.deserialize(slice(bytes as *const u8, size), into) {
            Ok(handle) => {
                *state = handle as fmi2FMUstate;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}
