//! The controller's operating-state machine, after dVRK's arm states.
//!
//! ```text
//!  Disabled ──enable──▶ Enabled ──path──▶ Busy ──finished──▶ Enabled
//!     ▲                   │ ▲               │ hold (brake along the path)
//!     └────disable────────┘ └──resume(no path left)── Holding ◀┘
//!                                             │ resume ─▶ Busy; path ─▶ Busy (preemption)
//!  any ──fault──▶ Fault ──┐
//!  any ──estop──▶ EStopped├─clear-fault (at rest)─▶ Disabled ──enable──▶ Enabled
//! ```
//!
//! The machine is pure: it decides whether a command or a path is allowed in the current
//! state and which action the executor must take. A refused command or path leaves the
//! state unchanged, so the arms keep doing what they did (holding, or at rest).

use shm_types::{CommandKind, OperatingState};

/// The controller-wide operating state.
pub type Mode = OperatingState;

/// What the executor must do after an accepted input.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Nothing moves; acknowledge.
    Ack,
    /// Start executing the offered path.
    StartPath,
    /// Brake along the path to rest and keep the rest of it.
    BrakeHold,
    /// Brake along the path as fast as the limits allow, and abandon the path.
    BrakeEStop,
    /// Brake along the path and abandon it, because of a fault.
    BrakeFault,
    /// Re-time the rest of the held path from rest and continue.
    ResumePath,
    /// Drop the held path; the arms are at rest.
    DropPath,
    /// Place arms and needle at a scenario's start (kinematic plant only).
    ResetPlant,
}

/// Why an input was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum Refusal {
    /// The state does not allow it.
    #[error("{what} refused in state {state:?}: {hint}")]
    State {
        /// The refused input.
        what: &'static str,
        /// The state it met.
        state: Mode,
        /// What to do instead.
        hint: &'static str,
    },
}

/// The state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Machine {
    mode: Mode,
    braking: bool,
    held_path: bool,
}

impl Machine {
    /// A machine in `mode`, at rest, without a path.
    pub const fn new(mode: Mode) -> Self {
        Self {
            mode,
            braking: false,
            held_path: false,
        }
    }

    /// The current state.
    pub const fn mode(&self) -> Mode {
        self.mode
    }

    /// True while braking to rest.
    pub const fn braking(&self) -> bool {
        self.braking
    }

    /// True when nothing moves and nothing brakes.
    pub const fn at_rest(&self) -> bool {
        !self.braking && !matches!(self.mode, Mode::Busy)
    }

    fn refuse(&self, what: &'static str, hint: &'static str) -> Refusal {
        Refusal::State {
            what,
            state: self.mode,
            hint,
        }
    }

    /// Decides on an operator command.
    pub fn command(&mut self, cmd: CommandKind) -> Result<Action, Refusal> {
        use CommandKind as C;
        use Mode as M;
        let (next, action) = match (cmd, self.mode) {
            (C::Enable, M::Disabled) => (M::Enabled, Action::Ack),
            (C::Enable, M::Enabled) => (M::Enabled, Action::Ack),
            (C::Enable, M::Fault | M::EStopped) => {
                return Err(self.refuse("enable", "clear the fault first"));
            }
            (C::Enable, _) => return Err(self.refuse("enable", "already enabled")),

            (C::Disable, M::Enabled | M::Disabled) => (M::Disabled, Action::Ack),
            (C::Disable, M::Holding) if !self.braking => (M::Disabled, Action::DropPath),
            (C::Disable, M::Fault | M::EStopped) => {
                return Err(self.refuse("disable", "clear the fault first"));
            }
            (C::Disable, _) => return Err(self.refuse("disable", "the arms move: hold first")),

            (C::Hold, M::Busy) => (M::Holding, Action::BrakeHold),
            (C::Hold, M::Enabled | M::Holding) => (self.mode, Action::Ack),
            (C::Hold, _) => return Err(self.refuse("hold", "the arms are not enabled")),

            (C::Resume, M::Holding) if self.braking => {
                return Err(self.refuse("resume", "still braking"));
            }
            (C::Resume, M::Holding) if self.held_path => (M::Busy, Action::ResumePath),
            (C::Resume, M::Holding) => (M::Enabled, Action::Ack),
            (C::Resume, _) => return Err(self.refuse("resume", "nothing is held")),

            (C::EStop, M::EStopped) => (M::EStopped, Action::Ack),
            (C::EStop, _) => (M::EStopped, Action::BrakeEStop),

            (C::ClearFault, M::Fault | M::EStopped) if !self.braking => (M::Disabled, Action::Ack),
            (C::ClearFault, M::Fault | M::EStopped) => {
                return Err(self.refuse("clear-fault", "still braking"));
            }
            (C::ClearFault, _) => return Err(self.refuse("clear-fault", "there is no fault")),

            (C::Reset, M::Enabled | M::Disabled) => (self.mode, Action::ResetPlant),
            (C::Reset, M::Holding) if !self.braking => (M::Enabled, Action::ResetPlant),
            (C::Reset, M::Fault | M::EStopped) => {
                return Err(self.refuse("reset", "clear the fault first"));
            }
            (C::Reset, _) => return Err(self.refuse("reset", "the arms move: hold first")),
        };
        self.apply(next, action);
        Ok(action)
    }

