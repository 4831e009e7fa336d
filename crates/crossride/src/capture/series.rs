//! The capture as time series: per-channel accelerations in m/s² on the
//! logger clock ([`Capture::channel_mps2`], [`Capture::times_s`]), the static
//! level (gravity stays in the series; later stages remove it) and clipping.
use super::model::{Capture, ChannelName, Defect, DefectKind, Sensor, G_MPS2};
use super::nmea::{self, NmeaReport};

/// A stretch of both channels: the logger time of its first sample, s,
/// and the seat's and the floor's m/s² (gravity removed), each `None`
/// where the capture lacks the channel.
pub type ChannelSegment = (f64, Option<Vec<f64>>, Option<Vec<f64>>);

impl Capture {
    /// The sample rate, Hz: the metadata's, or the measurement set's
    /// documented 1000 Hz when the metadata gives none.
    pub fn rate_hz(&self) -> f64 {
        if self.meta.sample_rate_hz > 0.0 {
            self.meta.sample_rate_hz
        } else {
            1000.0
        }
    }

    /// Seat and floor (m/s², gravity removed) from `t_a_s` to `t_b_s`, and
    /// the logger time of the first sample; `None` without both sensors or
    /// when no single block covers the span (a dropout inside it).
    pub fn segment_mps2(&self, t_a_s: f64, t_b_s: f64) -> Option<(f64, Vec<f64>, Vec<f64>)> {
        match self.segment_each_mps2(t_a_s, t_b_s)? {
            (t0, Some(s), Some(f)) => Some((t0, s, f)),
            _ => None,
        }
    }

    /// [`Capture::segment_mps2`] of whichever channels the capture has (a
    /// phone, an IMU: one); `None` without any or when no single block
    /// covers the span.
    pub fn segment_each_mps2(&self, t_a_s: f64, t_b_s: f64) -> Option<ChannelSegment> {
        if self.seat.is_none() && self.floor.is_none() {
            return None;
        }
        let fs = self.rate_hz();
        self.blocks.iter().find_map(|b| {
            // indices in the block's run (see `Block::first_index`)
            let i0 = ((t_a_s - b.t0_s) * fs).floor();
            let i1 = ((t_b_s - b.t0_s) * fs).ceil();
            let first = b.first_index;
            if i0 < first as f64 || i1 as usize >= first + b.len() {
                return None;
            }
            let r = i0 as usize - first..i1 as usize - first;
            let cut = |sensor: &Option<Sensor>, v: &[f64]| {
                let (sensor, v) = (sensor.as_ref()?, v.get(r.clone())?);
                Some(v.iter().map(|&x| sensor.to_mps2(x) - G_MPS2).collect())
            };
            Some((
                b.t0_s + i0 / fs,
                cut(&self.seat, &b.seat_v),
                cut(&self.floor, &b.floor_v),
            ))
        })
    }

    /// Decode the GPS sentences into fixes (the NMEA layer), with the
    /// logger's start time as the reference for week rollover.
    pub fn gps_report(&self) -> NmeaReport {
        nmea::decode_capture(self)
    }

    /// What every reader does last: list clipped runs and damaged sentences
    /// and GPS gaps as defects.
    pub fn finish_read(&mut self) {
        // The clipping scan and the NMEA decoding read different parts of
        // the capture: side by side on two cores, merged in the order the
        // one-after-the-other version gave.
        let (found, report) = rayon::join(|| self.clipping_defects(), || self.gps_report());
        self.defects
            .retain(|d| !matches!(d.kind, DefectKind::Clipped { .. }));
        self.defects.extend(found);
        self.defects.retain(|d| {
            !matches!(
                d.kind,
                DefectKind::BadSentence { .. } | DefectKind::GpsGap { .. }
            )
        });
        let file = if self.format == "csv" {
            format!("{}.gps.nmea", self.source)
        } else {
            self.source.clone()
        };
        self.defects.extend(report.defects(&file));
    }

    /// The constants of a channel's sensor.
    pub fn sensor(&self, ch: ChannelName) -> Option<&Sensor> {
        match ch {
            ChannelName::Seat => self.seat.as_ref(),
            ChannelName::Floor => self.floor.as_ref(),
        }
    }

