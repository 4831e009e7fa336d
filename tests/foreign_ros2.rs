//! The ROS 2 bag reader on real bags (robot_localization's Husky and
//! Jackal recordings, converted to ROS 2 MCAP), checked against a decoding
//! written here apart from the reader: the messages are read with the mcap
//! crate and the fields taken at their byte offsets.
mod common;

use crossride::capture::damage::{DamageCause, Loss};
use crossride::capture::error::CaptureError;
use crossride::capture::foreign::ros2::{looks_like_ros2, read_ros2_bytes, TopicChoice};
use crossride::capture::foreign::SourceFormat;
use std::collections::BTreeMap;

const HUSKY: &str = "realdata/ros2/robot_localization_test1_husky_ros2.mcap";
const JACKAL: &str = "realdata/ros2/robot_localization_test2_jackal_ros2.mcap";
const TALKER: &str = "realdata/mcap/ros2-talker.mcap";

/// One message as the mcap crate gives it.
struct Raw {
    data: Vec<u8>,
}

/// The messages of each topic, in file order.
fn by_topic(bytes: &[u8]) -> BTreeMap<String, Vec<Raw>> {
    let mut out: BTreeMap<String, Vec<Raw>> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).unwrap() {
        let m = m.unwrap();
        out.entry(m.channel.topic.clone()).or_default().push(Raw {
            data: m.data.into_owned(),
        });
    }
    out
}

fn u32_at(d: &[u8], off: usize) -> u32 {
    u32::from_le_bytes(d[off..off + 4].try_into().unwrap())
}

fn f64_at(d: &[u8], off: usize) -> f64 {
    f64::from_le_bytes(d[off..off + 8].try_into().unwrap())
}

/// The header's stamp, ns (these bags are little-endian XCDR1, checked).
fn stamp_ns(d: &[u8]) -> i64 {
    assert_eq!(&d[..2], &[0, 1], "little-endian CDR");
    let sec = i64::from(i32::from_le_bytes(d[4..8].try_into().unwrap()));
    sec * 1_000_000_000 + i64::from(u32_at(d, 8))
}

/// Body offset just after the header's frame_id (the body starts after the
/// 4-byte encapsulation; the frame_id's length is at body offset 8).
fn after_frame(d: &[u8]) -> usize {
    12 + u32_at(d, 12) as usize
}

fn up(p: usize, a: usize) -> usize {
    p.div_ceil(a) * a
}

/// NavSatFix latitude and longitude: after the frame_id, status (i8) and
/// service (u16, 2-aligned), 8-aligned.
fn lat_lon(d: &[u8]) -> (f64, f64) {
    let p = up(up(after_frame(d) + 1, 2) + 2, 8);
    (f64_at(d, 4 + p), f64_at(d, 4 + p + 8))
}

/// Imu linear_acceleration: after orientation (4), its covariance (9),
/// angular_velocity (3) and its covariance (9), all f64, 8-aligned.
fn linear_acceleration(d: &[u8]) -> [f64; 3] {
    let p = up(after_frame(d), 8) + 25 * 8;
    [0, 1, 2].map(|i| f64_at(d, 4 + p + 8 * i))
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    s / n as f64
}

