//! `evsim trip`: brings a measured trip (a logger's CSV export, often 10 Hz with GPS
//! speed noise) to a cycle file the Driver plays with a result that does not depend on the
//! communication step.
//!
//! Why: the driver's speed loop follows the trace. Noise of a few km/h at 10 Hz means
//! accelerations of 5 to 10 m/s^2 every tenth of a second; no car follows them, the loop
//! accelerates and brakes against them, and how much energy that costs depends on the step
//! (a 2 h trip with 2 km/h noise: 105.7 Wh/km at 0.1 s, 100.9 at 0.025 s, residual -0.17;
//! the same trip without noise: 57.5 Wh/km). What a car does is the smooth part of the log.
//!
//! What: a centred moving average over `--window` seconds (default 4 s: 40 samples of a
//! 10 Hz log, which divides uncorrelated noise by about 6, while a 4 s average changes a
//! WLTC-like acceleration phase (tens of seconds) very little), evaluated at `--rate` Hz
//! (default 1 Hz, the WLTC's own rate), speeds below `--stop-below` km/h (default 2: GPS
//! jitter at rest) set to 0 so that stops stay stops. The grade, if there is a grade
//! column, is averaged the same way. Columns are chosen by name (`--time`, `--speed`,
//! `--grade`); other columns are ignored.
//!
//! Output: `time_s,speed_kmh[,grade_percent]` (the Driver's cycle-file format, see
//! fmu-driver/src/trace.rs), with a comment line saying how it was made.

use crate::sweep::split_record;

pub const DEFAULT_WINDOW_S: f64 = 4.0;
pub const DEFAULT_RATE_HZ: f64 = 1.0;
pub const DEFAULT_STOP_BELOW_KMH: f64 = 2.0;

/// A measured trip in SI units.
#[derive(Clone, Debug, PartialEq)]
pub struct Trip {
    pub time: Vec<f64>,
    /// m/s
    pub speed: Vec<f64>,
    /// rad, if the log has a grade column
    pub grade: Option<Vec<f64>>,
}

/// Which columns to read and their units.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    pub time: Option<String>,
    pub speed: Option<String>,
    /// true: km/h, false: m/s (None: from the column's name).
    pub speed_kmh: Option<bool>,
    pub grade: Option<String>,
    /// true: percent, false: rad.
    pub grade_percent: Option<bool>,
}

fn find(names: &[String], wanted: &[&str]) -> Option<usize> {
    names
        .iter()
        .position(|n| wanted.iter().any(|w| n.eq_ignore_ascii_case(w)))
}

/// Reads a logger's CSV export (comma-separated, a header line, `#` comments).
pub fn parse(text: &str, what: &str, c: &Columns) -> Result<Trip, String> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (_, header) = lines
        .next()
        .ok_or_else(|| format!("{what}: no header line"))?;
    let names: Vec<String> = split_record(header)
        .ok_or_else(|| format!("{what}: the header is not CSV"))?
        .into_iter()
        .map(|n| n.trim().to_string())
        .collect();
    let column =
        |given: &Option<String>, defaults: &[&str], role: &str| -> Result<Option<usize>, String> {
            match given {
                Some(name) => find(&names, &[name.as_str()]).map(Some).ok_or_else(|| {
                    format!(
                        "{what}: no {role} column '{name}' (columns: {})",
                        names.join(", ")
                    )
                }),
                None => Ok(find(&names, defaults)),
            }
        };
    let time = column(&c.time, &["time_s", "time"], "time")?.ok_or_else(|| {
        format!("{what}: no time column (time_s or time; or name it with --time)")
    })?;
    let speed = column(&c.speed, &["speed_kmh", "speed_mps"], "speed")?.ok_or_else(|| {
        format!("{what}: no speed column (speed_kmh or speed_mps; or name it with --speed)")
    })?;
    let speed_kmh = match c.speed_kmh {
        Some(k) => k,
        None if names[speed].eq_ignore_ascii_case("speed_mps") => false,
        None if names[speed].eq_ignore_ascii_case("speed_kmh") => true,
        None => {
            return Err(format!(
                "{what}: give the unit of '{}' with --speed-unit kmh|mps",
                names[speed]
            ))
        }
    };
    let grade = column(&c.grade, &["grade_percent", "grade_rad"], "grade")?;
    let grade_percent = match (grade, c.grade_percent) {
        (None, _) => true,
        (Some(_), Some(p)) => p,
        (Some(g), None) if names[g].eq_ignore_ascii_case("grade_rad") => false,
        (Some(g), None) if names[g].eq_ignore_ascii_case("grade_percent") => true,
        (Some(g), None) => {
            return Err(format!(
                "{what}: give the unit of '{}' with --grade-unit percent|rad",
                names[g]
            ))
        }
    };
    let mut trip = Trip {
        time: Vec::new(),
        speed: Vec::new(),
        grade: grade.map(|_| Vec::new()),
    };
    for (line_no, line) in lines {
        let fields =
            split_record(line).ok_or_else(|| format!("{what}:{line_no}: an open quote"))?;
        let number = |i: usize, role: &str| -> Result<f64, String> {
            let text = fields.get(i).map(|f| f.trim()).unwrap_or("");
            text.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{what}:{line_no}: {role} '{text}' is not a finite number"))
        };
        let t = number(time, "time")?;
        if let Some(&previous) = trip.time.last() {
            if t <= previous {
                return Err(format!(
                    "{what}:{line_no}: time {t} is not greater than the previous time {previous}"
                ));
            }
        }
        let v = number(speed, "speed")?;
        if v < 0.0 {
            return Err(format!("{what}:{line_no}: speed {v} is negative"));
        }
        trip.time.push(t);
        trip.speed.push(if speed_kmh { v / 3.6 } else { v });
        if let (Some(g), Some(grades)) = (grade, trip.grade.as_mut()) {
            let x = number(g, "grade")?;
            grades.push(if grade_percent { (x / 100.0).atan() } else { x });
        }
    }
    if trip.time.len() < 2 {
        return Err(format!(
            "{what}: {} data row(s), a trip needs at least 2",
            trip.time.len()
        ));
    }
    Ok(trip)
}

