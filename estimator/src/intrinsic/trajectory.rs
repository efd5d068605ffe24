//! Contact estimates as touch trajectories (000 "Touch trajectory"; the touch trajectory file, type
//! [`crate::touch::TouchFile`]): one trajectory per contact region (structure, end effector), opened
//! by the first estimate and closed after a gap without estimates.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::localize::{ContactEstimate, ContactRegion};
use crate::touch::{TouchFile, TouchSample};

/// How estimates become trajectories.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrackerConfig {
    /// A trajectory ends after this long without an estimate.
    pub gap_s: f64,
    /// Keep one sample every this many seconds (the 8 kHz stream thinned, 000: resampling).
    pub sample_period_s: f64,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            gap_s: 0.05,
            sample_period_s: 0.001,
        }
    }
}

#[derive(Debug, Clone, Default)]
struct Track {
    samples: Vec<TouchSample>,
    links: BTreeMap<String, usize>,
    last_t: f64,
}

impl Track {
    fn into_file(self) -> TouchFile {
        // The link named most often (ties: the first in name order).
        let link = self
            .links
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(l, _)| l.clone());
        TouchFile {
            frame: "base".into(),
            samples: self.samples,
            surface: None,
            link,
        }
    }
}

/// Turns a stream of per-step contact estimates into touch trajectories.
#[derive(Debug, Clone, Default)]
pub struct ContactTracker {
    pub config: TrackerConfig,
    open: [Option<Track>; 2],
    done: Vec<TouchFile>,
}

impl ContactTracker {
    pub fn new(config: TrackerConfig) -> Self {
        Self {
            config,
            open: [None, None],
            done: Vec::new(),
        }
    }

    /// The estimates of the step at `t_s`.
    pub fn push(&mut self, t_s: f64, estimates: &[ContactEstimate]) {
        for (slot, region) in [ContactRegion::Structure, ContactRegion::EndEffector]
            .into_iter()
            .enumerate()
        {
            let est = estimates.iter().find(|e| e.region == region);
            if let Some(track) = &self.open[slot]
                && t_s - track.last_t > self.config.gap_s
            {
                let closed = self.open[slot].take().map(Track::into_file);
                self.done.extend(closed);
            }
            let Some(e) = est else { continue };
            let track = self.open[slot].get_or_insert_with(Track::default);
            let due = track
                .samples
                .last()
                .is_none_or(|s| t_s - s.t >= self.config.sample_period_s - 1e-12);
            if due {
                track.samples.push(TouchSample {
                    t: t_s,
                    p: [e.point_m.x, e.point_m.y, e.point_m.z],
                    f: [e.force_n.x, e.force_n.y, e.force_n.z],
                });
                *track.links.entry(e.link.clone()).or_default() += 1;
            }
            track.last_t = t_s;
        }
    }

    /// Close every open trajectory and hand back all of them, in the order they ended.
    pub fn finish(mut self) -> Vec<TouchFile> {
        for slot in 0..2 {
            if let Some(t) = self.open[slot].take() {
                self.done.push(t.into_file());
            }
        }
        self.done
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn estimates_split_into_trajectories_at_gaps() {
        let mut tr = ContactTracker::new(TrackerConfig::default());
        let e = |x: f64| ContactEstimate {
            link: "sara/link4".into(),
            region: ContactRegion::Structure,
            point_m: Vector3::new(x, 0.0, 0.5),
            force_n: Vector3::new(0.0, -4.0, 0.0),
            line_miss_m: 0.0,
        };
        for k in 0..800 {
            let t = k as f64 / 8000.0;
            tr.push(t, &[e(t)]);
        }
        for k in 0..800 {
            tr.push(0.1 + k as f64 / 8000.0, &[]);
        }
        tr.push(0.3, &[e(1.0)]);
        let files = tr.finish();
        assert_eq!(files.len(), 2);
        assert_eq!(files[0].link.as_deref(), Some("sara/link4"));
        assert_eq!(
            files[0].samples.len(),
            100,
            "8 kHz thinned to 1 kHz over 0.1 s"
        );
        assert!(files[0].validate().is_ok());
        assert_eq!(files[1].samples.len(), 1);
    }
}
