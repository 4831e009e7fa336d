//! `crossride record` and `crossride replay`: the live streams on tokio.
//!
//! The library's [`Recording`] does the recording (lines in, the
//! documented MCAP out); here are the sockets, the timers and the signals
//! around it. Each source has its own task that reads lines (bounded:
//! [`MAX_LINE`]), stamps their arrival on one monotonic clock and hands
//! them to the writer thread through a bounded queue: a slow disk fills
//! the queue, and what does not fit is dropped and counted, never waited
//! for, so a socket is always read. A source that drops is reconnected
//! with backoff and the gap recorded. `replay` serves a capture as the
//! logger and the receiver would (docs/live.md).
use super::{CliError, CliResult};
use crossride::capture::live::{RecordStats, Recording, StreamKind, SyncFile, MAX_LINE};
use crossride::capture::McapWriteOptions;
use std::time::{Duration, Instant};
use tokio::io::{AsyncBufReadExt, AsyncRead, AsyncWriteExt, BufReader};
use tokio::sync::mpsc;

/// `crossride record`.
#[derive(Debug, clap::Args)]
pub struct RecordArgs {
    /// The logger's accelerometer stream: `tcp://HOST:PORT` or `-` (stdin).
    #[arg(long, value_name = "URL")]
    pub accel: String,
    /// The receiver's NMEA: `tcp://HOST:PORT`, `gpsd://HOST:PORT` (gpsd's
    /// raw NMEA watch), `serial:///dev/ttyUSB0?baud=9600` (a receiver on a
    /// serial port; 9600 baud unless told) or `-` (stdin).
    #[arg(long, value_name = "URL")]
    pub gps: Option<String>,
    /// The capture to write (`.mcap`); refused if it exists.
    #[arg(long, value_name = "FILE.mcap")]
    pub out: String,
    /// Stop once no line has come from any source for this long, s
    /// (default: only SIGINT or SIGTERM stop).
    #[arg(long, value_name = "S")]
    pub stop_after_idle: Option<f64>,
    /// The catalogue: each pass is told as it completes (place, direction,
    /// speed, a_wz, comfort class, flags), by the same analysis as `passes`.
    #[arg(long, value_name = "FILE")]
    pub catalog: Option<String>,
    /// A survey plan `SPEEDSxREPEATS` (`10,20,30,40,50x3`): good passes
    /// wanted per place, direction and speed; each pass says how far its
    /// cell has come, and the stop what is still to drive (needs --catalog).
    #[arg(long, value_name = "PLAN", requires = "catalog")]
    pub plan: Option<String>,
    /// One JSON object per event on stdout instead of text.
    #[arg(long)]
    pub json: bool,
}

/// `crossride replay`.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The capture to serve.
    pub capture: String,
    /// Where to serve the accelerometer stream (`127.0.0.1:PORT`).
    #[arg(long, value_name = "ADDR")]
    pub accel_listen: String,
    /// Where to serve the NMEA (`127.0.0.1:PORT`).
    #[arg(long, value_name = "ADDR")]
    pub gps_listen: Option<String>,
    /// Speed: N times real time.
    #[arg(long, default_value_t = 1.0)]
    pub rate: f64,
    /// Close a stream at logger time T_S for DUR_S (`accel:T_S:DUR_S` or
    /// `gps:T_S:DUR_S`); what falls in between is not sent, as a real
    /// stream's would be lost; repeatable.
    #[arg(long, value_name = "STREAM:T_S:DUR_S")]
    pub disconnect: Vec<String>,
    /// Send N lines of garbage on the NMEA stream at logger time T_S
    /// (`T_S:N`).
    #[arg(long, value_name = "T_S:N")]
    pub bad_nmea: Option<String>,
}

/// One line (or what became of lines) on its way to the writer.
enum Msg {
    Line(StreamKind, Vec<u8>, f64),
    Gap(StreamKind, f64, f64),
    Dropped(StreamKind, u64),
    Stop,
}

/// Lines on the way to the writer: about 40 s of both streams at 1000 Hz
/// in 100-sample blocks; what does not fit is dropped and counted.
const QUEUE: usize = 4096;

fn runtime() -> Result<tokio::runtime::Runtime, CliError> {
    tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .map_err(CliError::failed)
}

