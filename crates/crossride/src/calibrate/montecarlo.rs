//! Monte Carlo a_wz of a simulated pass: many random roads over one section,
//! at one speed, each run with its own seeded stream.
//!
//! [`PassConfig`] names the section (crossing, bump or plain road with its
//! roughness k and lead-in), the speed and the vehicle; [`PassPlan::new`]
//! precomputes everything that does not change between runs, and
//! [`PassPlan::awz`] / [`monte_carlo`] execute. Run `i` of seed `s` draws its
//! phases from `Stream::new(s, i)`, and runs are paired (2i, 2i+1) in fixed
//! pairs, so the values do not depend on the thread count.
//!
//! **Two paths, one answer.** The reference path ([`awz_time_domain`]) does
//! what the paper describes, in the time domain: synthesise the Eq. 6 profile
//! over the lead-in and window, add the relief, run the exactly discretised
//! quarter car from static equilibrium, Wk-weight the whole record with
//! `comfort::Sos`, take the RMS over the window. The fast path
//! ([`PassPlan::awz`]) uses that the chain road → seat → Wk is linear and
//! time-invariant: Eq. 6 is a line spectrum periodic in L = lead + window, so
//! the *settled* response of the discrete recursion to it is, line by line,
//! `H(e^{jθ_m})·X_m` with H the exact transfer function of the same FOH
//! recursion and the same digital Wk sections. One inverse FFT per two runs
//! (real part one run, imaginary part the other) gives the weighted seat
//! acceleration; the relief's weighted response, the same every run, is
//! computed once in the time domain and added. The fast path is therefore the
//! reference path with an infinitely long lead-in; the tests check that the
//! two agree to 1e-6 once the reference's start-up transient has decayed.

use crate::comfort::{Sos, Weighting};
use crate::rng::Stream;
use crate::road::geometry::Section;
use crate::road::profile::{hermitian_spectrum, random_phase, random_phases, ProfileSpec};
use crate::road::RoadError;
use crate::stats::{summarize, Summary};
use crate::vehicle::ext_response::input_response;
use crate::vehicle::extended::{Extension, ModelSpec};
use crate::vehicle::{Discrete, QuarterCarParams, VehicleError};
use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::Fft;
use std::ops::Range;
use std::sync::Arc;

/// What can go wrong planning a pass.
#[derive(Debug, thiserror::Error)]
pub enum McError {
    /// The road section cannot be built.
    #[error(transparent)]
    Road(#[from] RoadError),
    /// The vehicle cannot be simulated.
    #[error(transparent)]
    Vehicle(#[from] VehicleError),
    /// A section with more samples than a run may hold.
    #[error("section of {samples} samples (lead-in + window at v/fs) exceeds {max}: shorten the lead-in or raise the speed")]
    TooLong {
        /// Samples the section needs.
        samples: usize,
        /// The limit.
        max: usize,
    },
    /// A nonlinear extension asked of the frequency-domain path.
    #[error("the {extension} extension is nonlinear: it has no frequency-domain Monte Carlo")]
    Nonlinear {
        /// The extension's name.
        extension: &'static str,
    },
    /// Speed or rate out of range.
    #[error(
        "speed {speed_mps} m/s at {fs_hz} Hz is unusable (speed 0.1–100 m/s, rate 10–100000 Hz)"
    )]
    BadSpeed {
        /// Speed given, m/s.
        speed_mps: f64,
        /// Sample rate given, Hz.
        fs_hz: f64,
    },
}

/// Most samples one run may have (memory: a few 16-byte buffers per thread).
pub const MAX_SAMPLES: usize = 2_000_000;

/// One Monte Carlo cell: a section driven at one speed.
#[derive(Clone, Debug, PartialEq)]
pub struct PassConfig {
    /// The road: roughness k, lead-in, window and relief.
    pub section: Section,
    /// Speed, m/s.
    pub speed_mps: f64,
    /// Sample rate, Hz (the paper: 1000, i.e. profile spacing v/1000).
    pub fs_hz: f64,
    /// The vehicle.
    pub params: QuarterCarParams,
}

impl PassConfig {
    /// Profile spacing v/fs, m.
    pub fn dx_m(&self) -> f64 {
        self.speed_mps / self.fs_hz
    }

