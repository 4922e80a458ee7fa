//! Instantiate and free, fmi2SetupExperiment, the mode changes, fmi2Reset and fmi2DoStep; calls
//! with NULL or another FMU's component; the platform and version strings.

use crate::callbacks::{alloc_callback, free_callback, step_finished_callback};
use crate::oracle::*;
use crate::seq::{fmt_f, Seq};
use crate::target::Val;
use fmi_import::{LogCapture, LogLine, DISCARD, ERROR, FATAL, OK, WARNING};
use fmi_sys::fmi2::*;
use std::ffi::{c_int, c_void, CStr, CString};

impl Seq<'_> {
    // ---- instantiate / free ----------------------------------------------------------------

    pub(crate) fn op_instantiate(&mut self) {
        let valid = self.rng.chance(0.8);
        let mut name_bytes: Vec<u8> = match self.rng.below(6) {
            0 => b"fuzz%s%n%x".to_vec(),
            1 => format!("inst{}", self.rng.below(1000)).into_bytes(),
            2 => vec![b'n'; 3000],
            3 => b"caf\xc3\xa9 \xff\xfe".to_vec(),
            _ => format!("{}_{}", self.t.id, self.insts.len()).into_bytes(),
        };
        let mut guid = self.t.guid.clone();
        let mut fmu_type = fmi2Type_fmi2CoSimulation;
        let mut null_name = false;
        let mut null_guid = false;
        let mut null_functions = false;
        if !valid {
            match self.rng.below(7) {
                0 => null_name = true,
                1 => name_bytes.clear(),
                2 => name_bytes = b"  \t ".to_vec(),
                3 => {
                    fmu_type = self
                        .rng
                        .pick(&[fmi2Type_fmi2ModelExchange, 2, 77, u32::MAX])
                }
                4 => guid = "{00000000-0000-0000-0000-000000000000}".into(),
                5 => null_guid = true,
                _ => null_functions = true,
            }
        }
        let resource = match self.rng.below(8) {
            0 => None,
            1 => Some(String::new()),
            2 => Some("file:///nonexistent/dir%20x".to_string()),
            3 => Some("http://example.com/resources".to_string()),
            4 => Some("file://%ZZ%".to_string()),
            _ => Some(self.t.resource_uri.clone()),
        };
        let resources_ok = resource.as_deref() == Some(self.t.resource_uri.as_str());
        let has_logger = self.rng.chance(0.95);
        let with_memory = self.rng.chance(0.2);
        let logging_on = self.rng.chance(0.3);
        let log = Box::new(LogCapture::default());
        let callbacks = Box::new(fmi2CallbackFunctions {
            logger: if has_logger { fmi_import::LOGGER } else { None },
            allocateMemory: if with_memory {
                Some(alloc_callback)
            } else {
                None
            },
            freeMemory: if with_memory {
                Some(free_callback)
            } else {
                None
            },
            stepFinished: if with_memory {
                Some(step_finished_callback)
            } else {
                None
            },
            componentEnvironment: &*log as *const LogCapture as *mut c_void,
        });
        let c_name = CString::new(name_bytes.clone()).expect("no NUL");
        let c_guid = CString::new(guid.clone()).expect("no NUL");
        let c_res = resource
            .as_ref()
            .map(|r| CString::new(r.clone()).expect("no NUL"));
        let api = &self.t.lib.api;
        let instantiate = api.instantiate;
        let visible = self.rng.pick(&[0, 1, -3]);
        let comp = self.call(0, "fmi2Instantiate", || unsafe {
            instantiate(
                if null_name {
                    std::ptr::null()
                } else {
                    c_name.as_ptr()
                },
                fmu_type,
                if null_guid {
                    std::ptr::null()
                } else {
                    c_guid.as_ptr()
                },
                c_res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                if null_functions {
                    std::ptr::null()
                } else {
                    &*callbacks
                },
                visible,
                logging_on as c_int,
            )
        });
        let lossy = String::from_utf8_lossy(&name_bytes).into_owned();
        let reported = if null_name || lossy.is_empty() {
            self.t.id.clone()
        } else {
            lossy.clone()
        };
        let lines: Vec<LogLine> = log.lines.lock().map(|l| l.clone()).unwrap_or_default();
        self.record(format!(
            "fmi2Instantiate(name {:?}{}, type {fmu_type}, guid {}, resources {:?}, logger {has_logger}, loggingOn {logging_on}, functions {}) -> {}{}",
            if lossy.len() > 40 { format!("{}...", &lossy[..20]) } else { lossy.clone() },
            if null_name { " NULL" } else { "" },
            if null_guid { "NULL".to_string() } else { guid.clone() },
            resource,
            if null_functions { "NULL" } else { "given" },
            if comp.is_null() { "NULL" } else { "component" },
            lines.iter().map(|l| format!(" | {}: {}", l.category, l.message)).collect::<String>()
        ));
        if valid && comp.is_null() {
            self.fail("a valid fmi2Instantiate returned NULL".into());
        }
        if !valid && !comp.is_null() {
            self.fail("an invalid fmi2Instantiate returned a component".into());
        }
        if comp.is_null() {
            if has_logger && !null_functions {
                let named = lines
                    .iter()
                    .any(|l| l.status == ERROR && l.category == "logStatusError");
                if !named {
                    self.fail("a refused fmi2Instantiate logged nothing".into());
                }
                if let Some(l) = lines.iter().find(|l| l.instance != reported) {
                    self.fail(format!(
                        "fmi2Instantiate refusal names instance {:?}, expected {reported:?}",
                        l.instance
                    ));
                }
            }
            return;
        }
        if lines.iter().any(|l| l.status >= ERROR) {
            self.fail(format!(
                "a successful fmi2Instantiate logged an error: {lines:?}"
            ));
        }
        log.lines.lock().map(|mut l| l.clear()).ok();
        self.insts.push(Inst {
            comp,
            log,
            _callbacks: callbacks,
            has_logger,
            resources_ok,
            name: reported,
            logging_on,
            disabled: 0,
            enabled: 0,
            s: Snap::fresh(self.t),
            states: Vec::new(),
            last_size: None,
        });
    }

    pub(crate) fn op_free_instance(&mut self, k: usize) {
        let inst = self.insts.remove(k);
        let free = self.t.lib.api.free_instance;
        self.call(1, "fmi2FreeInstance", || unsafe { free(inst.comp) });
        self.record(format!("[{k}] fmi2FreeInstance"));
        // The freed instance's handles: never dereferenced by the runtime, only looked up.
        self.dead_handles
            .extend(inst.states.iter().map(|s| s.handle));
    }

    // ---- life cycle ------------------------------------------------------------------------

    pub(crate) fn op_setup(&mut self, k: usize) {
        let start = if self.rng.chance(0.6) {
            0.0
        } else {
            self.rng.pick(&[
                1.5,
                -10.0,
                1e6,
                1e300,
                -1e300,
                5e-324,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ])
        };
        let stop_defined = self.rng.chance(0.5);
        let stop = match self.rng.below(8) {
            0 => start,
            1 => start - 1.0,
            2 => f64::NAN,
            3 => f64::INFINITY,
            4 => start + 10.0,
            5 => start + 3600.0,
            6 => 1e300,
            _ => start + 100.0,
        };
        let tolerance = self.rng.pick(&[1e-6, f64::NAN, -1.0, 0.0]);
        let inst = &self.insts[k];
        let want = if !inst.known() {
            Want::Any
        } else if !inst.in_phase(MASK_SETUP_EXPERIMENT)
            || !start.is_finite()
            || (stop_defined && (stop.is_nan() || stop < start))
        {
            Want::Error
        } else {
            Want::Ok
        };
        let f = self.t.lib.api.setup_experiment;
        let c = inst.comp;
        let tol_def = self.rng.pick(&[0, 1, 5]);
        let got = self.call(2, "fmi2SetupExperiment", || unsafe {
            f(c, tol_def, tolerance, start, stop_defined as c_int, stop)
        });
        self.check(
            k,
            &format!(
                "fmi2SetupExperiment(start {}, stop {} defined {stop_defined})",
                fmt_f(start),
                fmt_f(stop)
            ),
            got,
            want,
        );
        if got == OK && self.insts[k].known() {
            let s = &mut self.insts[k].s;
            s.start_time = start;
            s.time = start;
            s.last_ok = start;
            s.stop = stop_defined.then_some(stop);
        }
    }

    pub(crate) fn simple_call(&mut self, k: usize, which: usize) {
        let api = &self.t.lib.api;
        let (name, f, allowed): (
            &'static str,
            unsafe extern "C" fn(fmi2Component) -> fmi2Status,
            &[Phase],
        ) = match which {
            0 => (
                "fmi2EnterInitializationMode",
                api.enter_initialization_mode,
                MASK_ENTER_INITIALIZATION_MODE,
            ),
            1 => (
                "fmi2ExitInitializationMode",
                api.exit_initialization_mode,
                MASK_EXIT_INITIALIZATION_MODE,
            ),
            2 => ("fmi2Terminate", api.terminate, MASK_TERMINATE),
            _ => ("fmi2Reset", api.reset, &[]),
        };
        let inst = &self.insts[k];
        let c = inst.comp;
        let is_reset = which == 3;
        let want = if !inst.known() {
            Want::Any
        } else if is_reset {
            Want::Ok
        } else if !inst.in_phase(allowed) {
            Want::Error
        } else if which == 1 && !self.strict(k) {
            Want::OkOrError
        } else {
            Want::Ok
        };
        let kind = [3, 4, 5, 6][which.min(3)];
        let got = self.call(kind, name, || unsafe { f(c) });
        self.check(k, name, got, want);
        let t = self.t;
        let inst = &mut self.insts[k];
        if inst.s.phase == P::Fatal {
            return;
        }
        if got == FATAL {
            inst.s.phase = P::Fatal;
            return;
        }
        if got == OK {
            match which {
                0 if inst.known() => inst.s.phase = P::Init,
                1 if inst.known() => inst.s.phase = P::StepComplete,
                2 if inst.known() => inst.s.phase = P::Terminated,
                3 => {
                    inst.s = Snap::fresh(t);
                    inst.last_size = None;
                }
                _ => {}
            }
        } else if got == ERROR && which == 1 && inst.known() && allowed.contains(&inst.s.phase) {
            // Initialization failed: the instance is in the error state.
            inst.s.phase = P::Error;
        }
    }

    // ---- stepping ------------------------------------------------------------------------------

    pub(crate) fn max_step(&self, k: usize) -> Option<f64> {
        let i = self.t.max_step_var?;
        match &self.insts[k].s.values[i] {
            Some(Val::R(v)) => Some(*v),
            _ => None,
        }
    }

    pub(crate) fn op_do_step(&mut self, k: usize) {
        let inst = &self.insts[k];
        let time = inst.s.time;
        let known = inst.known();
        let max_step = self.max_step(k);
        let mut h = self.rng.pick(&[
            1e-3,
            0.01,
            0.05,
            0.1,
            0.25,
            1.0,
            2.5,
            10.0,
            self.t.default_step,
        ]);
        if let Some(ms) = max_step {
            if ms > 0.0 && h / ms > self.cfg.max_substeps {
                h = ms * self.cfg.max_substeps * self.rng.unit().max(0.01);
            }
        }
        let mut t = time;
        if self.rng.chance(0.1) {
            t = time + 1e-12 * time.abs().max(1.0) * self.rng.pick(&[1.0, -1.0]);
        }
        if let Some(stop) = inst.s.stop {
            if t + h > stop && self.rng.chance(0.8) && stop - t > 0.0 {
                h = stop - t;
            }
        }
        if self.rng.chance(0.15) {
            match self.rng.below(10) {
                0 => h = 0.0,
                1 => h = -1.0,
                2 => h = f64::NAN,
                3 => h = f64::INFINITY,
                4 => h = 1e300,
                5 => t = time - 1.0 - 1e-6 * time.abs(),
                6 => t = f64::NAN,
                7 => t = time + 1e-6 * time.abs().max(1.0) + 0.5,
                8 => h = -0.0,
                _ => t = f64::INFINITY,
            }
        }
        let tol = |t: f64, h: f64| 1e-9 * t.abs().max(h.abs()).max(1.0);
        let args_ok = (h > 0.0 && h.is_finite())
            && t.is_finite()
            && (t - time).abs() <= tol(time, h)
            && !inst.s.stop.is_some_and(|stop| t + h > stop + tol(stop, h))
            && max_step.is_none_or(|ms| {
                let n = (h / ms).ceil().max(1.0);
                !n.is_nan() && n <= 1e9
            });
        if args_ok && max_step.is_some_and(|ms| (h / ms).ceil() > self.cfg.max_substeps * 1.01) {
            // Would be a correct but long call: not this time.
            self.note("skipped a long fmi2DoStep");
            return;
        }
        let strict = self.strict(k);
        let want = if !known {
            Want::Any
        } else if !inst.in_phase(MASK_DO_STEP) || !args_ok {
            Want::Error
        } else {
            // Checked below.
            Want::Step
        };
        let c = inst.comp;
        let f = self.t.lib.api.do_step;
        let no_prior = self.rng.pick(&[0, 1, 7]);
        let got = self.call(9, "fmi2DoStep", || unsafe { f(c, t, h, no_prior) });
        let call = format!("fmi2DoStep(t {}, h {})", fmt_f(t), fmt_f(h));
        self.check(k, &call, got, want);
        if self.insts[k].s.phase == P::Fatal {
            return;
        }
        if got == FATAL {
            if want != Want::Any || known {
                self.fail(format!("{call} returned Fatal"));
            }
            self.insts[k].s.phase = P::Fatal;
            return;
        }
        if !known || want == Want::Error {
            return;
        }
        match got {
            OK | WARNING => {
                let s = &mut self.insts[k].s;
                s.time = t + h;
                s.last_ok = t + h;
            }
            DISCARD => {
                self.insts[k].s.phase = P::StepFailed;
                self.insts[k].s.terminated = true;
                // The crossing time, through fmi2GetRealStatus, and fmi2Terminated = true.
                let (st, v) = self.real_status(k, fmi2StatusKind_fmi2LastSuccessfulTime);
                self.check(
                    k,
                    "fmi2GetRealStatus(fmi2LastSuccessfulTime) after Discard",
                    st,
                    Want::Ok,
                );
                if !(v >= t - tol(t, h) && v <= t + h + tol(t, h)) {
                    self.fail(format!(
                        "after a Discard of {call}, fmi2LastSuccessfulTime = {v} is outside the step"
                    ));
                }
                let (st, b) = self.boolean_status(k, fmi2StatusKind_fmi2Terminated);
                self.check(
                    k,
                    "fmi2GetBooleanStatus(fmi2Terminated) after Discard",
                    st,
                    Want::Ok,
                );
                if b != 1 {
                    self.fail(format!(
                        "after a Discard, fmi2Terminated = {b}, expected fmi2True"
                    ));
                }
                let s = &mut self.insts[k].s;
                s.time = v;
                s.last_ok = v;
                let note = "fmi2DoStep stopped early (Discard)".to_string();
                self.note(&note);
            }
            ERROR => {
                if strict {
                    self.fail(format!(
                        "{call} failed with every input and parameter at its start value"
                    ));
                }
                self.insts[k].s.phase = P::Error;
                self.note("fmi2DoStep failed (Error state) after random inputs/parameters");
            }
            _ => self.fail(format!("{call} returned {}", status_name(got))),
        }
    }

    pub(crate) fn op_bad_component(&mut self) {
        let foreign = !self.foreign.components.is_empty() && self.rng.chance(0.5);
        let c = if foreign {
            self.rng.pick(&self.foreign.components) as fmi2Component
        } else {
            std::ptr::null_mut()
        };
        let api = &self.t.lib.api;
        let which = self.rng.below(12);
        let mut r = [0.0f64; 1];
        let vr = [0u32; 1];
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        let got = self.call(14, "bad component", || unsafe {
            match which {
                0 => (api.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
                1 => (api.enter_initialization_mode)(c),
                2 => (api.do_step)(c, 0.0, 0.1, 1),
                3 => (api.get_real)(c, vr.as_ptr(), 1, r.as_mut_ptr()),
                4 => (api.set_real)(c, vr.as_ptr(), 1, r.as_ptr()),
                5 => (api.reset)(c),
                6 => (api.get_fmu_state)(c, &mut state),
                7 => (api.set_debug_logging)(c, 1, 0, std::ptr::null()),
                8 => (api.get_real_status)(c, 2, r.as_mut_ptr()),
                9 => (api.terminate)(c),
                10 => (api.cancel_step)(c),
                _ => {
                    if !foreign {
                        // fmi2FreeInstance(NULL) is a no-op.
                        (api.free_instance)(c);
                    }
                    ERROR
                }
            }
        });
        self.record(format!(
            "call {which} with a {} component -> {}",
            if foreign { "foreign FMU's" } else { "NULL" },
            status_name(got)
        ));
        if got != ERROR {
            self.fail(format!(
                "a call ({which}) with a {} component returned {}, expected Error",
                if foreign { "foreign FMU's" } else { "NULL" },
                status_name(got)
            ));
        }
        if !state.is_null() {
            self.fail("a refused fmi2GetFMUstate wrote a state".into());
        }
    }

    pub(crate) fn op_platform(&mut self) {
        let api = &self.t.lib.api;
        let (p, v) = self.call(14, "fmi2GetTypesPlatform/Version", || unsafe {
            ((api.get_types_platform)(), (api.get_version)())
        });
        let p = unsafe { CStr::from_ptr(p) }.to_bytes();
        let v = unsafe { CStr::from_ptr(v) }.to_bytes();
        if p != b"default" || v != b"2.0" {
            self.fail(format!("fmi2GetTypesPlatform/Version returned {p:?}/{v:?}"));
        }
    }
}
