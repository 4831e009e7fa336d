//! The CSV capture pair (`NAME.accel.csv` + `NAME.gps.nmea`) of
//! `capture-format.md`: an incremental reader that does no I/O of its own
//! ([`AccelCsvParser`], fed bytes), [`parse_nmea_text`], and [`write_csv`].
//!
//! Rows are parsed in parallel slices of whole lines with the fast number
//! parser of [`super::numfmt`]; runs of rows whose stamps follow each other
//! exactly go to the [`Assembler`] in one piece.
use super::assemble::{stamp_text, Assembler, Place, Run};
use super::damage::{quote, quote_bytes, DamageCause, DamageEntry, Loss};
use super::error::{CaptureError, CaptureResult};
use super::meta;
use super::model::{Block, Capture, NmeaLine, NumFormat};
use super::numfmt::{
    fast_paths, fixed_digits, fixed_digits_bytewise, parse_number, scan_number, write_num,
    FieldPlan, Parsed, Shape, POW10,
};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::Path;

/// Longest line accepted (a crafted file cannot make the reader buffer more).
pub const MAX_LINE: usize = 64 * 1024;

/// Column positions of a data row.
#[derive(Clone, Copy, Debug)]
struct Columns {
    n: usize,
    t: usize,
    seat: usize,
    floor: usize,
}

/// A slice of rows parsed apart from the others.
#[derive(Default)]
struct Batch {
    runs: Vec<BatchRun>,
    seat: Vec<f64>,
    floor: Vec<f64>,
    lines: usize,
    /// Rows that did not parse: relative line, cause, what is wrong.
    bad: Vec<(usize, DamageCause, String)>,
}

struct BatchRun {
    t0_s: f64,
    t0_text: String,
    t0_ticks: Option<i64>,
    decimals: u8,
    start: usize,
    len: usize,
    seat_fmt: Option<NumFormat>,
    floor_fmt: Option<NumFormat>,
    line: usize,
    /// Ticks the next row's stamp must have to continue the run (None: any
    /// next row starts a new run).
    next_ticks: Option<i64>,
    step: i64,
}

enum State {
    Header(BTreeMap<String, String>),
    Data(Box<DataState>),
}

/// Sample buffers of a batch (seat, floor).
type Buffers = (Vec<f64>, Vec<f64>);

struct DataState {
    /// Whether the stamps were held against the rate yet.
    rate_checked: bool,
    pool: Vec<Buffers>,
    cols: Columns,
    asm: Assembler,
    step_ticks: [Option<i64>; 19],
    /// Batches parsed and not merged yet (merged during the next parse).
    pending: Vec<Batch>,
}

/// Incremental reader of `NAME.accel.csv`: [`feed`](Self::feed) it bytes in
/// any pieces, then [`finish`](Self::finish).
pub struct AccelCsvParser {
    file: String,
    state: State,
    carry: Vec<u8>,
    line: usize,
    expected_bytes: usize,
    meta: Option<super::model::Metadata>,
    seat: Option<super::model::Sensor>,
    floor: Option<super::model::Sensor>,
}

/// What the accel CSV held.
pub struct AccelCsv {
    /// Metadata.
    pub meta: super::model::Metadata,
    /// Seat sensor.
    pub seat: Option<super::model::Sensor>,
    /// Floor sensor.
    pub floor: Option<super::model::Sensor>,
    /// Blocks.
    pub blocks: Vec<Block>,
    /// Dropouts.
    pub defects: Vec<super::model::Defect>,
    /// The damage ledger of the accel file.
    pub damage: Vec<DamageEntry>,
    /// Whether the last line had no line end (the file was cut).
    pub truncated: bool,
}

impl AccelCsvParser {
    /// A parser naming `file` in its errors.
    pub fn new(file: &str) -> Self {
        AccelCsvParser {
            file: file.to_string(),
            state: State::Header(BTreeMap::new()),
            carry: Vec::new(),
            line: 0,
            expected_bytes: 0,
            meta: None,
            seat: None,
            floor: None,
        }
    }

    /// Tell the parser how large the whole input is, so it can reserve the
    /// sample vectors once.
    pub fn expect_bytes(&mut self, n: usize) {
        self.expected_bytes = n;
    }

    /// Feed the next bytes of the file.
    pub fn feed(&mut self, bytes: &[u8]) -> CaptureResult<()> {
        let Some(last_nl) = memchr::memrchr(b'\n', bytes) else {
            self.carry.extend_from_slice(bytes);
            return self.check_carry();
        };
        let (whole, rest) = bytes.split_at(last_nl + 1);
        if self.carry.is_empty() {
            self.lines(whole)?;
        } else {
            let first_nl = memchr::memchr(b'\n', whole).unwrap_or(whole.len() - 1);
            let mut head = std::mem::take(&mut self.carry);
            head.extend_from_slice(&whole[..=first_nl]);
            self.lines(&head)?;
            self.lines(&whole[first_nl + 1..])?;
        }
        self.carry.extend_from_slice(rest);
        self.check_carry()
    }

    fn check_carry(&mut self) -> CaptureResult<()> {
        if self.carry.len() > MAX_LINE {
            // the lines before it first: their error (if any) comes first,
            // and the line number counts them
            self.flush()?;
            return Err(CaptureError::malformed(
                &self.file,
                self.line + 1,
                format!("line longer than {MAX_LINE} bytes"),
            ));
        }
        Ok(())
    }

    /// Handle complete lines (each ending in `\n`).
    fn lines(&mut self, mut text: &[u8]) -> CaptureResult<()> {
        while matches!(self.state, State::Header(_)) && !text.is_empty() {
            let end = memchr::memchr(b'\n', text).map_or(text.len(), |i| i + 1);
            self.line += 1;
            self.header_line(&text[..end])?;
            text = &text[end..];
        }
        if !text.is_empty() {
            self.data(text)?;
        }
        Ok(())
    }

