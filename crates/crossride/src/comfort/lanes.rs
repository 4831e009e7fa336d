//! The fast path of the IIR filter: four lanes at once. A long record is cut
//! into segments that run side by side in the four lanes of one vector
//! register (AVX2 + FMA when the CPU has them, detected at run time; plain
//! scalar code that the compiler vectorises for SSE2 otherwise). Every segment
//! but the first starts from zero state; its true initial state is the final
//! state of the segment before it, and by linearity the difference is the
//! filter's free response from that state, which is added to the segment's
//! first [`Sos::settle_samples`] outputs. That free response decays below
//! 10⁻¹⁷ of the state within those samples, so the result equals the
//! sequential filter to rounding (the tests compare them). [`filter_lanes`] and
//! [`sum_squares_lanes`] compute what the planner ([`super::plan`]) gives them.
use super::sos::{Section, Sos, SosState};

/// How records run in the four lanes: `per` segments of `seg` samples each
/// (the rest of a record, after `per · seg`, runs sequentially). The planner
/// ([`super::plan::lane_split`]) decides it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct LaneSplit {
    /// Segments per record: 4 (one record), 2 (two) or 1 (four).
    pub per: usize,
    /// Samples per segment.
    pub seg: usize,
}

/// Filter each record in place from its state, leaving its final state in
/// it, as `split` cuts them.
pub(crate) fn filter_lanes(
    sos: &Sos,
    records: &mut [(&mut [f64], &mut SosState)],
    split: LaneSplit,
) {
    let LaneSplit { per, seg } = split;
    debug_assert_eq!(records.len() * per, 4);
    let m = sos.settle_samples();
    let n = sos.sections.len();
    // Lane l = record l / per, segment l % per; first segments start from the
    // record's state, the others from zero.
    let mut z = [[[0.0f64; 4]; 2]; 4];
    for l in (0..4).step_by(per) {
        for (k, zk) in records[l / per].1.z.iter().enumerate() {
            z[k][0][l] = zk[0];
            z[k][1][l] = zk[1];
        }
    }
    {
        let mut slices: Vec<&mut [f64]> = Vec::with_capacity(4);
        for (x, _) in records.iter_mut() {
            let mut rest: &mut [f64] = &mut x[..seg * per];
            for _ in 0..per {
                let (a, b) = std::mem::take(&mut rest).split_at_mut(seg);
                slices.push(a);
                rest = b;
            }
        }
        let arr: [&mut [f64]; 4] = slices.try_into().unwrap_or_else(|_| unreachable!());
        let mut c = [[0.0; 5]; 4];
        c[..n].copy_from_slice(&sos.sections);
        match n {
            1 => run_lanes::<1>(&c, &mut z, arr),
            2 => run_lanes::<2>(&c, &mut z, arr),
            3 => run_lanes::<3>(&c, &mut z, arr),
            _ => run_lanes::<4>(&c, &mut z, arr),
        }
    }
    let lane_state = |l: usize| SosState {
        z: (0..n).map(|k| [z[k][0][l], z[k][1][l]]).collect(),
    };
    for (r, (x, st)) in records.iter_mut().enumerate() {
        for s in 1..per {
            let start = s * seg;
            let free_len = m.min(seg);
            let mut free = vec![0.0; free_len];
            let mut from = lane_state(r * per + s - 1);
            sos.process_sequential(&mut from, &mut free);
            for (v, f) in x[start..start + free_len].iter_mut().zip(&free) {
                *v += f;
            }
        }
        **st = lane_state(r * per + per - 1);
        let tail_from = seg * per;
        sos.process_sequential(st, &mut x[tail_from..]);
    }
}

#[inline(always)]
fn madd<const FMA: bool>(a: f64, b: f64, c: f64) -> f64 {
    if FMA {
        a.mul_add(b, c)
    } else {
        a * b + c
    }
}

#[inline(always)]
fn lanes_body<const N: usize, const FMA: bool>(
    c: &[Section; 4],
    z: &mut [[[f64; 4]; 2]; 4],
    x: [&mut [f64]; 4],
) {
    let [x0, x1, x2, x3] = x;
    let len = x0.len().min(x1.len()).min(x2.len()).min(x3.len());
    let (x0, x1, x2, x3) = (
        &mut x0[..len],
        &mut x1[..len],
        &mut x2[..len],
        &mut x3[..len],
    );
    let mut zz: [[[f64; 4]; 2]; N] = std::array::from_fn(|k| z[k]);
    for i in 0..len {
        let u = cascade::<N, FMA>(c, &mut zz, [x0[i], x1[i], x2[i], x3[i]]);
        x0[i] = u[0];
        x1[i] = u[1];
        x2[i] = u[2];
        x3[i] = u[3];
    }
    z[..N].copy_from_slice(&zz);
}

