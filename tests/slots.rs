//! How many cells a test binary runs at once.
//!
//! The suite waits in wall time for most of its run (a real-time cycle takes its seconds
//! whatever the CPU does; measured 10–17 % of two cores busy through `faults`,
//! `stream_faults` and `realtime_faults`), so cells share the machine: by default one per
//! core, each cell's servo threads a core's worth of room. A test that measures the servo's
//! timing itself, or runs two cells, takes the machine [`alone`].
//! `CELL_TEST_CELLS=1` runs every cell alone, as before.

use std::sync::{Condvar, Mutex, OnceLock};

struct Slots {
    in_use: Mutex<usize>,
    freed: Condvar,
    capacity: usize,
}

/// A cell's claim on the machine, returned on drop.
pub struct Slot {
    taken: usize,
}

fn slots() -> &'static Slots {
    static SLOTS: OnceLock<Slots> = OnceLock::new();
    SLOTS.get_or_init(|| Slots { in_use: Mutex::new(0), freed: Condvar::new(), capacity: capacity() })
}

/// `CELL_TEST_CELLS` if set (1 to 8), else the number of cores (at least 1, at most 4).
fn capacity() -> usize {
    match std::env::var("CELL_TEST_CELLS") {
        Ok(text) => match text.parse::<usize>() {
            Ok(n @ 1..=8) => n,
            _ => panic!("CELL_TEST_CELLS = {text:?}: must be a whole number of cells from 1 to 8"),
        },
        Err(_) => std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, 4),
    }
}

/// Waits until `wanted` of the slots are free (None: all of them) and takes them.
fn take(wanted: Option<usize>) -> Slot {
    let slots = slots();
    let taken = wanted.unwrap_or(slots.capacity);
    let mut in_use = slots.in_use.lock().unwrap_or_else(|e| e.into_inner());
    loop {
        if *in_use + taken <= slots.capacity {
            *in_use += taken;
            return Slot { taken };
        }
        in_use = slots.freed.wait(in_use).unwrap_or_else(|e| e.into_inner());
    }
}

/// One cell's share of the machine.
pub fn shared() -> Slot {
    take(Some(1))
}

/// The whole machine: waits until no other cell of this binary runs.
pub fn alone() -> Slot {
    take(None)
}

impl Drop for Slot {
    fn drop(&mut self) {
        let slots = slots();
        *slots.in_use.lock().unwrap_or_else(|e| e.into_inner()) -= self.taken;
        slots.freed.notify_all();
    }
}
