//! Roughness tracks sampled at the moving contact points.

use crate::error::{HbrError, Result};

/// Road elevation r(x) (m) on one or more wheel tracks, sampled at a constant spacing `dx` (m)
/// from `x0` (m). Between samples the profile is linear, so r is continuous and dr/dx piecewise
/// constant; the contact moves at speed v, hence ṙ = v · dr/dx.
#[derive(Debug, Clone)]
pub struct RoughnessProfile {
    x0: f64,
    dx: f64,
    /// Samples per track (≥ 2).
    n_samples: usize,
    /// Per track, its n_samples − 1 intervals: what [`sample`](Self::sample) reads, one load a call.
    intervals: Vec<Vec<Interval>>,
}

/// The interval [x_i, x_i + dx] of a track: r_i, r_{i+1} − r_i and the slope (r_{i+1} − r_i)/dx, formed
/// once (the same expressions, hence the same bits, as forming them at each sample).
#[derive(Debug, Clone, Copy)]
struct Interval {
    r: f64,
    rise: f64,
    slope: f64,
}

fn intervals(t: &[f64], dx: f64) -> Vec<Interval> {
    t.windows(2)
        .map(|w| Interval {
            r: w[0],
            rise: w[1] - w[0],
            slope: (w[1] - w[0]) / dx,
        })
        .collect()
}

impl RoughnessProfile {
    pub fn new(x0: f64, dx: f64, tracks: Vec<Vec<f64>>) -> Result<Self> {
        if !(dx.is_finite() && dx > 0.0) {
            return Err(HbrError::invalid(
                "dx",
                format!("profile spacing must be positive, got {dx}"),
            ));
        }
        if !x0.is_finite() {
            return Err(HbrError::invalid("x0", "profile start must be finite"));
        }
        if tracks.is_empty() {
            return Err(HbrError::invalid(
                "tracks",
                "a profile needs at least one track",
            ));
        }
        let n = tracks[0].len();
        if n < 2 {
            return Err(HbrError::invalid(
                "tracks",
                format!("a track needs at least 2 samples, got {n}"),
            ));
        }
        for (i, t) in tracks.iter().enumerate() {
            if t.len() != n {
                return Err(HbrError::shape(
                    format!("tracks[{i}]"),
                    format!("{n} samples"),
                    t.len().to_string(),
                ));
            }
            if let Some(j) = t.iter().position(|v| !v.is_finite()) {
                return Err(HbrError::invalid(
                    format!("tracks[{i}]"),
                    format!("sample {j} is not finite"),
                ));
            }
        }
        Ok(RoughnessProfile {
            x0,
            dx,
            n_samples: n,
            intervals: tracks.iter().map(|t| intervals(t, dx)).collect(),
        })
    }

    /// A profile of zero elevation (smooth road) on `n_tracks` tracks covering [x0, x1].
    pub fn flat(n_tracks: usize, x0: f64, x1: f64) -> Self {
        let dx = (x1 - x0).max(1.0);
        RoughnessProfile {
            x0,
            dx,
            n_samples: 2,
            intervals: vec![intervals(&[0.0; 2], dx); n_tracks.max(1)],
        }
    }

    pub fn n_tracks(&self) -> usize {
        self.intervals.len()
    }

    /// The covered interval [x_start, x_end] in m.
    pub fn extent(&self) -> (f64, f64) {
        (self.x0, self.x0 + self.dx * (self.n_samples - 1) as f64)
    }

    /// Elevation (m) and slope dr/dx (-) on `track` at `x`; None when x is outside the profile.
    #[inline]
    pub fn sample(&self, track: usize, x: f64) -> Option<(f64, f64)> {
        self.track(track).sample(x)
    }

    /// One track, for sampling many points of it (the lookups of the track done once).
    #[inline]
    pub fn track(&self, track: usize) -> Track<'_> {
        Track {
            x0: self.x0,
            dx: self.dx,
            intervals: &self.intervals[track],
        }
    }
}

/// One track of a [`RoughnessProfile`].
#[derive(Debug, Clone, Copy)]
pub struct Track<'a> {
    x0: f64,
    dx: f64,
    intervals: &'a [Interval],
}

