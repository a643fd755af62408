use cell_shared::config::CellConfig;
use cell_shared::messages::SensorSample;
use motion::{Axis, AxisOutput};
use plant_sim::{Plant, PlantInputs};

/// Motion's axis servoing the simulated plant: each period the plant's sample goes to the
/// axis and the drive command answering it back to the plant, with no transport between.
#[derive(Clone)]
pub struct ClosedLoop {
    pub plant: Plant,
    pub axis: Axis,
    /// What the axis answered to the last sample (drive command, impulse report).
    pub out: AxisOutput,
}

impl ClosedLoop {
    pub fn new(config: &CellConfig) -> Self {
        Self::believing(config, config)
    }

    /// Motion configured with `belief`, the plant built from `truth` (a cell whose
    /// configuration is wrong about the machine).
    pub fn believing(belief: &CellConfig, truth: &CellConfig) -> Self {
        Self { plant: Plant::new(truth), axis: Axis::new(belief), out: AxisOutput::default() }
    }

    /// One servo period; returns the sample the axis answered.
    pub fn step(&mut self) -> SensorSample {
        let sample = self.plant.sample();
        self.answer(&sample);
        sample
    }

    /// One servo period motion misses (stalled): the plant steps on, its drive holding on
    /// its own as through a stall of the machine; returns the sample the axis never read.
    pub fn miss(&mut self) -> SensorSample {
        let sample = self.plant.sample();
        self.plant.step_period(None);
        sample
    }

    /// One servo period on `sample` instead of the plant's own (a corrupted sensor stream):
    /// the axis answers it and the plant applies that answer.
    pub fn answer(&mut self, sample: &SensorSample) {
        self.axis.on_sample(sample, &mut self.out);
        self.plant.step_period(Some(&PlantInputs::from_command(&self.out.drive)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_shared::messages::{AxisState, DRIVE_ENABLED};

    #[test]
    fn each_period_advances_the_plant_by_one_sample() {
        let mut l = ClosedLoop::new(&CellConfig::default());
        let first = l.step();
        let second = l.step();
        assert_eq!(second.sequence, first.sequence + 1);
        assert_eq!(l.plant.ground_truth().sequence, second.sequence + 1);
    }

    #[test]
    fn the_axis_settles_to_standstill_with_torque_on() {
        let mut l = ClosedLoop::new(&CellConfig::default());
        for _ in 0..50 {
            l.step();
        }
        assert_eq!(l.axis.state(), AxisState::Standstill);
        assert_ne!(l.out.drive.flags & DRIVE_ENABLED, 0);
    }
}
