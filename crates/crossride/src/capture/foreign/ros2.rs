//! ROS 2 bags in MCAP: `sensor_msgs/msg/Imu` as the accelerometer,
//! `sensor_msgs/msg/NavSatFix` as the GPS fixes, and a
//! `geometry_msgs/msg/TwistStamped` or `nav_msgs/msg/Odometry` topic, where
//! there is exactly one, as the fixes' ground speed.
//!
//! The messages are decoded by hand from their fixed CDR layouts rather
//! than by a schema engine: the four types are stable across ROS 2
//! releases, and a hand decoder can say exactly which message of which
//! topic it could not read and go on with the next one.
//!
//! # Times
//! A sample's time is its `header.stamp` (the sensor driver's clock), not
//! the bag's log time (when the recorder received it), because transport
//! delays make log times jitter by milliseconds while the stamps keep the
//! sampling's own spacing. A zero stamp (a driver that does not stamp) falls
//! back to the log time. `t_s = 0` is the earliest stamp of the chosen Imu
//! and NavSatFix topics.
//!
//! # Out-of-order and repeated stamps
//! A message whose stamp is before the previous message's on its topic is
//! kept and sorted into place (recorded as `time_backwards`, nothing lost):
//! a bag records messages in the order they arrive, which several
//! publishers or a congested transport can shuffle, while the stamp still
//! tells when the sample was taken. A message whose stamp equals an
//! earlier one's on its topic is dropped (recorded as `repeated_stamp`, one
//! sample lost): two values at one instant are a re-published or
//! coarsely-stamped reading, and keeping both would give the resampling
//! downstream a zero interval; the first one read is kept.
//!
//! # Damage
//! A message that does not decode costs that message only (`bad_message`).
//! A container that stops being readable part-way (a cut file) keeps what
//! was read before it, with a `truncated` (or `bad_record`, ...) entry whose
//! cost is unknown; a container with no readable message at all is
//! [`CaptureError::BadMcap`].

use super::ros2_msgs::{decode_imu, decode_nav_sat_fix, decode_odometry, decode_twist_stamped};
use super::{Accel3, Fix, Source, SourceFormat};
use crate::capture::damage::{DamageCause, DamageEntry, Loss};
use crate::capture::error::{CaptureError, CaptureResult};
use chrono::{DateTime, Utc};
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// The IMU message's schema name.
pub const IMU: &str = "sensor_msgs/msg/Imu";
/// The GPS fix message's schema name.
pub const NAV_SAT_FIX: &str = "sensor_msgs/msg/NavSatFix";
/// A stamped velocity, used for the fixes' speed.
pub const TWIST_STAMPED: &str = "geometry_msgs/msg/TwistStamped";
/// Odometry, whose twist is used for the fixes' speed.
pub const ODOMETRY: &str = "nav_msgs/msg/Odometry";

/// Which topics to read, for bags with more than one of a type (the
/// command line's `--imu-topic` and `--fix-topic`).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct TopicChoice {
    /// The `sensor_msgs/msg/Imu` topic; `None` takes the only one.
    pub imu: Option<String>,
    /// The `sensor_msgs/msg/NavSatFix` topic; `None` takes the only one.
    pub fix: Option<String>,
}

/// Stamps before 2000-01-01 are not UTC: a simulated clock or the time
/// since boot, which must not be dated.
const EARLIEST_UTC_S: i64 = 946_684_800;

/// Speeds are interpolated between odometry samples at most this far
/// apart: across a longer gap the speed is not known.
const SPEED_GAP_MAX_S: f64 = 1.0;

