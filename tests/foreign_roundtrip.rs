//! The bundled 4-minute field day written as the real loggers write it (a
//! ROS 2 bag, a phyphox export, a Sensor Logger export), at 100 Hz, with
//! the floor accelerometer as the device and the device tilted in its
//! holder, and `crossride passes` run on each: the same passes as on the
//! capture itself, with figures within a few per cent.
//!
//! The writers are written here from the formats' own descriptions, not
//! with the library's foreign-format code, so that a reader and a writer
//! sharing one misreading of a format cannot agree with each other. Each
//! writes what its logger writes beside the samples: a bag has the GPS
//! driver's `/vel` (without a speed the bumps' windows are placed with a
//! speed from the positions, which moves them by up to 0.05 s), the
//! phyphox export the current app's Location headers and a Sensor Logger
//! export the gravity-removed Accelerometer.csv beside the total one.
mod common;

use chrono::{DateTime, Utc};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// The native capture's rate over the device's: each device sample is the
/// mean of this many native samples (a crude anti-alias filter, as a
/// phone's own).
const DECIMATE: usize = 10;

/// Tolerance on a pass's a_w against the native capture's, relative.
const AW_TOL: f64 = 0.06;

/// Tolerance on a pass's start relative to the first pass's start, s.
const T_TOL_S: f64 = 0.05;

/// The tilt of the device in its holder: pitched 20° about its x axis,
/// then 10° about its y axis.
const TILT_X_DEG: f64 = 20.0;
const TILT_Y_DEG: f64 = 10.0;

/// One GPS fix as the device's GPS gave it, on the logger clock.
struct DevFix {
    t_s: f64,
    lat: f64,
    lon: f64,
    alt_m: Option<f64>,
    speed_mps: Option<f64>,
    course_deg: Option<f64>,
}

/// The field day as a one-accelerometer device recorded it.
struct Device {
    /// UTC of the logger's `t_s = 0`.
    start: DateTime<Utc>,
    /// Sample times on the logger clock, s.
    t_s: Vec<f64>,
    /// Specific force in the device's frame, m/s² (gravity included).
    xyz: Vec<[f64; 3]>,
    fixes: Vec<DevFix>,
}

impl Device {
    /// UTC of logger time `t_s`, ns since the epoch.
    fn epoch_ns(&self, t_s: f64) -> i64 {
        self.start.timestamp_nanos_opt().unwrap() + (t_s * 1e9).round() as i64
    }
}

/// The car's "up" in the device's frame: e_z turned by the tilt.
fn device_up() -> [f64; 3] {
    let (a, b) = (TILT_X_DEG.to_radians(), TILT_Y_DEG.to_radians());
    [a.cos() * b.sin(), -a.sin(), a.cos() * b.cos()]
}

fn stem() -> String {
    common::fixture("fieldday-4min").display().to_string()
}

fn catalog() -> String {
    common::fixture("fieldday-4min.catalog.geojson")
        .display()
        .to_string()
}

/// The fixture's floor channel decimated to 100 Hz and put into the
/// device's frame, and its NMEA fixes.
fn device() -> Device {
    let cap = crossride::capture::read(&stem()).unwrap();
    let floor = cap.floor.clone().expect("the fixture has a floor channel");
    let rate = cap.meta.sample_rate_hz;
    assert_eq!(rate, 1000.0, "the fixture is 1000 Hz");
    let up = device_up();
    let (mut t_s, mut xyz) = (Vec::new(), Vec::new());
    for b in &cap.blocks {
        for (k, chunk) in b.floor_v.chunks_exact(DECIMATE).enumerate() {
            let a = chunk.iter().map(|v| floor.to_mps2(*v)).sum::<f64>() / DECIMATE as f64;
            // a mean of ten is centred on its middle: stamped there, it
            // keeps the native clock
            let i = (k * DECIMATE) as f64 + (DECIMATE - 1) as f64 / 2.0;
            t_s.push(b.t0_s + i / rate);
            xyz.push(up.map(|u| u * a));
        }
    }
    let start: DateTime<Utc> = DateTime::parse_from_rfc3339(&cap.meta.logger_start_utc)
        .unwrap()
        .into();
    let rep = crossride::capture::nmea::decode_capture(&cap);
    let fixes: Vec<DevFix> = rep
        .fixes
        .iter()
        .filter(|f| f.valid)
        .map(|f| DevFix {
            // where the device's GPS delivered it: the logger's stamp
            t_s: f.t_s.expect("the fixture's sentences are stamped"),
            lat: f.lat_deg,
            lon: f.lon_deg,
            alt_m: f.alt_m,
            speed_mps: f.speed_mps,
            course_deg: f.course_deg,
        })
        .collect();
    assert!(fixes.len() > 200, "{} fixes", fixes.len());
    Device {
        start,
        t_s,
        xyz,
        fixes,
    }
}

