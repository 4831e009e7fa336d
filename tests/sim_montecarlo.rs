//! Monte Carlo: thread-count independence, linearity in 2^k, the grid.
use crossride::calibrate::paper::{grid, GridOptions};
use crossride::calibrate::{awz_time_domain, monte_carlo_values, PassConfig, PassPlan};
use crossride::rng::Stream;
use crossride::road::{Bump, Crossing, Section};
use crossride::vehicle::QuarterCarParams;

fn crossing(tracks: u8, k: f64, kmh: f64, depth: f64) -> PassConfig {
    let mut c = Crossing::paper(tracks);
    c.groove_depth_m = depth;
    PassConfig {
        section: Section::crossing(c, k, 20.0),
        speed_mps: kmh / 3.6,
        fs_hz: 1000.0,
        params: QuarterCarParams::default(),
    }
}

#[test]
fn values_do_not_depend_on_the_thread_count() {
    let cfg = crossing(2, 6.0, 40.0, 0.02);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| monte_carlo_values(&cfg, 101, 9).unwrap())
    };
    let (one, three) = (run(1), run(3));
    assert_eq!(one.len(), 101);
    assert_eq!(one, three, "bitwise identical whatever the pool size");
}

#[test]
fn without_grooves_a_wz_doubles_per_step_of_k() {
    // Linear model, same phases: the roughness amplitude is 2^k·10⁻³, so each
    // run's a_wz scales by exactly 2 per unit of k (domain.md §5's observation).
    let a = monte_carlo_values(&crossing(1, 5.0, 30.0, 0.0), 20, 4).unwrap();
    let b = monte_carlo_values(&crossing(1, 6.0, 30.0, 0.0), 20, 4).unwrap();
    for (x, y) in a.iter().zip(&b) {
        assert!((y / x - 2.0).abs() < 1e-9, "{x} {y}");
    }
}

#[test]
fn bump_sections_use_class_a_and_fast_equals_reference() {
    let cfg = PassConfig {
        section: Section::bump(
            Bump {
                chord_m: 3.7,
                height_m: 0.07,
                lead_m: 5.0,
            },
            20.0,
        ),
        speed_mps: 25.0 / 3.6,
        fs_hz: 1000.0,
        params: QuarterCarParams::default(),
    };
    assert_eq!(cfg.section.k, 3.0);
    let plan = PassPlan::new(&cfg).unwrap();
    let fast = plan.awz(&mut Stream::new(2, 0));
    let slow = awz_time_domain(&cfg, &mut Stream::new(2, 0), 200.0).unwrap();
    assert!((fast / slow - 1.0).abs() < 1e-6, "{fast} vs {slow}");
    // The bump dominates class A roughness: a_wz is well above the plain road's.
    let plain = PassConfig {
        section: Section::plain(cfg.section.window_m, 3.0, 20.0),
        ..cfg.clone()
    };
    let rough = PassPlan::new(&plain).unwrap().awz(&mut Stream::new(2, 0));
    assert!(fast > 3.0 * rough, "{fast} vs {rough}");
}

#[test]
fn paper_grid_has_30_cells_and_low_severity_is_near_the_paper() {
    let opts = GridOptions {
        runs: 200,
        ..GridOptions::default()
    };
    let cells = grid(&opts, [5.0, 6.0, 7.0]).unwrap();
    assert_eq!(cells.len(), 30);
    // domain.md §5: "Low reproduces within about 15 %" with this method.
    for c in cells.iter().filter(|c| c.severity == "L") {
        assert!((c.ratio - 1.0).abs() < 0.15, "{c:?}");
    }
    // ...and the linear model's H/L ratio is 4 where the paper's is 1.6–2.7.
    let h_over_l = cells[10].ours / cells[0].ours;
    assert!((h_over_l - 4.0).abs() < 1e-9, "{h_over_l}");
}

#[test]
fn wheel_lift_off_is_too_small_to_explain_the_papers_high_severity() {
    // domain.md §6 names lift-off as a saturating cause. At k = 7, 50 km/h the
    // linear tire pulls in every run, but letting the wheel leave the road
    // lowers a_wz by only a few per cent; the paper needs ×0.65 (Table 4).
    use crossride::comfort::{Sos, Weighting};
    use crossride::vehicle::{simulate, simulate_rk4, LiftOffQuarterCar};
    let p = QuarterCarParams::default();
    let sos = Sos::design(&Weighting::wk(), 1000.0);
    let sec = Section::crossing(Crossing::paper(2), 7.0, 20.0);
    let (mut lin, mut off, mut pulled) = (0.0, 0.0, 0);
    for r in 0..8 {
        let road = sec
            .sample(50.0 / 3.6 / 1000.0, &mut Stream::new(1, r))
            .unwrap();
        let h = &road.profile.heights_m;
        let a = simulate(&p, h, 1e-3).unwrap();
        let b = simulate_rk4(&LiftOffQuarterCar { params: p.clone() }, h, 1e-3, 2).unwrap();
        let w = road.window.clone();
        let awz = |x: &[f64]| {
            let y = sos.sosfilt(x);
            (y[w.clone()].iter().map(|v| v * v).sum::<f64>() / w.len() as f64).sqrt()
        };
        lin += awz(&a.seat_acc_mps2);
        off += awz(&b.seat_acc_mps2);
        pulled += usize::from(a.tire_force_n[w.clone()].iter().any(|f| *f < 0.0));
    }
    assert!(pulled >= 6, "{pulled}");
    let ratio = off / lin;
    assert!(ratio < 1.0 && ratio > 0.9, "{ratio}");
}
