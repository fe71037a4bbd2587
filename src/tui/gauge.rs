//! The tuning gauge on the sort thread: follows the servo angles the arm stands at (the bus's
//! reports) and holds every board registration from a frame (a live detection's, the sort
//! run's look, the `R` key's) against the model with the offsets as tuned now
//! ([`crate::calibrate_arm::Gauge`]). The Joints panel shows the reading.

use crate::calibrate_arm::{Gauge, GaugeReading};
use crate::config::Config;
use crate::joint::Joint;
use crate::servo::{BusEvent, ServoMap};
use crate::vision::geometry::BoardPose;

/// A reading and where its registration came from.
#[derive(Debug, Clone, PartialEq)]
pub struct GaugeShown {
    pub reading: GaugeReading,
    /// `live` (a live detection's) or `look` (the sort run's survey, or the `R` key's
    /// registration).
    pub source: &'static str,
    /// The camera's timestamp of the frame, rig clock ms.
    pub frame_ms: u64,
}

pub struct GaugeWatch {
    gauge: Gauge,
    map: ServoMap,
    /// Servo angles of q1..q5 while the arm stands; `None` while it moves or is unknown.
    standing: Option<[f64; 5]>,
}

impl GaugeWatch {
    pub fn new(config: &Config) -> GaugeWatch {
        GaugeWatch {
            gauge: Gauge::from_config(config),
            map: ServoMap::from_config(config),
            standing: None,
        }
    }

    /// The offsets changed: the model changed with them.
    pub fn retune(&mut self, config: &Config) {
        self.gauge = Gauge::from_config(config);
        self.map = ServoMap::from_config(config);
    }

    /// Follows the arm: standing (at these servo angles) or moving.
    pub fn on_bus(&mut self, event: &BusEvent) {
        match event {
            BusEvent::Connected { pose, .. }
            | BusEvent::MoveDone { pose, .. }
            | BusEvent::Stopped { pose, .. } => {
                let servo = pose.map(f64::from);
                self.standing = Some(Joint::ARM.map(|j| self.map.channel(j).of(&servo)));
            }
            BusEvent::MoveStarted { .. } | BusEvent::Sending { .. } => self.standing = None,
            BusEvent::Fault {
                pose_known: false, ..
            } => self.standing = None,
            _ => {}
        }
    }

    /// A board pose registered in a frame taken while the arm stood, against the model.
    pub fn read(
        &self,
        board_in_camera: &BoardPose,
        source: &'static str,
        frame_ms: u64,
    ) -> Option<GaugeShown> {
        let servo = self.standing?;
        Some(GaugeShown {
            reading: self.gauge.read(&servo, board_in_camera),
            source,
            frame_ms,
        })
    }
}