/// Whether `bytes` are a ROS 2 bag: an MCAP file with a channel whose
/// messages are CDR and whose schema is a `ros2msg` definition. The summary
/// decides where the file has one; otherwise the records are scanned up to
/// the first such channel (channels come before their messages, so a bag
/// is known within its first chunk), giving up after 10 000 messages of
/// other encodings.
pub fn looks_like_ros2(bytes: &[u8]) -> bool {
    if !bytes.starts_with(mcap::MAGIC) {
        return false;
    }
    if let Ok(Some(s)) = mcap::Summary::read(bytes) {
        if !s.channels.is_empty() {
            return s.channels.values().any(|c| {
                c.message_encoding == "cdr"
                    && c.schema.as_ref().is_some_and(|s| s.encoding == "ros2msg")
            });
        }
    }
    let Ok(records) = mcap::read::ChunkFlattener::new(bytes) else {
        return false;
    };
    let mut schema_encodings: HashMap<u16, String> = HashMap::new();
    let mut messages = 0u32;
    for r in records {
        match r {
            Ok(mcap::records::Record::Schema { header, .. }) => {
                schema_encodings.insert(header.id, header.encoding);
            }
            Ok(mcap::records::Record::Channel(c)) => {
                if c.message_encoding == "cdr"
                    && schema_encodings
                        .get(&c.schema_id)
                        .is_some_and(|e| e == "ros2msg")
                {
                    return true;
                }
            }
            Ok(mcap::records::Record::Message { .. }) => {
                messages += 1;
                if messages > 10_000 {
                    return false;
                }
            }
            Ok(_) => {}
            Err(_) => return false,
        }
    }
    false
}

/// The message types read, by schema name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Imu,
    Fix,
    Twist,
    Odometry,
}

impl Kind {
    /// The kind of a schema; the ROS 1 spelling (`sensor_msgs/Imu`) is taken
    /// too, since converters differ in which they write.
    fn of(schema: &str) -> Option<Kind> {
        let name = schema.replace("/msg/", "/");
        match name.as_str() {
            "sensor_msgs/Imu" => Some(Kind::Imu),
            "sensor_msgs/NavSatFix" => Some(Kind::Fix),
            "geometry_msgs/TwistStamped" => Some(Kind::Twist),
            "nav_msgs/Odometry" => Some(Kind::Odometry),
            _ => None,
        }
    }
}

/// One topic of the bag, with the messages of the kinds read.
#[derive(Debug, Default)]
struct Topic {
    schema: String,
    encoding: String,
    /// `(log_time_ns, payload)` in file order.
    messages: Vec<(u64, Vec<u8>)>,
    /// Messages on the topic, read or not (for the notes).
    count: u64,
}

impl Topic {
    fn kind(&self) -> Option<Kind> {
        if self.encoding == "cdr" {
            Kind::of(&self.schema)
        } else {
            None
        }
    }
}

