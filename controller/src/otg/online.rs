//! The online interface: call [`Otg::update`] once per control cycle.
//!
//! It recalculates only when the input differs from the one it planned for (so feeding
//! the output back with [`Output::pass_to_input`] costs one evaluation per cycle), and
//! otherwise advances its clock by one cycle and samples the stored trajectory.

use super::sync::{Trajectory, calculate};
use super::types::{Input, KinState, OtgError, Status};

/// The output of one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Output {
    /// The new setpoint state, one cycle ahead.
    pub state: KinState,
    /// Time since the start of the current trajectory.
    pub time: f64,
    /// Duration of the current trajectory.
    pub duration: f64,
    /// True when this cycle recalculated the trajectory.
    pub new_calculation: bool,
}

impl Output {
    /// Copies the new state into `input.current` (closing the loop on the setpoint).
    pub fn pass_to_input(&self, input: &mut Input) {
        input.current = self.state;
    }
}

/// The online trajectory generator with a fixed cycle time.
#[derive(Clone, Debug)]
pub struct Otg {
    dt: f64,
    input: Input,
    traj: Trajectory,
    time: f64,
    valid: bool,
}

impl Otg {
    /// A generator stepping `dt` seconds per update.
    pub fn new(dt: f64) -> Otg {
        Otg {
            dt,
            input: Input::default(),
            traj: Trajectory::default(),
            time: 0.0,
            valid: false,
        }
    }

    /// Forgets the stored trajectory: the next update recalculates.
    pub fn reset(&mut self) {
        self.valid = false;
    }

    /// The current trajectory.
    pub fn trajectory(&self) -> &Trajectory {
        &self.traj
    }

    /// One cycle: (re)calculate if the input changed, advance by `dt`, sample.
    ///
    /// # Returns
    /// `Working` or `Finished`, or the error of the calculation (the stored trajectory is
    /// then invalidated and the output left unchanged).
    ///
    /// # Performance
    /// Without recalculation: one comparison of the input and one trajectory evaluation.
    pub fn update(&mut self, input: &Input, out: &mut Output) -> Result<Status, OtgError> {
        out.new_calculation = false;
        if !self.valid || *input != self.input {
            if let Err(e) = calculate(input, &mut self.traj) {
                self.valid = false;
                return Err(e);
            }
            self.input = *input;
            self.time = 0.0;
            self.valid = true;
            out.new_calculation = true;
        }
        self.time += self.dt;
        self.traj.at_time(self.time, &mut out.state);
        out.time = self.time;
        out.duration = self.traj.duration();
        // Joints beyond dofs are left at zero.
        if self.time >= self.traj.duration() {
            Ok(Status::Finished)
        } else {
            Ok(Status::Working)
        }
    }
}