    fn header_line(&mut self, raw: &[u8]) -> CaptureResult<()> {
        let line = String::from_utf8_lossy(trim_eol(raw)).into_owned();
        let State::Header(map) = &mut self.state else {
            return Ok(());
        };
        if let Some(body) = line.strip_prefix('#') {
            let body = body.strip_prefix(' ').unwrap_or(body);
            return parse_header_body(body, map)
                .map_err(|d| CaptureError::malformed(&self.file, self.line, d));
        }
        if line.trim().is_empty() {
            return Ok(());
        }
        let cols = parse_columns(&line).ok_or_else(|| {
            CaptureError::malformed(
                &self.file,
                self.line,
                format!(
                    "expected the column line t_s,seat_v,floor_v, found \"{}\"",
                    super::damage::quote(&line, 80)
                ),
            )
        })?;
        let (meta, seat, floor) = meta::from_map(&self.file, map)?;
        let mut asm = Assembler::new(&self.file, meta.sample_rate_hz);
        // about 24 bytes a row in the documented layout
        asm.expect_samples(self.expected_bytes / 22 + 16);
        let mut step_ticks = [None; 19];
        for (d, s) in step_ticks.iter_mut().enumerate() {
            *s = super::assemble::step_ticks(d as u8, meta.sample_rate_hz);
        }
        self.meta = Some(meta);
        self.seat = seat;
        self.floor = floor;
        self.state = State::Data(Box::new(DataState {
            rate_checked: false,
            pool: Vec::new(),
            cols,
            asm,
            step_ticks,
            pending: Vec::new(),
        }));
        Ok(())
    }

    /// Parse whole data lines: on rayon, in slices, while the slices of
    /// the text before are merged into the assembler (in file order, as
    /// before: only the merge waits one step, so it overlaps the parse).
    fn data(&mut self, text: &[u8]) -> CaptureResult<()> {
        let State::Data(ds) = &mut self.state else {
            return Ok(());
        };
        let parts = split_lines(text, rayon::current_num_threads().max(1) * 2);
        let cols = ds.cols;
        let steps = ds.step_ticks;
        // Reused sample buffers: fresh ones would be page-faulted in again
        // for every piece of the file.
        let jobs: Vec<(&[u8], Buffers)> = parts
            .into_iter()
            .map(|p| (p, ds.pool.pop().unwrap_or_default()))
            .collect();
        let pending = std::mem::take(&mut ds.pending);
        let meta = &self.meta;
        let (file, line) = (&self.file, &mut self.line);
        let (batches, merged) = rayon::join(
            || {
                jobs.into_par_iter()
                    .map(|(p, bufs)| parse_rows(p, cols, &steps, bufs))
                    .collect::<Vec<Batch>>()
            },
            || merge_batches(ds, pending, meta.as_ref(), file, line),
        );
        ds.pending = batches;
        merged
    }

    /// Merge the batches still waiting (before an error that names a line,
    /// and at the end).
    fn flush(&mut self) -> CaptureResult<()> {
        let State::Data(ds) = &mut self.state else {
            return Ok(());
        };
        let pending = std::mem::take(&mut ds.pending);
        merge_batches(ds, pending, self.meta.as_ref(), &self.file, &mut self.line)
    }

    /// End of input: the capture's parts. A last line without its line end
    /// is where the file was cut: it is never read as a value (the cut may
    /// have shortened its last number), and costs its row.
    pub fn finish(mut self) -> CaptureResult<AccelCsv> {
        self.flush()?;
        let cut = std::mem::take(&mut self.carry);
        let cut = (!cut.iter().all(u8::is_ascii_whitespace)).then_some(cut);
        if let (Some(last), State::Header(_)) = (&cut, &self.state) {
            // a header line is whole even without its line end
            let mut last = last.clone();
            last.push(b'\n');
            self.lines(&last)?;
        }
        match self.state {
            State::Header(_) => Err(CaptureError::malformed(
                &self.file,
                self.line.max(1),
                "no column line t_s,seat_v,floor_v: not a crossride accel CSV",
            )),
            State::Data(mut ds) => {
                let truncated = cut.is_some();
                if let Some(last) = cut {
                    let line = self.line as u64 + 1;
                    let data_row = !last.starts_with(b"#");
                    // the cut row is lost, and whatever followed it: a CSV
                    // does not say how many rows it held
                    let mut e = DamageEntry::new(
                        DamageCause::Truncated,
                        &self.file,
                        format!(
                            "the last line has no line end (the file was cut in it): {}",
                            quote_bytes(&last)
                        ),
                    );
                    e.lines = Some([line, line]);
                    e.samples_lost = if data_row {
                        Loss::Unknown
                    } else {
                        Loss::Exact(0)
                    };
                    ds.asm.damage(e, false, None);
                }
                let (blocks, defects, damage) = ds.asm.finish();
                Ok(AccelCsv {
                    meta: self.meta.unwrap_or_default(),
                    seat: self.seat,
                    floor: self.floor,
                    blocks,
                    defects,
                    damage,
                    truncated,
                })
            }
        }
    }
}

/// Merge parsed batches into the assembler in file order; `line` is the
/// last line merged before them and moves past them.
fn merge_batches(
    ds: &mut DataState,
    batches: Vec<Batch>,
    meta: Option<&super::model::Metadata>,
    file: &str,
    line: &mut usize,
) -> CaptureResult<()> {
    for b in batches {
        if !ds.rate_checked && b.runs.len() + b.seat.len() > 0 {
            ds.rate_checked = true;
            let rate = meta.map_or(f64::NAN, |m| m.sample_rate_hz);
            if let Some(step_s) = contradicting_step(&b.runs, rate) {
                return Err(CaptureError::Metadata {
                    file: file.to_string(),
                    detail: format!(
                        "sample_rate_hz={rate} is contradicted by the stamps, which step by {step_s} s ({:.6} Hz)",
                        1.0 / step_s
                    ),
                });
            }
        }
        let base = *line;
        let (mut runs, mut bad) = (b.runs.iter().peekable(), b.bad.iter().peekable());
        loop {
            let run_first = match (runs.peek(), bad.peek()) {
                (Some(r), Some(x)) => r.line < x.0,
                (Some(_), None) => true,
                (None, Some(_)) => false,
                (None, None) => break,
            };
            if run_first {
                let r = runs.next().expect("peeked");
                let run = Run {
                    t0_s: r.t0_s,
                    t0_text: &r.t0_text,
                    t0_ticks: r.t0_ticks,
                    seat_v: &b.seat[r.start..r.start + r.len],
                    floor_v: &b.floor[r.start..r.start + r.len],
                    seat_fmt: r.seat_fmt.unwrap_or_default(),
                    floor_fmt: r.floor_fmt.unwrap_or_default(),
                };
                let first = (base + r.line) as u64;
                let last = first + r.len as u64 - 1;
                ds.asm.push(&run, &|| Place {
                    position: format!("line {first}"),
                    lines: Some([first, last]),
                    bytes: None,
                });
            } else {
                let (l, cause, detail) = bad.next().expect("peeked");
                let line = (base + l) as u64;
                let mut e = DamageEntry::new(*cause, file, detail.clone());
                e.lines = Some([line, line]);
                ds.asm.damage(e, true, Some(1));
            }
        }
        *line += b.lines;
        ds.pool.push((b.seat, b.floor));
    }
    Ok(())
}

