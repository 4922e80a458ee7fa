//! fmi2Get/Set{Real,Integer,Boolean,String} and the fmi2Get*Status calls: the arrays checked
//! and converted, the values forwarded to the instance.

use super::*;

pub unsafe fn get_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetReal",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.get_real(slice(vr, n), slice_mut(value, n)),
    )
}

pub unsafe fn get_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetInteger",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.get_integer(slice(vr, n), slice_mut(value, n)),
    )
}

pub unsafe fn get_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetBoolean",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            let out = slice_mut(value, n);
            with_buffer(n, |flags: &mut [bool]| {
                let status = inst.get_boolean(slice(vr, n), flags);
                if status == Status::Ok {
                    for (out, flag) in out.iter_mut().zip(flags.iter()) {
                        *out = *flag as c_int;
                    }
                }
                status
            })
        },
    )
}

pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2GetString",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| match inst.get_string(slice(vr, n)) {
            Ok(strings) => {
                for (out, s) in slice_mut(value, n).iter_mut().zip(strings) {
                    *out = s.as_ptr();
                }
                Status::Ok
            }
            Err(status) => status,
        },
    )
}

pub unsafe fn set_real<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetReal",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.set_real(slice(vr, n), slice(value, n)),
    )
}

pub unsafe fn set_integer<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetInteger",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| inst.set_integer(slice(vr, n), slice(value, n)),
    )
}

pub unsafe fn set_boolean<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetBoolean",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            with_buffer(n, |flags: &mut [bool]| {
                for (flag, &b) in flags.iter_mut().zip(slice(value, n)) {
                    *flag = b != 0;
                }
                inst.set_boolean(slice(vr, n), flags)
            })
        },
    )
}

pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    n: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_arrays::<M>(
        c,
        "fmi2SetString",
        n,
        !vr.is_null() && !value.is_null(),
        |inst| {
            let mut owned = Vec::with_capacity(n);
            for &p in slice(value, n) {
                match c_str(p) {
                    Some(s) => owned.push(s.into_owned()),
                    None => return inst.error("fmi2SetString: a string value is NULL"),
                }
            }
            let refs: Vec<&str> = owned.iter().map(String::as_str).collect();
            inst.set_string(slice(vr, n), &refs)
        },
    )
}

pub unsafe fn get_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    with::<M>(c, "fmi2GetStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetStatus", STATUS) {
            return s;
        }
        if kind == fmi2StatusKind_fmi2DoStepStatus {
            // Steps are synchronous: there is never a pending step to report on.
            inst.log(
                Status::Discard,
                Category::Discard,
                "fmi2GetStatus(fmi2DoStepStatus): no asynchronous step is running",
            );
            return Status::Discard;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}

pub unsafe fn get_real_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    with::<M>(c, "fmi2GetRealStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetRealStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetRealStatus", STATUS) {
            return s;
        }
        if kind != fmi2StatusKind_fmi2LastSuccessfulTime {
            inst.log(
                Status::Discard,
                Category::Discard,
                &format!(
                    "fmi2GetRealStatus: only fmi2LastSuccessfulTime (2) is available, not {kind}"
                ),
            );
            return Status::Discard;
        }
        match inst.last_successful_time() {
            Ok(t) => {
                *value = t;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn get_integer_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with::<M>(c, "fmi2GetIntegerStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetIntegerStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetIntegerStatus", STATUS) {
            return s;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetIntegerStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}

pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    with::<M>(c, "fmi2GetBooleanStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetBooleanStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetBooleanStatus", STATUS) {
            return s;
        }
        if kind != fmi2StatusKind_fmi2Terminated {
            inst.log(
                Status::Discard,
                Category::Discard,
                &format!("fmi2GetBooleanStatus: only fmi2Terminated (3) is available, not {kind}"),
            );
            return Status::Discard;
        }
        match inst.terminated() {
            Ok(t) => {
                *value = t as c_int;
                Status::Ok
            }
            Err(s) => s,
        }
    })
}

pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    with::<M>(c, "fmi2GetStringStatus", |inst| {
        if value.is_null() {
            return inst.error("fmi2GetStringStatus: value pointer is NULL");
        }
        // The whole status family is allowed in step complete, step failed and terminated only.
        if let Err(s) = inst.check("fmi2GetStringStatus", STATUS) {
            return s;
        }
        inst.log(
            Status::Discard,
            Category::Discard,
            &format!("fmi2GetStringStatus: status kind {kind} is not available"),
        );
        Status::Discard
    })
}
