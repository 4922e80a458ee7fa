//! Speed traces: the shipped WLTC and EPA schedules and custom CSV traces.
//!
//! # CSV format
//! UTF-8 text, one record per line, fields separated by commas (spaces around a field are
//! ignored, `\r\n` line ends and a leading byte-order mark are accepted). Blank lines and
//! lines starting with `#` are skipped (they still count for line numbers).
//! The first other line is the header; the columns are found by name, in any order, and
//! their names carry the units:
//!
//! | column | accepted names | unit |
//! |---|---|---|
//! | time | `time_s` or `time` | s |
//! | speed | `speed_kmh`, `speed_mps` or `speed_mph` | km/h, m/s or mph (0.44704 m/s) |
//! | grade (optional) | `grade_percent` or `grade_rad` | % (100 * rise/run) or rad |
//!
//! Any other column is ignored (a logger's export can be used as it is; its other fields
//! need not be numbers), but each of the three may appear only once.
//! Names are case-insensitive. Every data row has as many fields as the header; times are
//! finite and strictly increasing (the first time need not be 0: the trace is played from
//! its first point), speeds finite and >= 0, grades finite. At least two rows are needed.
//! The speed is linearly interpolated between rows, and so is the grade.

use serde::{Deserialize, Serialize};
use std::fmt;

/// File name of the shipped WLTC class 3b trace inside the FMU's `resources/`.
pub const WLTC_CLASS3B_FILE: &str = "wltc_class3b.csv";

/// The EPA dynamometer driving schedules shipped in `resources/` (40 CFR 86 Appendix I and
/// 40 CFR 600 Appendix I; resources/README.md has their provenance and checksums).
pub const UDDS_FILE: &str = "udds.csv";
pub const HWFET_FILE: &str = "hwfet.csv";
pub const US06_FILE: &str = "us06.csv";

/// Ends of the EPA schedules, seconds from their start: UDDS 1369 s (7.45 mi), HWFET 765 s
/// (10.26 mi), US06 600 s (8.01 mi). The FTP-75's first bag (the cold-start transient
/// phase) is the UDDS to the stop at 505 s, its second (stabilized) the rest (40 CFR
/// 86.137). Properties of the regulation's schedules, not model parameters.
pub const UDDS_END_S: f64 = 1369.0;
pub const HWFET_END_S: f64 = 765.0;
pub const US06_END_S: f64 = 600.0;
pub const FTP_BAG1_END_S: f64 = 505.0;

/// Ends of the WLTC class 3b phases, seconds from the start of the trace (UN GTR No. 15):
/// low 0-589, medium 589-1022, high 1022-1477, extra high 1477-1800. They are properties
/// of the regulation's trace, not model parameters.
pub const WLTC_LOW_END_S: f64 = 589.0;
pub const WLTC_MEDIUM_END_S: f64 = 1022.0;
pub const WLTC_HIGH_END_S: f64 = 1477.0;
pub const WLTC_EXTRA_HIGH_END_S: f64 = 1800.0;

/// A piecewise-linear speed (and grade) trace, SI units.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Trace {
    /// Times, s, strictly increasing, at least two.
    time: Vec<f64>,
    /// Speeds, m/s, >= 0.
    speed: Vec<f64>,
    /// Road grade, rad (all zero when the file has no grade column).
    grade: Vec<f64>,
    /// The piece the last sample fell in: a run samples forward, so the next sample is
    /// normally in it or the one after, and the search starts there (any result is checked;
    /// a wrong guess only costs the full search).
    #[serde(skip)]
    hint: std::cell::Cell<usize>,
}

impl PartialEq for Trace {
    fn eq(&self, other: &Self) -> bool {
        self.time == other.time && self.speed == other.speed && self.grade == other.grade
    }
}

/// Where a trace is sampled: the value, its slope, and how long it stays linear.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TraceSample {
    /// Speed, m/s.
    pub speed: f64,
    /// d speed / dt on the current linear piece, m/s^2.
    pub slope: f64,
    /// Grade, rad.
    pub grade: f64,
    /// Time from the sample to the next breakpoint (or the trace end), s.
    pub to_breakpoint: f64,
}

