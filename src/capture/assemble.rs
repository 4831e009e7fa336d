//! [`Assembler`]: joins runs of samples read from either format into the
//! capture's [`Block`]s, finds dropouts and refuses time going backwards.
//!
//! A run continues the current block when its first stamp is exactly the text
//! a writer would give that sample (see [`Block`]); so joining never loses a
//! stamp, and CSV rows and MCAP blocks of the same samples assemble into the
//! same blocks.
use super::error::CaptureError;
use super::model::{Block, Defect, DefectKind, NumFormat};
use super::numfmt::{stamp_format, write_num};

/// A run of consecutive samples from one reader.
#[derive(Clone, Debug)]
pub struct Run<'a> {
    /// First stamp, s.
    pub t0_s: f64,
    /// First stamp's text.
    pub t0_text: &'a str,
    /// First stamp in units of 10^-decimals when plain fixed-point.
    pub t0_ticks: Option<i64>,
    /// Seat voltages.
    pub seat_v: &'a [f64],
    /// Floor voltages.
    pub floor_v: &'a [f64],
    /// How the seat voltages were written.
    pub seat_fmt: NumFormat,
    /// How the floor voltages were written.
    pub floor_fmt: NumFormat,
}

/// State of the block being filled.
struct Current {
    ticks0: Option<i64>,
    step_ticks: Option<i64>,
    stamp_fmt: NumFormat,
}

/// Builds blocks from runs.
pub struct Assembler {
    file: String,
    rate_hz: f64,
    /// Finished and current blocks, in time order.
    pub blocks: Vec<Block>,
    /// Dropouts found.
    pub defects: Vec<Defect>,
    cur: Option<Current>,
    reserve: usize,
}

/// Combine the format of joined samples: equal hints stay, others fall back
/// to the shortest text (values stay exact either way).
pub fn join_format(a: NumFormat, b: NumFormat) -> NumFormat {
    if a == b {
        a
    } else {
        NumFormat::Shortest
    }
}

impl Assembler {
    /// An assembler for samples at `rate_hz`, naming `file` in errors.
    pub fn new(file: &str, rate_hz: f64) -> Self {
        Assembler {
            file: file.to_string(),
            rate_hz,
            blocks: Vec::new(),
            defects: Vec::new(),
            cur: None,
            reserve: 0,
        }
    }

    /// Expect about `n` more samples (reserves space once, to keep the peak
    /// memory near the decoded size).
    pub fn expect_samples(&mut self, n: usize) {
        self.reserve = n;
    }

    /// Time of the last sample so far, s.
    pub fn last_t_s(&self) -> Option<f64> {
        let b = self.blocks.last()?;
        Some(b.t0_s + (b.len().saturating_sub(1)) as f64 / self.rate_hz)
    }

    /// Add a run; `position` names where it came from (`line 12`, `byte 400`).
    pub fn push(&mut self, run: &Run, position: &dyn Fn() -> String) -> Result<(), CaptureError> {
        if run.seat_v.is_empty() {
            return Ok(());
        }
        if self.continues(run) {
            let b = self.blocks.last_mut().expect("continues implies a block");
            b.seat_v.extend_from_slice(run.seat_v);
            b.floor_v.extend_from_slice(run.floor_v);
            b.seat_fmt = join_format(b.seat_fmt, run.seat_fmt);
            b.floor_fmt = join_format(b.floor_fmt, run.floor_fmt);
            return Ok(());
        }
        if let Some(last) = self.last_t_s() {
            let dt = run.t0_s - last;
            if dt.is_nan() || dt <= 0.0 {
                return Err(CaptureError::TimeBackwards {
                    file: self.file.clone(),
                    position: position(),
                    prev_s: last,
                    t_s: run.t0_s,
                });
            }
            let steps = dt * self.rate_hz;
            if steps > 1.5 {
                self.defects.push(Defect {
                    file: self.file.clone(),
                    position: position(),
                    kind: DefectKind::Dropout {
                        from_s: last,
                        to_s: run.t0_s,
                        missing: (steps.round() as u64).saturating_sub(1),
                    },
                });
            }
        }
        self.start_block(run);
        Ok(())
    }

    fn start_block(&mut self, run: &Run) {
        let stamp_fmt = stamp_format(run.t0_text);
        let step_ticks = match stamp_fmt {
            NumFormat::Fixed(d) => step_ticks(d, self.rate_hz),
            NumFormat::Shortest => None,
        };
        let cap = self.reserve.max(run.seat_v.len());
        self.reserve = 0;
        let mut seat_v = Vec::with_capacity(cap);
        let mut floor_v = Vec::with_capacity(cap);
        seat_v.extend_from_slice(run.seat_v);
        floor_v.extend_from_slice(run.floor_v);
        self.blocks.push(Block {
            t0_s: run.t0_s,
            t0_text: run.t0_text.to_string(),
            seat_v,
            floor_v,
            seat_fmt: run.seat_fmt,
            floor_fmt: run.floor_fmt,
        });
        self.cur = Some(Current {
            ticks0: run.t0_ticks,
            step_ticks,
            stamp_fmt,
        });
    }