/// Run `crossride record`.
pub fn run_record(a: RecordArgs) -> CliResult {
    for (flag, url) in [("--accel", Some(&a.accel)), ("--gps", a.gps.as_ref())] {
        if let Some(url) = url {
            check_source(url).map_err(|e| CliError::input(format!("{flag}: {e}")))?;
        }
    }
    if a.accel == "-" && a.gps.as_deref() == Some("-") {
        return Err(CliError::input(
            "--accel - and --gps -: one stdin cannot carry both streams",
        ));
    }
    let path = std::path::Path::new(&a.out);
    let file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(|e| CliError::input(format!("{}: cannot create it: {e}", a.out)))?;
    let file = SyncFile::new(file);
    let synced = file.state();
    let out = std::io::BufWriter::with_capacity(1 << 16, file);
    let opts = McapWriteOptions {
        // chunks end every second of data (Recording), not by size
        chunk_size: u64::MAX,
        // each epoch's /gps/fix once the next has begun, as convert writes it
        gps_fix: true,
        ..McapWriteOptions::default()
    };
    let mut rec = Recording::new(out, &a.out, opts);
    // what is written feeds the status line, and the live passes
    rec.keep_written();
    let catalog = match &a.catalog {
        Some(c) => Some(crossride::places::Catalog::read(c).map_err(CliError::bad_input)?),
        None => None,
    };
    let coverage = match (&a.plan, &catalog) {
        (Some(p), Some(c)) => Some(
            crossride::places::live::Coverage::new(p, c)
                .map_err(|e| CliError::input(format!("--plan: {e}")))?,
        ),
        _ => None,
    };
    let (tx, rx) = mpsc::channel::<Msg>(QUEUE);
    let start = Instant::now();
    let json = a.json;
    let name = a.out.clone();
    // the writer: a thread of its own, so a slow disk holds up no socket;
    // it ends the recording when it can no longer write
    let writer_done = std::sync::Arc::new(tokio::sync::Notify::new());
    let done = writer_done.clone();
    let writer = std::thread::spawn(move || {
        let r = write_loop(rec, rx, json, catalog, coverage);
        done.notify_one();
        r
    });
    let rt = runtime()?;
    let why = rt.block_on(async {
        let mut tasks = Vec::new();
        let idle = std::sync::Arc::new(std::sync::Mutex::new(Instant::now()));
        for (kind, url) in [
            (StreamKind::Accel, Some(a.accel.clone())),
            (StreamKind::Gps, a.gps.clone()),
        ] {
            let Some(url) = url else { continue };
            let (tx, idle) = (tx.clone(), idle.clone());
            tasks.push(tokio::spawn(read_source(kind, url, tx, start, idle, json)));
        }
        let stop_idle = a.stop_after_idle;
        let watch_idle = async {
            loop {
                tokio::time::sleep(Duration::from_millis(100)).await;
                if let Some(s) = stop_idle {
                    let last = *idle.lock().expect("idle clock");
                    if last.elapsed().as_secs_f64() > s {
                        return "idle";
                    }
                }
            }
        };
        let why = tokio::select! {
            _ = tokio::signal::ctrl_c() => "SIGINT",
            _ = sigterm() => "SIGTERM",
            w = watch_idle => w,
            _ = writer_done.notified() => write_stop(&synced),
        };
        event(
            json,
            "stop",
            &serde_json::json!({ "why": why }),
            &format!("stopping ({why})"),
        );
        for t in &tasks {
            t.abort();
        }
        let _ = tx.send(Msg::Stop).await;
        why
    });
    drop(rt);
    let result = writer
        .join()
        .map_err(|_| CliError::failure("the writer thread failed"))?;
    let stats = match result {
        Ok(stats) => stats,
        Err(failed) => {
            let (e, stats) = *failed;
            return cut_short(path, &synced, stats, &e, json);
        }
    };
    summary(&name, &stats, why, json);
    if stats.blocks == 0 {
        return Err(CliError::partial(format!(
            "{name}: no accelerometer block was recorded"
        )));
    }
    Ok(())
}

#[cfg(unix)]
async fn sigterm() {
    use tokio::signal::unix::{signal, SignalKind};
    match signal(SignalKind::terminate()) {
        Ok(mut s) => {
            s.recv().await;
        }
        Err(_) => std::future::pending::<()>().await,
    }
}

#[cfg(not(unix))]
async fn sigterm() {
    std::future::pending::<()>().await
}

fn event(json: bool, kind: &str, v: &serde_json::Value, text: &str) {
    if json {
        let mut o = v.clone();
        o["event"] = serde_json::json!(kind);
        println!("{o}");
    } else {
        // an event line replaces the status line; the next tick redraws it
        let clear = if STATUS_SHOWN.swap(false, std::sync::atomic::Ordering::Relaxed) {
            "\r\x1b[K"
        } else {
            ""
        };
        eprintln!("{clear}crossride record: {text}");
    }
}

/// Whether the terminal's last line is the status line (drawn without a
/// newline, so an event line must clear it first).
static STATUS_SHOWN: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Logger time between status events, s.
const STATUS_S: f64 = 1.0;

/// The live status: every [`STATUS_S`] of logger time, what has been
/// recorded, the speed over ground and the catalogued place ahead with
/// its distance. A `status` event with `--json`; in text, one line on
/// stderr redrawn in place when stderr is a terminal (and nothing when it
/// is not: a log file needs no 4 lines a second).
#[derive(Default)]
struct StatusLine {
    /// The newest sentences, for the latest fix.
    recent: std::collections::VecDeque<crossride::capture::NmeaLine>,
    next_s: Option<f64>,
}

impl StatusLine {
    fn sentences(&mut self, lines: &[crossride::capture::NmeaLine]) {
        self.recent.extend(lines.iter().cloned());
        // an epoch is a few sentences (RMC, GGA, VTG, GSA, GSV...)
        while self.recent.len() > 24 {
            self.recent.pop_front();
        }
    }

