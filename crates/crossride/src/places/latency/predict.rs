//! Where a pass's window starts, from the fitted latency model: the
//! odometer off the neighbouring aligned passes and the position model
//! with the wander its neighbours show, combined by their variances.

use super::{
    bend_key, bend_prior_m, catalogue_distance_m, LatencyModel, PassObs, PlaceGeom, Prediction,
    Query,
};
use crate::track::Track;

impl LatencyModel {
    /// The shift the model predicts for a pass before the wander, m.
    pub fn shift_m(&self, speed_mps: f64, place: usize, forward: bool) -> f64 {
        let d = self
            .place_offsets
            .iter()
            .find(|o| o.place == place)
            .map_or(0.0, |o| o.offset_m);
        self.latency_s * speed_mps + self.constant_m + if forward { d } else { -d }
    }

    /// The lag of the GPS odometer (the speeds' integral), s: the
    /// latency, unless the odometer was fitted with its own.
    pub fn odometer_lag(&self) -> f64 {
        self.odometer_lag_s.unwrap_or(self.latency_s)
    }

    /// Whether the pass with this id was set aside as contradicting the rest.
    pub fn set_aside_id(&self, id: usize) -> bool {
        self.inner.set_aside.contains(&id)
    }

    fn offset(&self, place: usize) -> f64 {
        self.place_offsets
            .iter()
            .find(|o| o.place == place)
            .map_or(0.0, |o| o.offset_m)
    }

    /// Where the pass's window starts: from the position model with the
    /// wander its neighbours in time show, and from the odometer off the
    /// nearest aligned pass either side on the same drive, combined by
    /// their variances. The pass's own alignment is left out.
    pub fn predict_start(
        &self,
        q: &Query,
        track: &Track,
        geom: &[PlaceGeom],
    ) -> Option<Prediction> {
        let v = q.speed_mps;
        if v.is_nan() || v <= 0.0 {
            return None;
        }
        let sign = if q.forward { 1.0 } else { -1.0 };
        let mut est: Vec<(f64, f64)> = Vec::new();
        // Positions: kriging of the wander from the nearest passes in time.
        let shift = self.shift_m(v, q.place, q.forward);
        let (w_hat, w_var) = self.krige(q);
        let par_var = self.param_var(v, q.place, q.forward);
        est.push((q.t_gps_s - (shift + w_hat) / v, (w_var + par_var) / (v * v)));
        // Odometer off the neighbours.
        if let Some(noise) = self.inner.noise {
            let before = self
                .inner
                .used
                .iter()
                .rev()
                .find(|(o, _)| o.id != q.id && o.t_s < q.t_gps_s - shift / v);
            let after = self
                .inner
                .used
                .iter()
                .find(|(o, _)| o.id != q.id && o.t_s > q.t_gps_s - shift / v);
            for (o, is_before) in [(before, true), (after, false)] {
                let Some((o, _)) = o else { continue };
                let dot = o.u_en.0 * q.u_en.0 + o.u_en.1 * q.u_en.1;
                let dt = (q.t_gps_s - shift / v - o.t_s).abs();
                if o.segment != q.segment || dot < 0.7 || dt > 300.0 {
                    continue;
                }
                let (Some(ga), Some(gb)) = (geom.get(o.place), geom.get(q.place)) else {
                    continue;
                };
                let dq = sign * self.offset(q.place);
                let dj = o.sign() * self.offset(o.place);
                let y = self.lane_offset_m;
                let key = bend_key(o.place, q.place);
                let bend = self
                    .inner
                    .bends
                    .iter()
                    .find(|b| b.0 == key)
                    .map_or_else(|| bend_prior_m(ga, gb).0, |b| b.1);
                let target = if is_before {
                    let Some((d, turn)) = catalogue_distance_m(ga, gb, o.u_en) else {
                        continue;
                    };
                    o.odometer_m + d + bend - y * turn - dq + dj
                        - self.odometer_lag() * (v - o.speed_mps)
                } else {
                    let Some((d, turn)) = catalogue_distance_m(gb, ga, q.u_en) else {
                        continue;
                    };
                    o.odometer_m - (d + bend - y * turn) + dj - dq
                        + self.odometer_lag() * (o.speed_mps - v)
                };
                let Some(t) = track.time_at_distance(target) else {
                    continue;
                };
                est.push((t, noise.var_m2(dt) / (v * v)));
            }
        }
        let wsum: f64 = est.iter().map(|e| 1.0 / e.1).sum();
        let t_s = est.iter().map(|e| e.0 / e.1).sum::<f64>() / wsum;
        Some(Prediction {
            t_s,
            sd_m: v / wsum.sqrt(),
        })
    }

    /// Variance of the model's shift for a pass (its parameters), m².
    fn param_var(&self, v: f64, place: usize, forward: bool) -> f64 {
        let p = self.inner.col.iter().flatten().count()
            + 3
            + self.inner.bends.len()
            + usize::from(self.odometer_lag_s.is_some());
        if self.inner.cov.len() != p * p {
            return 0.0;
        }
        let mut x = vec![0.0; p];
        x[0] = v;
        x[1] = 1.0;
        if let Some(Some(c)) = self.inner.col.get(place) {
            x[*c] = if forward { 1.0 } else { -1.0 };
        }
        let mut s = 0.0;
        for i in 0..p {
            for j in 0..p {
                s += x[i] * self.inner.cov[i * p + j] * x[j];
            }
        }
        s.max(0.0)
    }

    /// The wander along `q`'s travel at its time from the position
    /// residuals of the (up to) eight passes nearest in time: mean and
    /// variance, m and m².
    fn krige(&self, q: &Query) -> (f64, f64) {
        use nalgebra::{DMatrix, DVector};
        let w = self.wander;
        let s2 = w.sd_m * w.sd_m;
        let r2 = w.independent_sd_m * w.independent_sd_m;
        // The pass's own time, not the GPS window's (that lies τ late).
        let t = q.t_gps_s - self.shift_m(q.speed_mps, q.place, q.forward) / q.speed_mps;
        let mut near: Vec<&(PassObs, f64)> = self
            .inner
            .used
            .iter()
            .filter(|(o, _)| o.id != q.id)
            .collect();
        near.sort_by(|a, b| (a.0.t_s - t).abs().total_cmp(&(b.0.t_s - t).abs()));
        near.truncate(8);
        if near.is_empty() {
            return (0.0, s2 + r2);
        }
        let cov = |a: f64, ua: (f64, f64), b: f64, ub: (f64, f64)| {
            s2 * (-(a - b).abs() / w.tau_s).exp() * (ua.0 * ub.0 + ua.1 * ub.1)
        };
        let k = near.len();
        let m = DMatrix::from_fn(k, k, |i, j| {
            cov(near[i].0.t_s, near[i].0.u_en, near[j].0.t_s, near[j].0.u_en)
                + if i == j { r2 } else { 0.0 }
        });
        let c = DVector::from_fn(k, |i, _| cov(t, q.u_en, near[i].0.t_s, near[i].0.u_en));
        let e = DVector::from_fn(k, |i, _| near[i].1);
        let Some(ch) = m.cholesky() else {
            return (0.0, s2 + r2);
        };
        let a = ch.solve(&c);
        (a.dot(&e), (s2 + r2 - a.dot(&c)).max(r2))
    }
}
