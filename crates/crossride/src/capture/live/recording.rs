//! A capture recorded as its lines arrive ([`Recording`]): the
//! accelerometer stream's header opens the documented MCAP (the same
//! metadata, schemas, channels and message bytes `convert` writes, through
//! [`StreamWriter`]), each block is written as it comes, each sentence is
//! stamped on the logger's clock ([`LoggerClock`]) and written, and every
//! second of logger time the chunk is closed and the file synced
//! ([`SyncFile`]), so a process killed at any moment leaves a file that
//! reads up to its last closed chunk. What could not be recorded (a bad
//! line, lines dropped for a full queue, a stream that went away) is
//! counted in [`RecordStats`], never silent.
use super::clock::LoggerClock;
use super::stream::{parse_accel_line, parse_nmea_line, AccelLine};
use crate::capture::mcap_write::{McapWriteOptions, StreamWriter};
use crate::capture::{meta, Block, Capture, CaptureError, CaptureResult};
use serde::Serialize;
use std::io::{Seek, SeekFrom, Write};

/// Logger time between chunk ends, s: what a crash can cost at most.
pub const CHUNK_S: f64 = 1.0;

/// Sentences kept while no block has tied the clocks yet (10 minutes of a
/// 1 Hz receiver's RMC + GGA + GSA + GSV); beyond, the oldest are dropped
/// and counted.
pub const MAX_PENDING: usize = 6000;

/// Which stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StreamKind {
    /// The logger's accelerometer stream.
    Accel,
    /// The receiver's NMEA.
    Gps,
}

impl StreamKind {
    fn index(self) -> usize {
        match self {
            StreamKind::Accel => 0,
            StreamKind::Gps => 1,
        }
    }
}

/// A file whose `flush` also syncs its data to the disk: the MCAP
/// writer flushes at each chunk's end, which then survives a power cut.
/// What it has synced, and whether the disk filled, are told through its
/// [`SyncState`], which the owner keeps while the recording holds the file.
#[derive(Debug)]
pub struct SyncFile {
    file: std::fs::File,
    state: SyncState,
}

/// What a [`SyncFile`] has made safe: the length synced at its last flush
/// (the end of the last closed chunk), and whether a write failed for want
/// of space.
#[derive(Clone, Debug, Default)]
pub struct SyncState(std::sync::Arc<SyncShared>);

#[derive(Debug, Default)]
struct SyncShared {
    synced_len: std::sync::atomic::AtomicU64,
    storage_full: std::sync::atomic::AtomicBool,
}

impl SyncState {
    /// Bytes on the disk at the last sync.
    pub fn synced_len(&self) -> u64 {
        self.0.synced_len.load(std::sync::atomic::Ordering::Acquire)
    }

    /// Whether a write failed because the disk (or the quota) was full.
    pub fn storage_full(&self) -> bool {
        self.0
            .storage_full
            .load(std::sync::atomic::Ordering::Acquire)
    }
}

impl SyncFile {
    /// `file`, written from its start.
    pub fn new(file: std::fs::File) -> Self {
        SyncFile {
            file,
            state: SyncState::default(),
        }
    }

    /// Its state, to keep while the recording holds the file.
    pub fn state(&self) -> SyncState {
        self.state.clone()
    }

    fn note(&self, e: &std::io::Error) {
        if matches!(
            e.kind(),
            std::io::ErrorKind::StorageFull | std::io::ErrorKind::QuotaExceeded
        ) {
            let full = &self.state.0.storage_full;
            full.store(true, std::sync::atomic::Ordering::Release);
        }
    }
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf).inspect_err(|e| self.note(e))
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()?;
        self.file.sync_data().inspect_err(|e| self.note(e))?;
        // the writer flushes with the file at its end, after a whole chunk
        // and its indexes: everything before here is complete records
        let len = self.file.stream_position()?;
        let synced = &self.state.0.synced_len;
        synced.store(len, std::sync::atomic::Ordering::Release);
        Ok(())
    }
}

impl Seek for SyncFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