    fn tick(
        &mut self,
        t_s: f64,
        stats: &RecordStats,
        catalog: Option<&crossride::places::Catalog>,
        json: bool,
    ) {
        if self.next_s.is_some_and(|n| t_s < n) {
            return;
        }
        self.next_s = Some(t_s + STATUS_S);
        use std::io::IsTerminal;
        let tty = std::io::stderr().is_terminal();
        if !json && !tty {
            return;
        }
        let fixes = crossride::capture::nmea::decode(self.recent.make_contiguous()).fixes;
        let fix = fixes.iter().rev().find(|f| f.valid);
        let speed_kmh = fix.and_then(|f| f.speed_mps).map(|v| v * 3.6);
        let ahead = match (fix, catalog) {
            (Some(f), Some(c)) => f.course_deg.and_then(|course| {
                crossride::places::live::place_ahead(c, f.lat_deg, f.lon_deg, course)
            }),
            _ => None,
        };
        if json {
            let v = serde_json::json!({
                "event": "status",
                "t_s": t_s,
                "samples": stats.samples,
                "sentences": stats.sentences,
                "gaps": stats.gaps.len(),
                "fix": fix.is_some(),
                "fix_t_s": fix.and_then(|f| f.t_s),
                "speed_kmh": speed_kmh,
                "next_place": ahead.map(|a| a.0.id.clone()),
                "distance_m": ahead.map(|a| a.1),
            });
            println!("{v}");
            return;
        }
        let speed = speed_kmh.map_or("no fix".to_string(), |v| format!("{v:5.1} km/h"));
        let next = ahead.map_or(String::new(), |(p, d)| format!(", {} in {d:.0} m", p.id));
        eprint!(
            "\r\x1b[Kcrossride record: {t_s:8.1} s, {speed}{next}; {} samples, {} sentences, {} gaps",
            stats.samples,
            stats.sentences,
            stats.gaps.len()
        );
        STATUS_SHOWN.store(true, std::sync::atomic::Ordering::Relaxed);
    }

    /// The status line ends with the recording.
    fn end(&self) {
        if STATUS_SHOWN.swap(false, std::sync::atomic::Ordering::Relaxed) {
            eprintln!();
        }
    }
}

fn summary(name: &str, s: &RecordStats, stopped: &str, json: bool) {
    if json {
        let mut v = serde_json::to_value(s).unwrap_or_default();
        v["event"] = serde_json::json!("summary");
        v["file"] = serde_json::json!(name);
        v["stopped"] = serde_json::json!(stopped);
        println!("{v}");
        return;
    }
    let span = s
        .span_s
        .map_or("nothing".to_string(), |(a, b)| format!("{a:.3}–{b:.3} s"));
    println!(
        "{name}: {} blocks ({} samples per channel), {} sentences, logger time {span}, {} chunks; stopped: {stopped}",
        s.blocks, s.samples, s.sentences, s.chunks
    );
    println!(
        "  refused lines: accel {}, gps {}; dropped (queue full): accel {}, gps {}; sentences without a clock: {}",
        s.bad_lines[0], s.bad_lines[1], s.dropped_lines[0], s.dropped_lines[1], s.unstamped_dropped
    );
    for g in &s.gaps {
        let f = |t: Option<f64>| t.map_or("?".into(), |t| format!("{t:.3}"));
        println!(
            "  gap: {:?} {} s .. {} s ({})",
            g.stream,
            f(g.from_s),
            f(g.to_s),
            g.reason
        );
    }
}

/// How often the live passes are looked for, s of logger time.
const POLL_S: f64 = 5.0;

fn pass_event(json: bool, p: &crossride::places::PassRecord) {
    let v = serde_json::to_value(p).unwrap_or_default();
    let f = |x: Option<f64>| x.map_or("-".to_string(), |x| format!("{x:.3}"));
    let text = format!(
        "pass {} {:?}: {} km/h, a_wz {} m/s² ({}), {}{}{}",
        p.place_id,
        p.direction,
        f(p.speed_kmh),
        f(p.awz_seat_mps2),
        crossride::comfort::classes::label_of(p.comfort),
        p.status,
        p.reason.map_or(String::new(), |r| format!(" ({r})")),
        if p.flags.is_empty() {
            String::new()
        } else {
            format!(" [{}]", crossride::places::join_flags(&p.flags, ","))
        }
    );
    event(json, "pass", &v, &text);
}

