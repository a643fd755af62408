//! Publishers that number what they send, for the channels whose payload has no sequence
//! of its own (statuses, cycle events): a reader that lost some (a recorder stalled past
//! its buffer) counts them from the gaps.

use core::cell::Cell;
use core::fmt::Debug;

use super::ports::{PortError, Publisher};
use iceoryx2::prelude::*;

use crate::messages::{CycleEvent, MotionStatus, PlannerStatus, PlantStatus, RecorderStatus};

/// A payload that carries the count of its kind its publisher has sent, itself included.
pub trait Numbered: Copy + Debug + ZeroCopySend + 'static {
    fn set_published(&mut self, count: u64);
    fn published(&self) -> u64;
}

macro_rules! numbered {
    ($($t:ty),*) => {$(
        impl Numbered for $t {
            fn set_published(&mut self, count: u64) {
                self.published = count;
            }
            fn published(&self) -> u64 {
                self.published
            }
        }
    )*};
}
numbered!(CycleEvent, MotionStatus, PlannerStatus, PlantStatus, RecorderStatus);

/// An iceoryx2 publisher that stamps each message with its count (1 for the first).
pub struct NumberedPublisher<T: Numbered> {
    inner: Publisher<T>,
    sent: Cell<u64>,
}

impl<T: Numbered> NumberedPublisher<T> {
    /// Numbers what `inner` sends from 1 (see `Topic::numbered_publisher`).
    pub fn new(inner: Publisher<T>) -> Self {
        Self { inner, sent: Cell::new(0) }
    }

    /// Sends `message` numbered; a message that could not be sent leaves no gap behind.
    pub fn send(&self, mut message: T) -> Result<(), PortError> {
        let count = self.sent.get() + 1;
        message.set_published(count);
        self.inner.send_copy(message)?;
        self.sent.set(count);
        Ok(())
    }
}
