//! Bump passes measured against simulated: the seat traces the report draws
//! to show how well the calibrated vehicle reproduces the bumps.

use super::crossings::nominal_kmh;
use super::record::BumpTrace;
use crate::calibrate::calibration::{collect_inputs, Calibration, CaptureData};
use crate::places::Catalog;
use crate::vehicle::Discrete;

fn demeaned(x: &[f64]) -> Vec<f64> {
    let m = x.iter().sum::<f64>() / x.len().max(1) as f64;
    x.iter().map(|v| v - m).collect()
}

/// Seat traces of up to `max` bump passes of the survey (one per 10 km/h
/// speed group, slowest first), measured vs simulated with the calibrated
/// vehicle, every `step`-th sample, from 0.5 s before the window start to
/// 0.8 s after its end. A pass the calibration fitted or validated uses its
/// refined time shift and a_wz figures; another (a calibration from another
/// day) is aligned with the calibrated vehicle (`align_pass`) and its a_wz
/// computed (`pass_awz`, without the road's random part), and is marked held
/// out.
pub fn bump_traces(
    data: &[CaptureData],
    catalog: &Catalog,
    cal: &Calibration,
    max: usize,
    step: usize,
) -> Vec<BumpTrace> {
    use crate::calibrate::vehicle_fit::{align_pass, pass_awz};
    let mut bumps = collect_inputs(data, catalog, Some(&cal.vehicle_params.seat_model())).bumps;
    bumps.sort_by(|a, b| a.speed_mps.total_cmp(&b.speed_mps));
    let mut seen = Vec::new();
    bumps.retain(|b| {
        let g = nominal_kmh(b.speed_mps * 3.6) as i64;
        let new = !seen.contains(&g);
        seen.push(g);
        new
    });
    bumps.truncate(max);
    let params = &cal.vehicle_params;
    bumps
        .iter()
        .filter_map(|p| {
            let fig = cal.fit.bump_passes.iter().find(|f| f.label == p.label);
            let (shift, meas_awz, pred_awz, held) = match fig {
                Some(f) => (
                    f.shift_s,
                    f.awz_measured_mps2,
                    f.awz_predicted_mps2,
                    f.heldout,
                ),
                None => {
                    let sh = align_pass(params, p, 0.15);
                    let (m, pr) = pass_awz(params, p, sh, 0.0);
                    (sh, m, pr, true)
                }
            };
            let d = Discrete::new(params, 1.0 / p.fs_hz).ok()?;
            let t_w = p.t_start_s + shift;
            let road: Vec<f64> = (0..p.seat_mps2.len())
                .map(|i| {
                    let t = p.t0_s + i as f64 / p.fs_hz;
                    p.bump.height_at_m(p.speed_mps * (t - t_w))
                })
                .collect();
            let sim = d.run(&road).seat_acc_mps2;
            let a = ((t_w - 0.5 - p.t0_s) * p.fs_hz).max(0.0) as usize;
            let b = (((t_w + p.window_s() + 0.8 - p.t0_s) * p.fs_hz) as usize).min(sim.len());
            if b <= a + 2 {
                return None;
            }
            let meas = demeaned(&p.seat_mps2[a..b]);
            let simd = demeaned(&sim[a..b]);
            let idx: Vec<usize> = (0..b - a).step_by(step.max(1)).collect();
            Some(BumpTrace {
                label: p.label.clone(),
                speed_kmh: p.speed_mps * 3.6,
                heldout: held,
                t_s: idx
                    .iter()
                    .map(|&i| p.t0_s + (a + i) as f64 / p.fs_hz - t_w)
                    .collect(),
                measured_mps2: idx.iter().map(|&i| meas[i]).collect(),
                simulated_mps2: idx.iter().map(|&i| simd[i]).collect(),
                awz_measured_mps2: meas_awz,
                awz_predicted_mps2: pred_awz,
            })
        })
        .collect()
}