/// The stamps' own step, when the first rows of a file step by something
/// else than one sample period: every row then starts a run of its own
/// (the rate says the next stamp is elsewhere), and the median spacing of
/// those runs is the step. None when the rows agree with the rate (long
/// runs) or are too few to tell.
fn contradicting_step(runs: &[BatchRun], rate_hz: f64) -> Option<f64> {
    let head = &runs[..runs.len().min(200)];
    let mut d: Vec<f64> = head
        .windows(2)
        .filter(|w| w[0].len == 1 && w[1].len == 1)
        .map(|w| w[1].t0_s - w[0].t0_s)
        .filter(|d| *d > 0.0)
        .collect();
    if d.len() < 50 || d.len() * 2 < head.len() {
        return None;
    }
    d.sort_by(f64::total_cmp);
    let step_s = d[d.len() / 2];
    ((step_s * rate_hz - 1.0).abs() > 0.01).then_some(step_s)
}

fn trim_eol(l: &[u8]) -> &[u8] {
    let l = l.strip_suffix(b"\n").unwrap_or(l);
    l.strip_suffix(b"\r").unwrap_or(l)
}

/// `key=value` pairs separated by spaces; a token without `=` belongs to the
/// previous value (`vehicle=C-segment passenger car`). A `channel=NAME` line
/// puts its keys under `NAME.`; the `crossride capture v1` line gives the
/// format version.
fn parse_header_body(body: &str, map: &mut BTreeMap<String, String>) -> Result<(), String> {
    if let Some(v) = body.trim().strip_prefix("crossride capture v") {
        map.insert("format_version".into(), v.to_string());
        return Ok(());
    }
    let mut pairs: Vec<(String, String)> = Vec::new();
    for tok in body.split(' ') {
        match tok.split_once('=') {
            Some((k, v)) if !k.is_empty() => pairs.push((k.to_string(), v.to_string())),
            _ => {
                if let Some(last) = pairs.last_mut() {
                    last.1.push(' ');
                    last.1.push_str(tok);
                }
            }
        }
    }
    let prefix = match pairs.first() {
        Some((k, v)) if k == "channel" => format!("{v}."),
        _ => String::new(),
    };
    let skip = usize::from(!prefix.is_empty());
    if skip == 1 && map.keys().any(|k| k.starts_with(&prefix)) {
        // a second line for one channel would silently give it the other
        // line's constants
        return Err(format!(
            "a second channel={} line",
            quote(prefix.trim_end_matches('.'), 80)
        ));
    }
    for (k, v) in pairs.into_iter().skip(skip) {
        map.insert(format!("{prefix}{k}"), v);
    }
    Ok(())
}

fn parse_columns(line: &str) -> Option<Columns> {
    let names: Vec<&str> = line.split(',').map(str::trim).collect();
    let find = |n: &str| names.iter().position(|c| *c == n);
    Some(Columns {
        n: names.len(),
        t: find("t_s")?,
        seat: find("seat_v")?,
        floor: find("floor_v")?,
    })
}

/// Split text of whole lines into about `parts` slices of whole lines.
fn split_lines(text: &[u8], parts: usize) -> Vec<&[u8]> {
    const MIN_PART: usize = 256 * 1024;
    let parts = parts.min(text.len() / MIN_PART).max(1);
    let mut out = Vec::with_capacity(parts);
    let mut start = 0;
    for k in 1..parts {
        let target = (text.len() * k / parts).max(start);
        let Some(nl) = memchr::memchr(b'\n', &text[target..]) else {
            break;
        };
        let end = target + nl + 1;
        out.push(&text[start..end]);
        start = end;
    }
    if start < text.len() {
        out.push(&text[start..]);
    }
    out
}

fn trim_field(f: &[u8]) -> &[u8] {
    let mut f = f;
    while let [b' ' | b'\t', rest @ ..] = f {
        f = rest;
    }
    while let [rest @ .., b' ' | b'\t'] = f {
        f = rest;
    }
    f
}

/// Parse whole lines of data rows. Line numbers in the result are relative
/// (1 = the slice's first line).
fn parse_rows(text: &[u8], cols: Columns, steps: &[Option<i64>; 19], bufs: Buffers) -> Batch {
    let mut b = Batch {
        seat: bufs.0,
        floor: bufs.1,
        ..Default::default()
    };
    b.seat.clear();
    b.floor.clear();
    let est = text.len() / 22 + 1;
    b.seat.reserve(est);
    b.floor.reserve(est);
    let documented = (cols.n, cols.t, cols.seat, cols.floor) == (3, 0, 1, 2);
    let mut pos = 0;
    while pos < text.len() {
        if documented {
            pos = fast_run(text, pos, &mut b);
            if pos >= text.len() {
                break;
            }
            if let Some(used) = fast_line(&text[pos..], &mut b, steps) {
                pos += used;
                continue;
            }
        }
        let end = memchr::memchr(b'\n', &text[pos..]).map_or(text.len(), |i| pos + i);
        let line = trim_eol(&text[pos..end]);
        pos = end + 1;
        b.lines += 1;
        if line.is_empty() || line[0] == b'#' {
            continue;
        }
        if let Err((cause, detail)) = parse_row(&mut b, line, cols, steps) {
            b.bad.push((b.lines, cause, detail));
        }
    }
    b
}

/// The offset just past the line end at `e` (`\n`, `\r\n`, or the end of
/// the text), or None when something else follows the last field.
#[inline(always)]
fn line_end(s: &[u8], mut e: usize) -> Option<usize> {
    if s.get(e) == Some(&b'\r') {
        e += 1;
    }
    match s.get(e) {
        Some(b'\n') => Some(e + 1),
        None => Some(e),
        Some(_) => None,
    }
}

