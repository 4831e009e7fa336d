//! The ROS 2 messages a bag's reader decodes, by hand from their fixed
//! CDR layouts (`std_msgs/msg/Header`, `sensor_msgs/msg/Imu`,
//! `sensor_msgs/msg/NavSatFix`, `geometry_msgs/msg/TwistStamped`,
//! `nav_msgs/msg/Odometry`): plain CDR and XCDR2, either byte order.

/// A reader of one CDR-encoded message: the encapsulation header says the
/// byte order and the alignment rule; every read aligns first.
struct Cdr<'a> {
    /// The body, after the 4-byte encapsulation header: alignment is
    /// counted from its first byte.
    body: &'a [u8],
    pos: usize,
    little_endian: bool,
    /// The largest alignment: 8 in XCDR1, 4 in XCDR2.
    max_align: usize,
}

impl<'a> Cdr<'a> {
    fn new(payload: &'a [u8]) -> Result<Self, String> {
        if payload.len() < 4 {
            return Err(format!(
                "{} bytes, shorter than the CDR encapsulation header",
                payload.len()
            ));
        }
        let (little_endian, max_align) = match (payload[0], payload[1]) {
            (0, 0) => (false, 8),
            (0, 1) => (true, 8),
            (0, 6) => (false, 4),
            (0, 7) => (true, 4),
            (a, b) => {
                return Err(format!(
                    "encapsulation {a:02x} {b:02x} is not plain CDR or XCDR2"
                ))
            }
        };
        Ok(Cdr {
            body: &payload[4..],
            pos: 0,
            little_endian,
            max_align,
        })
    }

    fn take(&mut self, n: usize, align: usize) -> Result<&'a [u8], String> {
        let a = align.min(self.max_align);
        let start = self.pos.div_ceil(a) * a;
        let end = start
            .checked_add(n)
            .filter(|&e| e <= self.body.len())
            .ok_or_else(|| {
                format!(
                    "too short: {} bytes wanted at byte {}, the body has {}",
                    n,
                    start + 4,
                    self.body.len() + 4
                )
            })?;
        self.pos = end;
        Ok(&self.body[start..end])
    }

    fn array<const N: usize>(&mut self, align: usize) -> Result<[u8; N], String> {
        let b = self.take(N, align)?;
        let mut a: [u8; N] = b.try_into().expect("N bytes taken");
        if !self.little_endian {
            a.reverse();
        }
        Ok(a) // now little-endian
    }

    fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1, 1)?[0])
    }

    fn i8(&mut self) -> Result<i8, String> {
        Ok(self.u8()? as i8)
    }

    fn u16(&mut self) -> Result<u16, String> {
        Ok(u16::from_le_bytes(self.array(2)?))
    }

    fn u32(&mut self) -> Result<u32, String> {
        Ok(u32::from_le_bytes(self.array(4)?))
    }

    fn i32(&mut self) -> Result<i32, String> {
        Ok(i32::from_le_bytes(self.array(4)?))
    }

    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(self.array(8)?))
    }

    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], String> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = self.f64()?;
        }
        Ok(out)
    }

    /// A string: its length (with the NUL), then its bytes.
    fn string(&mut self) -> Result<String, String> {
        let n = self.u32()? as usize;
        let b = self.take(n, 1)?;
        let b = b.strip_suffix(&[0]).unwrap_or(b);
        Ok(String::from_utf8_lossy(b).into_owned())
    }
}

/// `std_msgs/msg/Header`.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Header {
    pub(super) sec: i32,
    pub(super) nanosec: u32,
    pub(super) frame_id: String,
}

impl Header {
    fn read(c: &mut Cdr<'_>) -> Result<Header, String> {
        Ok(Header {
            sec: c.i32()?,
            nanosec: c.u32()?,
            frame_id: c.string()?,
        })
    }

    pub(super) fn is_zero(&self) -> bool {
        self.sec == 0 && self.nanosec == 0
    }