/// Read a ROS 2 bag's accelerometer and GPS fixes.
///
/// # Errors
/// [`CaptureError::BadMcap`] when no message can be read from the
/// container; [`CaptureError::NotACapture`] when the bag has neither an Imu
/// nor a NavSatFix topic, when a type has several topics and `choice` names
/// none of them, or when `choice` names a topic the bag lacks.
pub fn read_ros2_bytes(bytes: &[u8], file: &str, choice: &TopicChoice) -> CaptureResult<Source> {
    let mut src = Source::new(SourceFormat::Ros2Mcap, file);
    let topics = collect(bytes, file, &mut src)?;
    let has: Vec<String> = topics
        .iter()
        .map(|(t, i)| format!("{t} ({}, {})", i.schema, i.encoding))
        .collect();
    let of_kind = |k: Kind| -> Vec<&str> {
        topics
            .iter()
            .filter(|(_, i)| i.kind() == Some(k))
            .map(|(t, _)| t.as_str())
            .collect()
    };
    let imu_topics = of_kind(Kind::Imu);
    let fix_topics = of_kind(Kind::Fix);
    if imu_topics.is_empty() && fix_topics.is_empty() {
        return Err(CaptureError::NotACapture {
            file: file.to_string(),
            has,
            lacks: vec![IMU.to_string(), NAV_SAT_FIX.to_string()],
            note:
                "; a ROS 2 bag needs a sensor_msgs/msg/Imu or sensor_msgs/msg/NavSatFix topic (CDR)"
                    .into(),
        });
    }
    let imu = choose(
        file,
        &has,
        IMU,
        &imu_topics,
        choice.imu.as_deref(),
        "--imu-topic",
    )?;
    let fix = choose(
        file,
        &has,
        NAV_SAT_FIX,
        &fix_topics,
        choice.fix.as_deref(),
        "--fix-topic",
    )?;

    let mut imu_msgs = Vec::new();
    let mut imu_frames = BTreeSet::new();
    if let Some(t) = imu {
        for (n, (log_ns, data)) in topics[t].messages.iter().enumerate() {
            match decode_imu(data) {
                Ok(m) => {
                    imu_frames.insert(m.header.frame_id.clone());
                    imu_msgs.push(Stamped {
                        ns: m.header.stamp_ns(*log_ns),
                        index: n + 1,
                        zero_stamp: m.header.is_zero(),
                        value: (m.linear_acceleration_mps2, m.angular_velocity_radps),
                    });
                }
                Err(e) => src.damage.push(bad_message(file, t, n + 1, &e, true)),
            }
        }
    }
    let mut fix_msgs = Vec::new();
    let mut fix_frames = BTreeSet::new();
    if let Some(t) = fix {
        for (n, (log_ns, data)) in topics[t].messages.iter().enumerate() {
            match decode_nav_sat_fix(data) {
                Ok(m) => {
                    fix_frames.insert(m.header.frame_id.clone());
                    fix_msgs.push(Stamped {
                        ns: m.header.stamp_ns(*log_ns),
                        index: n + 1,
                        zero_stamp: m.header.is_zero(),
                        value: m,
                    });
                }
                Err(e) => src.damage.push(bad_message(file, t, n + 1, &e, false)),
            }
        }
    }

    let t0_ns = imu_msgs
        .iter()
        .map(|m| m.ns)
        .chain(fix_msgs.iter().map(|m| m.ns))
        .min();
    let t_of = |ns: i64| t0_ns.map_or(0.0, |t0| (ns - t0) as f64 / 1e9);
    let start_utc = t0_ns.and_then(|t0| {
        if t0.div_euclid(1_000_000_000) >= EARLIEST_UTC_S {
            Some(utc_of(t0))
        } else {
            src.notes.push(format!(
                "the first stamp is {:.3} s, before 2000: not UTC (a simulated clock or the time since boot?); the source is not dated",
                t0 as f64 * 1e-9
            ));
            None
        }
    });
    src.start_utc = start_utc;

    if let Some(t) = imu {
        let zero = imu_msgs.iter().filter(|m| m.zero_stamp).count();
        let msgs = order(imu_msgs, file, t, true, &t_of, &mut src.damage);
        // a gyroscope only where every message has one, and one that moved:
        // drivers that have none often write zeros with a zero covariance
        let gyro: Option<Vec<[f64; 3]>> = msgs.iter().map(|m| m.value.1).collect();
        let gyro = gyro
            .filter(|g| g.iter().any(|w| *w != [0.0; 3]))
            .unwrap_or_default();
        let acc = Accel3 {
            t_s: msgs.iter().map(|m| t_of(m.ns)).collect(),
            xyz_mps2: msgs.iter().map(|m| m.value.0).collect(),
            gyro_radps: gyro,
            origin: t.to_string(),
        };
        src.notes.push(topic_note(
            "accelerometer",
            t,
            &topics[t],
            &acc.t_s,
            &imu_frames,
            zero,
        ));
        src.accel = Some(acc);
    } else {
        src.notes
            .push(format!("no {IMU} topic: no accelerometer, GPS fixes only"));
    }

    let mut speed_topic = None;
    if let Some(t) = fix {
        let zero = fix_msgs.iter().filter(|m| m.zero_stamp).count();
        let msgs = order(fix_msgs, file, t, false, &t_of, &mut src.damage);
        let speeds = speed_series(&topics, file, &mut src);
        speed_topic = speeds.as_ref().map(|s| s.0.clone());
        let mut invalid = 0;
        for m in &msgs {
            let f = &m.value;
            let valid = f.status >= 0 && f.latitude_deg.is_finite() && f.longitude_deg.is_finite();
            invalid += usize::from(!valid);
            let speed_mps = speeds.as_ref().and_then(|s| speed_at(&s.1, m.ns));
            src.fixes.push(Fix {
                t_s: t_of(m.ns),
                utc: start_utc.map(|_| utc_of(m.ns)),
                lat_deg: f.latitude_deg,
                lon_deg: f.longitude_deg,
                alt_m: f.altitude_m.is_finite().then_some(f.altitude_m),
                speed_mps,
                course_deg: None,
                valid,
                position: format!("message {}", m.index),
            });
        }
        let t_s: Vec<f64> = src.fixes.iter().map(|f| f.t_s).collect();
        src.notes.push(topic_note(
            "GPS fixes",
            t,
            &topics[t],
            &t_s,
            &fix_frames,
            zero,
        ));
        if invalid > 0 {
            src.notes.push(format!(
                "{invalid} of {} fixes on {t} are not fixes (status NO_FIX or a NaN position): kept as invalid",
                msgs.len()
            ));
        }
    } else {
        src.notes.push(format!(
            "no {NAV_SAT_FIX} topic: no GPS fixes, accelerometer only"
        ));
    }
    let unused: Vec<&str> = topics
        .keys()
        .map(String::as_str)
        .filter(|t| Some(*t) != imu && Some(*t) != fix && Some(*t) != speed_topic.as_deref())
        .collect();
    if !unused.is_empty() {
        src.notes
            .push(format!("topics not used: {}", unused.join(", ")));
    }
    Ok(src)
}

