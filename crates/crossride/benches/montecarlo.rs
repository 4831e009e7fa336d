//! Monte Carlo throughput: a double-track 13 m crossing at 30 km/h, 1000 Hz,
//! 20 m lead-in, k = 5, 25 mm grooves (the Python peer's case). Per run:
//! random profile spectrum + vehicle + Wk + a_wz over the window.
//!
//! `fast_pair` is the production path (two runs per iteration: one FFT for
//! both); `time_domain` is the reference path (FFT profile, exact recursion,
//! `Sos::filter_in_place`, window RMS, planned once), one run per iteration; `table_cell_1000` is a
//! 1000-run cell on one thread.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use crossride::calibrate::{plan_values, PassConfig, PassPlan, ReferencePlan};
use crossride::rng::Stream;
use crossride::road::{Crossing, Section};
use crossride::vehicle::QuarterCarParams;
use std::hint::black_box;

fn peer_case() -> PassConfig {
    let mut c = Crossing::paper(2);
    c.groove_depth_m = 0.025;
    PassConfig {
        section: Section::crossing(c, 5.0, 20.0),
        speed_mps: 30.0 / 3.6,
        fs_hz: 1000.0,
        params: QuarterCarParams::default(),
    }
}

fn bench(c: &mut Criterion) {
    let cfg = peer_case();
    let plan = PassPlan::new(&cfg).unwrap();
    let mut g = c.benchmark_group("montecarlo");
    g.throughput(Throughput::Elements(2));
    let mut sc = plan.scratch();
    let mut i = 0u64;
    g.bench_function("fast_pair", |b| {
        b.iter(|| {
            let mut s1 = Stream::new(1, i);
            let mut s2 = Stream::new(1, i + 1);
            i += 2;
            black_box(plan.awz_pair(&mut s1, &mut Some(&mut s2), &mut sc))
        })
    });
    g.throughput(Throughput::Elements(1));
    let reference = ReferencePlan::new(&cfg).unwrap();
    g.bench_function("time_domain", |b| {
        b.iter(|| {
            i += 1;
            black_box(reference.awz(&mut Stream::new(1, i), 0))
        })
    });
    g.throughput(Throughput::Elements(1000));
    g.sample_size(20);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    g.bench_function("table_cell_1000", |b| {
        b.iter(|| pool.install(|| black_box(plan_values(&plan, 1000, 7))))
    });
    g.throughput(Throughput::Elements(1));
    g.sample_size(20);
    g.bench_function("plan", |b| {
        b.iter(|| black_box(PassPlan::new(&cfg).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