/// Like [`lanes_body`] but read-only: returns each lane's Σ y² instead of
/// writing y (half the memory traffic; what a_w needs).
#[inline(always)]
fn lanes_sumsq_body<const N: usize, const FMA: bool>(
    c: &[Section; 4],
    z: &mut [[[f64; 4]; 2]; 4],
    x: [&[f64]; 4],
) -> [f64; 4] {
    let [x0, x1, x2, x3] = x;
    let len = x0.len().min(x1.len()).min(x2.len()).min(x3.len());
    let (x0, x1, x2, x3) = (&x0[..len], &x1[..len], &x2[..len], &x3[..len]);
    let mut zz: [[[f64; 4]; 2]; N] = std::array::from_fn(|k| z[k]);
    let mut acc = [0.0f64; 4];
    for i in 0..len {
        let u = cascade::<N, FMA>(c, &mut zz, [x0[i], x1[i], x2[i], x3[i]]);
        for l in 0..4 {
            acc[l] = madd::<FMA>(u[l], u[l], acc[l]);
        }
    }
    z[..N].copy_from_slice(&zz);
    acc
}

#[inline(always)]
fn cascade<const N: usize, const FMA: bool>(
    c: &[Section; 4],
    zz: &mut [[[f64; 4]; 2]; N],
    mut u: [f64; 4],
) -> [f64; 4] {
    {
        for k in 0..N {
            let [b0, b1, b2, a1, a2] = c[k];
            let mut y = [0.0; 4];
            for l in 0..4 {
                y[l] = madd::<FMA>(b0, u[l], zz[k][0][l]);
                let t = madd::<FMA>(b1, u[l], zz[k][1][l]);
                zz[k][0][l] = madd::<FMA>(-a1, y[l], t);
                zz[k][1][l] = madd::<FMA>(-a2, y[l], b2 * u[l]);
            }
            u = y;
        }
    }
    u
}

