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
/// How long a request the plant has let through may take to reach this process before it
/// is taken as one sent before this process subscribed (and never coming).
const RELEASED_REQUEST_WAIT: Duration = Duration::from_millis(20);
/// The longest sleep between polls once the wait is long (a held or stopped cell).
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

    /// Yields the CPU during the first few hundred microseconds, then sleeps in growing
    /// steps up to a millisecond (a long wait costs no CPU).
    pub fn pause(&mut self) {
        if self.started.elapsed() < YIELD_FOR {
            std::thread::yield_now();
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
        Some(LockstepAck { answers_sequence: LOCKSTEP_HELLO, role: self.role.code(), flags: 0 })
    }
}

/// Acts on the control requests a sample lets through: `receive` reads the next one from
/// this process's subscriber, `apply` acts on it, until `applied` (this process's count,
/// `None` before its first sample: what came before is not its business) reaches the
/// sample's `released` count. A request still in flight is waited for briefly.
pub fn take_released_requests<E>(
    applied: &mut Option<u32>,
    released: u32,
    mut receive: impl FnMut() -> Result<Option<ControlRequest>, E>,
    mut apply: impl FnMut(&ControlRequest) -> Result<(), E>,
) -> Result<(), E> {
    let count = applied.get_or_insert(released);
    let mut waiter = Waiter::new();
    while *count != released {
        match receive()? {
            Some(request) => {
                *count = count.wrapping_add(1);
                apply(&request)?;
            }
            None if waiter.waited() > RELEASED_REQUEST_WAIT => *count = released,
            None => waiter.pause(),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn released_requests_are_taken_up_to_the_count_and_the_first_sample_sets_it() {
        let mut queue: Vec<ControlRequest> =
            (1..=3).map(|id| ControlRequest { request_id: id, ..Default::default() }).collect();
        queue.reverse();
        let mut applied = None;
        let mut seen = Vec::new();
        let mut take = |applied: &mut Option<u32>, released: u32, seen: &mut Vec<u64>| {
            take_released_requests::<()>(
                applied,
                released,
                || Ok(queue.pop()),
                |r| {
                    seen.push(r.request_id);
                    Ok(())
                },
            )
        };
        take(&mut applied, 5, &mut seen).unwrap();
        assert_eq!(applied, Some(5), "requests before the first sample are not this process's");
        take(&mut applied, 7, &mut seen).unwrap();
        assert_eq!(applied, Some(7));
        assert_eq!(seen, [1, 2], "the third request is not let through yet");
        let mut never = || Ok::<_, ()>(None);
        take_released_requests(&mut applied, 8, &mut never, |_| Ok(())).unwrap();
        assert_eq!(applied, Some(8), "a request that never comes is given up after a short wait");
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