/// Close a recording that a write failure cut short: `file` is cut back
/// to `synced_len` (the end of its last synced chunk, from [`SyncState`])
/// and ended as an MCAP without a summary, which every MCAP reader reads
/// from start to end. What was being written when the disk filled is
/// dropped: it was never whole. Truncating first frees the space the tail
/// needs.
///
/// # Errors
/// The file's own: it could not be cut or written (it then reads as a
/// truncated MCAP up to its last chunk).
pub fn seal_at(file: &mut std::fs::File, synced_len: u64) -> std::io::Result<()> {
    file.set_len(synced_len)?;
    file.seek(SeekFrom::Start(synced_len))?;
    file.write_all(&crate::capture::mcap_raw::end_without_summary())?;
    file.sync_data()
}

/// A stretch a stream was away, on the logger's clock where known.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StreamGap {
    /// The stream.
    pub stream: StreamKind,
    /// Logger time of the last data before it, s.
    pub from_s: Option<f64>,
    /// Logger time of the first data after it, s (None: it never came
    /// back).
    pub to_s: Option<f64>,
    /// Why (`disconnected`, `samples_missing`, ...).
    pub reason: String,
}

/// What a recording holds and what it could not record.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RecordStats {
    /// Blocks written.
    pub blocks: u64,
    /// Samples per channel written.
    pub samples: u64,
    /// Sentences written.
    pub sentences: u64,
    /// Lines refused, per stream (accel, gps).
    pub bad_lines: [u64; 2],
    /// Lines dropped before the writer saw them (a full queue), per stream.
    pub dropped_lines: [u64; 2],
    /// Sentences dropped for want of a clock (no block ever came, or too
    /// many before the first).
    pub unstamped_dropped: u64,
    /// Chunks closed and synced.
    pub chunks: u64,
    /// `/gps/fix` messages written (valid fixes, when the options ask).
    pub fixes: u64,
    /// Logger time of the first and last data written, s.
    pub span_s: Option<(f64, f64)>,
    /// Where a stream was away or samples are missing.
    pub gaps: Vec<StreamGap>,
    /// The first refused lines, with their reason (at most 20).
    pub first_bad: Vec<(StreamKind, String)>,
    /// What the file held at its last synced chunk end: what a recording
    /// cut short by a failed write keeps ([`seal_at`]).
    #[serde(skip)]
    pub synced: Synced,
}

/// Counts at a chunk end that reached the disk.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Synced {
    /// Blocks.
    pub blocks: u64,
    /// Samples per channel.
    pub samples: u64,
    /// Sentences.
    pub sentences: u64,
    /// Logger time of the first and last data, s.
    pub span_s: Option<(f64, f64)>,
}

/// A recording in progress.
pub struct Recording<W: Write + Seek> {
    name: String,
    opts: McapWriteOptions,
    out: Option<W>,
    writer: Option<StreamWriter<W>>,
    header: Option<std::collections::BTreeMap<String, String>>,
    rate_hz: f64,
    clock: LoggerClock,
    pending: std::collections::VecDeque<(f64, String)>,
    next_t0_s: Option<f64>,
    last_cut_s: Option<f64>,
    last_gps_s: Option<f64>,
    stats: RecordStats,
    /// What was written since [`Recording::take_written`], when kept.
    written: Option<Written>,
    header_cap: Option<Capture>,
    /// The newest sentences, decoded into `/gps/fix` as epochs complete.
    fix_window: std::collections::VecDeque<crate::capture::NmeaLine>,
    /// The epochs (UTC time of day) already decoded into a fix, newest
    /// last: by time of day, for the tail of an epoch whose first sentence
    /// left the window decodes with another date.
    fixes_done: std::collections::VecDeque<chrono::NaiveTime>,
    /// How the capture's log is decoded (its logger clock as reference).
    fix_opts: crate::capture::nmea::DecodeOptions,
}

/// Logger time of sentences kept to decode the newest epochs, s: the one
/// completing and the one before it (a GGA-only epoch takes its date from
/// an RMC before it).
const FIX_WINDOW_S: f64 = 3.0;