// ---------------------------------------------------------------- ROS 2

/// A CDR little-endian (XCDR1) message: alignment counts from the byte
/// after the 4-byte encapsulation header, doubles align to 8.
struct Cdr(Vec<u8>);

impl Cdr {
    fn new() -> Cdr {
        Cdr(vec![0x00, 0x01, 0x00, 0x00])
    }
    fn align(&mut self, n: usize) {
        while !(self.0.len() - 4).is_multiple_of(n) {
            self.0.push(0);
        }
    }
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.align(2);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn i32(&mut self, v: i32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.align(4);
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64s(&mut self, vs: &[f64]) {
        for v in vs {
            self.align(8);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
    }
    fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.0.extend_from_slice(s.as_bytes());
        self.0.push(0);
    }
    /// `std_msgs/msg/Header`: `builtin_interfaces/Time stamp`, `frame_id`.
    fn header(&mut self, ns: i64, frame: &str) {
        self.i32(i32::try_from(ns.div_euclid(1_000_000_000)).unwrap());
        self.u32(ns.rem_euclid(1_000_000_000) as u32);
        self.string(frame);
    }
}

const HEADER_DEF: &str =
    "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

fn imu_schema() -> String {
    format!(
        "std_msgs/Header header
geometry_msgs/Quaternion orientation
float64[9] orientation_covariance
geometry_msgs/Vector3 angular_velocity
float64[9] angular_velocity_covariance
geometry_msgs/Vector3 linear_acceleration
float64[9] linear_acceleration_covariance
{HEADER_DEF}================================================================================
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"
    )
}

fn fix_schema() -> String {
    format!(
        "std_msgs/Header header
NavSatStatus status
float64 latitude
float64 longitude
float64 altitude
float64[9] position_covariance
uint8 position_covariance_type
{HEADER_DEF}================================================================================
MSG: sensor_msgs/NavSatStatus
int8 status
uint16 service
"
    )
}

fn twist_schema() -> String {
    format!(
        "std_msgs/Header header
Twist twist
{HEADER_DEF}================================================================================
MSG: geometry_msgs/Twist
Vector3 linear
Vector3 angular
================================================================================
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"
    )
}

fn imu_message(ns: i64, a: [f64; 3]) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(ns, "imu_link");
    c.f64s(&[0.0, 0.0, 0.0, 1.0]);
    // covariance[0] = -1: the driver gives no orientation (REP 145)
    let mut no_orientation = [0.0; 9];
    no_orientation[0] = -1.0;
    c.f64s(&no_orientation);
    c.f64s(&[0.0; 3]);
    c.f64s(&[0.0; 9]);
    c.f64s(&a);
    let mut cov = [0.0; 9];
    for k in [0, 4, 8] {
        cov[k] = 1e-4;
    }
    c.f64s(&cov);
    c.0
}

fn fix_message(ns: i64, f: &DevFix) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(ns, "gps");
    c.u8(0); // STATUS_FIX
    c.u16(1); // SERVICE_GPS
    c.f64s(&[f.lat, f.lon, f.alt_m.unwrap_or(f64::NAN)]);
    let mut cov = [0.0; 9];
    for k in [0, 4] {
        cov[k] = 4.0;
    }
    cov[8] = 16.0;
    c.f64s(&cov);
    c.u8(1); // COVARIANCE_TYPE_APPROXIMATED
    c.0
}

/// `geometry_msgs/msg/TwistStamped` as nmea_navsat_driver publishes an
/// RMC's speed and course: x east, y north.
fn vel_message(ns: i64, speed_mps: f64, course_deg: f64) -> Vec<u8> {
    let mut c = Cdr::new();
    c.header(ns, "gps");
    let (s, co) = course_deg.to_radians().sin_cos();
    c.f64s(&[speed_mps * s, speed_mps * co, 0.0]);
    c.f64s(&[0.0; 3]);
    c.0
}

