//! The vehicle stage: the quarter car with seat fitted to the bump passes
//! at some speeds and validated at the others, with its fit figures and
//! what the passes cannot identify.

use super::error::CalibrateError;
use super::inputs::{collect_inputs, CaptureData, Inputs};
use super::montecarlo::{monte_carlo_values, PassConfig};
use super::record::CalibrateConfig;
pub use super::record::{
    BumpPassFigure, FitFigures, NotIdentifiable, IDENTIFIABLE_HALF_WIDTH, PROFILE_FACTORS,
    PROFILE_MAX_PASSES,
};
use super::vehicle_fit::{
    align_pass_ext, fit_vehicle, validate_ext, BumpPass, Param, ParamEstimate, Validation,
    ALL_PARAMS,
};
use crate::places::Catalog;
use crate::road::geometry::{Section, BUMP_ROAD_K};
use crate::stats::{finite, groups_by_gap};
use crate::vehicle::QuarterCarParams;
use std::collections::BTreeMap;

/// Split the free parameters into identifiable ones and the others.
fn identifiability(vf: &super::vehicle_fit::VehicleFit) -> (Vec<String>, Vec<NotIdentifiable>) {
    let (mut yes, mut no) = (Vec::new(), Vec::new());
    for (i, name) in vf.free_names.iter().enumerate() {
        let Some((_, e)) = vf.estimates.iter().find(|(n, _)| n == name) else {
            continue;
        };
        let half = 0.5 * (e.ci95[1].ln() - e.ci95[0].ln());
        let corr = vf.correlation[i]
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, c)| c.abs())
            .fold(0.0, f64::max);
        let unsep = vf.unseparable.iter().flatten().any(|n| n == name);
        let reason = if unsep {
            Some("unseparable")
        } else if half.is_nan() || half > IDENTIFIABLE_HALF_WIDTH {
            Some("wide_interval")
        } else {
            None
        };
        match reason {
            None => yes.push(name.clone()),
            Some(r) => no.push(NotIdentifiable {
                name: name.clone(),
                ci_half_width: half,
                max_abs_correlation: corr,
                reason: r.into(),
                profile: Vec::new(),
            }),
        }
    }
    (yes, no)
}

/// Split passes into (fit, held-out) by speed group: every other group from
/// the second is held out, so the fit spans the range and validation sits
/// at other speeds. One group: everything is fitted, nothing held out.
pub fn split_by_speed(speeds_kmh: &[f64]) -> (Vec<usize>, Vec<usize>) {
    let groups = groups_by_gap(speeds_kmh, 4.0);
    let (mut fit, mut held) = (Vec::new(), Vec::new());
    for (gi, g) in groups.iter().enumerate() {
        if groups.len() >= 2 && gi % 2 == 1 {
            held.extend(g);
        } else {
            fit.extend(g);
        }
    }
    (fit, held)
}

fn mean_kmh(passes: &[&BumpPass], idx: &[usize]) -> Vec<f64> {
    let speeds: Vec<f64> = idx.iter().map(|&i| passes[i].speed_mps * 3.6).collect();
    groups_by_gap(&speeds, 4.0)
        .iter()
        .map(|g| (g.iter().map(|&i| speeds[i]).sum::<f64>() / g.len() as f64 * 10.0).round() / 10.0)
        .collect()
}

/// Mean square a_wz of the class-A road around a bump at its speed.
fn bump_road_ms(p: &BumpPass, params: &QuarterCarParams, k: f64, seed: u64) -> f64 {
    let cfg = PassConfig {
        section: Section::plain(p.window_m(), k, 0.0),
        speed_mps: p.speed_mps,
        fs_hz: p.fs_hz,
        params: params.clone(),
    };
    monte_carlo_values(&cfg, 16, seed)
        .map(|v| v.iter().map(|a| a * a).sum::<f64>() / v.len().max(1) as f64)
        .unwrap_or(0.0)
}

/// What the vehicle stage gives the later ones.
pub(super) struct VehicleStage {
    pub(super) params: QuarterCarParams,
    pub(super) estimates: BTreeMap<String, ParamEstimate>,
    pub(super) figures: FitFigures,
    pub(super) road_share: Option<f64>,
}

fn fixed_estimates(p: &QuarterCarParams) -> BTreeMap<String, ParamEstimate> {
    ALL_PARAMS
        .iter()
        .map(|k| {
            let v = k.get(p);
            let e = ParamEstimate {
                value: v,
                ci95: [v, v],
                free: false,
            };
            (k.name().to_string(), e)
        })
        .collect()
}

