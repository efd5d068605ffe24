//! Where a command's observations go besides its report: the adapters (MCAP recorder, zenoh
//! bus, live view) behind one [`ObservationSink`]. Kept apart from `observe`, which only defines the stream,
//! so that the stream's types do not depend on the adapters that carry it.

use engine::observe::{Observation, ObservationSink};

/// Where a command's observations go beyond its own report: an MCAP recording (`--record`),
/// the zenoh bus (`--zenoh`) and the live view (`--foxglove`), opened from the command's flags;
/// any of them, or none.
pub struct Outputs {
    pub recorder: Option<crate::record::McapRecorder>,
    pub bus: Option<crate::bus::BusSink>,
    pub live: Option<crate::live::LiveView>,
}

impl Outputs {
    /// Open what the flags ask for; the bus publishes under `hexskin/<robot>/` (or the robot the
    /// flags name).
    pub fn open(
        record: Option<&std::path::Path>,
        bus: &crate::bus::BusArgs,
        robot: &str,
    ) -> Result<Self, files::CliError> {
        let recorder = match record {
            Some(path) => Some(crate::record::McapRecorder::create(
                path,
                crate::record::RecordOptions::default(),
            )?),
            None => None,
        };
        let bus_sink = bus.open_for(robot)?;
        Ok(Self {
            recorder,
            bus: bus_sink,
            live: bus.live.open()?,
        })
    }

    /// Nothing to record or publish.
    pub fn is_empty(&self) -> bool {
        self.recorder.is_none() && self.bus.is_none() && self.live.is_none()
    }

    /// What the live view did, when there is one (for the report).
    pub fn live_stats(&self) -> Option<crate::live::LiveStats> {
        self.live.as_ref().map(|l| l.stats())
    }
}

impl ObservationSink for Outputs {
    fn observe(&mut self, o: &Observation) -> Result<(), files::CliError> {
        if let Some(r) = self.recorder.as_mut() {
            r.observe(o)?;
        }
        if let Some(b) = self.bus.as_mut() {
            b.observe(o)?;
        }
        if let Some(l) = self.live.as_mut() {
            l.observe(o)?;
        }
        Ok(())
    }
    fn finish(&mut self) -> Result<(), files::CliError> {
        if let Some(r) = self.recorder.as_mut() {
            r.finish()?;
        }
        if let Some(b) = self.bus.as_mut() {
            b.finish()?;
        }
        if let Some(l) = self.live.as_mut() {
            l.finish()?;
        }
        Ok(())
    }
}