/// A ROS 2 bag as rosbag2's MCAP storage writes it (`ros2msg` schemas,
/// CDR messages, in log-time order) of an IMU driver's `/imu` and
/// nmea_navsat_driver's `/fix` and `/vel`: every stamp the UTC time at
/// which the driver had the sample (the logger's clock), and the log
/// times the stamps.
fn write_ros2(dev: &Device, path: &Path) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let opts = mcap::WriteOptions::new().profile("ros2");
    let mut w = opts.create(file).unwrap();
    let qos =
        std::collections::BTreeMap::from([("offered_qos_profiles".to_string(), String::new())]);
    let imu_schema = w
        .add_schema("sensor_msgs/msg/Imu", "ros2msg", imu_schema().as_bytes())
        .unwrap();
    let fix_schema = w
        .add_schema(
            "sensor_msgs/msg/NavSatFix",
            "ros2msg",
            fix_schema().as_bytes(),
        )
        .unwrap();
    let twist_schema = w
        .add_schema(
            "geometry_msgs/msg/TwistStamped",
            "ros2msg",
            twist_schema().as_bytes(),
        )
        .unwrap();
    let imu = w.add_channel(imu_schema, "/imu", "cdr", &qos).unwrap();
    let fix = w.add_channel(fix_schema, "/fix", "cdr", &qos).unwrap();
    let vel = w.add_channel(twist_schema, "/vel", "cdr", &qos).unwrap();
    let mut msgs: Vec<(i64, u16, Vec<u8>)> = Vec::new();
    for (t, a) in dev.t_s.iter().zip(&dev.xyz) {
        let ns = dev.epoch_ns(*t);
        msgs.push((ns, imu, imu_message(ns, *a)));
    }
    for f in &dev.fixes {
        let ns = dev.epoch_ns(f.t_s);
        msgs.push((ns, fix, fix_message(ns, f)));
        if let (Some(v), Some(c)) = (f.speed_mps, f.course_deg) {
            msgs.push((ns, vel, vel_message(ns, v, c)));
        }
    }
    msgs.sort_by_key(|m| m.0);
    let mut seq = std::collections::HashMap::new();
    for (ns, channel_id, data) in msgs {
        let s = seq.entry(channel_id).or_insert(0u32);
        *s += 1;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: *s,
            log_time: u64::try_from(ns).unwrap(),
            publish_time: u64::try_from(ns).unwrap(),
        };
        w.write_to_known_channel(&header, &data).unwrap();
    }
    w.finish().unwrap();
}

// -------------------------------------------------------------- phyphox

/// A number as phyphox's CSV export writes it (Java's `0.000000000E0`).
fn phy(v: f64) -> String {
    format!("{v:.9E}")
}