impl Trace {
    /// Number of points.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// Never true for a parsed trace (at least two points); here for clippy's sake.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Times as given in the file, s.
    pub fn times(&self) -> &[f64] {
        &self.time
    }

    /// Speeds, m/s.
    pub fn speeds(&self) -> &[f64] {
        &self.speed
    }

    /// Grades, rad.
    pub fn grades(&self) -> &[f64] {
        &self.grade
    }

    /// The largest |speed change / time| between consecutive points, m/s^2.
    pub fn max_acceleration(&self) -> f64 {
        self.time
            .windows(2)
            .zip(self.speed.windows(2))
            .map(|(t, v)| ((v[1] - v[0]) / (t[1] - t[0])).abs())
            .fold(0.0, f64::max)
    }

    /// Last time minus first time, s.
    pub fn duration(&self) -> f64 {
        match (self.time.first(), self.time.last()) {
            (Some(first), Some(last)) => last - first,
            _ => 0.0,
        }
    }

    /// The number of breakpoints among the first `n` at or before `t` (as partition_point).
    fn piece_after(&self, n: usize, t: f64) -> usize {
        let time = &self.time[..n];
        let at_or_before = |i: usize| time.get(i).is_some_and(|&ti| ti <= t);
        let guess = self.hint.get();
        for after in [guess, guess + 1] {
            if after <= n && (after == 0 || at_or_before(after - 1)) && !at_or_before(after) {
                self.hint.set(after);
                return after;
            }
        }
        let after = time.partition_point(|&ti| ti <= t);
        self.hint.set(after);
        after
    }

    /// Samples the trace `elapsed` seconds after its first point. A breakpoint closer than
    /// `snap` seconds ahead counts as passed, so callers stepping to breakpoints make
    /// progress despite rounding. Outside the trace the end values are held (slope 0).
    pub fn sample(&self, elapsed: f64, snap: f64) -> TraceSample {
        let n = self.time.len().min(self.speed.len()).min(self.grade.len());
        let hold = |i: usize| TraceSample {
            speed: self.speed.get(i).copied().unwrap_or(0.0),
            slope: 0.0,
            grade: self.grade.get(i).copied().unwrap_or(0.0),
            to_breakpoint: f64::INFINITY,
        };
        let Some(&t_first) = self.time.first() else {
            return hold(0);
        };
        if n < 2 {
            return hold(0);
        }
        let t = t_first + elapsed;
        if t + snap < t_first {
            return TraceSample {
                to_breakpoint: t_first - t,
                ..hold(0)
            };
        }
        // Index of the piece [time[i], time[i + 1]] that holds t (breakpoints within snap
        // ahead are treated as passed).
        let after = self.piece_after(n, t + snap);
        if after >= n {
            return hold(n - 1);
        }
        let i = after.saturating_sub(1);
        let (t0, t1) = (self.time[i], self.time[i + 1]);
        let span = t1 - t0;
        let fraction = (t - t0) / span;
        let lerp = |v: &[f64]| v[i] + (v[i + 1] - v[i]) * fraction;
        TraceSample {
            speed: lerp(&self.speed),
            slope: (self.speed[i + 1] - self.speed[i]) / span,
            grade: lerp(&self.grade),
            to_breakpoint: t1 - t,
        }
    }
}

