//! a_w of one hour at 1000 Hz: the IIR on both channels (3.6 M samples each),
//! the FFT reference, and the band method. Data: seeded white noise, as in the
//! Python peer (`python3 /work/shared/peers/awz_peer.py --synthetic 3600`).
use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use crossride::comfort::{a_w, fft, metrics, Method, Sos, Weighting};
use crossride::rng::Stream;
use std::hint::black_box;

const FS: f64 = 1000.0;
const N: usize = 3_600_000;

fn channel(stream: u64) -> Vec<f64> {
    let mut s = Stream::new(1, stream);
    (0..N).map(|_| 9.81 + s.normal()).collect()
}

fn iir(c: &mut Criterion) {
    let (seat, floor) = (channel(0), channel(1));
    let sos = Sos::design(&Weighting::wk(), FS);
    let mut g = c.benchmark_group("iir_1h");
    g.sample_size(10);
    g.throughput(Throughput::Elements(2 * N as u64));
    // a_w of both channels: the filter fused with the sum of squares, read-only.
    g.bench_function("a_w_both_channels", |b| {
        b.iter(|| black_box(sos.mean_squares_settled(&[&seat, &floor])))
    });
    g.bench_function("both_channels_pair", |b| {
        b.iter_batched_ref(
            || (seat.clone(), floor.clone()),
            |(a, f)| {
                sos.filter_pair_settled(a, f);
                black_box((metrics::rms(a), metrics::rms(f)))
            },
            BatchSize::LargeInput,
        )
    });
    g.bench_function("both_channels_one_by_one", |b| {
        b.iter_batched_ref(
            || (seat.clone(), floor.clone()),
            |(a, f)| {
                let mut sa = crossride::comfort::SosState::settled(&sos, a[0]);
                sos.process(&mut sa, a);
                let mut sf = crossride::comfort::SosState::settled(&sos, f[0]);
                sos.process(&mut sf, f);
                black_box((metrics::rms(a), metrics::rms(f)))
            },
            BatchSize::LargeInput,
        )
    });
    g.finish();
}

fn fft_and_bands(c: &mut Criterion) {
    let (seat, floor) = (channel(0), channel(1));
    let wk = Weighting::wk();
    let mut g = c.benchmark_group("fft_1h");
    g.sample_size(10);
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("one_channel", |b| {
        b.iter(|| black_box(metrics::rms(&fft::weight_fft(&wk, &seat, FS))))
    });
    g.throughput(Throughput::Elements(2 * N as u64));
    g.bench_function("both_channels_pair", |b| {
        b.iter(|| {
            let (a, f) = fft::weight_fft_pair(&wk, &seat, &floor, FS);
            black_box((metrics::rms(&a), metrics::rms(&f)))
        })
    });
    g.throughput(Throughput::Elements(N as u64));
    g.bench_function("bands_one_channel", |b| {
        b.iter(|| black_box(a_w(&seat, FS, &wk, Method::Bands).unwrap()))
    });
    g.finish();
}

criterion_group!(benches, iir, fft_and_bands);
criterion_main!(benches);
