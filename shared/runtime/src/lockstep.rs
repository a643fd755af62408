//! Waiting in lockstep, where every period is a hand-over between processes: the awaited
//! answer usually comes within microseconds, so a blocking wait's two scheduler wake-ups
//! (~70 µs on this class of machine) would cost more than the work. The lockstep clock is
//! never run under SCHED_FIFO (see [`crate::realtime::apply_unless_lockstep`]), so yielding
//! the CPU here cannot starve anyone.

use std::time::{Duration, Instant};

use cell_shared::messages::{ControlRequest, LockstepAck, LockstepRole, LOCKSTEP_HELLO};
use cell_shared::services::LIVENESS_CHECK_INTERVAL;

/// Yield (hand the core to whoever has work) for this long before sleeping.
const YIELD_FOR: Duration = Duration::from_micros(300);
/// Then sleep in short steps for this long (an answer that takes a planner's fit, a few
/// milliseconds, is noticed within ~0.1 ms)...
const SHORT_SLEEPS_FOR: Duration = Duration::from_millis(20);
const SHORT_SLEEP: Duration = Duration::from_micros(50);
/// How long a request the plant has let through may take to reach this process before it
/// is taken as one sent before this process subscribed (and never coming).
const RELEASED_REQUEST_WAIT: Duration = Duration::from_millis(20);
/// ...and at last up to this long between polls (a held or stopped cell).
const LONGEST_SLEEP: Duration = Duration::from_millis(1);

/// One wait for an answer: call [`Waiter::pause`] between polls.
pub struct Waiter {
    started: Instant,
    sleep: Duration,
    next_liveness_check: Instant,
}

impl Default for Waiter {
    fn default() -> Self {
        Self::new()
    }
}

impl Waiter {
    pub fn new() -> Self {
        let now = Instant::now();
        Self {
            started: now,
            sleep: Duration::from_micros(20),
            next_liveness_check: now + LIVENESS_CHECK_INTERVAL,
        }
    }

    /// Yields the CPU during the first few hundred microseconds, then sleeps in short steps,
    /// and after 20 ms in growing steps up to a millisecond (a long wait costs no CPU).
    pub fn pause(&mut self) {
        let waited = self.started.elapsed();
        if waited < YIELD_FOR {
            std::thread::yield_now();
        } else if waited < SHORT_SLEEPS_FOR {
            std::thread::sleep(SHORT_SLEEP);
        } else {
            std::thread::sleep(self.sleep);
            self.sleep = (self.sleep * 2).min(LONGEST_SLEEP);
        }
    }

    /// True once per [`LIVENESS_CHECK_INTERVAL`] of waiting: time to ask the node registry
    /// whether the awaited process still exists. A stopped process pauses simulated time; a
    /// dead one must not stop it for ever.
    pub fn liveness_check_due(&mut self) -> bool {
        let now = Instant::now();
        if now < self.next_liveness_check {
            return false;
        }
        self.next_liveness_check = now + LIVENESS_CHECK_INTERVAL;
        true
    }

    /// How long this wait has lasted.
    pub fn waited(&self) -> Duration {
        self.started.elapsed()
    }
}

/// How often a participant repeats its greeting until the first sample comes (the plant
/// may not have subscribed when the first one went out).
const GREETING_INTERVAL: Duration = Duration::from_millis(20);

/// A participant's greeting to the plant ([`LOCKSTEP_HELLO`]), repeated until it is answered
/// by a sample.
pub struct Greeting {
    role: LockstepRole,
    next: Instant,
}

impl Greeting {
    pub fn new(role: LockstepRole) -> Self {
        Self { role, next: Instant::now() }
    }

    /// The greeting to send now, if one is due.
    pub fn due(&mut self) -> Option<LockstepAck> {
        let now = Instant::now();
        if now < self.next {
            return None;
        }
        self.next = now + GREETING_INTERVAL;
        Some(LockstepAck {
            answers_sequence: LOCKSTEP_HELLO,
            role: self.role.code(),
            flags: 0,
            process_id: std::process::id().into(),
        })
    }
}

/// Requests one process holds at most while they wait to be let through (the control
/// topic's subscriber buffer).
const PENDING_CAPACITY: usize = 16;

/// Control requests this process has received and the plant has not let through yet, in
/// arrival order; no allocation (motion's loop keeps one).
#[derive(Clone, Copy)]
pub struct PendingRequests {
    queue: [ControlRequest; PENDING_CAPACITY],
    len: usize,
    /// The id of the last request let through that this process has dealt with.
    taken_through: u64,
}

