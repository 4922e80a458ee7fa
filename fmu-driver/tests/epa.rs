//! The EPA schedules as shipped, against the regulation's figures, and the EPA procedures
//! (udds, hwfet, us06, ftp75, mct) driven as the runtime drives the driver, with a scripted
//! vehicle that follows the reference.

use fmu_driver::physics::*;

mod common;

use common::*;

/// One shipped schedule and what the regulation and an independent copy say of it.
struct Schedule {
    file: &'static str,
    /// Points at 1 Hz from 0 s.
    points: usize,
    /// Sum of the speeds in mph: the EPA text files (`uddscol.txt`, `hwycol.txt`,
    /// `us06col.txt`) sum to these at their 0.1 mph resolution, and FASTSim's copies
    /// (`udds.csv`, `hwfet.csv`, `us06.csv` of the `fastsim` wheels, in m/s) agree with
    /// them point by point to 0.1 mph (tools/validate.sh checks that again).
    sum_mph: f64,
    /// Distance the EPA publishes for the schedule, miles (two decimals).
    miles: f64,
    /// Top speed, mph.
    max_mph: f64,
}

const SCHEDULES: [Schedule; 3] = [
    Schedule {
        file: UDDS_FILE,
        points: 1370,
        sum_mph: 26821.4,
        miles: 7.45,
        max_mph: 56.7,
    },
    Schedule {
        file: HWFET_FILE,
        points: 766,
        sum_mph: 36924.1,
        miles: 10.26,
        max_mph: 59.9,
    },
    Schedule {
        file: US06_FILE,
        points: 601,
        sum_mph: 28828.7,
        miles: 8.01,
        max_mph: 80.3,
    },
];

const MILE: f64 = 1609.344;

#[test]
fn shipped_epa_schedules_have_the_regulations_points_and_checksums() {
    for s in &SCHEDULES {
        let trace = shipped(s.file);
        assert_eq!(trace.len(), s.points, "{}", s.file);
        // 1 Hz from 0: every time is its own index.
        assert!(trace
            .times()
            .iter()
            .enumerate()
            .all(|(i, &t)| t == i as f64));
        // Sum of the mph column: 0.05 is half the last printed digit; the mph -> m/s -> mph
        // round trip costs ~1e-11.
        let sum: f64 = trace.speeds().iter().map(|v| v / 0.44704).sum();
        assert!((sum - s.sum_mph).abs() < 0.05, "{}: sum {sum}", s.file);
        let max = trace.speeds().iter().fold(0.0, |a: f64, &v| a.max(v)) / 0.44704;
        assert!((max - s.max_mph).abs() < 1e-9, "{}: top {max}", s.file);
        // The published distance to its two decimals (half a unit of the last digit).
        let end = trace.duration();
        let miles = trapezoid(&trace, 0.0, end) / MILE;
        assert!((miles - s.miles).abs() < 0.005, "{}: {miles} mi", s.file);
        // Starts and ends at rest, so cycles and bags chain without a speed jump.
        assert_eq!(trace.sample(0.0, 0.0).speed, 0.0);
        assert_eq!(trace.sample(end, 0.0).speed, 0.0);
        assert!(trace.grades().iter().all(|&g| g == 0.0));
    }
    assert_eq!(
        [UDDS_END_S, HWFET_END_S, US06_END_S],
        [1369.0, 765.0, 600.0]
    );
    // FTP-75 bag 1 ends at the stop at 505 s; 3.59 mi, the stabilized phase 3.86 mi, and
    // the FTP's 11.04 mi with bag 3 (EPA's figures; exact trapezoids 3.5910, 3.8594).
    let udds = shipped(UDDS_FILE);
    assert_eq!(udds.sample(FTP_BAG1_END_S, 0.0).speed, 0.0);
    let bag1 = trapezoid(&udds, 0.0, FTP_BAG1_END_S) / MILE;
    let bag2 = trapezoid(&udds, FTP_BAG1_END_S, UDDS_END_S) / MILE;
    assert!((bag1 - 3.59).abs() < 0.005 && (bag2 - 3.86).abs() < 0.005);
    assert!((2.0 * bag1 + bag2 - 11.04).abs() < 0.005);
}

fn procedure(procedure: Procedure) -> Params {
    Params {
        procedure,
        ..Params::default()
    }
}

