//! A multi-rate log as samples for off-line use (calibration, `am
//! identify`): one sample at every instant of any channel, each state
//! component interpolated linearly between its own samples (the attitude
//! normalised after), each input held from its own sample on, as a flight
//! controller applies a command.
//!
//! Holding the states too, as the closed-form estimators' on-line
//! resampling does, makes each one late by up to its own sample interval:
//! on a 20 Hz attitude that is 50 ms, enough to bias a thrust scale by
//! tens of per cent. Interpolation needs the next sample, which an
//! off-line reader has.

use estimator::nalgebra::SVector;
use estimator::GeneratedModel;

use super::stream::{self, Held, Instants};
use super::StreamOptions;
use crate::csv_log::LogSample;
use crate::logmap::{CompiledMap, LogIndex};
use crate::message::Message;

/// The samples of a multi-rate log (see the module documentation), from
/// the first instant at which every state component has been measured to
/// the last at which each still has a later sample (`line`: the sample's
/// ordinal, from 1; no accelerometer). At most `max_samples` instants are
/// held; more is an error naming the limit. Every warning goes to `warn`.
pub fn interpolated_samples<
    G: GeneratedModel<NQ, NV, NU, NF>,
    const NQ: usize,
    const NV: usize,
    const NU: usize,
    const NF: usize,
>(
    map: &mut CompiledMap,
    index: &LogIndex,
    messages: impl Iterator<Item = Result<Message, String>>,
    max_samples: usize,
    warn: &mut dyn FnMut(String),
) -> Result<Vec<LogSample<NQ, NV, NU, NF>>, Vec<String>> {
    let mut held = Held::<NQ, NV, NU, NF>::new(G::QUATERNION, false);
    let mut sink = Recorder { instants: Vec::new(), max_samples, warn };
    stream::run::<G, NQ, NV, NU, NF>(map, index, &StreamOptions::default(), messages, &mut held, &mut sink)?;
    Ok(interpolate::<NQ, NV, NU, NF>(&sink.instants, G::QUATERNION))
}

/// One instant as the stream held it, and which components were fresh.
struct Instant<const NQ: usize, const NV: usize, const NU: usize> {
    t: f64,
    q: SVector<f64, NQ>,
    v: SVector<f64, NV>,
    u: SVector<f64, NU>,
    fresh_q: [bool; NV],
    fresh_v: [bool; NV],
}

/// Every instant, kept.
struct Recorder<'a, const NQ: usize, const NV: usize, const NU: usize> {
    instants: Vec<Instant<NQ, NV, NU>>,
    max_samples: usize,
    warn: &'a mut dyn FnMut(String),
}

impl<const NQ: usize, const NV: usize, const NU: usize, const NF: usize> Instants<NQ, NV, NU, NF>
    for Recorder<'_, NQ, NV, NU>
{
    fn instant(&mut self, held: &mut Held<NQ, NV, NU, NF>, t: f64, _output: bool) -> Result<usize, Vec<String>> {
        if self.instants.len() >= self.max_samples {
            return Err(vec![format!("more than {} instants at t = {t} s; give a shorter log", self.max_samples)]);
        }
        self.instants.push(Instant {
            t,
            q: held.q,
            v: held.v,
            u: held.u,
            fresh_q: held.fresh.q,
            fresh_v: held.fresh.v,
        });
        held.clear_fresh();
        Ok(0)
    }

    fn warn(&mut self, warning: String) {
        (self.warn)(warning)
    }
}

/// The tangent index whose freshness stands for coordinate `j`.
fn tangent(j: usize, quaternion: Option<usize>) -> usize {
    match quaternion {
        Some(qi) if j >= qi + 4 => j - 1,
        Some(qi) if j >= qi => qi,
        _ => j,
    }
}

/// Linear interpolation of one component between its fresh instants;
/// its first and last fresh instant (None: never measured, left held).
fn fill(times: &[f64], x: &mut [f64], fresh: &[bool]) -> Option<(usize, usize)> {
    let marks: Vec<usize> = (0..x.len()).filter(|&k| fresh[k]).collect();
    for pair in marks.windows(2) {
        let (k0, k1) = (pair[0], pair[1]);
        let (t0, t1, x0, x1) = (times[k0], times[k1], x[k0], x[k1]);
        for k in k0 + 1..k1 {
            x[k] = x0 + (x1 - x0) * (times[k] - t0) / (t1 - t0);
        }
    }
    Some((*marks.first()?, *marks.last()?))
}