#[test]
fn husky_matches_an_independent_decoding() {
    let bytes = common::shared_bytes(HUSKY);
    let raw = by_topic(&bytes);
    let (imu, fix) = (&raw["/imu/data"], &raw["/fix"]);
    assert_eq!((imu.len(), fix.len()), (11865, 989));
    let t0 = imu
        .iter()
        .chain(fix)
        .map(|m| stamp_ns(&m.data))
        .min()
        .unwrap();

    let src = read_ros2_bytes(&bytes, HUSKY, &TopicChoice::default()).unwrap();
    assert_eq!(src.format, SourceFormat::Ros2Mcap);
    assert!(src.damage.is_empty(), "{:?}", src.damage);
    let start = src.start_utc.expect("the Husky's stamps are UTC");
    assert!((start.timestamp_nanos_opt().unwrap() - t0).abs() < 1_000_000);
    assert_eq!(start.to_rfc3339(), "2015-05-21T19:11:37.988949113+00:00");

    let acc = src.accel.as_ref().unwrap();
    assert_eq!(acc.origin, "/imu/data");
    assert_eq!(acc.t_s.len(), 11865);
    assert!(acc.t_s.windows(2).all(|w| w[1] > w[0]), "ascending");
    let t_last_s = (imu.iter().map(|m| stamp_ns(&m.data)).max().unwrap() - t0) as f64 * 1e-9;
    assert!((acc.t_s[0] - 0.0).abs() < 1e-3);
    assert!(
        (acc.t_s.last().unwrap() - t_last_s).abs() < 1e-3,
        "{t_last_s}"
    );
    assert!((t_last_s - 395.29).abs() < 0.01, "{t_last_s}");
    // Gravity on +Y: the IMU is mounted on its side.
    let mean_y = mean(acc.xyz_mps2.iter().map(|a| a[1]));
    let mean_y_raw = mean(imu.iter().map(|m| linear_acceleration(&m.data)[1]));
    assert!((mean_y - mean_y_raw).abs() < 1e-9);
    assert!((9.5..10.1).contains(&mean_y), "{mean_y}");
    for axis in [0, 2] {
        let m = mean(acc.xyz_mps2.iter().map(|a| a[axis]));
        assert!(m.abs() < 1.0, "axis {axis}: {m}");
    }

    assert_eq!(src.fixes.len(), 989);
    for (f, r, n) in [
        (&src.fixes[0], &fix[0], 1),
        (src.fixes.last().unwrap(), fix.last().unwrap(), 989),
    ] {
        let (lat, lon) = lat_lon(&r.data);
        assert!((f.lat_deg - lat).abs() < 1e-7 && (f.lon_deg - lon).abs() < 1e-7);
        let t_s = (stamp_ns(&r.data) - t0) as f64 * 1e-9;
        assert!((f.t_s - t_s).abs() < 1e-3, "{} vs {t_s}", f.t_s);
        assert_eq!(f.position, format!("message {n}"));
        assert!(f.valid);
        assert_eq!(f.course_deg, None);
    }
    // Every fix, in file order (the stamps on /fix never go back).
    for (f, r) in src.fixes.iter().zip(fix) {
        let (lat, lon) = lat_lon(&r.data);
        assert!((f.lat_deg - lat).abs() < 1e-7 && (f.lon_deg - lon).abs() < 1e-7);
    }
    assert!((src.fixes[0].lat_deg - 42.375812).abs() < 1e-7);
    assert!((src.fixes[0].lon_deg - -71.1473947).abs() < 1e-7);
    let last = src.fixes.last().unwrap();
    assert!((last.lat_deg - 42.3757998).abs() < 1e-7);
    assert!((last.lon_deg - -71.1472322).abs() < 1e-7);
    assert!((last.t_s - 395.239).abs() < 1e-3, "{}", last.t_s);
    // The one odometry topic gives the speed, a wheeled robot's walking pace.
    let speeds: Vec<f64> = src.fixes.iter().filter_map(|f| f.speed_mps).collect();
    assert!(speeds.len() > 900, "{}", speeds.len());
    assert!(speeds.iter().all(|s| (0.0..3.0).contains(s)));
    let notes = src.notes.join("\n");
    assert!(
        notes.contains("/imu/data") && notes.contains("30.0"),
        "{notes}"
    );
    assert!(
        notes.contains("/fix") && notes.contains("2.50 Hz"),
        "{notes}"
    );
    assert!(notes.contains("/husky_velocity_controller/odom"), "{notes}");
    assert!(notes.contains("imu_link"), "{notes}");
    eprintln!(
        "husky: {} samples, {} fixes, mean y {mean_y:.4} m/s², first fix {:.7} {:.7}, last {:.7} {:.7} at {:.3} s",
        acc.t_s.len(),
        src.fixes.len(),
        src.fixes[0].lat_deg,
        src.fixes[0].lon_deg,
        last.lat_deg,
        last.lon_deg,
        last.t_s
    );
}