    /// The stamp, ns; the log time when the stamp is zero.
    pub(super) fn stamp_ns(&self, log_time_ns: u64) -> i64 {
        if self.is_zero() {
            i64::try_from(log_time_ns).unwrap_or(i64::MAX)
        } else {
            i64::from(self.sec) * 1_000_000_000 + i64::from(self.nanosec)
        }
    }
}

/// The parts of `sensor_msgs/msg/Imu` used.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Imu {
    pub(super) header: Header,
    pub(super) linear_acceleration_mps2: [f64; 3],
    /// None where the message says it has none (covariance[0] = −1, the
    /// message's own convention).
    pub(super) angular_velocity_radps: Option<[f64; 3]>,
}

pub(super) fn decode_imu(payload: &[u8]) -> Result<Imu, String> {
    let mut c = Cdr::new(payload)?;
    let header = Header::read(&mut c)?;
    let _orientation: [f64; 4] = c.f64s()?;
    let _orientation_covariance: [f64; 9] = c.f64s()?;
    let angular_velocity_radps: [f64; 3] = c.f64s()?;
    let angular_velocity_covariance: [f64; 9] = c.f64s()?;
    let linear_acceleration_mps2: [f64; 3] = c.f64s()?;
    // Read so that a message cut short is refused, not half-used.
    let _linear_acceleration_covariance: [f64; 9] = c.f64s()?;
    Ok(Imu {
        header,
        linear_acceleration_mps2,
        angular_velocity_radps: (angular_velocity_covariance[0] != -1.0)
            .then_some(angular_velocity_radps),
    })
}

/// The parts of `sensor_msgs/msg/NavSatFix` used.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct NavSatFix {
    pub(super) header: Header,
    /// `status.status`: -1 no fix, 0 fix, 1 SBAS, 2 GBAS.
    pub(super) status: i8,
    pub(super) latitude_deg: f64,
    pub(super) longitude_deg: f64,
    pub(super) altitude_m: f64,
}

pub(super) fn decode_nav_sat_fix(payload: &[u8]) -> Result<NavSatFix, String> {
    let mut c = Cdr::new(payload)?;
    let header = Header::read(&mut c)?;
    let status = c.i8()?;
    let _service = c.u16()?;
    let latitude_deg = c.f64()?;
    let longitude_deg = c.f64()?;
    let altitude_m = c.f64()?;
    let _position_covariance_m2: [f64; 9] = c.f64s()?;
    let _position_covariance_type = c.u8()?;
    Ok(NavSatFix {
        header,
        status,
        latitude_deg,
        longitude_deg,
        altitude_m,
    })
}

/// `geometry_msgs/msg/TwistStamped`: the header and `twist.linear`, m/s.
pub(super) fn decode_twist_stamped(payload: &[u8]) -> Result<(Header, [f64; 3]), String> {
    let mut c = Cdr::new(payload)?;
    let header = Header::read(&mut c)?;
    let linear_mps: [f64; 3] = c.f64s()?;
    let _angular_radps: [f64; 3] = c.f64s()?;
    Ok((header, linear_mps))
}

/// `nav_msgs/msg/Odometry`: the header and `twist.twist.linear` (in the
/// child frame, the vehicle's), m/s.
pub(super) fn decode_odometry(payload: &[u8]) -> Result<(Header, [f64; 3]), String> {
    let mut c = Cdr::new(payload)?;
    let header = Header::read(&mut c)?;
    let _child_frame_id = c.string()?;
    let _position_m: [f64; 3] = c.f64s()?;
    let _orientation: [f64; 4] = c.f64s()?;
    let _pose_covariance: [f64; 36] = c.f64s()?;
    let linear_mps: [f64; 3] = c.f64s()?;
    let _angular_radps: [f64; 3] = c.f64s()?;
    let _twist_covariance: [f64; 36] = c.f64s()?;
    Ok((header, linear_mps))
}