    /// A channel's raw voltages, all blocks joined.
    pub fn channel_v(&self, ch: ChannelName) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.samples());
        for b in &self.blocks {
            out.extend_from_slice(match ch {
                ChannelName::Seat => &b.seat_v,
                ChannelName::Floor => &b.floor_v,
            });
        }
        out
    }

    /// A channel in m/s² (gravity included), all blocks joined; empty when
    /// the capture has no constants for that sensor.
    pub fn channel_mps2(&self, ch: ChannelName) -> Vec<f64> {
        use rayon::prelude::*;
        let Some(s) = self.sensor(ch) else {
            return Vec::new();
        };
        // One pass into the output, on both cores: the volts are not
        // copied first, and the output's fresh pages are faulted in by the
        // threads that write them (the same `to_mps2` for every sample).
        // `Sensor::to_mps2` with its constant divisor taken once (the loop
        // did not hoist it): the same operations, so the same bits.
        let (zero_v, v_per_g) = (s.zero_g_v, s.sensitivity_mv_per_g / 1000.0);
        let mut out = Vec::with_capacity(self.samples());
        advise_huge_pages(&mut out);
        for b in &self.blocks {
            let v = match ch {
                ChannelName::Seat => &b.seat_v,
                ChannelName::Floor => &b.floor_v,
            };
            out.par_extend(
                v.par_iter()
                    .with_min_len(1 << 16)
                    .map(|&x| (x - zero_v) / v_per_g * G_MPS2),
            );
        }
        out
    }

    /// Logger time of every sample, s (same order as [`Self::channel_mps2`]).
    pub fn times_s(&self) -> Vec<f64> {
        let rate = self.meta.sample_rate_hz;
        let mut out = Vec::with_capacity(self.samples());
        for b in &self.blocks {
            out.extend(
                (0..b.len()).map(|i| super::assemble::sample_time(b.t0_s, b.first_index + i, rate)),
            );
        }
        out
    }

    /// Time from the first to one period past the last sample, s (the span
    /// the samples cover, dropouts included).
    pub fn duration_s(&self) -> f64 {
        match (self.blocks.first(), self.blocks.last()) {
            (Some(a), Some(b)) => {
                let rate = self.meta.sample_rate_hz;
                super::assemble::sample_time(b.t0_s, b.first_index + b.len(), rate)
                    - super::assemble::sample_time(a.t0_s, a.first_index, rate)
            }
            _ => 0.0,
        }
    }

    /// Static level of a channel, m/s²: the median of the series. At rest it
    /// is +1 g for a sensor pointing up; while driving the median stays near
    /// it because road excitation is symmetric about the static level.
    pub fn static_level_mps2(&self, ch: ChannelName) -> Option<f64> {
        let mut v = self.channel_mps2(ch);
        if v.is_empty() {
            return None;
        }
        let mid = v.len() / 2;
        let (_, m, _) = v.select_nth_unstable_by(mid, f64::total_cmp);
        let upper = *m;
        if v.len() % 2 == 1 {
            return Some(upper);
        }
        let lower = v[..mid].iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(0.5 * (lower + upper))
    }

    /// Number of clipped samples of a channel (|a_g| >= range_g).
    pub fn clipped_count(&self, ch: ChannelName) -> u64 {
        let Some(s) = self.sensor(ch) else {
            return 0;
        };
        self.blocks
            .iter()
            .flat_map(|b| match ch {
                ChannelName::Seat => b.seat_v.iter(),
                ChannelName::Floor => b.floor_v.iter(),
            })
            .filter(|v| s.is_clipped(**v))
            .count() as u64
    }

    /// Add a [`DefectKind::Clipped`] defect for every run of clipped samples
    /// (replacing any found before).
    pub fn mark_clipping(&mut self) {
        self.defects
            .retain(|d| !matches!(d.kind, DefectKind::Clipped { .. }));
        let found = self.clipping_defects();
        self.defects.extend(found);
    }

    /// The [`DefectKind::Clipped`] defects [`Self::mark_clipping`] adds.
    fn clipping_defects(&self) -> Vec<Defect> {
        let rate = self.meta.sample_rate_hz;
        let mut found = Vec::new();
        for ch in [ChannelName::Seat, ChannelName::Floor] {
            let Some(s) = self.sensor(ch) else { continue };
            for b in &self.blocks {
                let v = match ch {
                    ChannelName::Seat => &b.seat_v,
                    ChannelName::Floor => &b.floor_v,
                };
                // volts safely inside the span need no division
                let half_span_v = s.range_g * s.sensitivity_mv_per_g / 1000.0 * (1.0 - 1e-9);
                let (lo, hi) = (s.zero_g_v - half_span_v, s.zero_g_v + half_span_v);
                let mut i = 0;
                while i < v.len() {
                    if (v[i] > lo && v[i] < hi) || !s.is_clipped(v[i]) {
                        i += 1;
                        continue;
                    }
                    let start = i;
                    while i < v.len() && s.is_clipped(v[i]) {
                        i += 1;
                    }
                    let t_s = super::assemble::sample_time(b.t0_s, start, rate);
                    found.push(Defect {
                        file: self.source.clone(),
                        position: format!("t_s {t_s}"),
                        kind: DefectKind::Clipped {
                            channel: ch,
                            count: (i - start) as u64,
                            t_s,
                        },
                    });
                }
            }
        }
        found
    }
}