/// A phyphox export folder: the "Acceleration (with g)" experiment's
/// table and the current app's "Location (GPS)" table, times since the
/// experiment's start, and `meta/time.csv` tying that start to the
/// phone's clock.
fn write_phyphox(dev: &Device, dir: &Path) {
    std::fs::create_dir_all(dir.join("meta")).unwrap();
    // the experiment starts at the first sample, as phyphox's tables do
    let t0 = dev.t_s[0];
    let mut acc = String::from(
        "\"Time (s)\",\"Acceleration x (m/s^2)\",\"Acceleration y (m/s^2)\",\"Acceleration z (m/s^2)\",\"Absolute acceleration (m/s^2)\"\n",
    );
    for (t, a) in dev.t_s.iter().zip(&dev.xyz) {
        let abs = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        let cells = [t - t0, a[0], a[1], a[2], abs].map(phy);
        writeln!(acc, "{}", cells.join(",")).unwrap();
    }
    std::fs::write(dir.join("Accelerometer.csv"), acc).unwrap();
    let mut loc = String::from(
        "\"Time (s)\",\"Latitude (°)\",\"Longitude (°)\",\"Altitude (m)\",\"Altitude WGS84 (m)\",\"Speed (m/s)\",\"Direction (°)\",\"Distance (km)\",\"Horizontal Accuracy (m)\",\"Vertical Accuracy (m)\",\"Satellites\"\n",
    );
    let mut km = 0.0;
    for (i, f) in dev.fixes.iter().enumerate() {
        if i > 0 {
            let p = &dev.fixes[i - 1];
            km += crossride::capture::nmea::haversine_m(p.lat, p.lon, f.lat, f.lon) / 1000.0;
        }
        let alt = f.alt_m.unwrap_or(0.0);
        let cells = [
            f.t_s - t0,
            f.lat,
            f.lon,
            alt,
            // the ellipsoid's height, 30 m off the sea level's: a reader
            // taking it for the altitude is caught
            alt + 30.0,
            f.speed_mps.unwrap_or(-1.0),
            f.course_deg.unwrap_or(-1.0),
            km,
            4.0,
            6.0,
            12.0,
        ]
        .map(phy);
        writeln!(loc, "{}", cells.join(",")).unwrap();
    }
    std::fs::write(dir.join("Location.csv"), loc).unwrap();
    let text = |t: f64| {
        let utc = dev.start + chrono::Duration::nanoseconds((t * 1e9).round() as i64);
        format!("{} UTC+00:00", utc.format("%Y-%m-%d %H:%M:%S%.3f"))
    };
    let sys = |t: f64| dev.epoch_ns(t) as f64 * 1e-9;
    let end = *dev.t_s.last().unwrap();
    let time = format!(
        "\"event\",\"experiment time\",\"system time\",\"system time text\"\n\"START\",{},{:.3},\"{}\"\n\"PAUSE\",{},{:.3},\"{}\"\n",
        phy(0.0),
        sys(t0),
        text(t0),
        phy(end - t0),
        sys(end),
        text(end)
    );
    std::fs::write(dir.join("meta/time.csv"), time).unwrap();
    std::fs::write(
        dir.join("meta/device.csv"),
        "\"property\",\"value\"\n\"version\",\"1.2.0\"\n\"deviceModel\",\"test\"\n",
    )
    .unwrap();
}

// -------------------------------------------------------- Sensor Logger

/// A Sensor Logger export folder: `TotalAcceleration.csv` (gravity
/// included) beside `Accelerometer.csv` (gravity removed, as the app
/// writes it), nanosecond epochs and seconds since the recording's start,
/// and `Location.csv`.
fn write_sensor_logger(dev: &Device, dir: &Path) {
    std::fs::create_dir_all(dir).unwrap();
    let t0 = dev.t_s[0];
    let up = device_up();
    let head = "time,seconds_elapsed,z,y,x\n";
    let (mut total, mut user) = (String::from(head), String::from(head));
    for (t, a) in dev.t_s.iter().zip(&dev.xyz) {
        let ns = dev.epoch_ns(*t);
        let g = up.map(|u| u * crossride::capture::G_MPS2);
        writeln!(total, "{ns},{},{},{},{}", t - t0, a[2], a[1], a[0]).unwrap();
        writeln!(
            user,
            "{ns},{},{},{},{}",
            t - t0,
            a[2] - g[2],
            a[1] - g[1],
            a[0] - g[0]
        )
        .unwrap();
    }
    std::fs::write(dir.join("TotalAcceleration.csv"), total).unwrap();
    std::fs::write(dir.join("Accelerometer.csv"), user).unwrap();
    let mut loc = String::from(
        "time,seconds_elapsed,bearingAccuracy,speedAccuracy,verticalAccuracy,horizontalAccuracy,speed,bearing,altitude,longitude,latitude\n",
    );
    for f in &dev.fixes {
        writeln!(
            loc,
            "{},{},10,0.5,6,4,{},{},{},{},{}",
            dev.epoch_ns(f.t_s),
            f.t_s - t0,
            f.speed_mps.unwrap_or(-1.0),
            f.course_deg.unwrap_or(-1.0),
            f.alt_m.unwrap_or(0.0),
            f.lon,
            f.lat
        )
        .unwrap();
    }
    std::fs::write(dir.join("Location.csv"), loc).unwrap();
}

// ---------------------------------------------------------------- checks

fn json(args: &[&str]) -> Value {
    let (code, out, err) = common::crossride(args);
    assert_eq!(code, 0, "{args:?}: {err}");
    serde_json::from_str(&out).unwrap_or_else(|e| panic!("{args:?}: {e}\n{out}"))
}

fn passes_of(capture: &str) -> Value {
    json(&["passes", capture, "--catalog", &catalog(), "--json"])
}