/// A documented row `t_s,seat_v,floor_v` of plain numbers at the start of
/// `s`, parsed in one pass up to and including its line end; None sends the
/// line to the general path (which also reports what is wrong with it).
#[inline(always)]
fn fast_line(s: &[u8], b: &mut Batch, steps: &[Option<i64>; 19]) -> Option<usize> {
    let (t, a) = scan_number(s, false)?;
    if s.get(a) != Some(&b',') {
        return None;
    }
    let (seat, l1) = scan_number(&s[a + 1..], false)?;
    let c = a + 1 + l1;
    if s.get(c) != Some(&b',') {
        return None;
    }
    let (floor, l2) = scan_number(&s[c + 1..], false)?;
    let e = line_end(s, c + 1 + l2)?;
    b.lines += 1;
    push_row(b, &s[..a], t, seat, floor, steps);
    Some(e)
}

/// A plain fixed-point field of exactly `d` decimals at the start of `s`
/// (the shape [`scan_number`] calls fixed: at most 15 digits, no superfluous
/// leading zero), as its signed digits and its length. None for any other
/// shape, which the general path then judges.
#[inline(always)]
fn fixed_field(s: &[u8], d: usize, fast: bool) -> Option<(Fixed, usize)> {
    let (mag, neg, len) = if fast {
        fixed_digits(s, d)?
    } else {
        fixed_digits_bytewise(s, d)?
    };
    // at most 15 digits: the magnitude is below 10^15
    Some((
        Fixed {
            mag: mag as i64,
            neg,
        },
        len,
    ))
}

/// Digits of a fixed-point field and its sign (kept apart so `-0.000` stays
/// negative zero).
#[derive(Clone, Copy)]
struct Fixed {
    mag: i64,
    neg: bool,
}

impl Fixed {
    fn ticks(self) -> i64 {
        if self.neg {
            -self.mag
        } else {
            self.mag
        }
    }

    /// `mag / div` with the sign, as [`scan_number`] forms it.
    #[inline(always)]
    fn value(self, div: f64) -> f64 {
        let v = self.mag as f64 / div;
        if self.neg {
            -v
        } else {
            v
        }
    }
}

/// Rows that continue the batch's last run in exactly its shape (stamp of
/// the run's decimals equal to the next expected tick, both voltages plain
/// fixed-point with the run's decimals), parsed in a tight loop from `pos`
/// on: stamps compare as integer ticks and each voltage is its digits
/// divided by an exact power of ten, the same correctly rounded value
/// [`scan_number`] gives. Returns where the first other row starts.
///
/// Each row is first read as the last row's shape (the fields' signs and
/// integer digits, the line end), with [`FieldPlan::read`]: three 8-byte loads
/// and no loop over the digits. A row of another shape, or near the end of
/// the text, is read by [`fixed_field`] (and gives the shape for the next).
fn fast_run(text: &[u8], mut pos: usize, b: &mut Batch) -> usize {
    let Some(r) = b.runs.last_mut() else {
        return pos;
    };
    let (Some(mut next), Some(NumFormat::Fixed(sd)), Some(NumFormat::Fixed(fd))) =
        (r.next_ticks, r.seat_fmt, r.floor_fmt)
    else {
        return pos;
    };
    let (td, sd, fd) = (usize::from(r.decimals), usize::from(sd), usize::from(fd));
    if td > 15 || sd > 15 || fd > 15 {
        return pos;
    }
    let (s_div, f_div) = (POW10[sd], POW10[fd]);
    let fast = fast_paths();
    let step = r.step;
    let mut rows = 0;
    // the last row's shapes and line end (1: `\n`, 2: `\r\n`)
    let mut plans: Option<([FieldPlan; 3], usize)> = None;
    loop {
        if let (Some(([tp, sp, fp], eol)), Some(s)) = (plans, text.get(pos..pos + 64)) {
            let a = tp.shape.len();
            let c = a + 1 + sp.shape.len();
            let e = c + 1 + fp.shape.len();
            let end = if eol == 2 { b'\r' } else { b'\n' };
            let t = tp.read(s, b',');
            let sv = sp.read(&s[a + 1..], b',');
            let fv = fp.read(&s[c + 1..], end);
            let after = next.checked_add(step);
            if let (Some(t), Some(sv), Some(fv), Some(after)) = (t, sv, fv, after) {
                let ticks = if tp.shape.neg { -(t as i64) } else { t as i64 };
                if ticks == next && (eol == 1 || s[e + 1] == b'\n') {
                    let sv = Fixed {
                        mag: sv as i64,
                        neg: sp.shape.neg,
                    };
                    let fv = Fixed {
                        mag: fv as i64,
                        neg: fp.shape.neg,
                    };
                    b.seat.push(sv.value(s_div));
                    b.floor.push(fv.value(f_div));
                    next = after;
                    rows += 1;
                    pos += e + eol;
                    continue;
                }
            }
        }
        let Some(s) = text.get(pos..).filter(|s| !s.is_empty()) else {
            break;
        };
        let Some((t, a)) = fixed_field(s, td, fast) else {
            break;
        };
        if t.ticks() != next || s.get(a) != Some(&b',') {
            break;
        }
        let Some((sv, l1)) = fixed_field(&s[a + 1..], sd, fast) else {
            break;
        };
        let c = a + 1 + l1;
        if s.get(c) != Some(&b',') {
            break;
        }
        let Some((fv, l2)) = fixed_field(&s[c + 1..], fd, fast) else {
            break;
        };
        let Some(e) = line_end(s, c + 1 + l2) else {
            break;
        };
        let Some(after) = next.checked_add(step) else {
            break;
        };
        b.seat.push(sv.value(s_div));
        b.floor.push(fv.value(f_div));
        next = after;
        rows += 1;
        pos += e;
        let eol = e - (c + 1 + l2);
        let plan = |neg, len, d| Shape::of(neg, len, d).and_then(FieldPlan::of);
        plans = match (
            plan(t.neg, a, td),
            plan(sv.neg, l1, sd),
            plan(fv.neg, l2, fd),
        ) {
            (Some(x), Some(y), Some(z)) if fast && (eol == 1 || eol == 2) => Some(([x, y, z], eol)),
            _ => None,
        };
    }
    r.len += rows;
    r.next_ticks = Some(next);
    b.lines += rows;
    pos
}