/// The bag's topics by name, with the payloads of the kinds read; what the
/// container could not give goes into `src.damage`.
fn collect(bytes: &[u8], file: &str, src: &mut Source) -> CaptureResult<BTreeMap<String, Topic>> {
    let mut topics: BTreeMap<String, Topic> = BTreeMap::new();
    let add_channel = |topics: &mut BTreeMap<String, Topic>, c: &mcap::Channel<'_>| {
        let t = topics.entry(c.topic.clone()).or_default();
        if t.schema.is_empty() && t.encoding.is_empty() {
            t.schema = c.schema.as_ref().map_or(String::new(), |s| s.name.clone());
            t.encoding = c.message_encoding.clone();
        }
    };
    // The summary lists the topics that have no messages too; a file cut
    // before it has none, and the scan below finds the topics that matter.
    if let Ok(Some(s)) = mcap::Summary::read(bytes) {
        for c in s.channels.values() {
            add_channel(&mut topics, c);
        }
    }
    let bad_mcap = |e: &mcap::McapError| CaptureError::BadMcap {
        file: file.to_string(),
        offset: error_offset(bytes, e),
        detail: e.to_string(),
    };
    let stream = mcap::MessageStream::new(bytes).map_err(|e| bad_mcap(&e))?;
    let mut read = 0u64;
    for m in stream {
        match m {
            Ok(m) => {
                read += 1;
                add_channel(&mut topics, &m.channel);
                let t = topics.get_mut(&m.channel.topic).expect("added above");
                t.count += 1;
                if t.kind().is_some() && m.channel.message_encoding == "cdr" {
                    t.messages.push((m.log_time, m.data.into_owned()));
                }
            }
            Err(mcap::McapError::UnknownChannel(seq, id)) => {
                // The stream goes on after this one: only the message is lost.
                let mut d = DamageEntry::new(
                    DamageCause::UndeclaredChannel,
                    file,
                    format!("message (sequence {seq}) on channel id {id}, which no channel record declares"),
                );
                d.samples_lost = Loss::Unknown;
                src.damage.push(d);
            }
            Err(e) if read == 0 => return Err(bad_mcap(&e)),
            Err(e) => {
                let cause = match e {
                    mcap::McapError::UnexpectedEof | mcap::McapError::BadMagic => {
                        DamageCause::Truncated
                    }
                    mcap::McapError::BadChunkCrc { .. } => DamageCause::ChunkCrc,
                    mcap::McapError::DecompressionError(_)
                    | mcap::McapError::UnsupportedCompression(_) => DamageCause::ChunkUndecodable,
                    _ => DamageCause::BadRecord,
                };
                let mut d = DamageEntry::new(
                    cause,
                    file,
                    format!(
                        "reading stopped after {read} messages: {e}; nothing after it was read"
                    ),
                );
                if cause == DamageCause::Truncated {
                    d.bytes = Some([bytes.len() as u64, bytes.len() as u64]);
                }
                d.samples_lost = Loss::Unknown;
                d.sentences_lost = Loss::Unknown;
                src.damage.push(d);
                break;
            }
        }
    }
    Ok(topics)
}