/// Ask the kernel to back a large vector's (still untouched) buffer with
/// transparent huge pages: a channel of an hour is some 29 MB, which in 4 KiB
/// pages is 7000 page faults, each zeroed and charged on its own, the
/// largest cost of filling it. Advice only: the contents are the same, and
/// where huge pages are off or scarce nothing changes.
pub(crate) fn advise_huge_pages<T>(v: &mut Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const PAGE: usize = 4096;
        let bytes = v.capacity() * std::mem::size_of::<T>();
        if bytes < (8 << 20) {
            return;
        }
        let start = v.as_mut_ptr() as usize;
        let (from, to) = (
            (start + PAGE - 1) & !(PAGE - 1),
            (start + bytes) & !(PAGE - 1),
        );
        if to > from {
            // SAFETY: the range lies inside the vector's own allocation;
            // MADV_HUGEPAGE changes how it is backed, never what it holds.
            unsafe {
                libc::madvise(from as *mut libc::c_void, to - from, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::capture::model::{Block, Metadata};

    fn cap(seat: Vec<f64>) -> Capture {
        let n = seat.len();
        Capture {
            meta: Metadata {
                sample_rate_hz: 1000.0,
                ..Default::default()
            },
            seat: Some(Sensor::new(500.0, 2.5, 4.0, "seat_surface")),
            floor: Some(Sensor::new(500.0, 2.5, 4.0, "floor")),
            blocks: vec![Block::new(1.0, seat, vec![3.0; n])],
            ..Default::default()
        }
    }

    #[test]
    fn volts_to_mps2_with_each_sensor() {
        // 500 mV/g, 2.5 V at 0 g: 3.0 V is +1 g, 2.0 V is -1 g
        let c = cap(vec![3.0, 2.0, 2.5]);
        let a = c.channel_mps2(ChannelName::Seat);
        assert_eq!(a, vec![9.80665, -9.80665, 0.0]);
        assert_eq!(c.times_s(), vec![1.0, 1.001, 1.002]);
        assert!((c.duration_s() - 0.003).abs() < 1e-12);
        assert_eq!(c.static_level_mps2(ChannelName::Seat), Some(0.0));
        assert_eq!(c.static_level_mps2(ChannelName::Floor), Some(9.80665));
    }

    /// The one-pass, parallel conversion against converting the joined
    /// volts one by one, bit for bit, over several blocks long enough to
    /// be split between threads.
    #[test]
    fn parallel_mps2_equals_one_by_one() {
        let mut c = cap((0..200_000)
            .map(|i| 2.0 + (i % 1013) as f64 * 1e-3)
            .collect());
        c.blocks
            .push(Block::new(300.0, vec![2.75, -0.0, 5.0], vec![2.5; 3]));
        c.blocks.push(Block::new(400.0, Vec::new(), Vec::new()));
        for ch in [ChannelName::Seat, ChannelName::Floor] {
            let s = c.sensor(ch).unwrap();
            let want: Vec<u64> = c
                .channel_v(ch)
                .iter()
                .map(|v| s.to_mps2(*v).to_bits())
                .collect();
            let got: Vec<u64> = c.channel_mps2(ch).iter().map(|v| v.to_bits()).collect();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn clipping_at_the_span() {
        // span 4 g = 2 V from zero: 4.5 V and 0.5 V are clipped, 4.49 V is not
        let mut c = cap(vec![4.5, 4.5, 4.49, 0.5]);
        assert_eq!(c.clipped_count(ChannelName::Seat), 3);
        c.mark_clipping();
        let runs: Vec<u64> = c
            .defects
            .iter()
            .filter_map(|d| match d.kind {
                DefectKind::Clipped { count, .. } => Some(count),
                _ => None,
            })
            .collect();
        assert_eq!(runs, vec![2, 1]);
    }
}