fn parse_row(
    b: &mut Batch,
    line: &[u8],
    cols: Columns,
    steps: &[Option<i64>; 19],
) -> Result<(), (DamageCause, String)> {
    let mut fields: [&[u8]; 3] = [&[]; 3];
    let mut n = 0;
    for (i, f) in line.split(|&c| c == b',').enumerate() {
        if i == cols.t {
            fields[0] = f;
        } else if i == cols.seat {
            fields[1] = f;
        } else if i == cols.floor {
            fields[2] = f;
        }
        n = i + 1;
    }
    if n != cols.n {
        return Err((
            DamageCause::BadRow,
            format!(
                "expected {} fields, found {n}: {}",
                cols.n,
                quote_bytes(line)
            ),
        ));
    }
    let num = |f: &[u8], what: &str| {
        parse_number(trim_field(f), false).ok_or_else(|| {
            (
                DamageCause::BadValue,
                format!("{what} \"{}\" is not a number", quote_bytes(f)),
            )
        })
    };
    let t = num(fields[0], "t_s")?;
    let s = num(fields[1], "seat_v")?;
    let f = num(fields[2], "floor_v")?;
    push_row(b, trim_field(fields[0]), t, s, f, steps);
    Ok(())
}

fn push_row(
    b: &mut Batch,
    t_text: &[u8],
    t: Parsed,
    s: Parsed,
    f: Parsed,
    steps: &[Option<i64>; 19],
) {
    let idx = b.seat.len();
    b.seat.push(s.value);
    b.floor.push(f.value);
    if let Some(r) = b.runs.last_mut() {
        if t.fixed && t.decimals == r.decimals && r.next_ticks.is_some() && t.ticks == r.next_ticks
        {
            r.len += 1;
            r.next_ticks = r.next_ticks.and_then(|x| x.checked_add(r.step));
            if r.seat_fmt != Some(s.format()) {
                r.seat_fmt = Some(join(r.seat_fmt, s.format()));
            }
            if r.floor_fmt != Some(f.format()) {
                r.floor_fmt = Some(join(r.floor_fmt, f.format()));
            }
            return;
        }
    }
    let step = steps.get(usize::from(t.decimals)).copied().flatten();
    let next_ticks = match (t.fixed, t.ticks, step) {
        (true, Some(tt), Some(st)) => tt.checked_add(st),
        _ => None,
    };
    b.runs.push(BatchRun {
        t0_s: t.value,
        t0_text: String::from_utf8_lossy(t_text).into_owned(),
        t0_ticks: if t.fixed { t.ticks } else { None },
        decimals: t.decimals,
        start: idx,
        len: 1,
        seat_fmt: Some(s.format()),
        floor_fmt: Some(f.format()),
        line: b.lines,
        next_ticks,
        step: step.unwrap_or(0),
    });
}

fn join(a: Option<NumFormat>, b: NumFormat) -> NumFormat {
    match a {
        Some(a) => super::assemble::join_format(a, b),
        None => b,
    }
}

/// Parse a `NAME.gps.nmea` text: stamped (`t_s<TAB>sentence`) or plain NMEA
/// lines. Blank lines are skipped; every other line is kept as it is, damaged
/// or not (the NMEA layer judges sentences), with its line number.
pub fn parse_nmea_text(text: &[u8]) -> Vec<NmeaLine> {
    let mut out = Vec::new();
    for (i, raw) in text.split(|&c| c == b'\n').enumerate() {
        let line = trim_eol(raw);
        if line.iter().all(|c| c.is_ascii_whitespace()) {
            continue;
        }
        let (t_s, t_text, sentence) = match memchr::memchr(b'\t', line) {
            Some(tab) => {
                let stamp = &line[..tab];
                // A stamp that does not read is kept as text (writers give
                // it back as it was) and the sentence after the tab is kept.
                let text = Some(String::from_utf8_lossy(stamp).into_owned());
                match parse_number(trim_field(stamp), false) {
                    Some(p) if p.value.is_finite() => (Some(p.value), text, &line[tab + 1..]),
                    _ => (None, text, &line[tab + 1..]),
                }
            }
            None => (None, None, line),
        };
        out.push(NmeaLine {
            t_s,
            t_text,
            sentence: String::from_utf8_lossy(sentence).into_owned(),
            line: i + 1,
        });
    }
    out
}

/// Read a CSV pair from its texts (no I/O). `nmea` is None when there is no
/// `.gps.nmea` file. `name` is the stem used in messages.
pub fn read_csv_text(accel: &[u8], nmea: Option<&[u8]>, name: &str) -> CaptureResult<Capture> {
    let mut p = AccelCsvParser::new(&format!("{name}.accel.csv"));
    p.expect_bytes(accel.len());
    p.feed(accel)?;
    let a = p.finish()?;
    Ok(assemble_capture(
        a,
        nmea.map(parse_nmea_text).unwrap_or_default(),
        name,
    ))
}

pub(crate) fn assemble_capture(a: AccelCsv, nmea: Vec<NmeaLine>, name: &str) -> Capture {
    let mut damage = a.damage;
    let nmea_file = format!("{name}.gps.nmea");
    for l in nmea
        .iter()
        .filter(|l| l.t_s.is_none() && l.t_text.is_some())
    {
        let mut e = DamageEntry::new(
            DamageCause::BadStamp,
            &nmea_file,
            format!(
                "stamp \"{}\" does not read: the sentence is kept without a logger time",
                quote_bytes(l.t_text.as_deref().unwrap_or("").as_bytes())
            ),
        );
        e.lines = Some([l.line as u64; 2]);
        damage.push(e);
    }
    let mut c = Capture {
        source: name.to_string(),
        format: "csv".into(),
        meta: a.meta,
        seat: a.seat,
        floor: a.floor,
        blocks: a.blocks,
        nmea,
        defects: a.defects,
        damage,
        truncated: a.truncated,
        foreign: Vec::new(),
        origin: None,
    };
    c.finish_read();
    c
}

/// Read the CSV pair `STEM.accel.csv` + `STEM.gps.nmea` from disk (the NMEA
/// file may be missing). Streams the accel file in pieces so memory stays
/// near the decoded samples.
pub fn read_csv_files(stem: &str) -> CaptureResult<Capture> {
    let accel_path = format!("{stem}.accel.csv");
    let nmea_path = format!("{stem}.gps.nmea");
    // The NMEA file is read and split into lines beside the accel file
    // (another core); errors are reported in the same order as before:
    // the accel file's first.
    let (a, nmea) = rayon::join(
        || read_accel_file(&accel_path),
        || match crate::safe_io::read_regular(&nmea_path, u64::MAX) {
            Ok(bytes) => Ok(parse_nmea_text(&bytes)),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
            Err(e) => Err(CaptureError::io(&nmea_path, e)),
        },
    );
    let a = a?;
    Ok(assemble_capture(a, nmea?, stem))
}

