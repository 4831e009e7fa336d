//! [`Assembler`]: joins runs of samples read from either format into the
//! capture's [`Block`]s, finds dropouts, and keeps out of the blocks what
//! cannot be on the logger's timeline (stamps that go back or jump
//! implausibly), as entries of the damage ledger. Damage the readers find
//! between runs is charged the samples missing around it.
//!
//! A run continues the current block when its first stamp is exactly the text
//! a writer would give that sample (see [`Block`]); so joining never loses a
//! stamp, and CSV rows and MCAP blocks of the same samples assemble into the
//! same blocks.
use super::damage::{quote, DamageCause, DamageEntry, Loss};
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

/// Where a run came from in the file, for the ledger and for messages.
#[derive(Clone, Debug, Default)]
pub struct Place {
    /// `line 12`, `chunk at byte 400, message 7`.
    pub position: String,
    /// Lines of the run (CSV), inclusive.
    pub lines: Option<[u64; 2]>,
    /// Bytes of the record the run came from (MCAP), `[start, end)`.
    pub bytes: Option<[u64; 2]>,
}

/// State of the block being filled.
#[derive(Clone, Copy)]
struct Current {
    ticks0: Option<i64>,
    step_ticks: Option<i64>,
    stamp_fmt: NumFormat,
    /// How far the block's stamps lie behind the slot it was given on the
    /// timeline before it, s: a stamp half a step off (0.0275 between
    /// 0.027 and 0.028) takes one slot, and the next run must be judged
    /// from that slot, or a sample is both repeated and missing.
    late_s: f64,
}

/// Steps between two stamps are judged with this slack, so that a stamp
/// exactly half a step off is read the same way whatever its rounding.
const TIE_STEPS: f64 = 1e-6;

/// A block whose stamp lies at least this far (in steps) off its slot keeps
/// the offset for the next judgement; smaller offsets are jitter or clock
/// drift and must not add up from block to block.
const LATE_STEPS: f64 = 0.4;

/// The last block was opened by a jump forward in time; if the next run
/// steps back between the jump's two sides, the jump was a bad stamp.
struct Jump {
    /// Time of the last sample before the jump (None: the block is the first).
    before_s: Option<f64>,
    /// Index of the dropout defect the jump made, if any.
    defect: Option<usize>,
    /// The ledger entries the jump's gap was charged to (and what each
    /// dropped itself).
    entries: Vec<(usize, Option<u64>)>,
    /// The state of the block before the jump, to continue it again.
    prev: Option<Current>,
    /// Where the jumped block came from.
    place: Place,
}

/// A ledger entry still waiting for the samples it cost: the next run's
/// stamps tell how many are missing.
struct Pending {
    entry: usize,
    /// Samples the reader dropped itself (a bad row, a block with a bad
    /// stamp), the cost when nothing follows.
    own: Option<u64>,
}

/// Latest plausible stamp, s (116 days): later ones are damage, not data.
pub const MAX_T_S: f64 = 1e7;

/// Largest plausible jump forward between two samples, s: a logger that
/// stops for a day has made two captures, not a dropout.
pub const MAX_GAP_S: f64 = 86_400.0;

/// Builds blocks from runs.
pub struct Assembler {
    file: String,
    rate_hz: f64,
    /// Finished and current blocks, in time order.
    pub blocks: Vec<Block>,
    /// Dropouts found.
    pub defects: Vec<Defect>,
    /// The damage ledger so far.
    pub damage: Vec<DamageEntry>,
    pending: Vec<Pending>,
    jump: Option<Jump>,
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
            damage: Vec::new(),
            pending: Vec::new(),
            jump: None,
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

    /// Record damage found at this point of the file (in file order with the
    /// runs). When `may_hold_samples`, the samples missing between the runs
    /// on either side of it are its cost, not a dropout of the logger;
    /// `own` is what the reader itself dropped, the cost if no run follows.
    pub fn damage(&mut self, entry: DamageEntry, may_hold_samples: bool, own: Option<u64>) {
        let i = self.damage.len();
        self.damage.push(entry);
        if may_hold_samples {
            self.pending.push(Pending { entry: i, own });
        }
    }