fn write_loop(
    mut rec: Recording<std::io::BufWriter<SyncFile>>,
    mut rx: mpsc::Receiver<Msg>,
    json: bool,
    catalog: Option<crossride::places::Catalog>,
    coverage: Option<crossride::places::live::Coverage>,
) -> Result<RecordStats, Box<(crossride::capture::CaptureError, RecordStats)>> {
    let mut gaps_seen = 0;
    let ahead_of = catalog.clone();
    // the live passes: a thread of their own, so that an analysis never
    // holds up the writing (and the queue behind it); they take what was
    // written, in order, and tell every pass, later if they must
    let mut passes = catalog.map(|c| {
        let (tx, feed) = std::sync::mpsc::channel::<PassFeed>();
        (
            tx,
            std::thread::spawn(move || pass_loop(feed, c, coverage, json)),
        )
    });
    let mut header_sent = false;
    let mut status = StatusLine::default();
    while let Some(m) = rx.blocking_recv() {
        let written = match m {
            Msg::Line(StreamKind::Accel, l, t) => rec.accel_line(&l, t),
            Msg::Line(StreamKind::Gps, l, t) => rec.gps_line(&l, t),
            Msg::Gap(k, from, to) => {
                rec.stream_gap(k, from, Some(to), "disconnected");
                Ok(())
            }
            Msg::Dropped(k, n) => {
                rec.dropped(k, n);
                Ok(())
            }
            Msg::Stop => break,
        };
        if let Err(e) = written {
            status.end();
            end_passes(passes.take());
            return Err(Box::new((e, rec.stats().clone())));
        }
        let gaps = &rec.stats().gaps;
        for g in &gaps[gaps_seen..] {
            let text = format!(
                "gap in {:?}: {:?} s .. {:?} s ({})",
                g.stream, g.from_s, g.to_s, g.reason
            );
            event(
                json,
                "gap",
                &serde_json::to_value(g).unwrap_or_default(),
                &text,
            );
        }
        gaps_seen = gaps.len();
        let w = rec.take_written();
        status.sentences(&w.nmea);
        if let Some(t) = w.blocks.last().map(|b| b.t0_s) {
            status.tick(t, rec.stats(), ahead_of.as_ref(), json);
        }
        feed_passes(&passes, &rec, &mut header_sent, w);
    }
    status.end();
    let w = rec.take_written();
    feed_passes(&passes, &rec, &mut header_sent, w);
    // every pass told before the summary
    end_passes(passes.take());
    let before = rec.stats().clone();
    let (w, stats) = rec.finish().map_err(|e| Box::new((e, before)))?;
    if let Some(mut w) = w {
        use std::io::Write;
        if let Err(e) = w.flush() {
            let e = crossride::capture::CaptureError::Unwritable {
                file: "the recording".into(),
                detail: e.to_string(),
            };
            return Err(Box::new((e, stats)));
        }
    }
    Ok(stats)
}

/// What the writer hands the live passes: the capture's header once, then
/// what was written.
enum PassFeed {
    Header(Box<crossride::capture::Capture>),
    Written(crossride::capture::live::Written),
}

type PassThread = (
    std::sync::mpsc::Sender<PassFeed>,
    std::thread::JoinHandle<()>,
);

fn feed_passes(
    passes: &Option<PassThread>,
    rec: &Recording<std::io::BufWriter<SyncFile>>,
    header_sent: &mut bool,
    w: crossride::capture::live::Written,
) {
    let Some((tx, _)) = passes else { return };
    if !*header_sent {
        let Some(h) = rec.header_capture() else {
            return;
        };
        let _ = tx.send(PassFeed::Header(Box::new(h.clone())));
        *header_sent = true;
    }
    if !w.blocks.is_empty() || !w.nmea.is_empty() {
        let _ = tx.send(PassFeed::Written(w));
    }
}

/// The feed closed; wait for the last passes.
fn end_passes(passes: Option<PassThread>) {
    if let Some((tx, h)) = passes {
        drop(tx);
        let _ = h.join();
    }
}

/// The live passes' thread: [`LivePasses`] polled every [`POLL_S`] of
/// logger time, each pass told (and counted in the plan) once.
///
/// [`LivePasses`]: crossride::places::live::LivePasses
fn pass_loop(
    feed: std::sync::mpsc::Receiver<PassFeed>,
    catalog: crossride::places::Catalog,
    mut coverage: Option<crossride::places::live::Coverage>,
    json: bool,
) {
    let mut tell = |p: &crossride::places::PassRecord| {
        pass_event(json, p);
        if let Some(row) = coverage.as_mut().and_then(|c| c.add(p)) {
            let text = format!(
                "  plan: {} {:?} {} km/h: {}/{}",
                row.place_id, row.direction, row.speed_kmh, row.done, row.wanted
            );
            event(
                json,
                "plan",
                &serde_json::to_value(row).unwrap_or_default(),
                &text,
            );
        }
    };
    let mut catalog = Some(catalog);
    let mut live: Option<crossride::places::live::LivePasses> = None;
    let mut next_poll = f64::NEG_INFINITY;
    for f in feed {
        match f {
            PassFeed::Header(h) => {
                if let Some(c) = catalog.take() {
                    live = Some(crossride::places::live::LivePasses::new(
                        &h,
                        c,
                        crossride::survey::pass_config(),
                    ));
                }
            }
            PassFeed::Written(w) => {
                let Some(lp) = &mut live else { continue };
                let newest = w.blocks.last().map(|b| b.t0_s);
                lp.push(w.blocks, w.nmea);
                if let Some(t) = newest {
                    if t >= next_poll {
                        next_poll = t + POLL_S;
                        for p in lp.poll() {
                            tell(&p);
                        }
                    }
                }
            }
        }
    }
    if let Some(lp) = &mut live {
        for p in lp.poll_last() {
            tell(&p);
        }
    }
    if let Some(c) = &coverage {
        let left = c.to_drive();
        let text = if left.is_empty() {
            "plan: every place, direction and speed has its passes".to_string()
        } else {
            let rows: Vec<String> = left
                .iter()
                .map(|r| {
                    format!(
                        "{} {:?} {} km/h {}/{}",
                        r.place_id, r.direction, r.speed_kmh, r.done, r.wanted
                    )
                })
                .collect();
            format!("plan: still to drive ({}): {}", left.len(), rows.join("; "))
        };
        event(
            json,
            "coverage",
            &serde_json::to_value(c).unwrap_or_default(),
            &text,
        );
    }
}