/// The largest |dv/dt| between consecutive points, m/s^2.
pub fn max_acceleration(time: &[f64], speed: &[f64]) -> f64 {
    time.windows(2)
        .zip(speed.windows(2))
        .map(|(t, v)| ((v[1] - v[0]) / (t[1] - t[0])).abs())
        .fold(0.0, f64::max)
}

/// Centred moving average of `values` over `window` s at the times `at` (each window
/// holds the samples within window/2 of its time; an empty window takes the linear
/// interpolation).
fn average(time: &[f64], values: &[f64], at: &[f64], window: f64) -> Vec<f64> {
    let mut prefix = vec![0.0];
    for v in values {
        prefix.push(prefix.last().copied().unwrap_or(0.0) + v);
    }
    let (mut lo, mut hi) = (0, 0);
    at.iter()
        .map(|&t| {
            while lo < time.len() && time[lo] < t - 0.5 * window {
                lo += 1;
            }
            while hi < time.len() && time[hi] <= t + 0.5 * window {
                hi += 1;
            }
            if hi > lo {
                (prefix[hi] - prefix[lo]) / (hi - lo) as f64
            } else {
                let i = time.partition_point(|&x| x <= t).clamp(1, time.len() - 1);
                let f = (t - time[i - 1]) / (time[i] - time[i - 1]);
                values[i - 1] + f * (values[i] - values[i - 1])
            }
        })
        .collect()
}

/// Smooths and resamples a trip (module notes).
pub fn smooth(trip: &Trip, window: f64, rate: f64, stop_below_mps: f64) -> Trip {
    let (t0, t1) = (trip.time[0], trip.time[trip.time.len() - 1]);
    let n = ((t1 - t0) * rate + 1e-9).floor() as usize + 1;
    let at: Vec<f64> = (0..n).map(|k| t0 + k as f64 / rate).collect();
    let speed = average(&trip.time, &trip.speed, &at, window)
        .into_iter()
        .map(|v| if v < stop_below_mps { 0.0 } else { v })
        .collect();
    let grade = trip
        .grade
        .as_ref()
        .map(|g| average(&trip.time, g, &at, window));
    Trip {
        time: at,
        speed,
        grade,
    }
}

/// The cycle file's text.
pub fn to_csv(trip: &Trip, comment: &str) -> String {
    let mut out = format!("# {comment}\n");
    out.push_str(if trip.grade.is_some() {
        "time_s,speed_kmh,grade_percent\n"
    } else {
        "time_s,speed_kmh\n"
    });
    for k in 0..trip.time.len() {
        // 1e-9 s and 1e-6 km/h: far below what matters, short lines.
        let t = (trip.time[k] * 1e9).round() / 1e9;
        let v = (trip.speed[k] * 3.6 * 1e6).round() / 1e6;
        out.push_str(&format!("{t},{v}"));
        if let Some(g) = &trip.grade {
            out.push_str(&format!(",{}", (g[k].tan() * 100.0 * 1e6).round() / 1e6));
        }
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_by_name_and_smoothing() {
        let text = "# log\nlat,Speed,t,x\n1,36,0,a\n1,36,0.5,b\n1,72,1,c\n1,72,1.5,d\n1,72,2,e\n";
        let c = Columns {
            time: Some("t".into()),
            speed: Some("speed".into()),
            speed_kmh: Some(true),
            ..Columns::default()
        };
        let trip = parse(text, "log.csv", &c).unwrap();
        assert_eq!(trip.time, [0.0, 0.5, 1.0, 1.5, 2.0]);
        assert!((trip.speed[2] - 20.0).abs() < 1e-12);
        // 1 s window at 1 Hz: t = 0 averages 0 and 0.5, t = 1 averages 0.5 to 1.5
        let s = smooth(&trip, 1.0, 1.0, 0.0);
        assert_eq!(s.time, [0.0, 1.0, 2.0]);
        assert!((s.speed[0] - 10.0).abs() < 1e-12);
        assert!((s.speed[1] - (10.0 + 20.0 + 20.0) / 3.0).abs() < 1e-12);
        assert!(parse(text, "log.csv", &Columns::default())
            .unwrap_err()
            .contains("no time column"));
        let slow = smooth(&trip, 1.0, 1.0, 15.0);
        assert_eq!(slow.speed[0], 0.0);
        let csv = to_csv(&s, "x");
        assert!(csv.starts_with("# x\ntime_s,speed_kmh\n0,36\n"), "{csv}");
        assert!((max_acceleration(&trip.time, &trip.speed) - 20.0).abs() < 1e-9);
    }
}