    /// Add a run; `at` says where it came from (`line 12`, `byte 400`).
    /// A run that is not plausible in time becomes a ledger entry.
    pub fn push(&mut self, run: &Run, at: &dyn Fn() -> Place) {
        if run.seat_v.is_empty() {
            return;
        }
        let n = run.seat_v.len();
        let dt_s = 1.0 / self.rate_hz;
        let span = |t0: f64| [t0, t0 + (n - 1) as f64 * dt_s];
        if !run.t0_s.is_finite() || run.t0_s < 0.0 || run.t0_s > MAX_T_S {
            let detail = format!("stamp t_s={} is not a logger time", quote(run.t0_text, 80));
            self.drop_run(DamageCause::BadStamp, detail, None, n, at);
            return;
        }
        if self.continues(run) {
            let b = self.blocks.last_mut().expect("continues implies a block");
            b.seat_v.extend_from_slice(run.seat_v);
            b.floor_v.extend_from_slice(run.floor_v);
            b.seat_fmt = join_format(b.seat_fmt, run.seat_fmt);
            b.floor_fmt = join_format(b.floor_fmt, run.floor_fmt);
            self.jump = None;
            self.settle_pending(None);
            return;
        }
        let Some(last) = self.last_t_s() else {
            // Damage before the first sample: the logger's clock starts at
            // 0, so at most the samples before this one are missing.
            let before = (run.t0_s * self.rate_hz).round() as u64;
            if let (Some(p), true) = (self.pending.first(), before > 0) {
                let e = &mut self.damage[p.entry];
                e.samples_lost = Loss::AtMost(before);
                e.t_s = Some(union(e.t_s, [0.0, run.t0_s - dt_s]));
                self.pending.remove(0);
            }
            self.start_block(run);
            self.jump = Some(Jump {
                before_s: None,
                defect: None,
                entries: Vec::new(),
                prev: None,
                place: at(),
            });
            self.settle_pending(None);
            return;
        };
        // the last sample's slot, where the next one is expected from
        let late_s = self.cur.map_or(0.0, |c| c.late_s);
        let last_slot = last - late_s;
        let dt = run.t0_s - last_slot;
        if dt * self.rate_hz <= 0.5 + TIE_STEPS {
            if self.retract_jump(run.t0_s) {
                return self.push(run, at);
            }
            // The samples at or before the last one are dropped; a later
            // part of the run continues the timeline.
            // at least one sample, so the rest moves on
            let k = (((last_slot - run.t0_s) * self.rate_hz + 0.5 - TIE_STEPS).ceil() as usize)
                .clamp(1, n);
            let cause = if dt.abs() < 0.5 * dt_s {
                DamageCause::RepeatedStamp
            } else {
                DamageCause::TimeBackwards
            };
            let detail = format!(
                "t_s={} after t_s={last}: {k} sample(s) dropped",
                quote(run.t0_text, 80)
            );
            self.drop_run(cause, detail, Some(span(run.t0_s)), k, at);
            if k < n {
                let rest = sub_run(run, k, self.rate_hz);
                self.push(&rest.as_run(run), at);
            }
            return;
        }
        if dt > MAX_GAP_S {
            let detail = format!(
                "t_s={} jumps {dt:.0} s past the last sample",
                quote(run.t0_text, 80)
            );
            self.drop_run(DamageCause::BadStamp, detail, Some(span(run.t0_s)), n, at);
            return;
        }
        let steps = dt * self.rate_hz;
        let slots = if steps > 1.5 + TIE_STEPS {
            (steps - TIE_STEPS).round()
        } else {
            1.0
        };
        let off = steps - slots;
        let mut jump = Jump {
            before_s: Some(last),
            defect: None,
            entries: Vec::new(),
            prev: self.cur,
            place: at(),
        };
        if slots > 1.0 {
            let missing = slots as u64 - 1;
            let gap = [last + dt_s, run.t0_s - dt_s];
            if !self.pending.is_empty() {
                jump.entries = self.charge_gap(missing, gap);
            } else {
                jump.defect = Some(self.defects.len());
                self.defects.push(Defect {
                    file: self.file.clone(),
                    position: at().position,
                    kind: DefectKind::Dropout {
                        from_s: last,
                        to_s: run.t0_s,
                        missing,
                    },
                });
            }
        }
        self.settle_pending(None);
        self.start_block(run);
        if off.abs() >= LATE_STEPS {
            if let Some(c) = &mut self.cur {
                c.late_s = off * dt_s;
            }
        }
        self.jump = Some(jump);
    }