/// Stream `NAME.accel.csv` through the parser: the file is mapped and fed
/// in pieces of 4 MiB (each one parallel step), each stretch given back to
/// the OS once parsed, so that memory stays near the decoded samples and no
/// byte is copied into a read buffer first.
fn read_accel_file(accel_path: &str) -> CaptureResult<AccelCsv> {
    let io = |e| CaptureError::io(accel_path, e);
    let f = crate::safe_io::open_regular(accel_path).map_err(io)?;
    let len = f.metadata().map_err(io)?.len() as usize;
    let mut p = AccelCsvParser::new(accel_path);
    p.expect_bytes(len);
    if len == 0 {
        return p.finish();
    }
    // SAFETY: the map is read-only and private; a file truncated by another
    // process while it is read would fault (SIGBUS), as with the MCAP
    // reader's map: the loggers this reads append, and never truncate.
    let map = unsafe { memmap2::Mmap::map(&f) }.map_err(io)?;
    const PIECE: usize = 4 << 20;
    let mut released = super::mapped::Released::new();
    let mut at = 0usize;
    while at < map.len() {
        let end = (at + PIECE).min(map.len());
        p.feed(&map[at..end])?;
        at = end;
        // what is fed is parsed or copied into the parser's carry: the
        // pages behind it are not read again
        released.upto(&map, at);
    }
    p.finish()
}

/// The header of the accel CSV.
fn header_text(cap: &Capture) -> String {
    let mut h = String::new();
    let version = cap
        .meta
        .raw
        .get("format_version")
        .map_or("1", String::as_str);
    h.push_str(&format!("# crossride capture v{version}\n"));
    let pairs = meta::meta_pairs(&cap.meta);
    let (known, extra) = pairs.split_at(2);
    for (k, v) in known {
        h.push_str(&format!("# {k}={v}\n"));
    }
    for (name, s) in [("seat", &cap.seat), ("floor", &cap.floor)] {
        if let Some(s) = s {
            h.push_str(&format!("# channel={name}"));
            for (k, v) in meta::sensor_pairs(s, true) {
                h.push_str(&format!(" {k}={v}"));
            }
            h.push('\n');
        }
    }
    for (k, v) in extra {
        h.push_str(&format!("# {k}={v}\n"));
    }
    h.push_str("t_s,seat_v,floor_v\n");
    h
}

/// The accel CSV text of a capture.
pub fn accel_csv_bytes(cap: &Capture) -> CaptureResult<Vec<u8>> {
    let mut out = header_text(cap).into_bytes();
    out.reserve(cap.samples() * 24);
    let rate = cap.meta.sample_rate_hz;
    for b in &cap.blocks {
        check_block(cap, b)?;
        for i in 0..b.len() {
            stamp_text(&mut out, b, i, rate);
            out.push(b',');
            write_num(&mut out, b.seat_v[i], b.seat_fmt);
            out.push(b',');
            write_num(&mut out, b.floor_v[i], b.floor_fmt);
            out.push(b'\n');
        }
    }
    Ok(out)
}

pub(crate) fn check_block(cap: &Capture, b: &Block) -> CaptureResult<()> {
    let finite = b.seat_v.iter().chain(&b.floor_v).all(|v| v.is_finite());
    if b.seat_v.len() != b.floor_v.len() || !finite || !b.t0_s.is_finite() {
        return Err(CaptureError::Unwritable {
            file: cap.source.clone(),
            detail: format!(
                "block at t0_s={} has channels of {} and {} samples or a non-finite value",
                b.t0_s,
                b.seat_v.len(),
                b.floor_v.len()
            ),
        });
    }
    Ok(())
}

/// The `.gps.nmea` text of a capture.
pub fn nmea_bytes(cap: &Capture) -> Vec<u8> {
    let mut out = Vec::new();
    for l in &cap.nmea {
        match (&l.t_text, l.t_s) {
            (Some(t), _) => out.extend_from_slice(t.as_bytes()),
            (None, Some(t)) => write_num(&mut out, t, NumFormat::Fixed(3)),
            (None, None) => {}
        }
        if l.t_text.is_some() || l.t_s.is_some() {
            out.push(b'\t');
        }
        out.extend_from_slice(l.sentence.as_bytes());
        out.push(b'\n');
    }
    out
}

/// Create the folder a file goes into, if missing.
pub(crate) fn create_parent(path: &str) -> CaptureResult<()> {
    match Path::new(path).parent() {
        Some(d) if !d.as_os_str().is_empty() => {
            std::fs::create_dir_all(d).map_err(|e| CaptureError::io(d.to_string_lossy(), e))
        }
        _ => Ok(()),
    }
}