/// A number for a message: plain (`12`, `0.5`) unless tiny or huge (`1e-310`).
pub(crate) fn show(x: f64) -> String {
    if x != 0.0 && x.is_finite() && !(1e-4..1e15).contains(&x.abs()) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

/// A refused trace file: which file, which line (1-based) and what is wrong.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceError {
    pub file: String,
    pub line: usize,
    pub kind: TraceErrorKind,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum TraceErrorKind {
    /// No header line (the file is empty or holds only blank and comment lines).
    Empty,
    /// The header's column names are not the accepted ones.
    BadHeader { header: String },
    /// A data row has a different number of fields than the header.
    ColumnCount { found: usize, expected: usize },
    /// A field is not a number.
    NotANumber { column: String, text: String },
    /// A field parses to NaN or an infinity.
    NotFinite { column: String, text: String },
    /// A time is not greater than the previous one.
    TimeNotIncreasing { time: f64, previous: f64 },
    /// A speed is below zero (reverse driving is not modelled).
    NegativeSpeed { text: String, unit: String },
    /// Fewer than two data rows.
    TooFewPoints { found: usize },
}

impl fmt::Display for TraceErrorKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Empty => write!(
                f,
                "the file has no header line (expected e.g. time_s,speed_kmh)"
            ),
            Self::BadHeader { header } => write!(
                f,
                "bad header \"{header}\": expected a time_s or time column, a speed_kmh, \
                 speed_mps or speed_mph column, optionally a grade_percent or grade_rad column \
                 (each once; other columns are ignored)"
            ),
            Self::ColumnCount { found, expected } => {
                write!(f, "{found} columns where the header has {expected}")
            }
            Self::NotANumber { column, text } => write!(f, "{column} \"{text}\" is not a number"),
            Self::NotFinite { column, text } => write!(f, "{column} {text} is not finite"),
            Self::TimeNotIncreasing { time, previous } => write!(
                f,
                "time {} is not greater than the previous time {}",
                show(*time),
                show(*previous)
            ),
            Self::NegativeSpeed { text, unit } => {
                write!(f, "speed {text} {unit} is negative (must be >= 0)")
            }
            Self::TooFewPoints { found } => {
                write!(f, "{found} data row(s), a trace needs at least 2")
            }
        }
    }
}

impl fmt::Display for TraceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.file, self.line, self.kind)
    }
}

impl std::error::Error for TraceError {}

#[derive(Clone, Copy)]
enum SpeedUnit {
    Kmh,
    Mps,
    Mph,
}

#[derive(Clone, Copy)]
enum GradeUnit {
    Percent,
    Rad,
}

/// Where the used columns are: (time, (speed, unit), (grade, unit)).
struct Columns {
    time: usize,
    speed: (usize, SpeedUnit),
    grade: Option<(usize, GradeUnit)>,
}

fn parse_header(fields: &[&str]) -> Option<Columns> {
    let mut time = None;
    let mut speed = None;
    let mut grade = None;
    // Each used column once: two speed columns would leave the choice to chance.
    fn once<T>(slot: &mut Option<T>, value: T) -> Option<()> {
        slot.replace(value).is_none().then_some(())
    }
    for (i, name) in fields.iter().enumerate() {
        match name.to_ascii_lowercase().as_str() {
            "time_s" | "time" => once(&mut time, i)?,
            "speed_kmh" => once(&mut speed, (i, SpeedUnit::Kmh))?,
            "speed_mps" => once(&mut speed, (i, SpeedUnit::Mps))?,
            "speed_mph" => once(&mut speed, (i, SpeedUnit::Mph))?,
            "grade_percent" => once(&mut grade, (i, GradeUnit::Percent))?,
            "grade_rad" => once(&mut grade, (i, GradeUnit::Rad))?,
            _ => {}
        }
    }
    Some(Columns {
        time: time?,
        speed: speed?,
        grade,
    })
}