/// Logger time after an epoch's first sentence by which all of its
/// sentences have come, s: a 1 Hz receiver at 4800 baud sends an epoch's
/// RMC, GGA, GSA and GSV in well under a second.
const EPOCH_DONE_S: f64 = 2.0;

/// Blocks and sentences as written, for a live view of the recording.
#[derive(Clone, Debug, Default)]
pub struct Written {
    /// Blocks, in order.
    pub blocks: Vec<Block>,
    /// Sentences with their logger stamps, in order.
    pub nmea: Vec<crate::capture::NmeaLine>,
}

impl<W: Write + Seek> Recording<W> {
    /// A recording into `out`, named `name` in messages. Nothing is written
    /// before the accelerometer stream's header.
    pub fn new(out: W, name: &str, opts: McapWriteOptions) -> Self {
        Recording {
            name: name.into(),
            opts,
            out: Some(out),
            writer: None,
            header: None,
            rate_hz: 0.0,
            clock: LoggerClock::default(),
            pending: Default::default(),
            next_t0_s: None,
            last_cut_s: None,
            last_gps_s: None,
            stats: RecordStats::default(),
            written: None,
            header_cap: None,
            fix_window: std::collections::VecDeque::new(),
            fixes_done: std::collections::VecDeque::new(),
            fix_opts: crate::capture::nmea::DecodeOptions::default(),
        }
    }

    /// Keep what is written for [`Recording::take_written`] (a live view).
    pub fn keep_written(&mut self) {
        self.written = Some(Written::default());
    }

