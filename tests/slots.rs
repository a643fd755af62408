//! How many cells the integration binary runs at once.
//!
//! The suite waits in wall time for most of its run (a real-time cycle takes its seconds
//! whatever the CPU does; the integration binary kept 27 % of two cores busy with two cells
//! at a time, and the plant alone steps at 74–87× real time in the bench's quick section 3,
//! so a real-time cell's plant needs under 1.5 % of a core), so cells share the machine: by
//! default one more than the cores (at most 4), with as many test threads
//! (`.cargo/config.toml`). A test that measures the servo's timing itself, or runs two
//! cells, takes the machine [`alone`]. `CELL_TEST_CELLS=1` runs every cell alone.

use std::sync::{Condvar, Mutex, OnceLock};

struct Slots {
    in_use: Mutex<InUse>,
    freed: Condvar,
    capacity: usize,
}

#[derive(Default)]
struct InUse {
    cells: usize,
    /// Tests waiting for the whole machine: while one waits no new cell starts, so it is not
    /// starved by the shared ones starting as others end (in one binary of many files).
    waiting_alone: usize,
}

/// A cell's claim on the machine, returned on drop.
pub struct Slot {
    taken: usize,
}

fn slots() -> &'static Slots {
    static SLOTS: OnceLock<Slots> = OnceLock::new();
    SLOTS.get_or_init(|| Slots {
        in_use: Mutex::new(InUse::default()),
        freed: Condvar::new(),
        capacity: capacity(),
    })
}

/// `CELL_TEST_CELLS` if set (1 to 8), else one more than the cores (at most 4).
fn capacity() -> usize {
    match std::env::var("CELL_TEST_CELLS") {
        Ok(text) => match text.parse::<usize>() {
            Ok(n @ 1..=8) => n,
            _ => panic!("CELL_TEST_CELLS = {text:?}: must be a whole number of cells from 1 to 8"),
        },
        Err(_) => std::thread::available_parallelism().map_or(1, |n| n.get() + 1).clamp(1, 4),
    }
}

/// Waits until `wanted` of the slots are free (None: all of them) and takes them.
fn take(wanted: Option<usize>) -> Slot {
    let slots = slots();
    let taken = wanted.unwrap_or(slots.capacity);
    let alone = wanted.is_none();
    let mut in_use = slots.in_use.lock().unwrap_or_else(|e| e.into_inner());
    if alone {
        in_use.waiting_alone += 1;
    }
    loop {
        let may = if alone { in_use.cells == 0 } else { in_use.waiting_alone == 0 };
        if may && in_use.cells + taken <= slots.capacity {
            in_use.cells += taken;
            if alone {
                in_use.waiting_alone -= 1;
            }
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
        slots.in_use.lock().unwrap_or_else(|e| e.into_inner()).cells -= self.taken;
        slots.freed.notify_all();
    }
}