#[test]
fn jackal_is_an_accelerometer_without_gps() {
    let bytes = common::shared_bytes(JACKAL);
    let raw = by_topic(&bytes);
    let imu = &raw["/imu/data"];
    let src = read_ros2_bytes(&bytes, JACKAL, &TopicChoice::default()).unwrap();
    let acc = src.accel.as_ref().unwrap();
    assert_eq!(acc.t_s.len(), imu.len());
    assert_eq!(imu.len(), 3061);
    assert!(src.fixes.is_empty());
    // Its stamps are the simulated clock of a ROS 1 playback (47.58 s):
    // not a date.
    assert_eq!(src.start_utc, None);
    let t0 = imu.iter().map(|m| stamp_ns(&m.data)).min().unwrap();
    assert_eq!(t0, 47_580_000_000);
    let last_s = (stamp_ns(&imu.last().unwrap().data) - t0) as f64 * 1e-9;
    assert!((acc.t_s.last().unwrap() - last_s).abs() < 1e-3);
    let rate_hz = (acc.t_s.len() - 1) as f64 / acc.t_s.last().unwrap();
    assert!((rate_hz - 50.0).abs() < 0.1, "{rate_hz}");
    let mean_z = mean(acc.xyz_mps2.iter().map(|a| a[2]));
    let mean_z_raw = mean(imu.iter().map(|m| linear_acceleration(&m.data)[2]));
    assert!((mean_z - mean_z_raw).abs() < 1e-9);
    assert!((9.5..10.1).contains(&mean_z), "{mean_z}");
    let notes = src.notes.join("\n");
    assert!(
        notes.contains("no sensor_msgs/msg/NavSatFix topic"),
        "{notes}"
    );
    assert!(notes.contains("not UTC"), "{notes}");
    eprintln!(
        "jackal: {} samples, {rate_hz:.2} Hz, mean z {mean_z:.4} m/s²",
        acc.t_s.len()
    );
}

#[test]
fn a_bag_without_imu_or_fix_is_refused_naming_its_topics() {
    let bytes = common::shared_bytes(TALKER);
    match read_ros2_bytes(&bytes, TALKER, &TopicChoice::default()) {
        Err(e @ CaptureError::NotACapture { .. }) => {
            let text = e.to_string();
            assert!(text.contains("/topic (std_msgs/msg/String, cdr)"), "{text}");
            assert!(text.contains("sensor_msgs/msg/Imu"), "{text}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_cut_bag_keeps_what_precedes_the_cut() {
    let bytes = common::shared_bytes(HUSKY);
    let full = read_ros2_bytes(&bytes, HUSKY, &TopicChoice::default()).unwrap();
    let full_acc = full.accel.unwrap();
    let cut = &bytes[..bytes.len() * 6 / 10];
    assert!(looks_like_ros2(cut));
    let src = read_ros2_bytes(cut, "cut.mcap", &TopicChoice::default()).unwrap();
    let acc = src.accel.unwrap();
    let n = acc.t_s.len();
    assert!(n > 5000 && n < full_acc.t_s.len(), "{n}");
    assert_eq!(acc.xyz_mps2[..], full_acc.xyz_mps2[..n]);
    assert_eq!(acc.t_s[..], full_acc.t_s[..n]);
    assert!(!src.fixes.is_empty() && src.fixes.len() < full.fixes.len());
    assert_eq!(src.fixes[..], full.fixes[..src.fixes.len()]);
    assert_eq!(src.damage.len(), 1, "{:?}", src.damage);
    let d = &src.damage[0];
    assert_eq!(d.cause, DamageCause::Truncated);
    assert_eq!(d.bytes, Some([cut.len() as u64; 2]));
    assert_eq!(d.samples_lost, Loss::Unknown);
    eprintln!(
        "cut at {}: {n} samples, {} fixes; {}",
        cut.len(),
        src.fixes.len(),
        d.human()
    );

    // Any cut reads or is refused, never panics; a cut inside the first
    // chunk leaves no message and is refused with the place.
    for tenth in 0..10 {
        let cut = &bytes[..bytes.len() * tenth / 10 + 17];
        match read_ros2_bytes(cut, "cut.mcap", &TopicChoice::default()) {
            Ok(s) => assert!(s.accel.is_some_and(|a| !a.t_s.is_empty())),
            Err(CaptureError::BadMcap { offset, detail, .. }) => {
                assert!(tenth < 2, "cut at {tenth}/10: {detail}");
                assert!(
                    offset == cut.len() as u64 || offset == 0,
                    "{offset}: {detail}"
                );
            }
            Err(e) => panic!("cut at {tenth}/10: {e}"),
        }
    }
}

#[test]
fn only_ros2_bags_look_like_ros2() {
    for f in [HUSKY, JACKAL, TALKER] {
        assert!(looks_like_ros2(&common::shared_bytes(f)), "{f}");
    }
    let mut fixtures = 0;
    for e in std::fs::read_dir(common::root().join("fixtures")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "mcap") {
            fixtures += 1;
            assert!(
                !looks_like_ros2(&std::fs::read(&p).unwrap()),
                "{}",
                p.display()
            );
        }
    }
    assert!(fixtures >= 1);
    assert!(!looks_like_ros2(b"not an mcap file"));
    assert!(!looks_like_ros2(&[]));
}

// ---- a bag made here: topic choice, damage, stamps ----

/// Little-endian XCDR1, padded from the byte after the encapsulation.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Cdr {
        Cdr(vec![0, 1, 0, 0])
    }
    fn pad(&mut self, a: usize) {
        while !(self.0.len() - 4).is_multiple_of(a) {
            self.0.push(0);
        }
    }
    fn u32(&mut self, v: u32) -> &mut Self {
        self.pad(4);
        self.0.extend(v.to_le_bytes());
        self
    }
    fn f64(&mut self, v: f64) -> &mut Self {
        self.pad(8);
        self.0.extend(v.to_le_bytes());
        self
    }
    fn header(&mut self, sec: u32, nsec: u32, frame: &str) -> &mut Self {
        self.u32(sec).u32(nsec).u32(frame.len() as u32 + 1);
        self.0.extend(frame.as_bytes());
        self.0.push(0);
        self
    }
}