    /// What was written since the last call (empty unless
    /// [`Recording::keep_written`]).
    pub fn take_written(&mut self) -> Written {
        self.written
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// The capture the header describes, without data (None before it).
    pub fn header_capture(&self) -> Option<&Capture> {
        self.header_cap.as_ref()
    }

    /// What has been recorded so far.
    pub fn stats(&self) -> &RecordStats {
        &self.stats
    }

    fn bad(&mut self, stream: StreamKind, why: String) {
        self.stats.bad_lines[stream.index()] += 1;
        if self.stats.first_bad.len() < 20 {
            self.stats.first_bad.push((stream, why));
        }
    }

    /// `n` lines of `stream` were dropped before reaching the recording.
    pub fn dropped(&mut self, stream: StreamKind, n: u64) {
        self.stats.dropped_lines[stream.index()] += n;
    }

    /// `stream` went away at recorder time `from_arrival_s` and came back
    /// at `to_arrival_s` (None: not yet).
    pub fn stream_gap(
        &mut self,
        stream: StreamKind,
        from_arrival_s: f64,
        to_arrival_s: Option<f64>,
        reason: &str,
    ) {
        let gap = StreamGap {
            stream,
            from_s: self.clock.logger_time(from_arrival_s),
            to_s: to_arrival_s.and_then(|t| self.clock.logger_time(t)),
            reason: reason.into(),
        };
        self.stats.gaps.push(gap);
    }

    fn span(&mut self, t_s: f64) {
        let s = self.stats.span_s.get_or_insert((t_s, t_s));
        s.0 = s.0.min(t_s);
        s.1 = s.1.max(t_s);
    }

    /// Close the chunk once [`CHUNK_S`] of logger time has passed since
    /// the last close.
    fn maybe_cut(&mut self, t_s: f64) -> CaptureResult<()> {
        let last = *self.last_cut_s.get_or_insert(t_s);
        if t_s - last >= CHUNK_S {
            if let Some(w) = &mut self.writer {
                w.cut_chunk()?;
                self.stats.chunks += 1;
                let s = &self.stats;
                self.stats.synced = Synced {
                    blocks: s.blocks,
                    samples: s.samples,
                    sentences: s.sentences,
                    span_s: s.span_s,
                };
            }
            self.last_cut_s = Some(t_s);
        }
        Ok(())
    }

    /// One line of the accelerometer stream, arrived at `arrival_s` on the
    /// recorder's monotonic clock.
    ///
    /// # Errors
    /// The header's metadata is unusable (the recording cannot start), or
    /// the file cannot be written.
    pub fn accel_line(&mut self, line: &[u8], arrival_s: f64) -> CaptureResult<()> {
        match parse_accel_line(line) {
            Err(why) => self.bad(StreamKind::Accel, why),
            Ok(AccelLine::Header(map)) => self.header(map)?,
            Ok(AccelLine::Block(m)) => {
                if self.writer.is_none() {
                    self.bad(StreamKind::Accel, "a block before the header".into());
                    return Ok(());
                }
                if (m.rate_hz - self.rate_hz).abs() > 1e-9 * self.rate_hz {
                    let why = format!(
                        "a block at {} Hz in a {} Hz capture",
                        m.rate_hz, self.rate_hz
                    );
                    self.bad(StreamKind::Accel, why);
                    return Ok(());
                }
                let n = m.seat_v.len();
                let end_s = m.t0_s + n as f64 / self.rate_hz;
                if let Some(next) = self.next_t0_s {
                    if m.t0_s > next + 0.5 / self.rate_hz {
                        self.stats.gaps.push(StreamGap {
                            stream: StreamKind::Accel,
                            from_s: Some(next - 1.0 / self.rate_hz),
                            to_s: Some(m.t0_s),
                            reason: "samples_missing".into(),
                        });
                    }
                }
                let block = Block {
                    t0_s: m.t0_s,
                    first_index: 0,
                    t0_text: m.t0_text,
                    seat_v: m.seat_v,
                    floor_v: m.floor_v,
                    seat_fmt: m.seat_fmt,
                    floor_fmt: m.floor_fmt,
                };
                if let Some(w) = &mut self.writer {
                    w.accel(&block, 0, n)?;
                }
                if let Some(k) = &mut self.written {
                    k.blocks.push(block);
                }
                self.stats.blocks += 1;
                self.stats.samples += n as u64;
                self.next_t0_s = Some(end_s);
                self.span(m.t0_s);
                self.span(end_s - 1.0 / self.rate_hz);
                self.clock.observe(arrival_s, end_s);
                self.flush_pending()?;
                self.maybe_cut(end_s)?;
            }
        }
        Ok(())
    }

    fn header(&mut self, map: std::collections::BTreeMap<String, String>) -> CaptureResult<()> {
        if let Some(first) = &self.header {
            if *first != map {
                self.bad(
                    StreamKind::Accel,
                    "a header unlike the first (another logger or new sensors): ignored, its blocks are taken as this capture's".into(),
                );
            }
            return Ok(());
        }
        let (meta, seat, floor) = meta::from_map(&self.name, &map)?;
        let cap = Capture {
            source: self.name.clone(),
            format: "mcap".into(),
            meta,
            seat,
            floor,
            ..Capture::default()
        };
        self.rate_hz = cap.meta.sample_rate_hz;
        let out = self.out.take().ok_or_else(|| CaptureError::Unwritable {
            file: self.name.clone(),
            detail: "the output is gone".into(),
        })?;
        let fix_channel = self.opts.gps_fix;
        self.fix_opts = crate::capture::nmea::capture_options(&cap);
        self.writer = Some(StreamWriter::begin(&cap, out, &self.opts, fix_channel)?);
        self.header_cap = Some(cap);
        self.header = Some(map);
        Ok(())
    }

    /// One line of the NMEA stream, arrived at `arrival_s`.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn gps_line(&mut self, line: &[u8], arrival_s: f64) -> CaptureResult<()> {
        match parse_nmea_line(line) {
            Err(why) => {
                self.bad(StreamKind::Gps, why);
                Ok(())
            }
            Ok(s) => {
                self.pending.push_back((arrival_s, s));
                if self.pending.len() > MAX_PENDING {
                    self.pending.pop_front();
                    self.stats.unstamped_dropped += 1;
                }
                self.flush_pending()
            }
        }
    }