    fn check(&self) -> Result<(), McError> {
        let speed_ok = (0.1..=100.0).contains(&self.speed_mps);
        let rate_ok = (10.0..=1e5).contains(&self.fs_hz);
        if !(speed_ok && rate_ok) {
            return Err(McError::BadSpeed {
                speed_mps: self.speed_mps,
                fs_hz: self.fs_hz,
            });
        }
        Ok(())
    }
}

/// Everything about a pass that is the same in every run.
#[derive(Clone)]
pub struct PassPlan {
    spec: ProfileSpec,
    window: Range<usize>,
    /// Line weights H(z_m)·A_m/2, m = 1..=M (m < N/2).
    lines: Vec<Complex64>,
    /// The Nyquist line's H·A (real), when M reaches N/2.
    nyquist: Option<f64>,
    /// Weighted seat response to the relief alone, over the window.
    relief_aw: Vec<f64>,
    /// Its mean square over the window.
    relief_power: f64,
    fft: Arc<dyn Fft<f64>>,
}

/// Scratch buffers of one worker.
pub struct Scratch {
    buf: Vec<Complex64>,
    fft: Vec<Complex64>,
}

impl PassPlan {
    /// Plan `cfg`: discretise the vehicle, design Wk, evaluate the chain's
    /// transfer function at every line, simulate the relief once.
    ///
    /// # Errors
    /// [`McError`] for unusable geometry, speed or vehicle parameters.
    pub fn new(cfg: &PassConfig) -> Result<PassPlan, McError> {
        Self::with_extension(cfg, &Extension::None)
    }

    /// Plan `cfg` with the base vehicle extended by the linear extension
    /// `ext` (its input transfer function multiplies the chain's, and the
    /// relief is run through the extended model).
    ///
    /// # Errors
    /// As [`PassPlan::new`]; [`McError::Nonlinear`] for an extension with no
    /// transfer function (use [`crate::calibrate::extended`]'s time-domain
    /// path).
    pub fn with_extension(cfg: &PassConfig, ext: &Extension) -> Result<PassPlan, McError> {
        cfg.check()?;
        let dx = cfg.dx_m();
        let spec = cfg.section.spec(dx)?;
        let n = spec.samples;
        if n > MAX_SAMPLES {
            return Err(McError::TooLong {
                samples: n,
                max: MAX_SAMPLES,
            });
        }
        let window = cfg.section.window_range(dx, n);
        let veh = Discrete::new(&cfg.params, 1.0 / cfg.fs_hz)?;
        let sos = wk_sos(cfg.fs_hz)?;
        let m_max = spec.harmonics();
        if input_response(ext, 0.0, dx).is_none() {
            return Err(McError::Nonlinear {
                extension: ext.name(),
            });
        }
        let chain = |m: usize| {
            let theta = std::f64::consts::TAU * m as f64 / n as f64;
            let g = input_response(ext, theta, dx).unwrap_or_default();
            g * veh.seat_response(theta) * sos.response(m as f64 * cfg.fs_hz / n as f64)
        };
        let mut lines = Vec::with_capacity(m_max);
        let mut nyquist = None;
        for m in 1..=m_max {
            if 2 * m == n {
                nyquist = Some(chain(m).re * spec.amplitude_m(m));
            } else {
                lines.push(chain(m) * (0.5 * spec.amplitude_m(m)));
            }
        }
        let relief = cfg.section.relief_heights(dx)?;
        let relief_aw = if relief.iter().any(|h| *h != 0.0) {
            let mut seat = Vec::new();
            if *ext == Extension::None {
                veh.run_seat(&relief, &mut seat);
            } else {
                let model = ModelSpec {
                    vehicle: cfg.params.clone(),
                    extension: ext.clone(),
                };
                seat = model
                    .simulate(&relief, 1.0 / cfg.fs_hz, cfg.speed_mps)?
                    .seat_acc_mps2;
            }
            sos.filter_in_place(&mut seat);
            seat[window.clone()].to_vec()
        } else {
            vec![0.0; window.len()]
        };
        let fft = crate::plans::inverse(n);
        let relief_power =
            relief_aw.iter().map(|d| d * d).sum::<f64>() / relief_aw.len().max(1) as f64;
        Ok(PassPlan {
            spec,
            window,
            lines,
            nyquist,
            relief_aw,
            relief_power,
            fft,
        })
    }