/// Parses a trace file's text (format in the module documentation). `file_name` only
/// labels the errors.
pub fn parse_trace(text: &str, file_name: &str) -> Result<Trace, TraceError> {
    let error = |line: usize, kind: TraceErrorKind| TraceError {
        file: file_name.to_string(),
        line,
        kind,
    };
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut records = text
        .lines()
        .enumerate()
        .map(|(i, raw)| (i + 1, raw.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'));

    let Some((header_line, header)) = records.next() else {
        return Err(error(text.lines().count().max(1), TraceErrorKind::Empty));
    };
    let header_fields: Vec<&str> = header.split(',').map(str::trim).collect();
    let used = parse_header(&header_fields).ok_or_else(|| {
        error(
            header_line,
            TraceErrorKind::BadHeader {
                header: header.to_string(),
            },
        )
    })?;
    let columns = header_fields.len();
    let speed_unit = used.speed.1;
    let grade_unit = used.grade.map(|g| g.1);
    let column_names = ["time", "speed", "grade"];
    let positions = [Some(used.time), Some(used.speed.0), used.grade.map(|g| g.0)];

    let mut trace = Trace {
        time: Vec::new(),
        speed: Vec::new(),
        grade: Vec::new(),
        hint: Default::default(),
    };
    let mut last_line = header_line;
    for (line_no, line) in records {
        last_line = line_no;
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        if fields.len() != columns {
            return Err(error(
                line_no,
                TraceErrorKind::ColumnCount {
                    found: fields.len(),
                    expected: columns,
                },
            ));
        }
        let mut values = [0.0_f64; 3];
        for ((value, position), name) in values.iter_mut().zip(positions).zip(column_names) {
            let Some(text) = position.map(|i| fields[i]) else {
                continue;
            };
            let parsed: f64 = text.parse().map_err(|_| {
                error(
                    line_no,
                    TraceErrorKind::NotANumber {
                        column: name.to_string(),
                        text: text.to_string(),
                    },
                )
            })?;
            if !parsed.is_finite() {
                return Err(error(
                    line_no,
                    TraceErrorKind::NotFinite {
                        column: name.to_string(),
                        text: text.to_string(),
                    },
                ));
            }
            *value = parsed;
        }
        let [time, speed, grade] = values;
        if let Some(&previous) = trace.time.last() {
            if time <= previous {
                return Err(error(
                    line_no,
                    TraceErrorKind::TimeNotIncreasing { time, previous },
                ));
            }
        }
        if speed < 0.0 {
            let unit = match speed_unit {
                SpeedUnit::Kmh => "km/h",
                SpeedUnit::Mps => "m/s",
                SpeedUnit::Mph => "mph",
            };
            return Err(error(
                line_no,
                TraceErrorKind::NegativeSpeed {
                    text: fields[used.speed.0].to_string(),
                    unit: unit.to_string(),
                },
            ));
        }
        trace.time.push(time);
        trace.speed.push(match speed_unit {
            SpeedUnit::Kmh => speed / 3.6,
            SpeedUnit::Mps => speed,
            // The international mile per hour, exactly.
            SpeedUnit::Mph => speed * 0.44704,
        });
        trace.grade.push(match grade_unit {
            None => 0.0,
            Some(GradeUnit::Percent) => (grade / 100.0).atan(),
            Some(GradeUnit::Rad) => grade,
        });
    }
    if trace.time.len() < 2 {
        return Err(error(
            last_line,
            TraceErrorKind::TooFewPoints {
                found: trace.time.len(),
            },
        ));
    }
    Ok(trace)
}

#[cfg(test)]
mod tests {
    use super::*;

    const WLTC: &str = include_str!("../resources/wltc_class3b.csv");

    fn wltc() -> Trace {
        parse_trace(WLTC, WLTC_CLASS3B_FILE).expect("the shipped trace parses")
    }

    /// The piece search that starts at the last piece finds what a search from scratch
    /// finds, forward at a run's pace, backward, jumping, at breakpoints and past both ends.
    #[test]
    fn hinted_piece_search_matches_partition_point() {
        let trace = wltc();
        let n = trace.len();
        let mut times: Vec<f64> = (0..40_000).map(|k| k as f64 * 0.05 - 10.0).collect();
        times.extend([
            1800.0,
            0.0,
            1.0,
            1.0 - 1e-13,
            900.5,
            3.0,
            2000.0,
            -1.0,
            f64::NAN,
        ]);
        times.extend((0..2000).rev().map(|k| k as f64 * 0.9));
        for t in times {
            let want = trace.time.partition_point(|&ti| ti <= t);
            assert_eq!(trace.piece_after(n, t), want, "t = {t}");
        }
    }

    /// Trapezoid distance of the 1 Hz trace between two whole seconds, km.
    fn phase_km(trace: &Trace, from_s: f64, to_s: f64) -> f64 {
        let t = trace.times();
        let v = trace.speeds();
        let mut metres = 0.0;
        for i in 1..t.len() {
            if t[i - 1] >= from_s && t[i] <= to_s {
                metres += 0.5 * (v[i - 1] + v[i]) * (t[i] - t[i - 1]);
            }
        }
        metres / 1000.0
    }

    #[test]
    fn shipped_wltc_has_1801_points_and_the_gtr_checksum() {
        let trace = wltc();
        assert_eq!(trace.len(), 1801);
        assert_eq!(trace.times().first(), Some(&0.0));
        assert_eq!(trace.times().last(), Some(&WLTC_EXTRA_HIGH_END_S));
        // 1 Hz: every time is its own index.
        assert!(trace
            .times()
            .iter()
            .enumerate()
            .all(|(i, &t)| t == i as f64));
        // GTR 15 checksum of the km/h column; 0.05 is half the last printed digit, and the
        // km/h -> m/s -> km/h round trip costs only ~1e-10.
        let sum_kmh: f64 = trace.speeds().iter().map(|v| v * 3.6).sum();
        assert!((sum_kmh - 83758.6).abs() < 0.05, "sum {sum_kmh}");
        assert!(trace.grades().iter().all(|&g| g == 0.0));
    }

    #[test]
    fn shipped_wltc_phases_and_distances() {
        let trace = wltc();
        assert_eq!(
            [
                WLTC_LOW_END_S,
                WLTC_MEDIUM_END_S,
                WLTC_HIGH_END_S,
                WLTC_EXTRA_HIGH_END_S
            ],
            [589.0, 1022.0, 1477.0, 1800.0]
        );
        // Each phase starts and ends at standstill, which is what lets the procedures
        // chain phases and cycles without a speed jump.
        for end in [0.0, 589.0, 1022.0, 1477.0, 1800.0] {
            assert_eq!(trace.sample(end, 0.0).speed, 0.0, "speed at {end} s");
        }
        // Phase distances of GTR 15 (printed to 1 m): 0.001 km is one printed digit; the
        // exact trapezoids are 3.09453, 4.75589, 7.16172, 8.25414 km.
        let bounds = [0.0, 589.0, 1022.0, 1477.0, 1800.0];
        let expected = [3.095, 4.756, 7.162, 8.254];
        for (k, want) in expected.iter().enumerate() {
            let km = phase_km(&trace, bounds[k], bounds[k + 1]);
            assert!((km - want).abs() < 0.001, "phase {k}: {km} km");
        }
    }

    #[test]
    fn sample_interpolates_and_reports_breakpoints() {
        let trace = parse_trace("time,speed_mps\n0,0\n2,4\n3,1\n", "t.csv").unwrap();
        let s = trace.sample(0.5, 1e-9);
        // Exact binary fractions: compare exactly.
        assert_eq!((s.speed, s.slope, s.to_breakpoint), (1.0, 2.0, 1.5));
        let s = trace.sample(2.5, 1e-9);
        assert_eq!((s.speed, s.slope, s.to_breakpoint), (2.5, -3.0, 0.5));
        // Within snap of a breakpoint: already on the next piece.
        let s = trace.sample(2.0 - 1e-12, 1e-9);
        assert_eq!(s.slope, -3.0);
        // After the end: the last value is held.
        let s = trace.sample(10.0, 1e-9);
        assert_eq!((s.speed, s.slope), (1.0, 0.0));
        assert_eq!(trace.duration(), 3.0);
    }

    #[test]
    fn formats_units_comments_and_grade() {
        let text = "\u{feff}# a comment\r\n\r\nTime_s , Speed_kmh, grade_percent\r\n\
                    10, 36, 5\r\n# inner comment\r\n11, 72, -5\r\n";
        let trace = parse_trace(text, "g.csv").unwrap();
        assert_eq!(trace.times(), &[10.0, 11.0]);
        // km/h -> m/s: 36/3.6 is 10 up to one rounding.
        assert!((trace.speeds()[0] - 10.0).abs() < 1e-12);
        assert!((trace.speeds()[1] - 20.0).abs() < 1e-12);
        assert_eq!(trace.grades(), &[0.05_f64.atan(), (-0.05_f64).atan()]);
        // The trace plays from its first point.
        assert_eq!(trace.duration(), 1.0);
        assert!((trace.sample(0.5, 0.0).speed - 15.0).abs() < 1e-12);
        let rad = parse_trace("time_s,speed_mps,grade_rad\n0,1,0.1\n1,1,0.2\n", "r.csv").unwrap();
        assert_eq!(rad.grades(), &[0.1, 0.2]);
    }

    /// A logger's export: the used columns found by name in any order, the others (even
    /// text) ignored; the largest acceleration is that of the steepest piece.
    #[test]
    fn extra_columns_are_ignored() {
        let text = "lat,speed_kmh,note,Time_s\n48.1,0,start,10\n48.2,36,ok,15\n48.3,36,x,16\n";
        let trace = parse_trace(text, "log.csv").unwrap();
        assert_eq!(trace.times(), &[10.0, 15.0, 16.0]);
        assert!((trace.speeds()[1] - 10.0).abs() < 1e-12);
        assert_eq!(trace.grades(), &[0.0; 3]);
        assert!((trace.max_acceleration() - 2.0).abs() < 1e-12);
        assert!(message("time_s,speed_kmh,x\n0,0,a\n1,fast,b\n")
            .ends_with("speed \"fast\" is not a number"));
        assert!((wltc().max_acceleration() - 1.0 / 0.6).abs() < 1e-9);
    }

    fn message(text: &str) -> String {
        match parse_trace(text, "cycle.csv") {
            Ok(_) => panic!("accepted: {text:?}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn refuses_bad_files_naming_file_line_and_problem() {
        let cases = [
            (
                "",
                "cycle.csv:1: the file has no header line (expected e.g. time_s,speed_kmh)",
            ),
            (
                "# only a comment\n\n",
                "cycle.csv:2: the file has no header line (expected e.g. time_s,speed_kmh)",
            ),
            (
                "t,v\n0,0\n",
                "cycle.csv:1: bad header \"t,v\": expected a time_s or time column, a \
                 speed_kmh, speed_mps or speed_mph column, optionally a grade_percent or \
                 grade_rad column (each once; other columns are ignored)",
            ),
            (
                "time,speed\n0,0\n",
                "cycle.csv:1: bad header \"time,speed\": expected a time_s or time column, a \
                 speed_kmh, speed_mps or speed_mph column, optionally a grade_percent or \
                 grade_rad column (each once; other columns are ignored)",
            ),
            (
                "time_s,speed_kmh,speed_mps\n",
                "cycle.csv:1: bad header \"time_s,speed_kmh,speed_mps\": expected a time_s or \
                 time column, a speed_kmh, speed_mps or speed_mph column, optionally a \
                 grade_percent or grade_rad column (each once; other columns are ignored)",
            ),
            (
                "time_s,speed_kmh\n0,0\n1,2,3\n",
                "cycle.csv:3: 3 columns where the header has 2",
            ),
            (
                "time_s,speed_kmh\n0,0\n1\n",
                "cycle.csv:3: 1 columns where the header has 2",
            ),
            (
                "time_s,speed_kmh\n0,0\n1,fast\n",
                "cycle.csv:3: speed \"fast\" is not a number",
            ),
            (
                "time_s,speed_kmh\n0,0\n,1\n",
                "cycle.csv:3: time \"\" is not a number",
            ),
            (
                "time_s,speed_kmh\n0,0\n1,NaN\n",
                "cycle.csv:3: speed NaN is not finite",
            ),
            (
                "time_s,speed_kmh\n0,0\ninf,1\n",
                "cycle.csv:3: time inf is not finite",
            ),
            (
                "time_s,speed_kmh,grade_percent\n0,0,0\n1,1,-inf\n",
                "cycle.csv:3: grade -inf is not finite",
            ),
            (
                "time_s,speed_kmh\n0,0\n# c\n12,1\n12,2\n",
                "cycle.csv:5: time 12 is not greater than the previous time 12",
            ),
            (
                "time_s,speed_kmh\n0,0\n12.5,1\n3,2\n",
                "cycle.csv:4: time 3 is not greater than the previous time 12.5",
            ),
            (
                "time_s,speed_kmh\n0,0\n1,-0.5\n",
                "cycle.csv:3: speed -0.5 km/h is negative (must be >= 0)",
            ),
            (
                "time_s,speed_mps\n0,-1\n1,0\n",
                "cycle.csv:2: speed -1 m/s is negative (must be >= 0)",
            ),
            (
                "time_s,speed_kmh\n",
                "cycle.csv:1: 0 data row(s), a trace needs at least 2",
            ),
            (
                "time_s,speed_kmh\n0,5\n\n",
                "cycle.csv:2: 1 data row(s), a trace needs at least 2",
            ),
        ];
        for (text, want) in cases {
            assert_eq!(message(text), want, "for {text:?}");
        }
    }
}