    /// Write the sentences waiting for a clock, once there is one.
    fn flush_pending(&mut self) -> CaptureResult<()> {
        if self.writer.is_none() || self.clock.is_empty() {
            return Ok(());
        }
        while let Some((arrival, s)) = self.pending.pop_front() {
            let Some(t) = self.clock.logger_time(arrival) else {
                self.pending.push_front((arrival, s));
                break;
            };
            // never before the last stamp: the fit's line moves as blocks
            // come, and the log keeps arrival order
            let t = self.last_gps_s.map_or(t, |l| t.max(l));
            let text = format!("{t:.3}");
            let t = text.parse().unwrap_or(t);
            if let Some(w) = &mut self.writer {
                w.nmea(&text, t, &s)?;
            }
            let line = crate::capture::NmeaLine {
                t_s: Some(t),
                t_text: Some(text),
                sentence: s,
                line: self.stats.sentences as usize + 1,
            };
            if self.opts.gps_fix {
                self.fix_window.push_back(line.clone());
                self.write_fixes(false)?;
            }
            if let Some(k) = &mut self.written {
                k.nmea.push(line);
            }
            self.last_gps_s = Some(t);
            self.stats.sentences += 1;
            self.span(t);
            self.maybe_cut(t)?;
        }
        Ok(())
    }

    /// Write the `/gps/fix` of each epoch the newest sentences completed
    /// (an epoch is complete once a later one has begun; at the end,
    /// `all`, the last too), decoded as a capture's log is
    /// ([`capture_options`]), so that the fixes are those `convert` writes.
    ///
    /// [`capture_options`]: crate::capture::nmea::capture_options
    fn write_fixes(&mut self, all: bool) -> CaptureResult<()> {
        let Some(newest) = self.fix_window.back().and_then(|l| l.t_s) else {
            return Ok(());
        };
        while self
            .fix_window
            .front()
            .is_some_and(|l| l.t_s.is_some_and(|t| t < newest - FIX_WINDOW_S))
        {
            self.fix_window.pop_front();
        }
        let window = self.fix_window.make_contiguous();
        let fixes = crate::capture::nmea::decode_with(window, &self.fix_opts).fixes;
        // complete: a later epoch has begun, by arrival (the decoder's
        // time order is UTC's, and a receiver that resets goes back in it),
        // or the epoch began EPOCH_DONE_S ago (what follows it may be no
        // fix at all: a receiver that lost its position)
        let latest = fixes
            .iter()
            .filter_map(|f| f.t_s)
            .fold(f64::NEG_INFINITY, f64::max);
        for f in &fixes {
            if !all
                && f.t_s
                    .is_none_or(|t| t >= latest && t > newest - EPOCH_DONE_S)
            {
                continue;
            }
            // an epoch only a later sentence dates (a cold start's first
            // GGA, before any RMC) comes out once dated, late
            let epoch = f.utc.time();
            if self.fixes_done.contains(&epoch) {
                continue;
            }
            self.fixes_done.push_back(epoch);
            if self.fixes_done.len() > 256 {
                self.fixes_done.pop_front();
            }
            if let (true, Some(_), Some(w)) = (f.valid, f.t_s, &mut self.writer) {
                w.fix(f)?;
                self.stats.fixes += 1;
            }
        }
        Ok(())
    }

    /// Finish the file: the summary and footer. The writer back (None if
    /// no header ever came: nothing was written), and the statistics.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn finish(mut self) -> CaptureResult<(Option<W>, RecordStats)> {
        self.flush_pending()?;
        if self.opts.gps_fix {
            self.write_fixes(true)?;
        }
        self.stats.unstamped_dropped += self.pending.len() as u64;
        let w = match self.writer.take() {
            Some(w) => Some(w.finish()?),
            None => None,
        };
        Ok((w, self.stats))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::live::stream::{block_line, header_line};