/// The vehicle fitted on the bump passes: what [`vehicle_stage`] reports
/// on, and all that [`fit_vehicle_only`] needs (the figures, profiles and
/// validation are left to the stage).
struct Fitted {
    vf: super::vehicle_fit::VehicleFit,
    held_masses: Vec<String>,
    fc: super::vehicle_fit::FitConfig,
    fit_passes: Vec<BumpPass>,
    held: Vec<BumpPass>,
}

/// `vf` in units `f` times its own (every mass, spring and damper, their
/// intervals with them): the same fit.
fn rescale(vf: &mut super::vehicle_fit::VehicleFit, f: f64) {
    vf.params = scaled(&vf.params, f);
    for (_, e) in &mut vf.estimates {
        e.value *= f;
        e.ci95 = e.ci95.map(|c| c * f);
    }
}

/// The fit of [`vehicle_stage`] on non-empty `bumps`.
fn fit_stage(
    bumps: &[BumpPass],
    start: &QuarterCarParams,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<Fitted, CalibrateError> {
    let speeds: Vec<f64> = bumps.iter().map(|b| b.speed_mps * 3.6).collect();
    let (fit_i, held_i) = split_by_speed(&speeds);
    if held_i.is_empty() {
        notes.push(
            "vehicle: bump passes at one speed only; fitted on all, no held-out validation".into(),
        );
    }
    let fit_passes: Vec<BumpPass> = fit_i.iter().map(|&i| bumps[i].clone()).collect();
    let held: Vec<BumpPass> = held_i.iter().map(|&i| bumps[i].clone()).collect();
    let mut fc = cfg.fit.clone();
    fc.start = start.clone();
    fc.extension = cfg.model.clone();
    let mut vf = fit_vehicle(&fit_passes, &fc)?;
    // A mass the passes cannot tell from its start (Table 2's ratio to the
    // quarter body, or the capture's driver mass) is held there and the
    // rest refitted: one they cannot separate from the springs and dampers,
    // or whose interval holds the start. One whose interval is wider than
    // the 5 % target but excludes the start stays fitted (and is reported
    // not identifiable): the passes do tell it is not Table 2's.
    let (_, unknown) = identifiability(&vf);
    let held_masses: Vec<&NotIdentifiable> = unknown
        .iter()
        .filter(|n| {
            let Some(p) = Param::by_name(&n.name).filter(|p| p.is_mass()) else {
                return false;
            };
            let start = p.get(&fc.start);
            let holds = vf
                .estimates
                .iter()
                .find(|(name, _)| *name == n.name)
                .is_none_or(|(_, e)| e.ci95[0] <= start && start <= e.ci95[1]);
            n.reason == "unseparable" || holds
        })
        .collect();
    if !held_masses.is_empty() {
        for n in &held_masses {
            let p = Param::by_name(&n.name).expect("a mass");
            notes.push(format!(
                "vehicle: {} not told from its start by these bump passes ({}: 95 % interval ±{:.1} %, largest |correlation| {:.2}); held at {:.1} kg (the start) and the rest refitted",
                n.name,
                n.reason,
                100.0 * n.ci_half_width,
                n.max_abs_correlation,
                p.get(&fc.start)
            ));
        }
        fc.free
            .retain(|p| !held_masses.iter().any(|n| n.name == p.name()));
        // from the first fit's springs, dampers and shifts
        let mut warm = fc.clone();
        for p in &warm.free {
            p.set(&mut warm.start, p.get(&vf.params));
        }
        warm.start_shifts_s = vf.shifts_s.clone();
        vf = fit_vehicle(&fit_passes, &warm)?;
    }
    if fc.seat_share.is_some() {
        // back to the curb weight's kg: the fitted wheel moved M1 + M2
        // off the start's quarter car, and the scale changes no output
        let quarter = |p: &QuarterCarParams| p.m1_kg + p.m2_kg;
        let f = quarter(start) / quarter(&vf.params);
        rescale(&mut vf, f);
    }
    Ok(Fitted {
        vf,
        held_masses: held_masses.iter().map(|n| n.name.clone()).collect(),
        fc,
        fit_passes,
        held,
    })
}

fn vehicle_stage(
    bumps: &[BumpPass],
    start: &QuarterCarParams,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<VehicleStage, CalibrateError> {
    if bumps.is_empty() {
        notes.push(
            "vehicle: no usable bump pass; Table 2 values (with the driver mass) kept, no R²/NRMSE"
                .into(),
        );
        return Ok(VehicleStage {
            params: start.clone(),
            estimates: fixed_estimates(start),
            figures: FitFigures::default(),
            road_share: None,
        });
    }
    let Fitted {
        vf,
        held_masses,
        fc,
        fit_passes,
        held,
    } = fit_stage(bumps, start, cfg, notes)?;
    let held_shifts: Vec<f64> = held
        .iter()
        .map(|p| align_pass_ext(&vf.params, &fc.extension, p, fc.max_shift_s))
        .collect();
    let rough = |ps: &[BumpPass]| -> Vec<f64> {
        ps.iter()
            .enumerate()
            .map(|(i, p)| bump_road_ms(p, &vf.params, BUMP_ROAD_K, cfg.seed + i as u64))
            .collect()
    };
    let (rf, rh) = (rough(&fit_passes), rough(&held));
    let vfit = validate_ext(&vf.params, &fc.extension, &fit_passes, &vf.shifts_s, &rf);
    let vheld = validate_ext(&vf.params, &fc.extension, &held, &held_shifts, &rh);
    let mut figures = figures_of(&vf, &fit_passes, &held, &vfit, &vheld, &held_shifts);
    figures.held = held_masses;
    // Each profile point is a whole refit; with many passes the linearised
    // interval is the asymptotic one and the refits would dominate the run
    // (a 4-hour day: 72 fitted passes, minutes per refit).
    let profile_passes = fit_passes.len() <= PROFILE_MAX_PASSES;
    for n in &mut figures.not_identifiable {
        if let Some(p) = super::vehicle_fit::Param::by_name(&n.name).filter(|_| profile_passes) {
            // the SSR sees the residual noise only, not the road around the
            // bumps: Δχ² on the whole variance
            let share = vf
                .free_names
                .iter()
                .position(|f| *f == n.name)
                .and_then(|i| vf.noise_share.get(i))
                .copied()
                .unwrap_or(1.0);
            n.profile = super::vehicle_fit::profile(&fit_passes, &fc, &vf, p, &PROFILE_FACTORS)
                .into_iter()
                .map(|(f, c)| [f, c * share])
                .collect();
        }
        let prof: Vec<String> = n
            .profile
            .iter()
            .map(|[f, c]| format!("×{f}: Δχ² {c:.2}"))
            .collect();
        let prof = if profile_passes {
            prof
        } else {
            vec![format!(
                "not computed with {} fitted passes (> {PROFILE_MAX_PASSES})",
                fit_passes.len()
            )]
        };
        notes.push(format!(
            "vehicle: {} not identifiable from these bump passes ({}: 95 % interval ±{:.1} %, largest |correlation| {:.2}; profile {}); reported, not held to the 5 % target",
            n.name,
            n.reason,
            100.0 * n.ci_half_width,
            n.max_abs_correlation,
            prof.join(", ")
        ));
    }
    let share = {
        let pred = [&vfit.awz_predicted_mps2[..], &vheld.awz_predicted_mps2[..]].concat();
        let r = [&rf[..], &rh[..]].concat();
        let s: f64 = r.iter().zip(&pred).map(|(a, p)| a / (p * p)).sum::<f64>() / r.len() as f64;
        finite(s)
    };
    let estimates = vf.estimates.iter().cloned().collect();
    Ok(VehicleStage {
        params: vf.params.clone(),
        estimates,
        figures,
        road_share: share,
    })
}

fn figures_of(
    vf: &super::vehicle_fit::VehicleFit,
    fit: &[BumpPass],
    held: &[BumpPass],
    vfit: &Validation,
    vheld: &Validation,
    held_shifts: &[f64],
) -> FitFigures {
    let meas = [&vfit.awz_measured_mps2[..], &vheld.awz_measured_mps2[..]].concat();
    let pred = [&vfit.awz_predicted_mps2[..], &vheld.awz_predicted_mps2[..]].concat();
    let has_held = !held.is_empty();
    let mut bump_passes = Vec::new();
    for (set, v, shifts, ho) in [
        (fit, vfit, &vf.shifts_s[..], false),
        (held, vheld, held_shifts, true),
    ] {
        for (i, p) in set.iter().enumerate() {
            bump_passes.push(BumpPassFigure {
                label: p.label.clone(),
                speed_kmh: p.speed_mps * 3.6,
                awz_measured_mps2: v.awz_measured_mps2[i],
                awz_predicted_mps2: v.awz_predicted_mps2[i],
                shift_s: shifts[i],
                heldout: ho,
            });
        }
    }
    let (identifiable, not_identifiable) = identifiability(vf);
    let all_fit: Vec<&BumpPass> = fit.iter().collect();
    let all_held: Vec<&BumpPass> = held.iter().collect();
    FitFigures {
        r2_awz: finite(super::vehicle_fit::r_squared(&meas, &pred)),
        r2_awz_heldout: if has_held { finite(vheld.r2_awz) } else { None },
        nrmse_seat: finite(if has_held {
            vheld.nrmse_seat
        } else {
            vfit.nrmse_seat
        }),
        nrmse_floor: finite(if has_held {
            vheld.nrmse_floor
        } else {
            vfit.nrmse_floor
        }),
        nrmse_seat_fit: finite(vfit.nrmse_seat),
        nrmse_floor_fit: finite(vfit.nrmse_floor),
        passes_fit: fit.len(),
        passes_heldout: held.len(),
        speeds_fit_kmh: mean_kmh(&all_fit, &(0..fit.len()).collect::<Vec<_>>()),
        speeds_heldout_kmh: mean_kmh(&all_held, &(0..held.len()).collect::<Vec<_>>()),
        free: vf.free_names.clone(),
        correlation: vf.correlation.clone(),
        unseparable: vf.unseparable.clone(),
        identifiable,
        not_identifiable,
        held: Vec::new(),
        iterations: vf.iterations,
        converged: vf.converged,
        bump_passes,
    }
}

/// The vehicle stage on `inp`'s bump passes, from Table 2 with the
/// captures' driver mass on the seat.
pub(super) fn vehicle_of(
    inp: &Inputs,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> Result<VehicleStage, CalibrateError> {
    let (start, cfg) = start_of(inp.driver_mass_kg, inp.curb_weight_kg, cfg, notes);
    let cfg = &seat_held(inp, &cfg, notes);
    vehicle_stage(&inp.bumps, &start, cfg, notes)
}

/// `cfg` with the seat's parameters held at the start when some pass's
/// seat is the start's seat driven by the floor (no seat channel): the
/// passes then say nothing about the seat that the model did not put in.
fn seat_held(inp: &Inputs, cfg: &CalibrateConfig, notes: &mut Vec<String>) -> CalibrateConfig {
    let mut cfg = cfg.clone();
    if inp.seat_from_floor {
        let seat = [Param::Kse, Param::Cse, Param::Mse];
        let held: Vec<&str> = cfg
            .fit
            .free
            .iter()
            .filter(|p| seat.contains(p))
            .map(|p| p.name())
            .collect();
        if !held.is_empty() {
            notes.push(format!(
                "vehicle: no seat channel: the seat is the start's seat driven by the measured floor, so {} are held at the start, not fitted",
                held.join(", ")
            ));
        }
        cfg.fit.free.retain(|p| !seat.contains(p));
    }
    cfg
}

/// The fit's start for `data` (its first driver mass), without notes: the
/// seat that estimates a seat-less capture's seat.
pub(super) fn start_for(data: &[CaptureData], cfg: &CalibrateConfig) -> QuarterCarParams {
    start_from(data, cfg, &mut Vec::new()).0
}

/// [`start_of`] with the first driver mass and curb weight of `data`'s
/// captures, as [`super::inputs::collect_inputs`] takes them.
fn start_from(
    data: &[CaptureData],
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> (QuarterCarParams, CalibrateConfig) {
    let driver = data.iter().find_map(|d| d.capture.meta.driver_mass_kg);
    let curb = data.iter().find_map(|d| d.capture.meta.curb_weight_kg);
    start_of(driver, curb, cfg, notes)
}

/// `start` with its masses, springs and dampers scaled by `f` (the seat
/// too): the same accelerations in other units.
fn scaled(start: &QuarterCarParams, f: f64) -> QuarterCarParams {
    let mut p = start.clone();
    p.m_se_kg *= f;
    p.m1_kg *= f;
    p.m2_kg *= f;
    p.k_se_n_per_m *= f;
    p.c_se_ns_per_m *= f;
    p.k1_n_per_m *= f;
    p.c1_ns_per_m *= f;
    p.k2_n_per_m *= f;
    p
}

fn positive(x: &f64) -> bool {
    x.is_finite() && *x > 0.0
}

/// The fit's start, and `cfg` with the seat's share of the quarter car set
/// where the car's weight gives it: `cfg`'s start at the scale of the
/// given quarter body, or else of a quarter of the car's curb weight (the
/// option's, or the captures'), or else Table 2's, with the captures'
/// driver mass on the seat. The scale changes no output, only the units
/// the fit reports in; the seat's mass against the car's does, which is
/// why a curb weight ties M_se to M1 + M2 ([`FitConfig::seat_share`]).
fn start_of(
    driver_mass_kg: Option<f64>,
    curb_weight_kg: Option<f64>,
    cfg: &CalibrateConfig,
    notes: &mut Vec<String>,
) -> (QuarterCarParams, CalibrateConfig) {
    let mut cfg = cfg.clone();
    let table = cfg.fit.start.clone();
    let curb = cfg
        .curb_weight_kg
        .filter(positive)
        .or(curb_weight_kg.filter(positive));
    let quarter = cfg.quarter_body_kg.filter(positive);
    let mut start = if let Some(q) = quarter {
        scaled(&table, q / table.m1_kg)
    } else if let Some(c) = curb {
        // a quarter of the curb weight is the quarter car, body and wheel
        scaled(&table, 0.25 * c / (table.m1_kg + table.m2_kg))
    } else {
        table.clone()
    };
    start.m_se_kg = table.m_se_kg;
    match driver_mass_kg {
        Some(m) if m.is_finite() && m > 0.0 => start.m_se_kg = cfg.seat_mass_kg + m,
        _ => notes.push(format!(
            "vehicle: no driver mass in the captures; Mse = {} kg kept",
            start.m_se_kg
        )),
    }
    match curb {
        Some(c) if quarter.is_none() => {
            cfg.fit.seat_share = Some(start.m_se_kg / (0.25 * c));
            notes.push(format!(
                "vehicle: the scale is the curb weight, {c} kg: body and wheel M1 + M2 = {:.1} kg, M_se {:.1} kg held at its share of them",
                0.25 * c,
                start.m_se_kg
            ));
        }
        Some(_) => notes.push(
            "vehicle: the scale is the given quarter body, not the curb weight; M_se held in kg"
                .into(),
        ),
        None if quarter.is_none() => notes.push(format!(
            "vehicle: no curb weight (the capture's curb_weight_kg, --curb-weight-kg) or quarter body (--quarter-body-kg): the scale is Table 2's quarter body, {} kg, and M_se's share of it ({:.3}) an assumption the fitted masses lean on",
            table.m1_kg,
            start.m_se_kg / table.m1_kg
        )),
        None => {}
    }
    (start, cfg)
}

/// Only the vehicle [`super::calibration::calibrate`] would fit (with `cfg.model` in the
/// model), without the roughness and table stages.
///
/// # Errors
/// [`CalibrateError`] when the fit fails.
pub fn fit_vehicle_only(
    data: &[CaptureData],
    catalog: &Catalog,
    cfg: &CalibrateConfig,
) -> Result<QuarterCarParams, CalibrateError> {
    let notes = &mut Vec::new();
    let (start, cfg) = start_from(data, cfg, notes);
    let inp = collect_inputs(data, catalog, Some(&start.seat_model()));
    if inp.bumps.is_empty() {
        return Ok(start);
    }
    let cfg = &seat_held(&inp, &cfg, notes);
    Ok(fit_stage(&inp.bumps, &start, cfg, notes)?.vf.params)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_other_speed_group_is_held_out() {
        let speeds = [10.2, 30.1, 9.8, 50.0, 29.5, 50.3];
        let (mut fit, mut held) = split_by_speed(&speeds);
        fit.sort_unstable();
        held.sort_unstable();
        assert_eq!(fit, [0, 2, 3, 5], "10 and 50 km/h fitted");
        assert_eq!(held, [1, 4], "30 km/h held out");
        let (fit, held) = split_by_speed(&[30.0, 31.0, 29.0]);
        assert_eq!(fit.len(), 3);
        assert!(held.is_empty(), "one speed: nothing held out");
    }

    #[test]
    fn without_bump_passes_the_start_vehicle_is_kept_and_said_so() {
        let start = QuarterCarParams::default();
        let mut notes = Vec::new();
        let st = vehicle_stage(&[], &start, &CalibrateConfig::default(), &mut notes).unwrap();
        assert_eq!(st.params, start);
        assert!(st
            .estimates
            .values()
            .all(|e| !e.free && e.ci95 == [e.value, e.value]));
        assert_eq!(st.estimates.len(), ALL_PARAMS.len());
        assert_eq!(st.figures.passes_fit, 0);
        assert!(st.road_share.is_none());
        assert_eq!(notes.len(), 1);
        assert!(notes[0].contains("no usable bump pass"), "{}", notes[0]);
    }
}