/// Why a recording whose writer ended stopped: the disk filled, or
/// another write failed.
fn write_stop(synced: &crossride::capture::live::SyncState) -> &'static str {
    if synced.storage_full() {
        "disk_full"
    } else {
        "write_failed"
    }
}

/// A recording whose writes failed (the disk filled, or worse): the file
/// cut back to its last synced chunk and closed as a valid MCAP without a
/// summary, the summary said from what the file then holds, and a gap from
/// its end for each stream that was recorded. A full disk leaves a valid
/// but partial file (exit 3); any other write failure is exit 1.
fn cut_short(
    path: &std::path::Path,
    synced: &crossride::capture::live::SyncState,
    mut stats: RecordStats,
    e: &crossride::capture::CaptureError,
    json: bool,
) -> CliResult {
    let name = path.display().to_string();
    let why = write_stop(synced);
    let len = synced.synced_len();
    let sealed = if len == 0 {
        // not one chunk reached the disk: there is nothing to keep
        std::fs::remove_file(path).map(|()| None)
    } else {
        std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|mut f| crossride::capture::live::seal_at(&mut f, len))
            .map(|()| Some(len))
    };
    let failed = |what: String| {
        let m = format!("{name}: {e}; {what}");
        if why == "disk_full" {
            CliError::partial(m)
        } else {
            CliError::failure(m)
        }
    };
    match sealed {
        Ok(None) => {
            stats = RecordStats::default();
            summary(&name, &stats, why, json);
            Err(failed("nothing had reached the disk, the file is removed".into()))
        }
        Ok(Some(len)) => {
            // what the file holds now: the counts at its last synced chunk
            let kept = std::mem::take(&mut stats.synced);
            let end = kept.span_s.map(|(_, b)| b);
            for (stream, n) in [
                (StreamKind::Accel, stats.blocks),
                (StreamKind::Gps, stats.sentences),
            ] {
                if n > 0 {
                    stats.gaps.push(crossride::capture::live::StreamGap {
                        stream,
                        from_s: end,
                        to_s: None,
                        reason: why.into(),
                    });
                }
            }
            stats.blocks = kept.blocks;
            stats.samples = kept.samples;
            stats.sentences = kept.sentences;
            stats.span_s = kept.span_s;
            summary(&name, &stats, why, json);
            Err(failed(format!(
                "the recording stopped; the file is closed at its last synced chunk ({len} bytes, data to {})",
                end.map_or("-".into(), |t| format!("{t:.3} s"))
            )))
        }
        Err(se) => Err(CliError::failure(format!(
            "{name}: {e}; closing it failed too ({se}): it reads as a truncated MCAP up to its last chunk"
        ))),
    }
}

/// Read lines from one source for as long as the recording runs,
/// reconnecting with backoff (0.1 s doubling to 5 s) when it drops. A
/// connection counts once its first line comes: one hung up on at once
/// (a stream that is down behind a listening socket) is no reconnection.
async fn read_source(
    kind: StreamKind,
    url: String,
    tx: mpsc::Sender<Msg>,
    start: Instant,
    idle: std::sync::Arc<std::sync::Mutex<Instant>>,
    json: bool,
) {
    let mut backoff = Duration::from_millis(100);
    // since when the stream has been away, once it had been there (not
    // reachable yet at the start is no gap in the data)
    let mut lost_at: Option<f64> = None;
    let mut dropped = 0u64;
    let mut told_unreachable = false;
    loop {
        match connect(&url).await {
            Ok(r) => {
                let mut link = Link {
                    kind,
                    tx: &tx,
                    start,
                    idle: &idle,
                    dropped: &mut dropped,
                    lost_at: lost_at.take(),
                    lines: 0,
                    json,
                    url: &url,
                };
                read_lines(r, &mut link).await;
                let got = link.lines;
                lost_at = link.lost_at;
                if got > 0 {
                    backoff = Duration::from_millis(100);
                    told_unreachable = false;
                    event(
                        json,
                        "disconnected",
                        &serde_json::json!({ "stream": kind, "url": url }),
                        &format!("{kind:?}: {url} closed after {got} lines; reconnecting"),
                    );
                    lost_at = Some(start.elapsed().as_secs_f64());
                }
                if url == "-" {
                    return;
                }
            }
            Err(e) => {
                if url == "-" {
                    return;
                }
                if !told_unreachable {
                    told_unreachable = true;
                    event(
                        json,
                        "unreachable",
                        &serde_json::json!({ "stream": kind, "url": url, "error": e }),
                        &format!("{kind:?}: {url}: {e}; retrying"),
                    );
                }
            }
        }
        tokio::time::sleep(backoff).await;
        backoff = (backoff * 2).min(Duration::from_secs(5));
    }
}