    /// The same pass on a road of roughness `k` instead: the line amplitudes
    /// scale by 2^(k − k_plan), the relief's response stays (cheap: no new
    /// transfer functions).
    pub fn with_k(&self, k: f64) -> PassPlan {
        let g = 2f64.powf(k - self.spec.k);
        let mut p = self.clone();
        p.spec.k = k;
        p.lines.iter_mut().for_each(|w| *w *= g);
        p.nyquist = p.nyquist.map(|v| v * g);
        p
    }

    /// Samples per run (lead-in + window).
    pub fn samples(&self) -> usize {
        self.spec.samples
    }

    /// Window sample range.
    pub fn window(&self) -> Range<usize> {
        self.window.clone()
    }

    /// Fresh scratch buffers for [`PassPlan::awz_pair`].
    pub fn scratch(&self) -> Scratch {
        Scratch {
            buf: vec![Complex64::new(0.0, 0.0); self.spec.samples],
            fft: vec![Complex64::new(0.0, 0.0); self.fft.get_inplace_scratch_len()],
        }
    }

    /// a_wz of one run drawing its phases from `stream`.
    pub fn awz(&self, stream: &mut Stream) -> f64 {
        let mut sc = self.scratch();
        let mut none = None;
        self.awz_pair(stream, &mut none, &mut sc).0
    }

    /// a_wz of two runs at once (one FFT); `b` may be `None`.
    pub fn awz_pair(
        &self,
        a: &mut Stream,
        b: &mut Option<&mut Stream>,
        sc: &mut Scratch,
    ) -> (f64, f64) {
        let (ma, mb) = self.moments_pair(a, b, sc);
        (ma.awz(1.0), mb.awz(1.0))
    }

    /// The window moments of two runs at once (one FFT); `b` may be `None`.
    pub fn moments_pair(
        &self,
        a: &mut Stream,
        b: &mut Option<&mut Stream>,
        sc: &mut Scratch,
    ) -> (Moments, Moments) {
        let n = self.spec.samples;
        let buf = &mut sc.buf;
        buf[0] = Complex64::new(0.0, 0.0);
        for (i, w) in self.lines.iter().enumerate() {
            let m = i + 1;
            let (ca, sa) = random_phase(a);
            let ya = *w * Complex64::new(ca, sa);
            let yb = match b {
                Some(s) => {
                    let (cb, sb) = random_phase(s);
                    *w * Complex64::new(cb, sb)
                }
                None => Complex64::new(0.0, 0.0),
            };
            // Z = Ya + j·Yb at m, conj(Ya) + j·conj(Yb) at N − m.
            buf[m] = Complex64::new(ya.re - yb.im, ya.im + yb.re);
            buf[n - m] = Complex64::new(ya.re + yb.im, -ya.im + yb.re);
        }
        if let Some(g) = self.nyquist {
            let (ca, _) = random_phase(a);
            let cb = b.as_mut().map_or(0.0, |s| random_phase(s).0);
            buf[n / 2] = Complex64::new(g * ca, g * cb);
        }
        self.fft.process_with_scratch(buf, &mut sc.fft);
        let (mut aa, mut ab, mut ba, mut bb) = (0.0, 0.0, 0.0, 0.0);
        for (z, r) in buf[self.window.clone()].iter().zip(&self.relief_aw) {
            aa += z.re * z.re;
            ab += z.re * r;
            ba += z.im * z.im;
            bb += z.im * r;
        }
        let len = self.window.len().max(1) as f64;
        let c = self.relief_power;
        (
            Moments {
                rough: aa / len,
                cross: ab / len,
                relief: c,
            },
            Moments {
                rough: ba / len,
                cross: bb / len,
                relief: c,
            },
        )
    }
}

