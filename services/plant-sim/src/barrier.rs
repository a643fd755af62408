//! The lockstep clock as a barrier: which participants the plant waits for before it
//! steps, when it may hold its clock, and the count of control requests it has let through.
//! Pure bookkeeping; `main.rs` does the waiting.
//!
//! A period: the plant publishes sample N; motion answers with its drive command; the
//! planner, once it has seen that command and published what sample N made it decide,
//! acknowledges N. Only then does simulated time move on, so every decision reaches the
//! other processes at the same simulated instant, however the scheduler ran them.
//!
//! Control requests (start, abort, place...) come from outside, in wall time. The plant
//! marks each sample with the last it has seen ([`SensorSample::last_released_request_id`]), and
//! motion and the planner act on a request only at the sample that lets it through. While
//! the cell is idle the plant holds its clock until a request comes, so a cycle starts at
//! the same simulated instant after start-up however late its request was sent.
//!
//! [`SensorSample::last_released_request_id`]: cell_shared::messages::SensorSample::last_released_request_id

use cell_shared::messages::{
    DriveCommand, LockstepAck, LockstepRole, LOCKSTEP_HELLO, MOTION_AT_REST, PLANNER_IDLE,
};
use cell_shared::services::SETTLE_PERIODS;

/// One participant as the barrier sees it.
#[derive(Debug, Clone, Copy, Default)]
struct Participant {
    /// Greeted (or answered) and not found dead since: the plant waits for it.
    present: bool,
    /// Has answered the current sample.
    answered: bool,
    /// What its last answer said: motion at rest, the planner idle.
    at_rest: bool,
    /// The process that greeted last (0: none yet).
    process_id: u64,
}

#[derive(Debug, Default)]
pub struct Barrier {
    motion: Participant,
    planner: Participant,
    sequence: u64,
    released_requests: u32,
    last_released_request_id: u64,
    /// The sequence of the sample that let the last request through.
    last_release_sequence: u64,
}

impl Barrier {
    pub fn new() -> Self {
        Self::default()
    }

    fn participant(&mut self, role: LockstepRole) -> &mut Participant {
        match role {
            LockstepRole::Motion => &mut self.motion,
            LockstepRole::Planner => &mut self.planner,
        }
    }

    /// Both participants have greeted: the first sample may go out.
    pub fn all_present(&self) -> bool {
        self.motion.present && self.planner.present
    }

    /// A control request arrived before the sample `sequence` was published.
    pub fn release(&mut self, request_id: u64, sequence: u64) {
        self.released_requests = self.released_requests.wrapping_add(1);
        self.last_released_request_id = request_id;
        self.last_release_sequence = sequence;
    }

    /// What the next sample carries: the count let through and the last one's id.
    pub fn released(&self) -> (u32, u64) {
        (self.released_requests, self.last_released_request_id)
    }

    /// Whether the plant holds its clock before publishing `sequence`: the cell idle
    /// (motion at rest, no cycle in progress, both present, the world `still`: asked last) and settled
    /// since the last request ([`SETTLE_PERIODS`]).
    pub fn hold(&self, sequence: u64, still: impl FnOnce() -> bool) -> bool {
        self.all_present()
            && self.motion.at_rest
            && self.planner.at_rest
            && sequence >= self.last_release_sequence + SETTLE_PERIODS
            && still()
    }

    /// The sample `sequence` went out: answers are awaited anew.
    pub fn begin(&mut self, sequence: u64) {
        self.sequence = sequence;
        self.motion.answered = false;
        self.planner.answered = false;
    }

    /// A drive command arrived (motion is evidently there).
    pub fn on_drive(&mut self, command: &DriveCommand) {
        if command.answers_sequence == self.sequence {
            self.motion.present = true;
            self.motion.answered = true;
            self.motion.at_rest = command.motion_flags & MOTION_AT_REST != 0;
        }
    }

    /// A participant's greeting or acknowledgement; unknown roles are ignored.
    pub fn on_ack(&mut self, ack: &LockstepAck) {
        let Some(role) = LockstepRole::from_code(ack.role) else { return };
        let sequence = self.sequence;
        let p = self.participant(role);
        if ack.answers_sequence == LOCKSTEP_HELLO {
            // A new process (restarted) never received the sample already out: it answers
            // from the next. A repeated greeting of the same process changes nothing.
            if p.process_id != ack.process_id {
                p.answered = p.present;
                p.process_id = ack.process_id;
            }
            p.present = true;
        } else if ack.answers_sequence == sequence {
            p.present = true;
            p.answered = true;
            p.at_rest = ack.flags & PLANNER_IDLE != 0;
        }
    }

    /// Every participant present has answered the current sample.
    pub fn complete(&self) -> bool {
        [self.motion, self.planner].iter().all(|p| !p.present || p.answered)
    }