    /// Decides on a validated, checked path.
    pub fn offer_path(&mut self) -> Result<Action, Refusal> {
        match self.mode {
            Mode::Enabled => {}
            Mode::Holding if !self.braking => {}
            Mode::Holding => return Err(self.refuse("path", "still braking")),
            Mode::Busy => return Err(self.refuse("path", "busy: hold first (preemption)")),
            Mode::Disabled => return Err(self.refuse("path", "the arms are disabled")),
            Mode::Fault | Mode::EStopped => {
                return Err(self.refuse("path", "clear the fault first"));
            }
        }
        self.apply(Mode::Busy, Action::StartPath);
        Ok(Action::StartPath)
    }

    /// The executor finished the path.
    pub fn path_finished(&mut self) {
        if self.mode == Mode::Busy {
            self.mode = Mode::Enabled;
            self.held_path = false;
        }
    }

    /// The executor came to rest after braking.
    pub fn brake_done(&mut self) {
        self.braking = false;
    }

    /// A fault (tracking error, plant fault, watchdog, invalid state).
    pub fn fault(&mut self) -> Action {
        if self.mode == Mode::EStopped {
            return Action::Ack;
        }
        let moving = !self.at_rest();
        self.mode = Mode::Fault;
        self.held_path = false;
        if moving {
            self.braking = true;
            Action::BrakeFault
        } else {
            Action::DropPath
        }
    }