/// Window moments of one run: with y the weighted roughness response and d
/// the weighted relief response, `rough` = ⟨y²⟩, `cross` = ⟨y·d⟩, `relief` =
/// ⟨d²⟩ over the window. Scaling the roughness by g (k → k + log2 g) gives
/// a_wz = √(g²·rough + 2g·cross + relief) exactly, so a search over k needs
/// no new runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Moments {
    /// ⟨y²⟩, (m/s²)².
    pub rough: f64,
    /// ⟨y·d⟩, (m/s²)².
    pub cross: f64,
    /// ⟨d²⟩, (m/s²)².
    pub relief: f64,
}

impl Moments {
    /// a_wz with the roughness scaled by `g`.
    pub fn awz(&self, g: f64) -> f64 {
        (g * g * self.rough + 2.0 * g * self.cross + self.relief)
            .max(0.0)
            .sqrt()
    }
}

/// Window moments of `runs` runs of a planned pass, run i from
/// `Stream::new(seed, i)` (thread-count independent, like [`plan_values`]).
pub fn plan_moments(plan: &PassPlan, runs: usize, seed: u64) -> Vec<Moments> {
    let pairs = runs.div_ceil(2);
    let out: Vec<(Moments, Moments)> = (0..pairs)
        .into_par_iter()
        .map_init(
            || plan.scratch(),
            |sc, p| {
                let i = 2 * p as u64;
                let mut a = Stream::new(seed, i);
                if 2 * p + 1 < runs {
                    let mut b = Stream::new(seed, i + 1);
                    plan.moments_pair(&mut a, &mut Some(&mut b), sc)
                } else {
                    plan.moments_pair(&mut a, &mut None, sc)
                }
            },
        )
        .collect();
    out.into_iter()
        .flat_map(|(a, b)| [a, b])
        .take(runs)
        .collect()
}

/// The Wk sections at `fs_hz` (comfort's default design).
fn wk_sos(fs_hz: f64) -> Result<Sos, McError> {
    Sos::try_design(&Weighting::wk(), fs_hz).map_err(|_| McError::BadSpeed {
        speed_mps: f64::NAN,
        fs_hz,
    })
}

/// a_wz of `runs` runs of `cfg`, run i from `Stream::new(seed, i)`, in run
/// order, on rayon's pool (the values do not depend on its size).
///
/// # Errors
/// As [`PassPlan::new`].
pub fn monte_carlo_values(cfg: &PassConfig, runs: usize, seed: u64) -> Result<Vec<f64>, McError> {
    let plan = PassPlan::new(cfg)?;
    Ok(plan_values(&plan, runs, seed))
}

/// The values of a planned pass; see [`monte_carlo_values`]. The a_wz of
/// each run is its window moments' a_wz, so this is [`plan_moments`] reduced.
pub fn plan_values(plan: &PassPlan, runs: usize, seed: u64) -> Vec<f64> {
    plan_moments(plan, runs, seed)
        .iter()
        .map(|m| m.awz(1.0))
        .collect()
}

/// Monte Carlo summary of `cfg`.
///
/// # Errors
/// As [`PassPlan::new`].
pub fn monte_carlo(cfg: &PassConfig, runs: usize, seed: u64) -> Result<Summary, McError> {
    Ok(summarize(&monte_carlo_values(cfg, runs, seed)?))
}

/// The reference path, planned: the paper's procedure in the time domain.
#[derive(Clone)]
pub struct ReferencePlan {
    spec: ProfileSpec,
    window: Range<usize>,
    relief: Vec<f64>,
    veh: Discrete,
    sos: Sos,
    fft: Arc<dyn Fft<f64>>,
}

impl ReferencePlan {
    /// Plan `cfg` for the time-domain path.
    ///
    /// # Errors
    /// As [`PassPlan::new`].
    pub fn new(cfg: &PassConfig) -> Result<ReferencePlan, McError> {
        cfg.check()?;
        let dx = cfg.dx_m();
        let spec = cfg.section.spec(dx)?;
        if spec.samples > MAX_SAMPLES {
            return Err(McError::TooLong {
                samples: spec.samples,
                max: MAX_SAMPLES,
            });
        }
        Ok(ReferencePlan {
            window: cfg.section.window_range(dx, spec.samples),
            relief: cfg.section.relief_heights(dx)?,
            veh: Discrete::new(&cfg.params, 1.0 / cfg.fs_hz)?,
            sos: wk_sos(cfg.fs_hz)?,
            fft: crate::plans::inverse(spec.samples),
            spec,
        })
    }