/// Where in `bytes` the container error is, where the error tells.
fn error_offset(bytes: &[u8], e: &mcap::McapError) -> u64 {
    match e {
        mcap::McapError::UnexpectedEof => bytes.len() as u64,
        mcap::McapError::BadMagic if bytes.starts_with(mcap::MAGIC) => {
            bytes.len().saturating_sub(mcap::MAGIC.len()) as u64
        }
        _ => 0,
    }
}

/// The topic of type `schema` to read: the one named, or the only one.
fn choose<'t>(
    file: &str,
    has: &[String],
    schema: &str,
    candidates: &[&'t str],
    named: Option<&str>,
    flag: &str,
) -> CaptureResult<Option<&'t str>> {
    let refuse = |note: String| CaptureError::NotACapture {
        file: file.to_string(),
        has: has.to_vec(),
        lacks: vec![format!("one {schema} topic")],
        note,
    };
    match (named, candidates) {
        (Some(n), _) => match candidates.iter().find(|c| **c == n) {
            Some(c) => Ok(Some(c)),
            None => Err(refuse(format!(
                "; no {schema} topic named {n} (given with {flag}); it has [{}]",
                candidates.join(", ")
            ))),
        },
        (None, []) => Ok(None),
        (None, [one]) => Ok(Some(one)),
        (None, _) => Err(refuse(format!(
            "; several {schema} topics: choose one with {flag}"
        ))),
    }
}

/// A decoded message with its stamp and place on its topic.
struct Stamped<T> {
    /// Stamp, ns since the epoch of the bag's clock.
    ns: i64,
    /// 1-based index of the message on its topic.
    index: usize,
    /// The header's stamp was zero and the log time was used.
    zero_stamp: bool,
    value: T,
}

/// `msgs` in stamp order with repeated stamps dropped; the damage says
/// which went backwards and which were dropped (see the module's doc).
fn order<T>(
    mut msgs: Vec<Stamped<T>>,
    file: &str,
    topic: &str,
    samples: bool,
    t_of: &dyn Fn(i64) -> f64,
    damage: &mut Vec<DamageEntry>,
) -> Vec<Stamped<T>> {
    for w in msgs.windows(2) {
        if w[1].ns < w[0].ns {
            let mut d = DamageEntry::new(
                DamageCause::TimeBackwards,
                file,
                format!(
                    "{topic} message {}: stamp {:.6} s is before the previous message's {:.6} s; kept, sorted into place",
                    w[1].index,
                    t_of(w[1].ns),
                    t_of(w[0].ns)
                ),
            );
            d.t_s = Some([t_of(w[1].ns), t_of(w[0].ns)]);
            damage.push(d);
        }
    }
    msgs.sort_by_key(|m| m.ns); // stable: the first read of equal stamps stays first
    let mut out: Vec<Stamped<T>> = Vec::with_capacity(msgs.len());
    for m in msgs {
        if let Some(prev) = out.last() {
            if prev.ns == m.ns {
                let mut d = DamageEntry::new(
                    DamageCause::RepeatedStamp,
                    file,
                    format!(
                        "{topic} message {}: stamp {:.6} s repeats message {}'s; dropped",
                        m.index,
                        t_of(m.ns),
                        prev.index
                    ),
                );
                d.t_s = Some([t_of(m.ns), t_of(m.ns)]);
                if samples {
                    d.samples_lost = Loss::Exact(1);
                } else {
                    d.sentences_lost = Loss::Exact(1);
                }
                damage.push(d);
                continue;
            }
        }
        out.push(m);
    }
    out
}

fn bad_message(file: &str, topic: &str, n: usize, e: &str, samples: bool) -> DamageEntry {
    let mut d = DamageEntry::new(
        DamageCause::BadMessage,
        file,
        format!("{topic} message {n}: {e}"),
    );
    if samples {
        d.samples_lost = Loss::Exact(1);
    } else {
        d.sentences_lost = Loss::Exact(1);
    }
    d
}