    /// Charge the `missing` samples of a gap to the pending entries, in file
    /// order: each takes what it dropped itself (a bad row: one), the last
    /// takes the rest, and each its part of the gap's time. Returns what was
    /// charged, to undo if the gap turns out to be a bad stamp's.
    fn charge_gap(&mut self, missing: u64, gap_s: [f64; 2]) -> Vec<(usize, Option<u64>)> {
        let dt_s = 1.0 / self.rate_hz;
        let pending = std::mem::take(&mut self.pending);
        let n = pending.len();
        let mut off = 0u64;
        let mut charged = Vec::with_capacity(n);
        for (i, p) in pending.into_iter().enumerate() {
            let left = missing - off;
            let take = if i + 1 == n {
                left
            } else {
                p.own.unwrap_or(0).min(left)
            };
            let e = &mut self.damage[p.entry];
            e.samples_lost = Loss::Exact(take);
            if take > 0 {
                let part = [
                    gap_s[0] + off as f64 * dt_s,
                    gap_s[0] + (off + take - 1) as f64 * dt_s,
                ];
                // a stamp that was wrong says nothing of where its samples
                // were: the gap they leave does
                let stamp = matches!(
                    e.cause,
                    DamageCause::BadStamp | DamageCause::TimeBackwards | DamageCause::RepeatedStamp
                );
                e.t_s = Some(if stamp { part } else { union(e.t_s, part) });
            }
            off += take;
            charged.push((p.entry, p.own));
        }
        charged
    }

    /// Drop a run (or its first `k` samples) into the ledger.
    fn drop_run(
        &mut self,
        cause: DamageCause,
        detail: String,
        t_s: Option<[f64; 2]>,
        k: usize,
        at: &dyn Fn() -> Place,
    ) {
        let p = at();
        let mut e = DamageEntry::new(cause, &self.file, detail);
        e.lines = p.lines.map(|[a, b]| [a, b.min(a + k as u64 - 1)]);
        e.bytes = p.bytes;
        e.t_s = t_s.filter(|[a, b]| a.is_finite() && b.is_finite());
        self.damage(e, true, Some(k as u64));
    }

    /// The last block was opened by a jump and `t0_s` lies between the
    /// jump's two sides: the jump was a bad stamp. Take its block back into
    /// the ledger and undo what the jump reported.
    fn retract_jump(&mut self, t0_s: f64) -> bool {
        let Some(j) = &self.jump else {
            return false;
        };
        let Some(b) = self.blocks.last() else {
            return false;
        };
        if t0_s >= b.t0_s || j.before_s.is_some_and(|before| t0_s <= before) {
            return false;
        }
        let j = self.jump.take().expect("checked");
        let b = self.blocks.pop().expect("checked");
        if let Some(d) = j.defect {
            self.defects.remove(d);
        }
        let n = b.len();
        let detail = format!(
            "stamp t_s={} out of line with the samples around it: {n} sample(s) dropped",
            quote(&b.t0_text, 80)
        );
        let mut e = DamageEntry::new(DamageCause::BadStamp, &self.file, detail);
        e.t_s = Some([b.t0_s, b.t0_s + (n - 1) as f64 / self.rate_hz]);
        e.lines = j.place.lines;
        e.bytes = j.place.bytes;
        // the gap the jump was charged to is open again
        for (k, (i, own)) in j.entries.into_iter().enumerate() {
            self.damage[i].samples_lost = Loss::Exact(0);
            self.pending.insert(k, Pending { entry: i, own });
        }
        self.damage(e, true, Some(n as u64));
        self.cur = j.prev;
        true
    }