fn imu_msg(sec: u32, nsec: u32, acc: [f64; 3]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(sec, nsec, "imu");
    for _ in 0..25 {
        c.f64(0.0);
    }
    for a in acc {
        c.f64(a);
    }
    for _ in 0..9 {
        c.f64(0.0);
    }
    c.0
}

fn fix_msg(sec: u32, status: i8, lat: f64) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(sec, 0, "gps");
    c.0.push(status as u8);
    c.0.extend([0, 1, 0]); // pad, service
    c.f64(lat).f64(8.5).f64(100.0);
    for _ in 0..9 {
        c.f64(0.0);
    }
    c.0.push(0);
    c.0
}

/// `(log_time_ns, payload)` of each message of a topic.
type Messages = Vec<(u64, Vec<u8>)>;

/// A bag of `(topic, schema, messages)`.
fn bag(topics: &[(&str, &str, Messages)]) -> Vec<u8> {
    let mut w = mcap::Writer::new(std::io::Cursor::new(Vec::new())).unwrap();
    for (topic, schema, msgs) in topics {
        let s = w.add_schema(schema, "ros2msg", b"").unwrap();
        let ch = w.add_channel(s, topic, "cdr", &BTreeMap::new()).unwrap();
        for (i, (log, data)) in msgs.iter().enumerate() {
            let h = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: i as u32,
                log_time: *log,
                publish_time: *log,
            };
            w.write_to_known_channel(&h, data).unwrap();
        }
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

const IMU: &str = "sensor_msgs/msg/Imu";
const FIX: &str = "sensor_msgs/msg/NavSatFix";
const T: u32 = 1_700_000_000;

fn made_bag() -> Vec<u8> {
    let a = vec![
        (0, imu_msg(T, 0, [1.0, 2.0, 9.8])),
        (0, imu_msg(T, 200_000_000, [1.0, 2.0, 9.9])),
        (0, imu_msg(T, 100_000_000, [1.0, 2.0, 10.0])), // backwards
        (0, imu_msg(T, 100_000_000, [1.0, 2.0, 10.1])), // repeats
        (0, vec![0, 1, 0, 0, 1, 2]),                    // too short
        (
            u64::from(T + 1) * 1_000_000_000,
            imu_msg(0, 0, [0.0, 0.0, 9.7]),
        ), // no stamp
    ];
    let b = vec![(0, imu_msg(T, 0, [0.0; 3]))];
    let f = vec![
        (0, fix_msg(T, 0, 47.0)),
        (0, fix_msg(T + 1, -1, 47.1)),
        (0, fix_msg(T + 2, 0, f64::NAN)),
        (0, vec![0, 0x0a, 0, 0, 0, 0, 0, 0]), // PL_CDR2
    ];
    bag(&[("/imu/a", IMU, a), ("/imu/b", IMU, b), ("/fix", FIX, f)])
}

#[test]
fn several_imu_topics_need_a_choice() {
    let bytes = made_bag();
    assert!(looks_like_ros2(&bytes));
    let e = read_ros2_bytes(&bytes, "m.mcap", &TopicChoice::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.contains("; several sensor_msgs/msg/Imu topics: choose one with --imu-topic"),
        "{text}"
    );
    assert!(text.contains("/imu/a (sensor_msgs/msg/Imu, cdr)"), "{text}");
    let wrong = TopicChoice {
        imu: Some("/imu/c".into()),
        fix: None,
    };
    let text = read_ros2_bytes(&bytes, "m.mcap", &wrong)
        .unwrap_err()
        .to_string();
    assert!(
        text.contains("/imu/c") && text.contains("--imu-topic"),
        "{text}"
    );
    let b = TopicChoice {
        imu: Some("/imu/b".into()),
        fix: None,
    };
    let src = read_ros2_bytes(&bytes, "m.mcap", &b).unwrap();
    assert_eq!(src.accel.unwrap().origin, "/imu/b");
}

#[test]
fn damaged_and_disordered_messages_are_recorded() {
    let bytes = made_bag();
    let choice = TopicChoice {
        imu: Some("/imu/a".into()),
        fix: Some("/fix".into()),
    };
    let src = read_ros2_bytes(&bytes, "m.mcap", &choice).unwrap();
    let acc = src.accel.unwrap();
    // Sorted, the repeat dropped, the stampless one at its log time.
    assert_eq!(acc.t_s, [0.0, 0.1, 0.2, 1.0]);
    assert_eq!(
        acc.xyz_mps2.iter().map(|a| a[2]).collect::<Vec<_>>(),
        [9.8, 10.0, 9.9, 9.7]
    );
    assert_eq!(
        src.start_utc.unwrap().timestamp(),
        i64::from(T),
        "t_s = 0 is the earliest stamp"
    );
    let cost: Vec<_> = src
        .damage
        .iter()
        .map(|d| (d.cause, d.samples_lost, d.sentences_lost))
        .collect();
    use DamageCause::*;
    use Loss::Exact;
    assert_eq!(
        cost,
        [
            (BadMessage, Exact(1), Exact(0)),
            (BadMessage, Exact(0), Exact(1)),
            (TimeBackwards, Exact(0), Exact(0)),
            (RepeatedStamp, Exact(1), Exact(0)),
        ],
        "{:#?}",
        src.damage
    );
    assert!(src.damage[0].detail.contains("/imu/a message 5"));
    assert!(src.damage[1].detail.contains("/fix message 4"));
    assert!(src.damage[2].detail.contains("message 3"));
    assert!(src.damage[3].detail.contains("message 4"));
    let fixes = &src.fixes;
    assert_eq!(fixes.len(), 3);
    assert_eq!(
        fixes.iter().map(|f| f.valid).collect::<Vec<_>>(),
        [true, false, false]
    );
    assert_eq!(fixes[1].position, "message 2");
    assert_eq!(fixes[1].t_s, 1.0);
    assert_eq!(fixes[0].alt_m, Some(100.0));
    assert!(fixes.iter().all(|f| f.speed_mps.is_none()));
}

#[test]
fn a_bag_with_fixes_only_is_read() {
    let bytes = bag(&[(
        "/gps",
        FIX,
        vec![(0, fix_msg(T, 0, 47.0)), (0, fix_msg(T + 1, 2, 47.5))],
    )]);
    let src = read_ros2_bytes(&bytes, "g.mcap", &TopicChoice::default()).unwrap();
    assert!(src.accel.is_none());
    assert_eq!(src.fixes.len(), 2);
    assert_eq!(src.fixes[1].lat_deg, 47.5);
    assert!(src
        .notes
        .iter()
        .any(|n| n.contains("no sensor_msgs/msg/Imu topic")));
}