#[test]
fn single_cycles_play_their_schedule_once() {
    for (proc, kind, s) in [
        (Procedure::Udds, SegmentKind::Udds, &SCHEDULES[0]),
        (Procedure::Hwfet, SegmentKind::Hwfet, &SCHEDULES[1]),
        (Procedure::Us06, SegmentKind::Us06, &SCHEDULES[2]),
    ] {
        let params = procedure(proc);
        let d = epa_driver(params.clone());
        let trace = shipped(s.file);
        let end = trace.duration();
        let samples = run(&d, 0.5, end + 5.0, follow(0.5));
        for x in &samples {
            assert_eq!(params.segment_kind(x.out.segment), Some(kind));
            assert_eq!(x.out.finished, x.time >= end, "{proc:?} at {}", x.time);
            if x.time < end && x.time.fract() == 0.0 {
                assert_eq!(x.out.v_ref, trace.speeds()[x.time as usize]);
            }
        }
        let last = samples.last().unwrap();
        assert!((last.out.t_finished - end).abs() < T_TOL);
        assert!((last.out.s_finished - trapezoid(&trace, 0.0, end)).abs() < S_TOL);
        // The largest acceleration of what it plays: US06's 8.4 mph/s.
        let a = d.trace_acceleration_max();
        assert!(
            (a - trace.max_acceleration()).abs() < 1e-15,
            "{proc:?}: {a}"
        );
    }
}

#[test]
fn ftp75_is_two_bags_a_soak_and_the_hot_start_bag() {
    let params = procedure(Procedure::Ftp75);
    let d = epa_driver(params.clone());
    let samples = run(&d, 0.5, 2500.0, follow(0.5));
    let starts = segment_starts(&samples);
    let want = [0.0, 505.0, 1369.0, 1969.0];
    assert_eq!(starts.len(), want.len());
    for ((seg, t), wt) in starts.iter().zip(want) {
        assert!((t - wt).abs() < T_TOL, "segment {seg} starts at {t}");
    }
    let kinds: Vec<_> = (0..4).map(|k| params.segment_kind(k).unwrap()).collect();
    use SegmentKind::*;
    assert_eq!(kinds, [FtpBag1, FtpBag2, Soak, FtpBag3]);
    let udds = shipped(UDDS_FILE);
    let at = |t: f64| samples.iter().find(|s| s.time == t).unwrap();
    for x in samples.iter().filter(|s| s.time.fract() == 0.0) {
        let t = x.time;
        let want = if t < 1369.0 {
            udds.speeds()[t as usize]
        } else if t < 1969.0 {
            0.0
        } else if t < 2474.0 {
            // Bag 3 replays bag 1 from its start.
            udds.speeds()[(t - 1969.0) as usize]
        } else {
            0.0
        };
        assert_eq!(x.out.v_ref, want, "v_ref at {t}");
    }
    // The soak: the car stands, the PID rests, nothing is asked of the motors.
    for t in [1400.0, 1700.0, 1968.0] {
        let s = at(t);
        assert_eq!(
            (s.out.t_ref, s.out.t_brake, s.state.integral),
            (0.0, 0.0, 0.0)
        );
    }
    let last = samples.last().unwrap();
    assert!(last.out.finished);
    assert!((last.out.t_finished - 2474.0).abs() < T_TOL);
    let bag1 = trapezoid(&udds, 0.0, 505.0);
    let exact = 2.0 * bag1 + trapezoid(&udds, 505.0, 1369.0);
    assert!((last.out.s_finished - exact).abs() < S_TOL);
}