fn num(v: &Value, k: &str) -> f64 {
    v[k].as_f64()
        .unwrap_or_else(|| panic!("{k} is not a number: {v}"))
}

/// The worst differences of one format's passes from the native's.
struct Worst {
    aw_floor: f64,
    awz_seat: f64,
    t_start_s: f64,
}

/// `got`'s passes against `native`'s: the same passes in the same order,
/// each ok, its figures within the tolerances.
fn compare(what: &str, native: &Value, got: &Value) -> Worst {
    let n = native["passes"].as_array().unwrap();
    let g = got["passes"].as_array().unwrap();
    let key = |p: &Value| (p["place_id"].clone(), p["direction"].clone());
    assert_eq!(
        n.iter().map(key).collect::<Vec<_>>(),
        g.iter().map(key).collect::<Vec<_>>(),
        "{what}: the passes"
    );
    let summary = &got["captures"][0];
    assert_eq!(summary["seat_source"], "floor_model", "{what}: {summary}");
    assert_eq!(summary["bandwidth_limited_hz"], 50.0, "{what}");
    let (n0, g0) = (num(&n[0], "t_start_s"), num(&g[0], "t_start_s"));
    let mut worst = Worst {
        aw_floor: 0.0,
        awz_seat: 0.0,
        t_start_s: 0.0,
    };
    for (a, b) in n.iter().zip(g) {
        let at = format!("{what} {} {}", b["place_id"], b["direction"]);
        assert_eq!(b["status"], "ok", "{at}: {b}");
        let flags: Vec<&str> = b["flags"]
            .as_array()
            .unwrap()
            .iter()
            .filter_map(Value::as_str)
            .collect();
        for f in ["seat_from_floor_model", "bandwidth_limited"] {
            assert!(flags.contains(&f), "{at}: no {f} in {flags:?}");
        }
        let rel = |k: &str| num(b, k) / num(a, k) - 1.0;
        let (floor, seat) = (rel("aw_floor"), rel("awz_seat"));
        let dt = (num(b, "t_start_s") - g0) - (num(a, "t_start_s") - n0);
        eprintln!(
            "{at}: aw_floor {:+.2} %, awz_seat {:+.2} %, start {:+.4} s",
            100.0 * floor,
            100.0 * seat,
            dt
        );
        assert!(floor.abs() <= AW_TOL, "{at}: aw_floor {floor:+.4}");
        assert!(seat.abs() <= AW_TOL, "{at}: awz_seat {seat:+.4}");
        assert!(dt.abs() <= T_TOL_S, "{at}: start {dt:+.4} s");
        worst.aw_floor = worst.aw_floor.max(floor.abs());
        worst.awz_seat = worst.awz_seat.max(seat.abs());
        worst.t_start_s = worst.t_start_s.max(dt.abs());
    }
    eprintln!(
        "{what}: {} passes; worst aw_floor {:.2} %, awz_seat {:.2} %, relative start {:.4} s",
        g.len(),
        100.0 * worst.aw_floor,
        100.0 * worst.awz_seat,
        worst.t_start_s
    );
    worst
}

/// `info` read the source as `format`, at 100 Hz, with the tilt found and
/// the start's UTC time; `gps` gives every fix with its speed and altitude.
fn check_info(what: &str, path: &str, format: &str, dev: &Device) {
    let info = json(&["info", path, "--json"]);
    assert_eq!(info["format"], format, "{what}");
    let o = &info["origin"];
    assert_eq!(o["timing"]["rate_hz"], 100.0, "{what}: {o}");
    assert_eq!(o["vertical"]["nearest_axis"], "+z", "{what}: {o}");
    let want = (TILT_X_DEG.to_radians().cos() * TILT_Y_DEG.to_radians().cos())
        .acos()
        .to_degrees();
    let tilt = num(&o["vertical"], "tilt_deg");
    assert!(
        (tilt - want).abs() < 0.1,
        "{what}: tilt {tilt}° against {want}°"
    );
    // every source starts at its first sample
    let start: DateTime<Utc> =
        DateTime::parse_from_rfc3339(info["logger_start_utc"].as_str().unwrap())
            .unwrap()
            .into();
    let off_ns = dev.epoch_ns(dev.t_s[0]) - start.timestamp_nanos_opt().unwrap();
    assert!(
        off_ns.abs() <= 1_000_000,
        "{what}: start {start} is {off_ns} ns off"
    );
    let (code, out, err) = common::crossride(&["gps", path, "--json"]);
    assert_eq!(code, 0, "{what}: {err}");
    let fixes: Vec<Value> = serde_json::from_str(&out).unwrap();
    assert_eq!(fixes.len(), dev.fixes.len(), "{what}: fixes");
    for (g, f) in fixes.iter().zip(&dev.fixes) {
        let close = |k: &str, want: Option<f64>, tol: f64| {
            let got = g[k].as_f64();
            assert!(
                matches!((got, want), (Some(a), Some(b)) if (a - b).abs() <= tol),
                "{what}: fix at {} s: {k} {got:?} against {want:?}",
                f.t_s
            );
        };
        close("lat", Some(f.lat), 1e-7);
        close("lon", Some(f.lon), 1e-7);
        close("alt_m", f.alt_m, 1e-3);
        close("speed_mps", f.speed_mps, 1e-3);
    }
}

