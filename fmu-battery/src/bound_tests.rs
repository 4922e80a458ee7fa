//! The terminal-voltage lower bound that lets a step skip the end-of-discharge search.

use super::*;

/// The bound that lets a step skip the V_min search is never above the terminal voltage
/// anywhere in the step (a fine grid of 2001 points), over charge and discharge currents,
/// relaxed and charged RC pairs (recovery against a falling OCV makes the dips), SOCs
/// across the fit and steps from 1 ms to 100 s; and far from V_min it is close (within
/// 1 %), so that it does decide.
#[test]
fn terminal_voltage_lower_bound_holds() {
    let params = Params::default();
    let pack = params.pack();
    let mut tight = 0;
    for (k, &i) in [-300.0, -20.0, 0.0, 5.0, 120.0, 400.0].iter().enumerate() {
        for &soc in &[0.02, 0.2, 0.5, 0.9, 1.0] {
            for &(v_ts, v_tl) in &[(0.0, 0.0), (3.0, 6.0), (-2.0, 4.0), (5.0, -5.0)] {
                for &h in &[1e-3, 0.1, 2.0, 100.0] {
                    let state = State {
                        soc,
                        v_ts,
                        v_tl,
                        ..State::initial(&params, 0.0)
                    };
                    // Only the pack current matters to the bound; the bus voltage is a stand-in.
                    let bus = Bus {
                        v_bus: 150.0,
                        i_aux: 0.0,
                        i_hvac: 0.0,
                        i_batt: i,
                        v_terminal: 150.0,
                    };
                    let held = HeldCurrent::new(
                        &params,
                        &pack,
                        &state,
                        &bus,
                        i,
                        params.ocv_pack(state.soc),
                    );
                    let bound = held.v_terminal_lower_bound(&held.decays(h));
                    let min = (0..=2000)
                        .map(|j| held.v_terminal(h * j as f64 / 2000.0))
                        .fold(f64::INFINITY, f64::min);
                    assert!(
                        bound <= min + 1e-12 * min.abs(),
                        "case {k}: i {i} soc {soc} rc ({v_ts}, {v_tl}) h {h}: bound {bound} > min {min}"
                    );
                    if h <= 2.0 && (min - bound) <= 0.01 * min.abs() {
                        tight += 1;
                    }
                }
            }
        }
    }
    assert!(
        tight >= 300,
        "the bound was close in only {tight} of 360 short steps"
    );
}