    /// The road of one run (phases from `stream`): `pre_samples` of the same
    /// periodic road, then the section with its relief, one height per
    /// sample.
    pub fn road(&self, stream: &mut Stream, pre_samples: usize) -> Vec<f64> {
        let n = self.spec.samples;
        let phases = random_phases(stream, self.spec.harmonics());
        let mut buf = hermitian_spectrum(&self.spec, &phases);
        self.fft.process(&mut buf);
        let pre = pre_samples;
        // Eq. 6 is periodic in L: x < 0 continues the same road.
        (0..pre + n)
            .map(|j| {
                let i = (j + n * (pre / n + 1) - pre) % n;
                buf[i].re + if j >= pre { self.relief[j - pre] } else { 0.0 }
            })
            .collect()
    }

    /// The window's samples within the section (add the pre-roll).
    pub fn window(&self) -> Range<usize> {
        self.window.clone()
    }

    /// The Wk weighting of the plan's rate.
    pub fn wk(&self) -> &Sos {
        &self.sos
    }

    /// One run: synthesise the profile (inverse FFT of Eq. 6's lines, phases
    /// from `stream`), add the relief, drive `pre_samples` of the same periodic
    /// road first, then the section, from static equilibrium; Wk-weight the
    /// whole record from zero state; RMS over the window.
    pub fn awz(&self, stream: &mut Stream, pre_samples: usize) -> f64 {
        let pre = pre_samples;
        let road = self.road(stream, pre);
        let mut seat = Vec::with_capacity(road.len());
        self.veh.run_seat(&road, &mut seat);
        self.sos.filter_in_place(&mut seat);
        let win = &seat[pre + self.window.start..pre + self.window.end];
        (win.iter().map(|v| v * v).sum::<f64>() / win.len().max(1) as f64).sqrt()
    }
}

/// The reference path: one run in the time domain, as the paper describes it,
/// with `pre_m` of the same (periodic) road driven before the section starts so
/// the start-up transient can die out. `pre_m = 0` starts at static
/// equilibrium at the start of the lead-in.
///
/// # Errors
/// As [`PassPlan::new`].
pub fn awz_time_domain(cfg: &PassConfig, stream: &mut Stream, pre_m: f64) -> Result<f64, McError> {
    let plan = ReferencePlan::new(cfg)?;
    let pre = (pre_m.max(0.0) / cfg.dx_m()).round() as usize;
    Ok(plan.awz(stream, pre))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::road::geometry::Crossing;

    fn cfg(speed_kmh: f64, depth_m: f64) -> PassConfig {
        let mut c = Crossing::paper(2);
        c.groove_depth_m = depth_m;
        PassConfig {
            section: Section::crossing(c, 5.0, 20.0),
            speed_mps: speed_kmh / 3.6,
            fs_hz: 1000.0,
            params: QuarterCarParams::default(),
        }
    }

    #[test]
    fn fast_path_equals_the_time_domain_reference() {
        for (kmh, depth) in [(30.0, 0.0), (47.0, 0.02), (10.0, 0.01)] {
            let c = cfg(kmh, depth);
            let plan = PassPlan::new(&c).unwrap();
            for run in 0..2 {
                let fast = plan.awz(&mut Stream::new(11, run));
                // 25 s of settling: e^{-1.8·25} leaves nothing.
                let slow =
                    awz_time_domain(&c, &mut Stream::new(11, run), 25.0 * c.speed_mps).unwrap();
                assert!(
                    (fast / slow - 1.0).abs() < 1e-6,
                    "{kmh} km/h: {fast} vs {slow}"
                );
            }
        }
    }

    #[test]
    fn pairs_equal_singles() {
        let c = cfg(30.0, 0.02);
        let v = monte_carlo_values(&c, 5, 3).unwrap();
        let plan = PassPlan::new(&c).unwrap();
        for (i, x) in v.iter().enumerate() {
            let single = plan.awz(&mut Stream::new(3, i as u64));
            assert!((x - single).abs() < 1e-12 * single, "{i}");
        }
    }
}