    fn apply(&mut self, next: Mode, action: Action) {
        match action {
            Action::BrakeHold => {
                self.braking = true;
                self.held_path = true;
            }
            Action::BrakeEStop | Action::BrakeFault => {
                self.braking = self.mode == Mode::Busy || self.braking;
                self.held_path = false;
            }
            Action::StartPath | Action::ResumePath => {
                self.held_path = false;
                self.braking = false;
            }
            Action::DropPath | Action::ResetPlant => self.held_path = false,
            Action::Ack => {}
        }
        self.mode = next;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use CommandKind as C;
    use Mode as M;

    fn at(mode: Mode) -> Machine {
        Machine::new(mode)
    }

    #[test]
    fn the_nominal_cycle() {
        let mut m = at(M::Disabled);
        assert_eq!(
            m.offer_path(),
            Err(Refusal::State {
                what: "path",
                state: M::Disabled,
                hint: "the arms are disabled"
            })
        );
        assert_eq!(m.command(C::Enable), Ok(Action::Ack));
        assert_eq!(m.mode(), M::Enabled);
        assert_eq!(m.offer_path(), Ok(Action::StartPath));
        assert_eq!(m.mode(), M::Busy);
        assert!(!m.at_rest());
        m.path_finished();
        assert_eq!(m.mode(), M::Enabled);
        assert_eq!(m.command(C::Disable), Ok(Action::Ack));
        assert_eq!(m.mode(), M::Disabled);
    }

    #[test]
    fn hold_resume_and_preemption() {
        let mut m = at(M::Enabled);
        m.offer_path().unwrap();
        assert_eq!(m.command(C::Hold), Ok(Action::BrakeHold));
        assert_eq!(m.mode(), M::Holding);
        assert!(m.braking());
        assert!(m.command(C::Resume).is_err(), "resume while braking");
        assert!(m.offer_path().is_err(), "path while braking");
        assert!(m.command(C::Disable).is_err());
        assert!(m.command(C::Reset).is_err());
        m.brake_done();
        assert!(m.at_rest());
        assert_eq!(
            m.command(C::Hold),
            Ok(Action::Ack),
            "hold at rest acknowledges"
        );
        assert_eq!(m.command(C::Resume), Ok(Action::ResumePath));
        assert_eq!(m.mode(), M::Busy);
        // Preemption: hold, then a new path from rest.
        m.command(C::Hold).unwrap();
        m.brake_done();
        assert_eq!(m.offer_path(), Ok(Action::StartPath));
        assert_eq!(m.mode(), M::Busy);
        // A path while busy is refused: the planner must hold first.
        assert!(m.offer_path().is_err());
        assert_eq!(m.mode(), M::Busy);
    }

    #[test]
    fn resume_without_a_path_returns_to_enabled_and_disable_drops_a_held_path() {
        let mut m = at(M::Enabled);
        m.offer_path().unwrap();
        m.command(C::Hold).unwrap();
        m.brake_done();
        assert_eq!(m.command(C::Disable), Ok(Action::DropPath));
        assert_eq!(m.mode(), M::Disabled);
        assert!(m.command(C::Resume).is_err());
        let mut m = Machine {
            mode: M::Holding,
            braking: false,
            held_path: false,
        };
        assert_eq!(m.command(C::Resume), Ok(Action::Ack));
        assert_eq!(m.mode(), M::Enabled);
    }

    #[test]
    fn estop_latches_until_clear_fault_then_enable() {
        for start in [M::Disabled, M::Enabled, M::Busy, M::Holding, M::Fault] {
            let mut m = at(start);
            if start == M::Busy {
                m = at(M::Enabled);
                m.offer_path().unwrap();
            }
            assert_eq!(
                m.command(C::EStop),
                Ok(Action::BrakeEStop),
                "from {start:?}"
            );
            assert_eq!(m.mode(), M::EStopped);
            assert_eq!(m.braking(), start == M::Busy);
            m.brake_done();
            for refused in [C::Enable, C::Disable, C::Hold, C::Resume, C::Reset] {
                assert!(m.command(refused).is_err(), "{refused:?} in EStopped");
            }
            assert!(m.offer_path().is_err());
            assert_eq!(m.command(C::EStop), Ok(Action::Ack));
            assert_eq!(m.command(C::ClearFault), Ok(Action::Ack));
            assert_eq!(m.mode(), M::Disabled);
            assert_eq!(m.command(C::Enable), Ok(Action::Ack));
            assert_eq!(m.mode(), M::Enabled);
        }
    }

    #[test]
    fn faults_brake_when_moving_and_need_clearing() {
        let mut m = at(M::Enabled);
        m.offer_path().unwrap();
        assert_eq!(m.fault(), Action::BrakeFault);
        assert_eq!(m.mode(), M::Fault);
        assert!(m.command(C::ClearFault).is_err(), "clear while braking");
        m.brake_done();
        assert_eq!(m.command(C::ClearFault), Ok(Action::Ack));
        assert_eq!(m.mode(), M::Disabled);
        let mut m = at(M::Enabled);
        assert_eq!(m.fault(), Action::DropPath);
        let mut m = at(M::EStopped);
        assert_eq!(m.fault(), Action::Ack);
        assert_eq!(m.mode(), M::EStopped);
    }

    #[test]
    fn every_refused_command_leaves_the_state_unchanged() {
        let all = [
            C::Enable,
            C::Disable,
            C::Hold,
            C::Resume,
            C::EStop,
            C::ClearFault,
            C::Reset,
        ];
        for mode in [
            M::Disabled,
            M::Enabled,
            M::Busy,
            M::Holding,
            M::Fault,
            M::EStopped,
        ] {
            for braking in [false, true] {
                for cmd in all {
                    let mut m = Machine {
                        mode,
                        braking,
                        held_path: true,
                    };
                    let before = m;
                    if m.command(cmd).is_err() {
                        assert_eq!(m, before, "{cmd:?} in {mode:?} braking={braking}");
                    }
                }
            }
        }
    }

    #[test]
    fn reset_and_clear_fault_rules() {
        let mut m = at(M::Enabled);
        assert_eq!(m.command(C::Reset), Ok(Action::ResetPlant));
        assert_eq!(m.mode(), M::Enabled);
        let mut m = at(M::Disabled);
        assert_eq!(m.command(C::Reset), Ok(Action::ResetPlant));
        assert_eq!(m.mode(), M::Disabled);
        assert!(m.command(C::ClearFault).is_err());
        let mut m = at(M::Fault);
        assert!(m.command(C::Reset).is_err());
        assert!(m.command(C::Enable).is_err());
    }
}