/// One connection's way to the writer.
struct Link<'a> {
    kind: StreamKind,
    tx: &'a mpsc::Sender<Msg>,
    start: Instant,
    idle: &'a std::sync::Mutex<Instant>,
    dropped: &'a mut u64,
    /// Since when the stream was away, told with the first line.
    lost_at: Option<f64>,
    lines: u64,
    json: bool,
    url: &'a str,
}

impl Link<'_> {
    fn send(&mut self, line: Vec<u8>) {
        let t = self.start.elapsed().as_secs_f64();
        *self.idle.lock().expect("idle clock") = Instant::now();
        if self.lines == 0 {
            event(
                self.json,
                "connected",
                &serde_json::json!({ "stream": self.kind, "url": self.url }),
                &format!("{:?}: receiving from {}", self.kind, self.url),
            );
            if let Some(from) = self.lost_at.take() {
                if self.tx.try_send(Msg::Gap(self.kind, from, t)).is_err() {
                    *self.dropped += 1;
                }
            }
        }
        self.lines += 1;
        if *self.dropped > 0
            && self
                .tx
                .try_send(Msg::Dropped(self.kind, *self.dropped))
                .is_ok()
        {
            *self.dropped = 0;
        }
        if self.tx.try_send(Msg::Line(self.kind, line, t)).is_err() {
            *self.dropped += 1;
        }
    }
}

async fn connect(url: &str) -> Result<Box<dyn AsyncRead + Unpin + Send>, String> {
    if url == "-" {
        return Ok(Box::new(tokio::io::stdin()));
    }
    if let Some(addr) = url.strip_prefix("tcp://") {
        let s = tokio::net::TcpStream::connect(addr)
            .await
            .map_err(|e| e.to_string())?;
        return Ok(Box::new(s));
    }
    if let Some(addr) = url.strip_prefix("gpsd://") {
        let mut s = tokio::net::TcpStream::connect(addr)
            .await
            .map_err(|e| e.to_string())?;
        // gpsd's raw NMEA watch: it then sends the receivers' sentences
        // (and its own JSON banner lines, which are refused as not NMEA)
        s.write_all(b"?WATCH={\"enable\":true,\"nmea\":true};\n")
            .await
            .map_err(|e| e.to_string())?;
        return Ok(Box::new(s));
    }
    if let Some(rest) = url.strip_prefix("serial://") {
        let (path, baud) = serial_url(rest)?;
        use tokio_serial::SerialPortBuilderExt;
        // 8N1, no flow control: what NMEA 0183 receivers speak
        let port = tokio_serial::new(path, baud)
            .data_bits(tokio_serial::DataBits::Eight)
            .parity(tokio_serial::Parity::None)
            .stop_bits(tokio_serial::StopBits::One)
            .flow_control(tokio_serial::FlowControl::None)
            .open_native_async()
            .map_err(|e| format!("{path}: {e}"))?;
        return Ok(Box::new(port));
    }
    Err(format!(
        "{url}: not a source this recorder reads ({SOURCES})"
    ))
}

/// The sources `record` reads, for the messages that refuse another.
const SOURCES: &str = "tcp://HOST:PORT, gpsd://HOST:PORT, serial:///dev/PORT?baud=N or -";

/// Refuse a source URL that could never connect, before anything starts.
fn check_source(url: &str) -> Result<(), String> {
    if url == "-" {
        return Ok(());
    }
    if let Some(rest) = url.strip_prefix("serial://") {
        return serial_url(rest).map(|_| ());
    }
    for scheme in ["tcp://", "gpsd://"] {
        if let Some(addr) = url.strip_prefix(scheme) {
            return match addr.rsplit_once(':') {
                Some((host, port)) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(()),
                _ => Err(format!("{url}: not HOST:PORT after {scheme}")),
            };
        }
    }
    Err(format!(
        "{url}: not a source this recorder reads ({SOURCES})"
    ))
}

/// The default line speed: NMEA 0183 says 4800 baud, but the receivers a
/// survey car carries today (u-blox and most others) start at 9600.
const DEFAULT_BAUD: u32 = 9600;