impl Default for PendingRequests {
    fn default() -> Self {
        Self { queue: [ControlRequest::default(); PENDING_CAPACITY], len: 0, taken_through: 0 }
    }
}

impl PendingRequests {
    /// Acts (`apply`) on the request a sample lets through: the one with id `released_id`
    /// (the plant lets one through a period, so that is all of them, in the plant's order,
    /// whatever order this process received them in from their several senders). `receive`
    /// reads the next one from this process's subscriber. A request the plant has and this
    /// process not yet is waited for briefly; one that never comes was sent before this
    /// process subscribed (a restarted participant). Others stay pending until let through.
    pub fn take_released<E>(
        &mut self,
        released_id: u64,
        mut receive: impl FnMut() -> Result<Option<ControlRequest>, E>,
        mut apply: impl FnMut(&ControlRequest) -> Result<(), E>,
    ) -> Result<(), E> {
        self.fill(&mut receive)?;
        if released_id == self.taken_through {
            return Ok(());
        }
        let mut waiter = Waiter::new();
        loop {
            if let Some(k) = self.queue[..self.len].iter().position(|r| r.request_id == released_id) {
                let request = self.queue[k];
                self.queue.copy_within(k + 1..self.len, k);
                self.len -= 1;
                apply(&request)?;
                break;
            }
            if waiter.waited() > RELEASED_REQUEST_WAIT {
                break;
            }
            waiter.pause();
            self.fill(&mut receive)?;
        }
        self.taken_through = released_id;
        Ok(())
    }

    fn fill<E>(&mut self, receive: &mut impl FnMut() -> Result<Option<ControlRequest>, E>) -> Result<(), E> {
        while self.len < PENDING_CAPACITY {
            match receive()? {
                Some(request) => {
                    self.queue[self.len] = request;
                    self.len += 1;
                }
                None => break,
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn request(id: u64) -> ControlRequest {
        ControlRequest { request_id: id, ..Default::default() }
    }

    /// Runs `take_released` on `queue` (oldest last); returns the ids applied.
    fn take(pending: &mut PendingRequests, released_id: u64, queue: &mut Vec<ControlRequest>) -> Vec<u64> {
        let mut applied = Vec::new();
        pending
            .take_released::<()>(
                released_id,
                || Ok(queue.pop()),
                |r| {
                    applied.push(r.request_id);
                    Ok(())
                },
            )
            .unwrap();
        applied
    }

    #[test]
    fn the_request_let_through_is_taken_and_the_others_wait() {
        let mut pending = PendingRequests::default();
        let mut queue = vec![request(3), request(2), request(1)];
        assert_eq!(take(&mut pending, 0, &mut queue), Vec::<u64>::new(), "none let through yet");
        assert_eq!(take(&mut pending, 2, &mut queue), [2]);
        assert_eq!(take(&mut pending, 2, &mut queue), Vec::<u64>::new(), "2 was taken already");
        assert_eq!(take(&mut pending, 1, &mut queue), [1]);
        assert_eq!(take(&mut pending, 3, &mut queue), [3]);
    }

    /// Two CLIs' requests reach the plant and a participant in opposite orders: the
    /// participant takes them in the plant's order, each at the sample that lets it through.
    #[test]
    fn requests_are_taken_in_the_plants_order_not_in_their_arrival_order() {
        let mut pending = PendingRequests::default();
        // This process received 8 before 9 (popped from the end); the plant, 9 before 8.
        let mut queue = vec![request(9), request(8)];
        assert_eq!(take(&mut pending, 9, &mut queue), [9]);
        assert_eq!(take(&mut pending, 8, &mut queue), [8]);
    }

    #[test]
    fn a_request_let_through_before_this_process_subscribed_leaves_later_ones_pending() {
        let mut pending = PendingRequests::default();
        // The plant let request 7 through before this (restarted) process was there; 8 came
        // after and is not let through yet.
        let mut queue = vec![request(8)];
        assert_eq!(take(&mut pending, 7, &mut queue), Vec::<u64>::new());
        assert_eq!(take(&mut pending, 8, &mut queue), [8]);
    }

    #[test]
    fn a_long_wait_sleeps_and_asks_for_a_liveness_check_once_per_interval() {
        let mut w = Waiter::new();
        assert!(!w.liveness_check_due());
        let t = Instant::now();
        while t.elapsed() < LIVENESS_CHECK_INTERVAL + Duration::from_millis(50) {
            w.pause();
        }
        assert!(w.liveness_check_due());
        assert!(!w.liveness_check_due(), "once per interval");
        assert_eq!(w.sleep, LONGEST_SLEEP);
    }
}