    #[test]
    fn lines_in_give_the_capture_out() {
        let cap = crate::capture::read("../../fixtures/fieldday-4min").unwrap();
        let mut rec = Recording::new(
            std::io::Cursor::new(Vec::new()),
            "live",
            McapWriteOptions::default(),
        );
        rec.gps_line(b"$GPRMC,early*00", 0.0).unwrap();
        rec.accel_line(header_line(&cap).as_bytes(), 0.0).unwrap();
        rec.accel_line(b"not json", 0.0).unwrap();
        let b = &cap.blocks[0];
        let mut arrival = 0.0;
        for from in (0..20_000).step_by(100) {
            arrival += 0.1;
            rec.accel_line(&block_line(&cap, b, from, from + 100), arrival)
                .unwrap();
        }
        rec.gps_line(b"$GPGGA,late*00\r\n", arrival).unwrap();
        assert_eq!(rec.stats().bad_lines, [1, 0]);
        let (w, stats) = rec.finish().unwrap();
        assert_eq!(
            (stats.blocks, stats.samples, stats.sentences),
            (200, 20_000, 2)
        );
        assert!(stats.chunks >= 19, "{}", stats.chunks);
        let back = crate::capture::read_mcap_bytes(&w.unwrap().into_inner(), "live").unwrap();
        assert_eq!(back.blocks[0].seat_v[..], b.seat_v[..20_000]);
        assert_eq!(back.blocks[0].floor_v[..], b.floor_v[..20_000]);
        // the constants as the MCAP metadata holds them (the CSV's default
        // `axis=z` is not written there, as `convert` does not)
        let k = |s: &Option<crate::capture::Sensor>| {
            s.as_ref().map(|s| {
                (
                    s.sensitivity_mv_per_g,
                    s.zero_g_v,
                    s.range_g,
                    s.location.clone(),
                )
            })
        };
        assert_eq!(
            (k(&back.seat), k(&back.floor)),
            (k(&cap.seat), k(&cap.floor))
        );
        assert_eq!(back.meta.logger_start_utc, cap.meta.logger_start_utc);
        let s: Vec<&str> = back.nmea.iter().map(|l| l.sentence.as_str()).collect();
        assert_eq!(s, ["$GPRMC,early*00", "$GPGGA,late*00"]);
    }

    #[test]
    fn a_file_cut_at_its_last_sync_and_sealed_holds_what_was_synced() {
        let cap = crate::capture::read("../../fixtures/fieldday-4min").unwrap();
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("live.mcap");
        let file = SyncFile::new(std::fs::File::create(&path).unwrap());
        let state = file.state();
        let out = std::io::BufWriter::with_capacity(1 << 16, file);
        let opts = McapWriteOptions {
            chunk_size: u64::MAX,
            ..McapWriteOptions::default()
        };
        let mut rec = Recording::new(out, "live", opts);
        rec.accel_line(header_line(&cap).as_bytes(), 0.0).unwrap();
        let b = &cap.blocks[0];
        // 3.45 s of blocks: a chunk ends each second, the rest is written
        // but not synced
        for (k, from) in (0..3450).step_by(50).enumerate() {
            rec.accel_line(&block_line(&cap, b, from, from + 50), 0.05 * k as f64)
                .unwrap();
        }
        assert!(!state.storage_full());
        let synced = rec.stats().synced.clone();
        let len = state.synced_len();
        let n = synced.samples as usize;
        assert!(len > 0 && (2000..3450).contains(&n), "{len} {synced:?}");
        assert!((whole_len(&path) as u64) > len);
        // the disk filled here: what follows the last sync is lost
        let whole = std::fs::read(&path).unwrap();
        let cut = dir.path().join("cut.mcap");
        std::fs::write(&cut, &whole[..len as usize]).unwrap();
        let mut f = std::fs::OpenOptions::new().write(true).open(&cut).unwrap();
        seal_at(&mut f, len).unwrap();
        let back = crate::capture::read(cut.to_str().unwrap()).unwrap();
        assert!(
            !back.truncated && back.damage.is_empty(),
            "{:?}",
            back.damage
        );
        assert_eq!(back.blocks[0].seat_v[..], b.seat_v[..n]);
        assert_eq!(back.blocks.iter().map(|b| b.len()).sum::<usize>(), n);
        drop(rec);
    }

    fn whole_len(p: &std::path::Path) -> usize {
        std::fs::metadata(p).unwrap().len() as usize
    }
}