    fn continues(&self, run: &Run) -> bool {
        let (Some(cur), Some(b)) = (&self.cur, self.blocks.last()) else {
            return false;
        };
        let n = b.len() as i64;
        if let (Some(t0), Some(step), Some(t)) = (cur.ticks0, cur.step_ticks, run.t0_ticks) {
            let same_dec = stamp_format(run.t0_text) == cur.stamp_fmt;
            return same_dec && n.checked_mul(step).and_then(|x| x.checked_add(t0)) == Some(t);
        }
        let mut want = Vec::with_capacity(24);
        write_num(
            &mut want,
            sample_time(b.t0_s, n as usize, self.rate_hz),
            cur.stamp_fmt,
        );
        want == run.t0_text.as_bytes()
    }

    /// The blocks and dropouts.
    pub fn finish(self) -> (Vec<Block>, Vec<Defect>) {
        (self.blocks, self.defects)
    }
}

/// Logger time of sample `i` of a block starting at `t0_s`.
pub fn sample_time(t0_s: f64, i: usize, rate_hz: f64) -> f64 {
    t0_s + i as f64 / rate_hz
}

/// Stamp increment per sample in units of 10^-d, when it is a whole number.
pub fn step_ticks(d: u8, rate_hz: f64) -> Option<i64> {
    if d > 18 || rate_hz.is_nan() || rate_hz <= 0.0 {
        return None;
    }
    let scale = 10f64.powi(i32::from(d));
    let step = scale / rate_hz;
    let r = step.round();
    (r >= 1.0 && (step - r).abs() < 1e-9 * r).then_some(r as i64)
}

/// Text of sample `i`'s stamp in block `b` (see [`Block`]).
pub fn stamp_text(out: &mut Vec<u8>, b: &Block, i: usize, rate_hz: f64) {
    if i == 0 && !b.t0_text.is_empty() {
        out.extend_from_slice(b.t0_text.as_bytes());
        return;
    }
    write_num(
        out,
        sample_time(b.t0_s, i, rate_hz),
        stamp_format(&b.t0_text),
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run<'a>(t: &'a str, s: &'a [f64]) -> Run<'a> {
        let p = super::super::numfmt::parse_number(t.as_bytes(), false).unwrap();
        Run {
            t0_s: p.value,
            t0_text: t,
            t0_ticks: p.ticks,
            seat_v: s,
            floor_v: s,
            seat_fmt: NumFormat::Fixed(5),
            floor_fmt: NumFormat::Fixed(5),
        }
    }

    #[test]
    fn joins_contiguous_and_marks_dropouts() {
        let mut a = Assembler::new("f", 1000.0);
        let v = [1.0, 2.0];
        a.push(&run("0.000", &v), &|| "l1".into()).unwrap();
        a.push(&run("0.002", &v), &|| "l2".into()).unwrap();
        a.push(&run("0.010", &v), &|| "l3".into()).unwrap();
        let (blocks, defects) = a.finish();
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[0].len(), 4);
        // last sample of block 0 at 0.003, next at 0.010: 6 samples missing
        assert_eq!(
            defects[0].kind,
            DefectKind::Dropout {
                from_s: 0.003,
                to_s: 0.010,
                missing: 6
            }
        );
    }

    #[test]
    fn refuses_time_backwards_and_repeats() {
        let mut a = Assembler::new("f", 1000.0);
        let v = [1.0, 2.0];
        a.push(&run("1.000", &v), &|| "l1".into()).unwrap();
        assert!(a.push(&run("1.001", &v), &|| "l2".into()).is_err());
    }

    #[test]
    fn odd_rates_join_by_text() {
        // 300 Hz with 3 decimals: steps of 3 or 4 ms as the text rounds.
        let mut a = Assembler::new("f", 300.0);
        let v = [1.0];
        for t in ["0.000", "0.003", "0.007", "0.010"] {
            a.push(&run(t, &v), &|| "l".into()).unwrap();
        }
        let (blocks, defects) = a.finish();
        assert_eq!((blocks.len(), defects.len()), (1, 0));
        let mut o = Vec::new();
        stamp_text(&mut o, &blocks[0], 2, 300.0);
        assert_eq!(o, b"0.007");
        assert_eq!(step_ticks(3, 1000.0), Some(1));
        assert_eq!(step_ticks(3, 300.0), None);
    }
}