/// `serial://` URL's rest (`/dev/ttyUSB0?baud=9600`): the device and
/// the line speed.
fn serial_url(rest: &str) -> Result<(&str, u32), String> {
    let (path, query) = rest.split_once('?').unwrap_or((rest, ""));
    if path.is_empty() {
        return Err(format!(
            "serial://{rest}: no device (serial:///dev/ttyUSB0?baud=9600)"
        ));
    }
    let mut baud = DEFAULT_BAUD;
    for kv in query.split('&').filter(|kv| !kv.is_empty()) {
        match kv.split_once('=') {
            Some(("baud", v)) => {
                baud = v
                    .parse()
                    .ok()
                    .filter(|b| *b > 0)
                    .ok_or_else(|| format!("serial://{rest}: baud={v} is not a line speed"))?;
            }
            _ => return Err(format!("serial://{rest}: {kv}: only baud=N is understood")),
        }
    }
    Ok((path, baud))
}

/// Lines of one connection to the writer, until it ends. A line longer
/// than [`MAX_LINE`] is cut off there and sent (the recording refuses
/// it, counted) and the rest up to its end skipped: memory stays bounded
/// whatever the peer sends.
async fn read_lines(r: Box<dyn AsyncRead + Unpin + Send>, link: &mut Link<'_>) {
    let mut r = BufReader::with_capacity(1 << 16, r);
    let mut line = Vec::with_capacity(4096);
    let mut skipping = false;
    loop {
        let buf = match r.fill_buf().await {
            Ok([]) | Err(_) => return,
            Ok(b) => b,
        };
        let (take, done) = match memchr::memchr(b'\n', buf) {
            Some(i) => (i + 1, true),
            None => (buf.len(), false),
        };
        if !skipping {
            let room = (MAX_LINE + 1).saturating_sub(line.len());
            line.extend_from_slice(&buf[..take.min(room)]);
        }
        r.consume(take);
        if !done {
            if line.len() > MAX_LINE && !skipping {
                skipping = true;
                link.send(std::mem::take(&mut line));
            }
            continue;
        }
        if skipping {
            skipping = false;
            line.clear();
            continue;
        }
        link.send(std::mem::take(&mut line));
    }
}

/// One line due at a logger time, on one stream.
struct Due {
    t_s: f64,
    line: Vec<u8>,
}

/// Run `crossride replay`.
pub fn run_replay(a: ReplayArgs) -> CliResult {
    if !(a.rate.is_finite() && a.rate > 0.0) {
        return Err(CliError::input(format!(
            "--rate {}: must be positive",
            a.rate
        )));
    }
    let cap = super::read_capture(&a.capture)?;
    let mut accel = Vec::new();
    let header = crossride::capture::live::stream::header_line(&cap).into_bytes();
    let rate = cap.meta.sample_rate_hz;
    for b in &cap.blocks {
        for from in (0..b.len()).step_by(100) {
            let to = (from + 100).min(b.len());
            let mut line = crossride::capture::live::stream::block_line(&cap, b, from, to);
            line.push(b'\n');
            // a block leaves the logger once its last sample is taken
            accel.push(Due {
                t_s: b.t0_s + to as f64 / rate,
                line,
            });
        }
    }
    let stamps = crossride::capture::mcap_write::nmea_stamps(&cap);
    let mut gps: Vec<Due> = cap
        .nmea
        .iter()
        .zip(stamps)
        .map(|(l, t)| Due {
            t_s: t,
            line: format!("{}\r\n", l.sentence).into_bytes(),
        })
        .collect();
    if let Some(b) = &a.bad_nmea {
        let (t, n) = b
            .split_once(':')
            .and_then(|(t, n)| Some((t.parse::<f64>().ok()?, n.parse::<usize>().ok()?)))
            .ok_or_else(|| CliError::input(format!("--bad-nmea {b}: expected T_S:N")))?;
        for k in 0..n {
            gps.push(Due {
                t_s: t,
                line: format!("$GP{k}garbage\x01\x02,,,*ZZ\r\n").into_bytes(),
            });
        }
        gps.sort_by(|x, y| x.t_s.total_cmp(&y.t_s));
    }
    let mut cuts: Vec<(StreamKind, f64, f64)> = Vec::new();
    for d in &a.disconnect {
        let p: Vec<&str> = d.split(':').collect();
        let kind = match p.first() {
            Some(&"accel") => StreamKind::Accel,
            Some(&"gps") => StreamKind::Gps,
            _ => {
                return Err(CliError::input(format!(
                    "--disconnect {d}: expected accel|gps:T_S:DUR_S"
                )))
            }
        };
        let (Some(Ok(t)), Some(Ok(dur))) = (
            p.get(1).map(|x| x.parse::<f64>()),
            p.get(2).map(|x| x.parse::<f64>()),
        ) else {
            return Err(CliError::input(format!(
                "--disconnect {d}: expected accel|gps:T_S:DUR_S"
            )));
        };
        cuts.push((kind, t, t + dur));
    }
    let t0 = accel
        .first()
        .map_or(0.0, |d| d.t_s - 0.1)
        .min(gps.first().map_or(f64::INFINITY, |d| d.t_s));
    let rt = runtime()?;
    rt.block_on(async {
        let al = tokio::net::TcpListener::bind(&a.accel_listen)
            .await
            .map_err(|e| CliError::input(format!("{}: {e}", a.accel_listen)))?;
        let gl = match &a.gps_listen {
            Some(g) => Some(
                tokio::net::TcpListener::bind(g)
                    .await
                    .map_err(|e| CliError::input(format!("{g}: {e}")))?,
            ),
            None => None,
        };
        eprintln!(
            "crossride replay: {} at {}× on {} (accel){}",
            a.capture,
            a.rate,
            a.accel_listen,
            a.gps_listen
                .as_ref()
                .map_or(String::new(), |g| format!(", {g} (gps)"))
        );
        // the logger's clock starts when the accelerometer's client comes
        let (first, _) = al.accept().await.map_err(CliError::failed)?;
        let origin = Instant::now();
        let clock = move || t0 + origin.elapsed().as_secs_f64() * a.rate;
        let rate = a.rate;
        let cuts_a: Vec<(f64, f64)> = cuts
            .iter()
            .filter(|c| c.0 == StreamKind::Accel)
            .map(|c| (c.1, c.2))
            .collect();
        let cuts_g: Vec<(f64, f64)> = cuts
            .iter()
            .filter(|c| c.0 == StreamKind::Gps)
            .map(|c| (c.1, c.2))
            .collect();
        let serve_a = serve(al, Some(first), Some(header), accel, cuts_a, clock, rate);
        let serve_g = async {
            if let Some(gl) = gl {
                serve(gl, None, None, gps, cuts_g, clock, rate).await;
            }
        };
        tokio::join!(serve_a, serve_g);
        Ok::<(), CliError>(())
    })?;
    Ok(())
}

