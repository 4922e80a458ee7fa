//! Release benchmark of the motor drive as the FMU steps it: every 0.1 s communication
//! step has new inputs (T_ref, w_rotor, v_dc), split into ceil(h / solver.max_step)
//! internal steps of `Params::step_cached`, then the outputs are evaluated once.
//!
//!     cargo run --release -p fmu-motor-drive --example bench [-- [replay.txt] [max_step]]
//!
//! Without a file: a synthetic WLTC-like profile (speed 0..130 km/h with stops, w = v /
//! 0.3172, T_ref in [-400, 400] N m changing every step with exact zeros while coasting
//! and braking, v_dc 150..176 V). A replay file holds one `T_ref w_rotor v_dc` line per
//! communication step. Prints us per communication step (median of 7 runs).

use fmu_motor_drive::params::{Inputs, Params, State};
use fmu_motor_drive::physics::{StepCache, StepOutcome};
use std::time::Instant;

fn synthetic(n: usize) -> Vec<Inputs> {
    let mut seed: u64 = 12345;
    let mut uniform = move || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    // Trips: accelerate to a peak speed, cruise, brake to a stop, wait.
    let mut out = Vec::with_capacity(n);
    let mut v: f64 = 0.0;
    let mut t_ref: f64 = 0.0;
    while out.len() < n {
        let peak = (20.0 + 110.0 * uniform()) / 3.6;
        let accel = 0.5 + 1.2 * uniform();
        let decel = 0.5 + 1.0 * uniform();
        let cruise = (50.0 + 300.0 * uniform()) as usize;
        let stop = (20.0 + 150.0 * uniform()) as usize;
        let mut phase = 0;
        let mut count = 0;
        loop {
            if out.len() >= n {
                break;
            }
            let target = match phase {
                0 => {
                    v += accel * 0.1;
                    if v >= peak {
                        v = peak;
                        phase = 1;
                    }
                    // Traction: acceleration plus road load, two motors.
                    (accel * 1000.0 * 0.3172 / 2.0 / 1.0 + 0.02 * v * v).min(400.0)
                }
                1 => {
                    count += 1;
                    v += 0.05 * (uniform() - 0.5);
                    if count >= cruise {
                        phase = 2;
                    }
                    10.0 + 0.03 * v * v + 40.0 * (uniform() - 0.5)
                }
                2 => {
                    v -= decel * 0.1;
                    if v <= 0.0 {
                        v = 0.0;
                        phase = 3;
                        count = 0;
                    }
                    // Regeneration; the friction brake takes the rest (T_ref = 0 at times).
                    if uniform() < 0.4 {
                        0.0
                    } else {
                        -(decel * 600.0).min(400.0)
                    }
                }
                _ => {
                    count += 1;
                    if count >= stop {
                        break;
                    }
                    0.0
                }
            };
            // A driver PID: the request moves towards its target with some noise.
            t_ref = if target == 0.0 {
                0.0
            } else {
                (t_ref + 0.5 * (target - t_ref) + 5.0 * (uniform() - 0.5)).clamp(-400.0, 400.0)
            };
            let w = v / 0.3172;
            let v_dc = 176.0 - 26.0 * (out.len() as f64 / n as f64) - 0.02 * t_ref.abs();
            out.push(Inputs {
                t_ref,
                w_rotor: w,
                v_dc,
            });
        }
    }
    out
}

fn replay(path: &str) -> Vec<Inputs> {
    std::fs::read_to_string(path)
        .expect("replay file")
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            Inputs {
                t_ref: v[0],
                w_rotor: v[1],
                v_dc: v[2],
            }
        })
        .collect()
}

/// One run over the sequence; per-step wall times in `per_step` (us).
fn run(p: &Params, seq: &[Inputs], h: f64, per_step: &mut [f64]) -> (f64, State) {
    let mut s = State::default();
    let mut cache = StepCache::new();
    let n = (h / p.max_step).ceil().max(1.0) as usize;
    let mut sink = 0.0;
    let start = Instant::now();
    let mut last = start;
    for (inp, slot) in seq.iter().zip(per_step.iter_mut()) {
        let t0 = s.time;
        let mut tk = t0;
        for k in 1..=n {
            let t_next = if k == n {
                t0 + h
            } else {
                t0 + h * (k as f64 / n as f64)
            };
            if let StepOutcome::Err(e) = p.step_cached(&mut cache, &mut s, inp, t_next - tk) {
                panic!("{e}");
            }
            tk = t_next;
        }
        s.time = t0 + h;
        sink += p.outputs(&s, inp).p_dc;
        let now = Instant::now();
        *slot = (now - last).as_secs_f64() * 1e6;
        last = now;
    }
    let el = start.elapsed().as_secs_f64();
    std::hint::black_box(sink);
    (el / seq.len() as f64 * 1e6, s)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (name, seq) = match args.first() {
        Some(path) if path != "-" => (path.clone(), replay(path)),
        _ => ("synthetic".to_string(), synthetic(14_770)),
    };
    let mut p = Params::default();
    if let Some(ms) = args.get(1) {
        p.max_step = ms.parse().unwrap();
    }
    let mut times = Vec::new();
    let mut last = State::default();
    let mut best = vec![f64::INFINITY; seq.len()];
    let mut per_step = vec![0.0; seq.len()];
    for _ in 0..7 {
        let (us, s) = run(&p, &seq, 0.1, &mut per_step);
        for (b, t) in best.iter_mut().zip(&per_step) {
            *b = b.min(*t);
        }
        times.push(us);
        last = s;
    }
    // Preemption on a shared machine inflates single steps by milliseconds: the sum of
    // each step's fastest run is the robust figure.
    let robust = best.iter().sum::<f64>() / seq.len() as f64;
    if std::env::var("BUCKETS").is_ok() {
        let mut b = [(0.0f64, 0usize); 2];
        for (t, inp) in best.iter().zip(&seq) {
            let i = usize::from(inp.t_ref == 0.0);
            b[i].0 += t;
            b[i].1 += 1;
        }
        println!(
            "T_ref != 0: {} steps {:.2} us; T_ref = 0: {} steps {:.2} us",
            b[0].1,
            b[0].0 / b[0].1 as f64,
            b[1].1,
            b[1].0 / b[1].1.max(1) as f64
        );
        let mut idx: Vec<usize> = (0..seq.len()).collect();
        idx.sort_by(|a, b| best[*b].partial_cmp(&best[*a]).unwrap());
        for &k in idx.iter().take(6) {
            println!(
                "step {k}: {:.1} us {:?} prev {:?}",
                best[k],
                seq[k],
                seq[k.saturating_sub(1)]
            );
        }
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "{name}: {} steps, max_step {} s: {:.3} us per communication step (median of 7 runs; min {:.3}, max {:.3}; per-step best {robust:.3})",
        seq.len(),
        p.max_step,
        times[3],
        times[0],
        times[6]
    );
    println!(
        "final: i_q {:.9e} z_q {:.9e} E_dc {:.12e} E_shaft {:.12e} E_sw {:.12e} E_cu {:.12e}",
        last.i_q, last.z_q, last.e_dc, last.e_shaft, last.e_loss_switching, last.e_loss_copper
    );
}