    /// The roles still awaited for the current sample.
    pub fn awaited(&self) -> impl Iterator<Item = LockstepRole> + '_ {
        [(LockstepRole::Motion, self.motion), (LockstepRole::Planner, self.planner)]
            .into_iter()
            .filter(|(_, p)| p.present && !p.answered)
            .map(|(role, _)| role)
    }

    /// `role`'s process is gone: time steps on without it until it greets again.
    pub fn gone(&mut self, role: LockstepRole) {
        *self.participant(role) = Participant::default();
    }

    /// The sample whose answers are awaited.
    pub fn sequence(&self) -> u64 {
        self.sequence
    }

    /// Whether `role` is counted in.
    pub fn present(&self, role: LockstepRole) -> bool {
        match role {
            LockstepRole::Motion => self.motion.present,
            LockstepRole::Planner => self.planner.present,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hello(role: LockstepRole) -> LockstepAck {
        hello_from(role, 100)
    }

    fn hello_from(role: LockstepRole, process_id: u64) -> LockstepAck {
        LockstepAck { answers_sequence: LOCKSTEP_HELLO, role: role.code(), flags: 0, process_id }
    }

    fn planner_ack(sequence: u64, flags: u32) -> LockstepAck {
        LockstepAck { answers_sequence: sequence, role: LockstepRole::Planner.code(), flags, process_id: 100 }
    }

    fn answer_both(b: &mut Barrier, sequence: u64, idle: bool) {
        let flags = if idle { MOTION_AT_REST } else { 0 };
        b.on_drive(&DriveCommand { answers_sequence: sequence, motion_flags: flags, ..Default::default() });
        let flags = if idle { PLANNER_IDLE } else { 0 };
        b.on_ack(&planner_ack(sequence, flags));
    }

    #[test]
    fn a_period_completes_only_when_both_have_answered_it() {
        let mut b = Barrier::new();
        b.on_ack(&hello(LockstepRole::Motion));
        assert!(!b.all_present());
        b.on_ack(&hello(LockstepRole::Planner));
        b.begin(7);
        assert!(!b.complete());
        b.on_drive(&DriveCommand { answers_sequence: 6, ..Default::default() });
        assert!(!b.complete(), "an answer to another sample does not count");
        b.on_drive(&DriveCommand { answers_sequence: 7, ..Default::default() });
        assert_eq!(b.awaited().collect::<Vec<_>>(), [LockstepRole::Planner]);
        b.on_ack(&planner_ack(7, 0));
        assert!(b.complete());
    }

    #[test]
    fn a_gone_participant_is_not_waited_for_until_it_greets_again() {
        let mut b = Barrier::new();
        b.on_ack(&hello(LockstepRole::Motion));
        b.on_ack(&hello(LockstepRole::Planner));
        b.begin(1);
        b.gone(LockstepRole::Planner);
        b.on_drive(&DriveCommand { answers_sequence: 1, ..Default::default() });
        assert!(b.complete());
        b.on_ack(&hello(LockstepRole::Planner));
        b.begin(2);
        b.on_drive(&DriveCommand { answers_sequence: 2, ..Default::default() });
        assert!(!b.complete());
    }

    #[test]
    fn a_held_clock_is_let_go_when_a_participant_is_gone() {
        let mut b = Barrier::new();
        b.on_ack(&hello(LockstepRole::Motion));
        b.on_ack(&hello(LockstepRole::Planner));
        for s in 0..=SETTLE_PERIODS {
            b.begin(s);
            answer_both(&mut b, s, true);
        }
        assert!(b.hold(SETTLE_PERIODS + 1, || true), "idle and settled: held");
        b.gone(LockstepRole::Motion);
        assert!(!b.present(LockstepRole::Motion) && b.present(LockstepRole::Planner));
        assert!(!b.hold(SETTLE_PERIODS + 1, || true), "motion dead: time steps on for the drive's watchdog");
    }

    #[test]
    fn a_restarted_participant_is_not_waited_for_on_the_sample_it_never_received() {
        let mut b = Barrier::new();
        b.on_ack(&hello(LockstepRole::Motion));
        b.on_ack(&hello(LockstepRole::Planner));
        b.begin(5);
        b.on_drive(&DriveCommand { answers_sequence: 5, ..Default::default() });
        b.on_ack(&hello(LockstepRole::Planner));
        assert!(!b.complete(), "the same process greeting again still owes its answer");
        b.on_ack(&hello_from(LockstepRole::Planner, 101));
        assert!(b.complete(), "a new planner process cannot answer sample 5");
        b.begin(6);
        b.on_drive(&DriveCommand { answers_sequence: 6, ..Default::default() });
        assert!(!b.complete(), "it answers from the next sample on");
    }

    #[test]
    fn the_clock_holds_only_when_idle_and_settled_since_the_last_request() {
        let mut b = Barrier::new();
        b.on_ack(&hello(LockstepRole::Motion));
        b.on_ack(&hello(LockstepRole::Planner));
        for s in 0..SETTLE_PERIODS {
            assert!(!b.hold(s, || true), "settling at {s}");
            b.begin(s);
            answer_both(&mut b, s, true);
        }
        assert!(b.hold(SETTLE_PERIODS, || true));
        assert!(!b.hold(SETTLE_PERIODS, || false), "something still moves");
        b.release(42, SETTLE_PERIODS);
        assert_eq!(b.released(), (1, 42));
        assert!(!b.hold(SETTLE_PERIODS + 1, || true));
        b.begin(SETTLE_PERIODS + 1);
        answer_both(&mut b, SETTLE_PERIODS + 1, false);
        assert!(!b.hold(3 * SETTLE_PERIODS, || true), "a cycle in progress");
    }
}