/// Each component interpolated between its fresh instants; the span
/// where every measured component lies between two of its samples.
fn interpolate<const NQ: usize, const NV: usize, const NU: usize, const NF: usize>(
    instants: &[Instant<NQ, NV, NU>],
    quaternion: Option<usize>,
) -> Vec<LogSample<NQ, NV, NU, NF>> {
    let n = instants.len();
    let times: Vec<f64> = instants.iter().map(|i| i.t).collect();
    let mut q: Vec<SVector<f64, NQ>> = instants.iter().map(|i| i.q).collect();
    let mut v: Vec<SVector<f64, NV>> = instants.iter().map(|i| i.v).collect();
    let (mut first, mut last) = (0usize, n.saturating_sub(1));
    let mut column = vec![0.0; n];
    let mut fresh = vec![false; n];
    for j in 0..NQ + NV {
        for k in 0..n {
            (column[k], fresh[k]) = if j < NQ {
                (q[k][j], instants[k].fresh_q[tangent(j, quaternion)])
            } else {
                (v[k][j - NQ], instants[k].fresh_v[j - NQ])
            };
        }
        let Some((a, b)) = fill(&times, &mut column, &fresh) else { continue };
        first = first.max(a);
        last = last.min(b);
        for k in 0..n {
            if j < NQ {
                q[k][j] = column[k];
            } else {
                v[k][j - NQ] = column[k];
            }
        }
    }
    if let Some(qi) = quaternion {
        for x in &mut q {
            let norm = x.fixed_rows::<4>(qi).norm();
            if norm > 0.0 {
                x.fixed_rows_mut::<4>(qi).unscale_mut(norm);
            }
        }
    }
    if n == 0 || first > last {
        return Vec::new();
    }
    (first..=last)
        .enumerate()
        .map(|(ordinal, k)| LogSample {
            line: ordinal as u64 + 1,
            t: instants[k].t,
            q: q[k],
            v: v[k],
            u: instants[k].u,
            acc: None,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    //! Catches: a state held instead of interpolated (late by its own
    //! interval), an input interpolated instead of held (a command acts
    //! from its sample on), the span running past a component's last
    //! sample (extrapolated values), the quaternion left unnormalised.
    use super::*;

    fn instant(t: f64, q: [f64; 5], fresh_att: bool, fresh_x: bool, u: f64) -> Instant<5, 4, 1> {
        let mut fq = [false; 4];
        fq[0] = fresh_x;
        fq[1] = fresh_att;
        Instant { t, q: SVector::from(q), v: SVector::zeros(), u: SVector::from([u]), fresh_q: fq, fresh_v: [true; 4] }
    }

    #[test]
    fn states_are_interpolated_inputs_held_and_the_span_bounded() {
        // x at 0, 0.3, 0.6 s; the attitude (a quaternion at 1..5) at 0.1
        // and 0.5 s; the input changes at 0.2 s.
        let half = std::f64::consts::FRAC_1_SQRT_2;
        let instants = vec![
            instant(0.0, [0.0, 1.0, 0.0, 0.0, 0.0], false, true, 1.0),
            instant(0.1, [0.0, 1.0, 0.0, 0.0, 0.0], true, false, 1.0),
            instant(0.2, [0.0, 1.0, 0.0, 0.0, 0.0], false, false, 2.0),
            instant(0.3, [3.0, 1.0, 0.0, 0.0, 0.0], false, true, 2.0),
            instant(0.5, [3.0, half, 0.0, 0.0, half], true, false, 2.0),
            instant(0.6, [6.0, half, 0.0, 0.0, half], false, true, 2.0),
        ];
        let s = interpolate::<5, 4, 1, 2>(&instants, Some(1));
        let times: Vec<f64> = s.iter().map(|s| s.t).collect();
        assert_eq!(times, [0.1, 0.2, 0.3, 0.5], "from the attitude's first sample to its last");
        assert!((s[1].q[0] - 2.0).abs() < 1e-12, "x at 0.2 s: {}", s[1].q[0]);
        assert!((s[3].q[0] - 5.0).abs() < 1e-12, "x at 0.5 s: {}", s[3].q[0]);
        assert_eq!(s[1].u[0], 2.0, "the input from its own sample on");
        // Halfway between the two attitudes, normalised.
        let quaternion = s[2].q.fixed_rows::<4>(1);
        assert!((quaternion.norm() - 1.0).abs() < 1e-12);
        assert!((quaternion[3] / quaternion[0] - (0.5 * half) / (0.5 + 0.5 * half)).abs() < 1e-12);
        assert_eq!(s[0].line, 1);
    }
}