fn run_lanes<const N: usize>(c: &[Section; 4], z: &mut [[[f64; 4]; 2]; 4], x: [&mut [f64]; 4]) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been found to support AVX2 and FMA.
        unsafe { run_lanes_avx2::<N>(c, z, x) };
        return;
    }
    lanes_body::<N, false>(c, z, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_lanes_avx2<const N: usize>(
    c: &[Section; 4],
    z: &mut [[[f64; 4]; 2]; 4],
    x: [&mut [f64]; 4],
) {
    lanes_body::<N, true>(c, z, x)
}

fn run_lanes_sumsq<const N: usize>(
    c: &[Section; 4],
    z: &mut [[[f64; 4]; 2]; 4],
    x: [&[f64]; 4],
) -> [f64; 4] {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been found to support AVX2 and FMA.
        return unsafe { run_lanes_sumsq_avx2::<N>(c, z, x) };
    }
    lanes_sumsq_body::<N, false>(c, z, x)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn run_lanes_sumsq_avx2<const N: usize>(
    c: &[Section; 4],
    z: &mut [[[f64; 4]; 2]; 4],
    x: [&[f64]; 4],
) -> [f64; 4] {
    lanes_sumsq_body::<N, true>(c, z, x)
}

/// Σ y² of each record filtered from its state (records of 1, 2 or 4), without
/// writing the filtered signal: the lanes run read-only except over each
/// segment's first `settle_samples`, which go to scratch so the free-response
/// correction can be added before squaring; `split` must give segments of
/// at least `settle_samples` ([`super::plan::lane_split`] sees to it).
pub(crate) fn sum_squares_lanes(
    sos: &Sos,
    records: &[(&[f64], SosState)],
    split: LaneSplit,
) -> Vec<f64> {
    let LaneSplit { per, seg } = split;
    debug_assert_eq!(records.len() * per, 4);
    let n = sos.sections.len();
    let m = sos.settle_samples();
    debug_assert!(seg >= m);
    let mut c = [[0.0; 5]; 4];
    c[..n].copy_from_slice(&sos.sections);
    let mut z = [[[0.0f64; 4]; 2]; 4];
    for l in (0..4).step_by(per) {
        for (k, zk) in records[l / per].1.z.iter().enumerate() {
            z[k][0][l] = zk[0];
            z[k][1][l] = zk[1];
        }
    }
    let lane_slice = |l: usize| {
        let (x, _) = &records[l / per];
        let s = (l % per) * seg;
        &x[s..s + seg]
    };
    // Phase 1: the first m samples of every segment, written to scratch.
    let mut scratch: Vec<Vec<f64>> = (0..4).map(|l| lane_slice(l)[..m].to_vec()).collect();
    {
        let [a, b, cc, d] = &mut scratch[..] else {
            unreachable!()
        };
        let arr = [&mut a[..], &mut b[..], &mut cc[..], &mut d[..]];
        match n {
            1 => run_lanes::<1>(&c, &mut z, arr),
            2 => run_lanes::<2>(&c, &mut z, arr),
            3 => run_lanes::<3>(&c, &mut z, arr),
            _ => run_lanes::<4>(&c, &mut z, arr),
        }
    }
    // Phase 2: the rest, read-only.
    let rest: [&[f64]; 4] = std::array::from_fn(|l| &lane_slice(l)[m..]);
    let acc = match n {
        1 => run_lanes_sumsq::<1>(&c, &mut z, rest),
        2 => run_lanes_sumsq::<2>(&c, &mut z, rest),
        3 => run_lanes_sumsq::<3>(&c, &mut z, rest),
        _ => run_lanes_sumsq::<4>(&c, &mut z, rest),
    };
    let lane_state = |l: usize| SosState {
        z: (0..n).map(|k| [z[k][0][l], z[k][1][l]]).collect(),
    };
    let mut out = Vec::with_capacity(records.len());
    for (r, (x, _)) in records.iter().enumerate() {
        let mut total = 0.0;
        for s in 0..per {
            let l = r * per + s;
            if s > 0 {
                let mut free = vec![0.0; m];
                sos.process_sequential(&mut lane_state(l - 1), &mut free);
                for (v, f) in scratch[l].iter_mut().zip(&free) {
                    *v += f;
                }
            }
            total += scratch[l].iter().map(|v| v * v).sum::<f64>() + acc[l];
        }
        let mut st = lane_state(r * per + per - 1);
        let mut tail = x[seg * per..].to_vec();
        sos.process_sequential(&mut st, &mut tail);
        total += tail.iter().map(|v| v * v).sum::<f64>();
        out.push(total);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::comfort::Weighting;
    use crate::rng::Stream;

    fn signal(n: usize, seed: u64) -> Vec<f64> {
        let mut s = Stream::new(seed, 7);
        (0..n).map(|_| 9.81 + s.normal()).collect()
    }

    #[test]
    fn lanes_equal_the_sequential_recursion() {
        for (w, fs) in [(Weighting::wk(), 1000.0), (Weighting::wd(), 250.0)] {
            let sos = Sos::design(&w, fs);
            // Long enough for one record in four lanes (the old test's 8·m
            // left one record on the sequential path and tested only pairs).
            let n = 16 * sos.settle_samples() + 12_345;
            let x = signal(n, 1);
            let mut want = x.clone();
            let mut st_want = SosState::settled(&sos, x[0]);
            sos.process_sequential(&mut st_want, &mut want);
            let mut got = x.clone();
            let mut st = SosState::settled(&sos, x[0]);
            let split = super::super::plan::lane_split(&sos, &[got.len()], 1)
                .expect("one record long enough for four lanes");
            filter_lanes(&sos, &mut [(&mut got, &mut st)], split);
            let scale = want.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let err = want
                .iter()
                .zip(&got)
                .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            assert!(err < 1e-10 * scale, "{}: {err}", w.name);
            // The final state to the same rounding as the output (the lanes
            // sum in another order; the state is of the signal's size).
            for (a, b) in st.z.iter().zip(&st_want.z) {
                assert!(
                    (a[0] - b[0]).abs() < 1e-10 * scale && (a[1] - b[1]).abs() < 1e-10 * scale,
                    "{}: state {a:?} vs {b:?}",
                    w.name
                );
            }
            // Two records at once, and the read-only sum of squares.
            let y = signal(n, 2);
            let (mut a, mut b) = (x.clone(), y.clone());
            sos.filter_pair_settled(&mut a, &mut b);
            let wy = sos.sosfilt_settled(&y);
            let err = wy
                .iter()
                .zip(&b)
                .fold(0.0f64, |m, (p, q)| m.max((p - q).abs()));
            assert!(err < 1e-10 * scale, "{}: pair {err}", w.name);
            let ms = sos.mean_squares_settled(&[&x, &y]);
            let direct = |v: &[f64]| v.iter().map(|q| q * q).sum::<f64>() / v.len() as f64;
            assert!((ms[0] / direct(&want) - 1.0).abs() < 1e-12);
            assert!((ms[1] / direct(&wy) - 1.0).abs() < 1e-12);
        }
    }
}