    /// Pending damage followed directly by samples cost nothing (or, at the
    /// end, what the reader dropped itself).
    fn settle_pending(&mut self, at_end: Option<()>) {
        for p in std::mem::take(&mut self.pending) {
            let e = &mut self.damage[p.entry];
            if at_end.is_some() {
                if let Some(own) = p.own {
                    e.samples_lost = Loss::Exact(own);
                }
            } else {
                e.samples_lost = Loss::Exact(0);
            }
        }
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
        super::series::advise_huge_pages(&mut seat_v);
        super::series::advise_huge_pages(&mut floor_v);
        seat_v.extend_from_slice(run.seat_v);
        floor_v.extend_from_slice(run.floor_v);
        self.blocks.push(Block {
            t0_s: run.t0_s,
            first_index: 0,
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
            late_s: 0.0,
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

    /// The blocks, the dropouts and the damage ledger. Damage that no run
    /// followed keeps the cost the reader gave it (or what it dropped).
    pub fn finish(mut self) -> (Vec<Block>, Vec<Defect>, Vec<DamageEntry>) {
        self.settle_pending(Some(()));
        (self.blocks, self.defects, self.damage)
    }
}

fn union(a: Option<[f64; 2]>, b: [f64; 2]) -> [f64; 2] {
    match a {
        Some([x, y]) => [x.min(b[0]), y.max(b[1])],
        None => b,
    }
}

/// The part of a run from sample `k` on, with its stamp text written as a
/// writer would write that sample's stamp.
struct SubRun {
    t0_s: f64,
    t0_text: String,
    t0_ticks: Option<i64>,
    k: usize,
}

fn sub_run(run: &Run, k: usize, rate_hz: f64) -> SubRun {
    let fmt = stamp_format(run.t0_text);
    let t0_s = sample_time(run.t0_s, k, rate_hz);
    let mut text = Vec::new();
    write_num(&mut text, t0_s, fmt);
    let ticks = match fmt {
        NumFormat::Fixed(d) => step_ticks(d, rate_hz)
            .and_then(|st| run.t0_ticks?.checked_add(st.checked_mul(k as i64)?)),
        NumFormat::Shortest => None,
    };
    SubRun {
        t0_s,
        t0_text: String::from_utf8_lossy(&text).into_owned(),
        t0_ticks: ticks,
        k,
    }
}

impl SubRun {
    fn as_run<'a>(&'a self, run: &Run<'a>) -> Run<'a> {
        Run {
            t0_s: self.t0_s,
            t0_text: &self.t0_text,
            t0_ticks: self.t0_ticks,
            seat_v: &run.seat_v[self.k..],
            floor_v: &run.floor_v[self.k..],
            seat_fmt: run.seat_fmt,
            floor_fmt: run.floor_fmt,
        }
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

    fn at() -> Place {
        Place {
            position: "here".into(),
            ..Default::default()
        }
    }

    /// Stamps half a step off the grid, either side and in a gap: each
    /// sample takes one slot, so nothing is both repeated and missing.
    #[test]
    fn half_step_stamps_take_one_slot() {
        let one = [1.0];
        for stamps in [
            &["0.025", "0.026", "0.0275", "0.028", "0.029"][..],
            &["0.025", "0.026", "0.0265", "0.028", "0.029"][..],
            &["0.025", "0.026", "0.0285", "0.030", "0.031"][..],
        ] {
            let mut a = Assembler::new("f", 1000.0);
            for t in stamps {
                a.push(&run(t, &one), &at);
            }
            let (blocks, defects, damage) = a.finish();
            let samples: usize = blocks.iter().map(Block::len).sum();
            let lost: u64 = damage.iter().filter_map(|d| d.samples_lost.exact()).sum();
            let missing: u64 = defects
                .iter()
                .map(|d| match d.kind {
                    DefectKind::Dropout { missing, .. } => missing,
                    _ => 0,
                })
                .sum();
            // every row is kept or charged, and the slots from the first
            // stamp to the last hold a sample, a charged row or a dropout
            let span_ms: f64 = stamps[stamps.len() - 1].parse::<f64>().unwrap() * 1e3
                - stamps[0].parse::<f64>().unwrap() * 1e3;
            let slots = span_ms.round() as u64 + 1;
            assert_eq!(
                samples as u64 + lost,
                stamps.len() as u64,
                "{stamps:?}: {damage:?}"
            );
            assert_eq!(
                samples as u64 + lost + missing,
                slots,
                "{stamps:?}: {defects:?}"
            );
        }
    }

    #[test]
    fn joins_contiguous_and_marks_dropouts() {
        let mut a = Assembler::new("f", 1000.0);
        let v = [1.0, 2.0];
        a.push(&run("0.000", &v), &at);
        a.push(&run("0.002", &v), &at);
        a.push(&run("0.010", &v), &at);
        let (blocks, defects, damage) = a.finish();
        assert_eq!(blocks.len(), 2);
        assert_eq!(blocks[0].len(), 4);
        assert!(damage.is_empty());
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
    fn a_repeated_sample_is_dropped_and_costs_nothing() {
        let mut a = Assembler::new("f", 1000.0);
        a.push(&run("1.000", &[1.0, 2.0]), &at);
        // repeats 1.001, then continues with 1.002 and 1.003
        a.push(&run("1.001", &[2.0, 3.0, 4.0]), &at);
        let (blocks, defects, damage) = a.finish();
        assert_eq!(blocks.len(), 1);
        assert_eq!(blocks[0].seat_v, vec![1.0, 2.0, 3.0, 4.0]);
        assert!(defects.is_empty());
        assert_eq!(damage.len(), 1);
        assert_eq!(damage[0].cause, DamageCause::RepeatedStamp);
        assert_eq!(damage[0].samples_lost, Loss::Exact(0));
    }

    #[test]
    fn a_stamp_out_of_line_is_taken_back_and_charged_its_gap() {
        // 0.000 0.001 | 0.052 (a digit changed from 0.002) | 0.003 0.004
        let mut a = Assembler::new("f", 1000.0);
        a.push(&run("0.000", &[1.0, 2.0]), &at);
        a.push(&run("0.052", &[3.0]), &at);
        a.push(&run("0.003", &[4.0, 5.0]), &at);
        let (blocks, defects, damage) = a.finish();
        assert!(defects.is_empty(), "{defects:?}");
        assert_eq!(blocks.len(), 2);
        assert_eq!(damage.len(), 1);
        assert_eq!(damage[0].cause, DamageCause::BadStamp);
        // the one sample of 0.002 is missing from the timeline
        assert_eq!(damage[0].samples_lost, Loss::Exact(1));
        let t = damage[0].t_s.unwrap();
        assert!(t[0] <= 0.002 && t[1] >= 0.002, "{t:?}");
    }

    #[test]
    fn damage_between_runs_is_charged_the_missing_samples() {
        let mut a = Assembler::new("f", 1000.0);
        a.push(&run("0.000", &[1.0; 10]), &at);
        a.damage(
            DamageEntry::new(DamageCause::BadRecord, "f", "x"),
            true,
            None,
        );
        a.push(&run("0.030", &[1.0; 10]), &at);
        a.damage(
            DamageEntry::new(DamageCause::BadRecord, "f", "y"),
            true,
            None,
        );
        a.push(&run("0.040", &[1.0; 10]), &at);
        let mut tail = DamageEntry::new(DamageCause::BadRecord, "f", "z");
        tail.samples_lost = Loss::Unknown;
        a.damage(tail, true, None);
        let (_, defects, damage) = a.finish();
        assert!(
            defects.is_empty(),
            "not a dropout of the logger: {defects:?}"
        );
        let lost: Vec<Loss> = damage.iter().map(|d| d.samples_lost).collect();
        assert_eq!(lost, vec![Loss::Exact(20), Loss::Exact(0), Loss::Unknown]);
    }

    #[test]
    fn implausible_stamps_are_damage() {
        let mut a = Assembler::new("f", 1000.0);
        a.push(&run("0.000", &[1.0; 3]), &at);
        a.push(&run("1e308", &[1.0; 3]), &at);
        a.push(&run("-5.000", &[1.0; 3]), &at);
        a.push(&run("0.003", &[1.0; 3]), &at);
        a.push(&run("100000.000", &[1.0; 3]), &at);
        let (blocks, _, damage) = a.finish();
        assert_eq!((blocks.len(), blocks[0].len()), (1, 6));
        assert_eq!(damage.len(), 3);
        assert!(damage.iter().all(|d| d.cause == DamageCause::BadStamp));
        // the two between good samples cost nothing; the last one its own 3
        assert_eq!(damage[2].samples_lost, Loss::Exact(3));
    }

    #[test]
    fn odd_rates_join_by_text() {
        // 300 Hz with 3 decimals: steps of 3 or 4 ms as the text rounds.
        let mut a = Assembler::new("f", 300.0);
        let v = [1.0];
        for t in ["0.000", "0.003", "0.007", "0.010"] {
            a.push(&run(t, &v), &at);
        }
        let (blocks, defects, _) = a.finish();
        assert_eq!((blocks.len(), defects.len()), (1, 0));
        let mut o = Vec::new();
        stamp_text(&mut o, &blocks[0], 2, 300.0);
        assert_eq!(o, b"0.007");
        assert_eq!(step_ticks(3, 1000.0), Some(1));
        assert_eq!(step_ticks(3, 300.0), None);
    }
}
