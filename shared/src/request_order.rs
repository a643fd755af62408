//! Which cycles an abort applies to: every one whose start was asked for before it.
//!
//! Requests reach motion and the planner from several supervisor processes, each through a
//! publisher of its own, and neither daemon can tell in which order they were sent from the
//! order it receives them. A request id is taken when the operator asks (microseconds since
//! the epoch, see the supervisor's `new_request_id`), so the ids order the requests as the
//! operators gave them, whichever daemon hears of which first. An abort with id `a` cancels
//! every start with a smaller id: a running one is stopped, and one that arrives later is
//! refused. A start asked for after the abort is not the abort's business.

/// The newest abort a daemon has handled, and so the starts it cancels.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct AbortLine {
    through_request_id: u64,
}

impl AbortLine {
    /// Notes an abort (or shutdown) request.
    pub fn on_abort(&mut self, request_id: u64) {
        self.through_request_id = self.through_request_id.max(request_id);
    }

    /// Whether the cycle started by request `start_request_id` was asked for before an abort
    /// this daemon has handled, or in the same microsecond (two processes may take one id:
    /// the abort wins).
    pub fn cancels(&self, start_request_id: u64) -> bool {
        self.through_request_id > 0 && start_request_id <= self.through_request_id
    }

    /// The id of the newest abort handled (0: none yet).
    pub fn through_request_id(&self) -> u64 {
        self.through_request_id
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_abort_cancels_the_starts_asked_for_before_it_in_either_order_of_arrival() {
        let mut line = AbortLine::default();
        assert!(!line.cancels(5), "no abort yet");
        line.on_abort(10);
        assert!(line.cancels(5), "a start asked for before the abort, arriving after it");
        assert!(line.cancels(10), "a start of the same microsecond");
        assert!(!line.cancels(11), "a start asked for after the abort");
        line.on_abort(7);
        assert_eq!(line.through_request_id(), 10, "an older abort arriving late moves nothing");
        assert!(line.cancels(9));
        line.on_abort(20);
        assert!(line.cancels(11));
    }
}