/// Write `STEM.accel.csv` and `STEM.gps.nmea` (`stem` may also be given as
/// the `.accel.csv` path). Returns the two paths.
pub fn write_csv(cap: &Capture, stem: &Path) -> CaptureResult<(String, String)> {
    let s = stem.to_string_lossy();
    let s = s.strip_suffix(".accel.csv").unwrap_or(&s).to_string();
    let accel = format!("{s}.accel.csv");
    let nmea = format!("{s}.gps.nmea");
    create_parent(&accel)?;
    let write = |path: &str, bytes: &[u8]| -> CaptureResult<()> {
        let io = |e| CaptureError::io(path, e);
        let mut f = crate::safe_io::atomic_create(path).map_err(io)?;
        f.write_all(bytes).map_err(io)?;
        f.commit().map_err(io)
    };
    write(&accel, &accel_csv_bytes(cap)?)?;
    write(&nmea, &nmea_bytes(cap))?;
    Ok((accel, nmea))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::model::DefectKind;

    const HEAD: &str = "# crossride capture v1\n# logger_start_utc=2021-06-14T09:30:00.000Z\n# sample_rate_hz=1000\n# channel=seat sensitivity_mv_per_g=497.6 zero_g_v=2.5008 range_g=4 axis=z location=seat_surface\n# channel=floor sensitivity_mv_per_g=503.9 zero_g_v=2.4991 range_g=4 axis=z location=floor\n# vehicle=C-segment passenger car\n# driver_mass_kg=80\nt_s,seat_v,floor_v\n";

    fn read(rows: &str) -> CaptureResult<Capture> {
        read_csv_text(format!("{HEAD}{rows}").as_bytes(), None, "x")
    }

    #[test]
    fn reads_the_documented_example() {
        let c = read("0.000,3.00012,2.99950\n0.001,3.00020,2.99941\n").unwrap();
        assert_eq!(c.samples(), 2);
        assert_eq!(c.blocks[0].seat_v, vec![3.00012, 3.00020]);
        assert_eq!(c.meta.vehicle.as_deref(), Some("C-segment passenger car"));
        assert_eq!(c.meta.driver_mass_kg, Some(80.0));
        assert_eq!(c.floor.as_ref().unwrap().zero_g_v, 2.4991);
        // the documented example writes back to the character
        assert_eq!(
            String::from_utf8(accel_csv_bytes(&c).unwrap()).unwrap(),
            format!("{HEAD}0.000,3.00012,2.99950\n0.001,3.00020,2.99941\n")
        );
    }

    #[test]
    fn a_bad_row_costs_its_row_and_names_its_line() {
        let c = read("0.000,3.0,2.9\n0.001,3.0\n0.002,3.0,2.9\n").unwrap();
        assert_eq!(c.samples(), 2);
        assert_eq!(c.damage.len(), 1, "{:?}", c.damage);
        let d = &c.damage[0];
        assert_eq!((d.cause, d.lines), (DamageCause::BadRow, Some([10, 10])));
        assert_eq!(d.samples_lost, Loss::Exact(1));
        assert!(c.defects.is_empty(), "not a dropout of the logger");
        for bad in ["abc", "NaN", "", "inf"] {
            let c = read(&format!("0.000,3.0,2.9\n0.001,{bad},2.9\n0.002,3.0,2.9\n")).unwrap();
            let d = &c.damage[0];
            assert_eq!((d.cause, d.lines), (DamageCause::BadValue, Some([10, 10])));
            assert!(d.detail.contains("seat_v"), "{}", d.detail);
        }
    }

    #[test]
    fn consecutive_bad_rows_are_charged_one_sample_each_at_their_times() {
        let c =
            read("0.000,3.0,2.9\n0.001,x,2.9\n0.002,3.0\n0.003,y,2.9\n0.004,3.0,2.9\n").unwrap();
        assert_eq!(c.samples(), 2);
        let got: Vec<(Loss, Option<[f64; 2]>)> =
            c.damage.iter().map(|d| (d.samples_lost, d.t_s)).collect();
        assert_eq!(
            got,
            vec![
                (Loss::Exact(1), Some([0.001, 0.001])),
                (Loss::Exact(1), Some([0.002, 0.002])),
                (Loss::Exact(1), Some([0.003, 0.003])),
            ]
        );
    }

    #[test]
    fn a_cut_last_line_is_truncation_never_a_value() {
        let c = read("0.000,3.0,2.9\n0.001,3.0,2.974972\n0.002,3.0,2.9").unwrap();
        assert!(c.truncated);
        assert_eq!(c.samples(), 2);
        let d = &c.damage[0];
        assert_eq!((d.cause, d.lines), (DamageCause::Truncated, Some([11, 11])));
        assert_eq!(d.samples_lost, Loss::Unknown);
        // cut in the middle of a row: the same
        let c = read("0.000,3.0,2.9\n0.001,3.0,2.974972\n0.002,3.").unwrap();
        assert_eq!((c.samples(), c.truncated), (2, true));
    }

    #[test]
    fn header_damage_is_refused_with_its_place() {
        let twice = HEAD.replace(
            "# vehicle=",
            "# channel=seat sensitivity_mv_per_g=1 zero_g_v=2 range_g=4\n# vehicle=",
        );
        let e = read_csv_text(format!("{twice}0.000,3.0,2.9\n").as_bytes(), None, "x")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("line 6") && e.contains("second channel=seat"),
            "{e}"
        );
        for (from, to, what) in [
            ("2021-06-14T09:30:00.000Z", "yesterday", "logger_start_utc"),
            (
                "sample_rate_hz=1000",
                "sample_rate_hz=1e-300",
                "sample_rate_hz",
            ),
            ("capture v1", "capture v7", "format version"),
        ] {
            let h = HEAD.replace(from, to);
            let e = read_csv_text(format!("{h}0.000,3.0,2.9\n").as_bytes(), None, "x")
                .unwrap_err()
                .to_string();
            assert!(e.contains(what), "{e}");
        }
        let nul = HEAD.replace(
            "sample_rate_hz=1000",
            &format!("sample_rate_hz={}", "\0".repeat(4096)),
        );
        let e = read_csv_text(format!("{nul}0.000,3.0,2.9\n").as_bytes(), None, "x")
            .unwrap_err()
            .to_string();
        assert!(e.len() < 300, "{} bytes: {e}", e.len());
    }

    #[test]
    fn a_rate_the_stamps_contradict_is_refused() {
        let h = HEAD.replace("sample_rate_hz=1000", "sample_rate_hz=500");
        let mut rows = String::new();
        for i in 0..300 {
            rows.push_str(&format!("0.{i:03},3.0,2.9\n"));
        }
        let e = read_csv_text(format!("{h}{rows}").as_bytes(), None, "x")
            .unwrap_err()
            .to_string();
        assert!(e.contains("contradicted") && e.contains("0.001"), "{e}");
        // the same rows at their own rate read whole
        assert_eq!(read(&rows).unwrap().samples(), 300);
    }

    #[test]
    fn repeated_and_backward_stamps_are_ledger_entries() {
        let c = read("0.000,3.0,2.9\n0.001,3.0,2.9\n0.001,3.0,2.9\n0.002,3.0,2.9\n").unwrap();
        assert_eq!(c.samples(), 3);
        assert_eq!(c.damage[0].cause, DamageCause::RepeatedStamp);
        assert_eq!(c.damage[0].lines, Some([11, 11]));
        assert_eq!(c.damage[0].samples_lost, Loss::Exact(0));
        let c = read("0.000,3.0,2.9\n0.001,3.0,2.9\n0.000,3.0,2.9\n0.002,3.0,2.9\n").unwrap();
        assert_eq!(c.samples(), 3);
        assert_eq!(c.damage[0].cause, DamageCause::TimeBackwards);
    }

    #[test]
    fn gap_is_a_dropout() {
        let c = read("0.000,3.0,2.9\n0.001,3.0,2.9\n0.005,3.0,2.9\n").unwrap();
        assert_eq!(c.blocks.len(), 2);
        assert_eq!(c.defects.len(), 1);
        assert_eq!(c.defects[0].position, "line 11");
        assert!(matches!(
            c.defects[0].kind,
            DefectKind::Dropout { missing: 3, .. }
        ));
    }

    #[test]
    fn pieces_of_any_size_read_the_same() {
        let mut rows = String::new();
        for i in 0..3000 {
            rows.push_str(&format!(
                "{}.{:03},3.{:05},2.99950\r\n",
                i / 1000,
                i % 1000,
                i
            ));
        }
        let text = format!("{HEAD}{rows}");
        let whole = read_csv_text(text.as_bytes(), None, "x").unwrap();
        let mut p = AccelCsvParser::new("x.accel.csv");
        for piece in text.as_bytes().chunks(777) {
            p.feed(piece).unwrap();
        }
        let a = p.finish().unwrap();
        assert_eq!(a.blocks, whole.blocks);
        assert_eq!(whole.blocks.len(), 1);
        assert_eq!(whole.blocks[0].seat_v[2999], 3.02999);
    }

    /// A voltage text of a random shape: mostly the logger's `d.ddddd`,
    /// sometimes negative, other decimals, a superfluous leading zero,
    /// negative zero or an exponent.
    fn volt_text(kind: u8, mag: u64) -> String {
        match kind % 8 {
            0 => format!("-{}.{:05}", mag / 100_000, mag % 100_000),
            1 => format!("{}.{:03}", mag / 1000, mag % 1000),
            2 => format!("0{}.{:05}", mag / 100_000, mag % 100_000),
            3 => "-0.00000".to_string(),
            4 => format!("{mag}e-5"),
            _ => format!("{}.{:05}", mag / 100_000, mag % 100_000),
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 64,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x6373_7672),
            failure_persistence: None,
            ..Default::default()
        })]
        #[test]
        fn fast_rows_match_std_and_the_general_path(
            rows in proptest::collection::vec((0u8..40, 0u64..1_000_000, 0u8..40, 0u64..1_000_000, 0u8..20), 1..300)
        ) {
            let mut documented = String::new();
            let mut reordered = HEAD.replace("t_s,seat_v,floor_v\n", "seat_v,t_s,floor_v\n");
            let mut texts = Vec::new();
            let mut ms = 0u64;
            for (sk, sm, fk, fm, gap) in rows {
                // now and then a dropout, so runs end and start again
                ms += if gap == 0 { 7 } else { 1 };
                let t = format!("{}.{:03}", ms / 1000, ms % 1000);
                let (sv, fv) = (volt_text(sk, sm), volt_text(fk, fm));
                documented.push_str(&format!("{t},{sv},{fv}\n"));
                reordered.push_str(&format!("{sv},{t},{fv}\n"));
                texts.push((sv, fv));
            }
            let fast = read(&documented).unwrap();
            let general = read_csv_text(reordered.as_bytes(), None, "x").unwrap();
            proptest::prop_assert_eq!(&fast.blocks, &general.blocks);
            let seat: Vec<u64> = fast.blocks.iter().flat_map(|b| b.seat_v.iter().map(|v| v.to_bits())).collect();
            let floor: Vec<u64> = fast.blocks.iter().flat_map(|b| b.floor_v.iter().map(|v| v.to_bits())).collect();
            let want_s: Vec<u64> = texts.iter().map(|(s, _)| s.parse::<f64>().unwrap().to_bits()).collect();
            let want_f: Vec<u64> = texts.iter().map(|(_, f)| f.parse::<f64>().unwrap().to_bits()).collect();
            proptest::prop_assert_eq!(seat, want_s);
            proptest::prop_assert_eq!(floor, want_f);
        }
    }

    /// Rows whose shapes change (stamps growing a digit, voltages turning
    /// negative or growing an integer digit, `\r\n` and `\n` line ends,
    /// a leading zero, damage): the shape-guessing row loop reads what the
    /// general path reads (the columns reordered) and what `str::parse`
    /// gives, bit for bit.
    #[test]
    fn shape_changes_read_like_the_general_path() {
        let mut documented = String::new();
        let mut reordered = HEAD.replace("t_s,seat_v,floor_v\n", "seat_v,t_s,floor_v\n");
        let mut want = Vec::new();
        for i in 0..12_000u64 {
            let t = format!("{}.{:03}", i / 1000, i % 1000);
            let sv = match i % 997 {
                0..=5 => format!("-{}.{:05}", i % 3, i % 100_000),
                6 => format!("1{}.{:05}", i % 10, i % 100_000),
                7 => format!("0{}.{:05}", i % 10, i % 100_000),
                8 => "3.0147x".to_string(),
                _ => format!("{}.{:05}", 2 + i % 2, (i * 7919) % 100_000),
            };
            let fv = format!("{}.{:05}", 2 + i % 3, (i * 104_729) % 100_000);
            let eol = if (i / 500) % 2 == 0 { "\n" } else { "\r\n" };
            documented.push_str(&format!("{t},{sv},{fv}{eol}"));
            reordered.push_str(&format!("{sv},{t},{fv}{eol}"));
            if let (Ok(a), Ok(b)) = (sv.parse::<f64>(), fv.parse::<f64>()) {
                want.push((a.to_bits(), b.to_bits()));
            }
        }
        let fast = read(&documented).unwrap();
        let general = read_csv_text(reordered.as_bytes(), None, "x").unwrap();
        assert_eq!(fast.blocks, general.blocks);
        assert_eq!(fast.damage, general.damage);
        let got: Vec<(u64, u64)> = fast
            .blocks
            .iter()
            .flat_map(|b| b.seat_v.iter().zip(&b.floor_v))
            .map(|(a, b)| (a.to_bits(), b.to_bits()))
            .collect();
        assert_eq!(got, want);
        assert_eq!(fast.damage.len(), 13, "{:?}", fast.damage);
    }

    #[test]
    fn nmea_lines_stamped_plain_and_damaged() {
        let l = parse_nmea_text(b"12.874\t$GPRMC,1*00\r\n\n$GPGGA,2*00\ngarbage\n");
        assert_eq!(l.len(), 3);
        assert_eq!(l[0].t_s, Some(12.874));
        assert_eq!(l[0].sentence, "$GPRMC,1*00");
        assert_eq!((l[1].t_s, l[1].line), (None, 3));
        assert_eq!(l[2].sentence, "garbage");
    }
}
