//! Where a command's observations go besides its report: the adapters (MCAP recorder, zenoh
//! bus) behind one [`ObservationSink`]. Kept apart from `observe`, which only defines the stream,
//! so that the stream's types do not depend on the adapters that carry it.

use engine::observe::{Observation, ObservationSink};

/// Where a command's observations go beyond its own report: an MCAP recording (`--record`) and
/// the zenoh bus (`--zenoh`), opened from the command's flags; either, both or neither.
pub struct Outputs {
    pub recorder: Option<crate::record::McapRecorder>,
    pub bus: Option<crate::bus::BusSink>,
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
        Ok(Self {
            recorder,
            bus: bus.open_for(robot)?,
        })
    }

    /// Nothing to record or publish.
    pub fn is_empty(&self) -> bool {
        self.recorder.is_none() && self.bus.is_none()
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
        Ok(())
    }
    fn finish(&mut self) -> Result<(), files::CliError> {
        if let Some(r) = self.recorder.as_mut() {
            r.finish()?;
        }
        if let Some(b) = self.bus.as_mut() {
            b.finish()?;
        }
        Ok(())
    }
}