/// Serve `lines` on `listener`, each when the logger's clock reaches it;
/// one client at a time; closed during each cut (what falls in it is not
/// sent) and after the last line.
async fn serve(
    listener: tokio::net::TcpListener,
    mut first: Option<tokio::net::TcpStream>,
    header: Option<Vec<u8>>,
    lines: Vec<Due>,
    cuts: Vec<(f64, f64)>,
    clock: impl Fn() -> f64,
    rate: f64,
) {
    let mut next = 0;
    // a line already due is sent at once: a timer, even of zero, waits for
    // the next tick of tokio's millisecond wheel, which would cap a fast
    // replay at a thousand lines a second
    let sleep_until = |t: f64| {
        let wait = (t - clock()) / rate;
        async move {
            if wait > 0.0 {
                tokio::time::sleep(Duration::from_secs_f64(wait)).await;
            }
        }
    };
    while next < lines.len() {
        let mut s = match first.take() {
            Some(s) => s,
            None => match listener.accept().await {
                Ok((s, _)) => s,
                Err(_) => return,
            },
        };
        let now = clock();
        if cuts.iter().any(|&(a, b)| now >= a && now < b) {
            // a stream that is down: the client is hung up on at once
            drop(s);
            continue;
        }
        // what came while no client was connected is lost
        while next < lines.len() && lines[next].t_s < now - 0.5 {
            next += 1;
        }
        if let Some(h) = &header {
            if s.write_all(h).await.is_err() || s.write_all(b"\n").await.is_err() {
                continue;
            }
        }
        let mut ok = true;
        while next < lines.len() {
            let t = lines[next].t_s;
            if let Some(&(at, end)) = cuts.iter().find(|&&(a, b)| t >= a && t < b) {
                // the cut: hang up when it comes, skip what falls inside it
                sleep_until(at).await;
                let _ = s.shutdown().await;
                while next < lines.len() && lines[next].t_s < end {
                    next += 1;
                }
                ok = false;
                break;
            }
            sleep_until(t).await;
            if s.write_all(&lines[next].line).await.is_err() {
                ok = false;
                break;
            }
            next += 1;
        }
        let _ = s.shutdown().await;
        if ok {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serial_urls_give_device_and_baud() {
        assert_eq!(serial_url("/dev/ttyUSB0"), Ok(("/dev/ttyUSB0", 9600)));
        assert_eq!(
            serial_url("/dev/ttyACM1?baud=115200"),
            Ok(("/dev/ttyACM1", 115_200))
        );
        assert!(serial_url("?baud=9600").is_err());
        assert!(serial_url("/dev/ttyUSB0?baud=fast").is_err());
        assert!(serial_url("/dev/ttyUSB0?baud=0").is_err());
        assert!(serial_url("/dev/ttyUSB0?parity=even").is_err());
    }

    #[test]
    fn sources_that_could_never_connect_are_refused() {
        for ok in [
            "-",
            "tcp://127.0.0.1:7301",
            "gpsd://localhost:2947",
            "serial:///dev/ttyUSB0?baud=4800",
        ] {
            assert_eq!(check_source(ok), Ok(()), "{ok}");
        }
        for bad in [
            "udp://127.0.0.1:1",
            "tcp://127.0.0.1",
            "tcp://:80",
            "gpsd://host:port",
            "/dev/ttyUSB0",
        ] {
            assert!(check_source(bad).is_err(), "{bad}");
        }
    }
}