/// J1634's multi-cycle test: the sequence of 40 CFR 600.116-12(a)(2) with its pauses and
/// soaks, CSC_M ended automatically so that `css_energy_fraction` of the SOC is left at
/// the start of CSC_E, and CSC_E held at 65 mph to depletion.
#[test]
fn mct_runs_the_j1634_sequence_to_depletion() {
    let params = procedure(Procedure::Mct);
    let fraction = params.css_energy_fraction;
    let csc = params.csc_speed;
    assert!((csc - 29.0576).abs() < 1e-12, "65 mph");
    let d = epa_driver(params.clone());
    // A "battery" of 1 per 300 km: the four UDDS and two HWFET take 81 km, CSC_M the rest
    // down to 10 %, CSC_E the last 30 km; depleted at soc 0.
    let k = 1.0 / 300_000.0;
    let h = 0.25;
    let samples = run(&d, h, 20_000.0, |_, v_ref, s| Inputs {
        v: v_ref,
        soc: 1.0 - k * s,
        depleted: 1.0 - k * s <= 0.0,
    });
    use SegmentKind::*;
    let kinds: Vec<_> = (0..12).map(|i| params.segment_kind(i).unwrap()).collect();
    assert_eq!(
        kinds,
        [Udds, Pause, Hwfet, Soak, Udds, CssM, Udds, Pause, Hwfet, Soak, Udds, CssE]
    );
    assert_eq!(params.segment_kind(12), None);
    let starts = segment_starts(&samples);
    assert_eq!(
        starts.iter().map(|s| s.0).collect::<Vec<_>>(),
        (0..12).collect::<Vec<i32>>()
    );
    // Before CSC_M: UDDS, 15 s, HWFET, 600 s, UDDS.
    for (k, want) in [0.0, 1369.0, 1384.0, 2149.0, 2749.0, 4118.0]
        .into_iter()
        .enumerate()
    {
        assert!(
            (starts[k].1 - want).abs() < T_TOL,
            "segment {k}: {}",
            starts[k].1
        );
    }
    // After CSC_M the same again: UDDS 1369 s, pause, HWFET, soak, UDDS.
    let t6 = starts[6].1;
    for (k, offset) in [
        (7, 1369.0),
        (8, 1384.0),
        (9, 2149.0),
        (10, 2749.0),
        (11, 4118.0),
    ] {
        assert!((starts[k].1 - t6 - offset).abs() < T_TOL);
    }
    // CSC_M and CSC_E at 65 mph, reached by the ramp.
    let hold = |seg: i32| {
        samples
            .iter()
            .filter(|s| s.out.segment == seg && s.time - starts[seg as usize].1 > 100.0)
            .take(10)
            .all(|s| (s.out.v_ref - csc).abs() < 1e-12)
    };
    assert!(hold(5) && hold(11));
    // The automatic CSC_M end (as STP's CSS_M, see procedures.rs): the SOC at the start of
    // CSC_E is the fraction, up to what the communication step costs (the decision lags by
    // under one step, v csc h = 7.3 m; v held over each step overruns the ramp down by
    // v h / 2 = 3.6 m; kinks off the step grid, under 1 m): k x 12 m = 4e-5.
    let css_e = samples.iter().find(|s| s.out.segment == 11).unwrap();
    let soc_at_css_e = 1.0 - k * css_e.state.distance;
    assert!(
        (soc_at_css_e - fraction).abs() < 4e-5,
        "soc at CSC_E {soc_at_css_e}"
    );
    // Depletion at soc 0 (300 km) ends it, in CSC_E.
    let last = samples.last().unwrap();
    assert!(last.out.finished && last.out.segment == 11);
    assert_eq!(last.out.t_finished, last.out.t_depleted);
    assert!((last.out.s_depleted - 300_000.0).abs() < csc * h + 1e-6);
    // Only the UDDS and HWFET are read.
    assert_eq!(Procedure::Mct.cycles(), &[Cycle::Udds, Cycle::Hwfet]);
}

#[test]
fn a_procedure_refuses_a_missing_or_short_trace() {
    let mct = procedure(Procedure::Mct);
    let only_udds = Cycles {
        udds: Some(shipped(UDDS_FILE)),
        ..Cycles::default()
    };
    assert_eq!(
        Driver::new(mct, only_udds),
        Err("hwfet.csv: the procedure needs this trace".to_string())
    );
    let short = parse_trace("time_s,speed_mph\n0,0\n700,0\n", "short.csv").unwrap();
    let hwfet = Cycles {
        hwfet: Some(short),
        ..Cycles::default()
    };
    assert_eq!(
        Driver::new(procedure(Procedure::Hwfet), hwfet),
        Err("hwfet.csv: the trace lasts 700 s, the procedure needs 765 s".to_string())
    );
    // The WLTP procedures need no EPA trace, and the EPA ones no WLTC.
    assert!(Driver::new(Params::default(), Cycles::wltp(wltc(), None)).is_ok());
    let udds = Cycles {
        udds: Some(shipped(UDDS_FILE)),
        ..Cycles::default()
    };
    assert!(Driver::new(procedure(Procedure::Ftp75), udds).is_ok());
}

#[test]
fn mph_traces_parse_with_the_international_mile() {
    let t = parse_trace("time_s,speed_mph\n0,0\n10,65\n", "m.csv").unwrap();
    assert_eq!(t.speeds(), &[0.0, 65.0 * 0.44704]);
    let e = parse_trace("time_s,speed_mph\n0,-1\n1,0\n", "m.csv").unwrap_err();
    assert_eq!(
        e.to_string(),
        "m.csv:2: speed -1 mph is negative (must be >= 0)"
    );
}