#[test]
fn the_field_day_written_by_each_logger_gives_the_same_passes() {
    let native = passes_of(&stem());
    assert_eq!(native["captures"][0]["seat_source"], "measured");
    let n = native["passes"].as_array().unwrap();
    assert!(n.len() >= 10, "{} native passes", n.len());
    assert!(n.iter().all(|p| p["status"] == "ok"), "native: {native}");

    let dev = device();
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("fieldday.mcap");
    write_ros2(&dev, &bag);
    let phyphox = tmp.path().join("phyphox");
    write_phyphox(&dev, &phyphox);
    let logger = tmp.path().join("sensor-logger");
    write_sensor_logger(&dev, &logger);

    let mut report = Vec::new();
    for (what, path, format) in [
        ("ros2", &bag, "ros2-mcap"),
        ("phyphox", &phyphox, "phyphox"),
        ("sensor-logger", &logger, "sensor-logger"),
    ] {
        let path = path.display().to_string();
        check_info(what, &path, format, &dev);
        let w = compare(what, &native, &passes_of(&path));
        report.push(format!(
            "{what}: aw_floor {:.2} %, awz_seat {:.2} %, start {:.4} s",
            100.0 * w.aw_floor,
            100.0 * w.awz_seat,
            w.t_start_s
        ));
    }
    eprintln!(
        "worst differences from the native capture:\n{}",
        report.join("\n")
    );

    // the whole chain on the bag: every pass in the survey's passes table
    let out = tmp.path().join("report");
    let out_s = out.display().to_string();
    let bag_s = bag.display().to_string();
    let (code, _, err) = common::crossride(&[
        "survey",
        &bag_s,
        "--catalog",
        &catalog(),
        "--out",
        &out_s,
        "--quiet",
    ]);
    // A one-accelerometer source is a partial survey by design (exit 3):
    // the report lists the seat channel as missing (its figures are the
    // seat model's) and what needs a measured seat. Anything else missing
    // is a failure.
    let survey: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let missing = survey["missing"].as_array().unwrap();
    eprintln!("survey of the bag: exit {code}");
    for m in missing {
        eprintln!("  missing {} {}: {}", m["what"], m["which"], m["why"]);
    }
    assert!(code == 0 || code == 3, "survey: exit {code}: {err}");
    assert_eq!(code == 0, missing.is_empty(), "survey: exit {code}: {err}");
    for m in missing {
        let ok =
            (m["what"] == "channel" && m["which"] == bag_s.as_str()) || m["what"] == "diagnosis";
        assert!(ok, "survey: missing {m}");
    }
    let table = std::fs::read_to_string(out.join("passes.csv")).unwrap();
    let mut lines = table.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| {
        head.iter()
            .position(|c| *c == name)
            .unwrap_or_else(|| panic!("passes.csv has no {name}: {head:?}"))
    };
    let (ip, id) = (col("place_id"), col("direction"));
    let rows: Vec<(String, String)> = lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            (c[ip].to_string(), c[id].to_string())
        })
        .collect();
    let want: Vec<(String, String)> = n
        .iter()
        .map(|p| {
            (
                p["place_id"].as_str().unwrap().to_string(),
                p["direction"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(rows, want, "survey's passes.csv");
}