/// The note for a topic used: its type, counts, rate and frame.
fn topic_note(
    what: &str,
    t: &str,
    info: &Topic,
    t_s: &[f64],
    frames: &BTreeSet<String>,
    zero_stamps: usize,
) -> String {
    let mut s = format!(
        "{what}: {t} ({}), {} of {} messages",
        info.schema,
        t_s.len(),
        info.count
    );
    if let (Some(a), Some(b)) = (t_s.first(), t_s.last()) {
        if t_s.len() >= 2 && b > a {
            s.push_str(&format!(
                ", {:.2} Hz over {:.1} s",
                (t_s.len() - 1) as f64 / (b - a),
                b - a
            ));
        }
    }
    let frames: Vec<String> = frames.iter().map(|f| format!("{f:?}")).collect();
    if !frames.is_empty() {
        s.push_str(&format!(", frame_id {}", frames.join(", ")));
    }
    if zero_stamps > 0 {
        s.push_str(&format!(
            "; {zero_stamps} messages had a zero stamp: their log time was used"
        ));
    }
    s
}

/// The speed topic and its `(stamp_ns, speed_mps)` in stamp order, if the bag has
/// exactly one TwistStamped or Odometry topic: with several, which one is
/// the vehicle's ground speed (wheel odometry, a filter's output, a command)
/// cannot be told from the bag, so none is used.
fn speed_series(
    topics: &BTreeMap<String, Topic>,
    file: &str,
    src: &mut Source,
) -> Option<(String, Vec<(i64, f64)>)> {
    let cands: Vec<(&String, &Topic)> = topics
        .iter()
        .filter(|(_, i)| matches!(i.kind(), Some(Kind::Twist | Kind::Odometry)))
        .collect();
    let (t, info) = match cands.as_slice() {
        [] => {
            src.notes.push(format!(
                "no {TWIST_STAMPED} or {ODOMETRY} topic: the fixes have no speed"
            ));
            return None;
        }
        [one] => *one,
        many => {
            src.notes.push(format!(
                "several speed topics [{}]: none used, the fixes have no speed",
                many.iter()
                    .map(|(t, _)| t.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
            return None;
        }
    };
    let odometry = info.kind() == Some(Kind::Odometry);
    let mut out = Vec::new();
    let mut bad = 0;
    for (n, (log_ns, data)) in info.messages.iter().enumerate() {
        let r = if odometry {
            decode_odometry(data)
        } else {
            decode_twist_stamped(data)
        };
        match r {
            Ok((h, v)) => out.push((h.stamp_ns(*log_ns), v[0].hypot(v[1]))),
            Err(e) => {
                bad += 1;
                // Costs no sample or sentence: the fix keeps its position.
                let mut d = bad_message(file, t, n + 1, &e, true);
                d.samples_lost = Loss::Exact(0);
                src.damage.push(d);
            }
        }
    }
    out.sort_by_key(|s| s.0);
    src.notes.push(format!(
        "speed: {t} ({}), the horizontal speed of its twist ({} messages, {bad} unreadable), interpolated to the fixes' stamps across gaps up to {SPEED_GAP_MAX_S} s",
        info.schema,
        out.len()
    ));
    Some((t.clone(), out))
}

/// The speed at `ns`, interpolated between the samples on either side when
/// they are close enough to tell it.
fn speed_at(s: &[(i64, f64)], ns: i64) -> Option<f64> {
    let i = s.partition_point(|p| p.0 < ns);
    if let Some(p) = s.get(i).filter(|p| p.0 == ns) {
        return Some(p.1);
    }
    if i == 0 || i == s.len() {
        return None;
    }
    let (a, b) = (s[i - 1], s[i]);
    let gap_s = (b.0 - a.0) as f64 * 1e-9;
    if gap_s > SPEED_GAP_MAX_S {
        return None;
    }
    let w = (ns - a.0) as f64 / (b.0 - a.0) as f64;
    Some(a.1 + w * (b.1 - a.1))
}

/// `ns` since the epoch as UTC.
fn utc_of(ns: i64) -> DateTime<Utc> {
    DateTime::from_timestamp_nanos(ns)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A CDR writer built apart from the reader: it pads by counting from
    /// the byte after the encapsulation header, as the specification says.
    struct W {
        out: Vec<u8>,
        le: bool,
        max_align: usize,
    }

    impl W {
        fn new(kind: u8) -> W {
            W {
                out: vec![0, kind, 0, 0],
                le: kind % 2 == 1,
                max_align: if kind >= 6 { 4 } else { 8 },
            }
        }
        fn pad(&mut self, size: usize) {
            let a = size.min(self.max_align);
            while !(self.out.len() - 4).is_multiple_of(a) {
                self.out.push(0xAA); // padding is not zero, to catch a reader using it
            }
        }
        fn raw(&mut self, size: usize, le_bytes: &[u8]) {
            self.pad(size);
            if self.le {
                self.out.extend_from_slice(le_bytes);
            } else {
                self.out.extend(le_bytes.iter().rev());
            }
        }
        fn u8(&mut self, v: u8) {
            self.out.push(v);
        }
        fn u16(&mut self, v: u16) {
            self.raw(2, &v.to_le_bytes());
        }
        fn i32(&mut self, v: i32) {
            self.raw(4, &v.to_le_bytes());
        }
        fn u32(&mut self, v: u32) {
            self.raw(4, &v.to_le_bytes());
        }
        fn f64(&mut self, v: f64) {
            self.raw(8, &v.to_le_bytes());
        }
        fn string(&mut self, s: &str) {
            self.u32(s.len() as u32 + 1);
            self.out.extend_from_slice(s.as_bytes());
            self.out.push(0);
        }
        fn header(&mut self, sec: i32, nsec: u32, frame: &str) {
            self.i32(sec);
            self.u32(nsec);
            self.string(frame);
        }
    }

    fn imu_bytes(kind: u8, frame: &str, acc: [f64; 3]) -> Vec<u8> {
        let mut w = W::new(kind);
        w.header(1_700_000_000, 250_000_000, frame);
        for i in 0..(4 + 9 + 3 + 9) {
            w.f64(100.0 + f64::from(i));
        }
        for a in acc {
            w.f64(a);
        }
        for _ in 0..9 {
            w.f64(-1.0);
        }
        w.out
    }

    fn fix_bytes(kind: u8, frame: &str, status: i8) -> Vec<u8> {
        let mut w = W::new(kind);
        w.header(-5, 7, frame);
        w.u8(status as u8);
        w.u16(1);
        w.f64(42.123456789);
        w.f64(-71.5);
        w.f64(f64::NAN);
        for _ in 0..9 {
            w.f64(0.5);
        }
        w.u8(2);
        w.out
    }

    #[test]
    fn imu_decodes_in_every_encapsulation() {
        // "abcdefg" (8 bytes with the NUL) ends the header at body byte 20:
        // XCDR1 pads the doubles to 24, XCDR2 not at all.
        for kind in [0u8, 1, 6, 7] {
            for frame in ["ab", "abcdefg", ""] {
                let b = imu_bytes(kind, frame, [0.25, -9.81, 3.5]);
                let m = decode_imu(&b).unwrap_or_else(|e| panic!("kind {kind} {frame:?}: {e}"));
                assert_eq!(m.header.sec, 1_700_000_000);
                assert_eq!(m.header.nanosec, 250_000_000);
                assert_eq!(m.header.frame_id, frame);
                assert_eq!(
                    m.linear_acceleration_mps2,
                    [0.25, -9.81, 3.5],
                    "kind {kind}"
                );
            }
        }
    }

    #[test]
    fn xcdr1_and_xcdr2_differ_in_the_padding_of_doubles() {
        let a = imu_bytes(1, "abcdefg", [1.0, 2.0, 3.0]);
        let b = imu_bytes(7, "abcdefg", [1.0, 2.0, 3.0]);
        assert_eq!(a.len(), b.len() + 4);
        // The little-endian body read as big-endian gives other numbers.
        let mut swapped = a.clone();
        swapped[1] = 0;
        let m = decode_imu(&swapped);
        assert!(m.map_or(true, |m| m.linear_acceleration_mps2 != [1.0, 2.0, 3.0]));
    }

    #[test]
    fn nav_sat_fix_decodes_le_be_and_xcdr2() {
        for kind in [0u8, 1, 6, 7] {
            let b = fix_bytes(kind, "gps", -1);
            let f = decode_nav_sat_fix(&b).unwrap_or_else(|e| panic!("kind {kind}: {e}"));
            assert_eq!((f.header.sec, f.header.nanosec), (-5, 7));
            assert_eq!(f.header.frame_id, "gps");
            assert_eq!(f.status, -1);
            assert_eq!(f.latitude_deg, 42.123456789);
            assert_eq!(f.longitude_deg, -71.5);
            assert!(f.altitude_m.is_nan());
            assert_eq!(f.header.stamp_ns(9), -5_000_000_000 + 7);
        }
    }

    #[test]
    fn short_and_foreign_payloads_are_refused() {
        let b = imu_bytes(1, "imu", [0.0; 3]);
        for cut in [0, 3, 4, 10, b.len() - 1] {
            assert!(decode_imu(&b[..cut]).is_err(), "cut at {cut}");
        }
        let mut pl = b.clone();
        pl[1] = 0x03; // PL_CDR: parameter lists, not read
        let e = decode_imu(&pl).unwrap_err();
        assert!(e.contains("encapsulation 00 03"), "{e}");
        let mut long = fix_bytes(7, "x", 0);
        long[4..8].copy_from_slice(&u32::MAX.to_le_bytes()); // an absurd sec is fine...
        assert!(decode_nav_sat_fix(&long).is_ok());
        long[12..16].copy_from_slice(&u32::MAX.to_le_bytes()); // ...a string past the end is not
        assert!(decode_nav_sat_fix(&long).unwrap_err().contains("too short"));
    }

    #[test]
    fn odometry_and_twist_give_the_linear_velocity() {
        for kind in [1u8, 0, 7] {
            let mut w = W::new(kind);
            w.header(3, 4, "odom");
            w.string("base_link");
            for i in 0..(3 + 4 + 36) {
                w.f64(f64::from(i));
            }
            w.f64(1.5);
            w.f64(-2.0);
            w.f64(0.1);
            for _ in 0..(3 + 36) {
                w.f64(9.0);
            }
            let (h, v) = decode_odometry(&w.out).unwrap();
            assert_eq!((h.sec, v), (3, [1.5, -2.0, 0.1]));
            let mut w = W::new(kind);
            w.header(3, 4, "b");
            for x in [0.5, 0.25, 0.0, 1.0, 2.0, 3.0] {
                w.f64(x);
            }
            let (_, v) = decode_twist_stamped(&w.out).unwrap();
            assert_eq!(v, [0.5, 0.25, 0.0]);
        }
    }

    #[test]
    fn speed_is_interpolated_only_across_short_gaps() {
        let s = [(0, 1.0), (500_000_000, 2.0), (3_000_000_000, 4.0)];
        assert_eq!(speed_at(&s, 250_000_000), Some(1.5));
        assert_eq!(speed_at(&s, 0), Some(1.0));
        assert_eq!(speed_at(&s, 1_000_000_000), None);
        assert_eq!(speed_at(&s, -1), None);
        assert_eq!(speed_at(&s, 3_000_000_001), None);
    }

    #[test]
    fn backwards_stamps_are_sorted_and_repeats_dropped() {
        let mk = |ns, index| Stamped {
            ns,
            index,
            zero_stamp: false,
            value: (),
        };
        let msgs = vec![mk(10, 1), mk(30, 2), mk(20, 3), mk(30, 4), mk(40, 5)];
        let mut damage = Vec::new();
        let out = order(msgs, "f", "/imu", true, &|ns| ns as f64, &mut damage);
        let idx: Vec<usize> = out.iter().map(|m| m.index).collect();
        assert_eq!(idx, [1, 3, 2, 5]);
        let causes: Vec<_> = damage.iter().map(|d| (d.cause, d.samples_lost)).collect();
        assert_eq!(
            causes,
            [
                (DamageCause::TimeBackwards, Loss::Exact(0)),
                (DamageCause::RepeatedStamp, Loss::Exact(1))
            ]
        );
        assert!(
            damage[0].detail.contains("message 3"),
            "{}",
            damage[0].detail
        );
        assert!(
            damage[1].detail.contains("message 4"),
            "{}",
            damage[1].detail
        );
    }
}