impl Track<'_> {
    /// Elevation (m) and slope dr/dx (-) at `x`; None when x is outside the track.
    #[inline(always)]
    pub fn sample(&self, x: f64) -> Option<(f64, f64)> {
        let u = self.coordinate(x);
        self.covers(u).then(|| self.sample_at(u))
    }

    /// The coordinate u = (x − x0)/dx of `x` along the track (sample spacings from its start).
    #[inline(always)]
    pub fn coordinate(&self, x: f64) -> f64 {
        (x - self.x0) / self.dx
    }

    /// Whether coordinate `u` is on the track (within 1e-9 of a spacing beyond its ends; NaN is not).
    #[inline(always)]
    pub fn covers(&self, u: f64) -> bool {
        u >= -1e-9 && u <= self.intervals.len() as f64 + 1e-9
    }

    /// Elevation (m) and slope (-) at a coordinate `u` on the track ([`covers`](Self::covers)).
    #[inline(always)]
    pub fn sample_at(&self, u: f64) -> (f64, f64) {
        let t = self.intervals;
        debug_assert!(self.covers(u));
        // Interval index; the end point belongs to the last interval. Truncation = floor for u >= 0.
        // The conversions go through i64, one instruction each way (usize's take several).
        // SAFETY: for any u the value converted is in [0, len] (f64::max gives 0 for NaN), far inside
        // i64's range. The clamp to len changes no index of a covered u (the last interval's either way).
        let i = unsafe { u.max(0.0).min(t.len() as f64).to_int_unchecked::<i64>() }
            .min(t.len() as i64 - 1);
        let f = u - i as f64;
        let g = t[i as usize];
        (g.r + f * g.rise, g.slope)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_linearly() {
        let p = RoughnessProfile::new(1.0, 0.5, vec![vec![0.0, 1.0, 0.0]]).unwrap();
        let (r, s) = p.sample(0, 1.25).unwrap();
        assert!((r - 0.5).abs() < 1e-15 && (s - 2.0).abs() < 1e-15);
        let (r, s) = p.sample(0, 2.0).unwrap();
        assert!(r.abs() < 1e-15 && (s + 2.0).abs() < 1e-15);
        assert!(p.sample(0, 2.01).is_none());
        assert!(p.sample(0, 0.99).is_none());
        assert_eq!(p.extent(), (1.0, 2.0));
    }

    /// Sampling reads the intervals formed once; its values are the direct interpolation's
    /// r_i + (s − i)(r_{i+1} − r_i) and slope (r_{i+1} − r_i)/dx bit for bit, across the whole track,
    /// at its ends and within the 1e-9 tolerance beyond them.
    #[test]
    fn samples_equal_the_direct_interpolation_bit_for_bit() {
        let mut next = crate::test_util::uniform(3);
        let (x0, dx) = (-1.3, 0.05);
        let t: Vec<f64> = (0..400).map(|_| 1e-2 * next()).collect();
        let p =
            RoughnessProfile::new(x0, dx, vec![t.clone(), t.iter().map(|v| -v).collect()]).unwrap();
        let (start, end) = p.extent();
        let mut xs: Vec<f64> = (0..5000)
            .map(|_| start + (end - start) * (next() + 0.5))
            .collect();
        xs.extend([start, end, start - 1e-12, end + 1e-12, start + 0.5 * dx]);
        for &x in &xs {
            let s = (x - x0) / dx;
            let i = (s.max(0.0).floor() as usize).min(t.len() - 2);
            let f = s - i as f64;
            let want = (t[i] + f * (t[i + 1] - t[i]), (t[i + 1] - t[i]) / dx);
            let got = p.sample(0, x).unwrap();
            assert_eq!(
                (got.0.to_bits(), got.1.to_bits()),
                (want.0.to_bits(), want.1.to_bits()),
                "x = {x}"
            );
            let other = p.track(1).sample(x).unwrap();
            assert_eq!(other.1.to_bits(), (-want.1).to_bits(), "x = {x}");
        }
        assert!(p.sample(0, start - 1e-6).is_none() && p.sample(1, end + 1e-6).is_none());
    }

    #[test]
    fn rejects_bad_tracks() {
        assert!(RoughnessProfile::new(0.0, 0.1, vec![vec![0.0, f64::NAN]]).is_err());
        assert!(RoughnessProfile::new(0.0, 0.1, vec![vec![0.0, 1.0], vec![0.0]]).is_err());
        assert!(RoughnessProfile::new(0.0, -0.1, vec![vec![0.0, 1.0]]).is_err());
    }
}
