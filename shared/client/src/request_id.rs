//! Request ids: unique on this machine, and ordered as the operators asked
//! (`cell_shared::request_order`: an abort cancels the starts asked for before it).
//!
//! "Asked" is when the command was started: `start &` then `abort` is a start asked for
//! first, even when the abort's process, on a warm page cache, reaches its `main` before the
//! start's does (seen: `abort` at once after `start` on a fresh machine took the smaller id,
//! and the start ran). So a process's first id is its creation time, from the kernel
//! (`/proc/self/stat`'s start time, in clock ticks since boot, ties within a tick broken by
//! the pid, which the kernel hands out in fork order); its later ids come from the same
//! clock read now. The clock is the boot-time clock put on the epoch (`/proc/stat`'s btime):
//! monotonic and the same in every process, where the wall clock may be stepped. Ids are
//! microseconds since the epoch, below 2^53 (until the year 2255), so a JSON reader that
//! holds numbers as doubles (jq, JavaScript, Foxglove) reads a cycle's id exactly.

use std::sync::atomic::{AtomicU64, Ordering};

/// A request id no earlier request on this machine used, above any this process gave.
pub fn new_request_id() -> u64 {
    static LAST: AtomicU64 = AtomicU64::new(0);
    let clock = Clock::read();
    let mut last = LAST.load(Ordering::Relaxed);
    loop {
        let next = match last {
            0 => clock.process_created_us(),
            _ => clock.now_us().max(last + 1),
        };
        match LAST.compare_exchange_weak(last, next, Ordering::Relaxed, Ordering::Relaxed) {
            Ok(_) => return next,
            Err(seen) => last = seen,
        }
    }
}

/// The machine's boot-time clock on the epoch, or the wall clock where /proc cannot say.
struct Clock {
    boot_epoch_us: Option<u64>,
}

impl Clock {
    fn read() -> Self {
        Self { boot_epoch_us: boot_epoch_s().map(|s| s * 1_000_000) }
    }

    fn now_us(&self) -> u64 {
        match (self.boot_epoch_us, boottime_us()) {
            (Some(boot), Some(since_boot)) => boot + since_boot,
            _ => wall_us(),
        }
    }

    /// When this process was created, as an id: its tick plus its pid within the tick.
    fn process_created_us(&self) -> u64 {
        let tick_us = 1_000_000 / clock_ticks_per_s();
        match (self.boot_epoch_us, started_ticks()) {
            (Some(boot), Some(ticks)) => boot + ticks * tick_us + u64::from(std::process::id()) % tick_us,
            _ => self.now_us(),
        }
    }
}

fn wall_us() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(1, |d| d.as_micros() as u64)
}

fn boottime_us() -> Option<u64> {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_BOOTTIME, &mut t) } == 0;
    ok.then(|| t.tv_sec as u64 * 1_000_000 + t.tv_nsec as u64 / 1_000)
}

fn clock_ticks_per_s() -> u64 {
    // SAFETY: sysconf takes a constant and returns a number.
    let hz = unsafe { libc::sysconf(libc::_SC_CLK_TCK) };
    if hz > 0 {
        hz as u64
    } else {
        100
    }
}

/// `btime` of /proc/stat: the boot, in seconds since the epoch.
fn boot_epoch_s() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    stat.lines().find_map(|l| l.strip_prefix("btime "))?.trim().parse().ok()
}

/// Field 22 of /proc/self/stat: this process's start, in clock ticks since boot.
fn started_ticks() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after_name = stat.rsplit_once(')')?.1;
    after_name.split_whitespace().nth(22 - 3)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_begin_at_the_process_creation_and_rise_with_the_clock() {
        let clock = Clock::read();
        let created = clock.process_created_us();
        let now = clock.now_us();
        assert!(created <= now, "created {created} after now {now}");
        assert!(now - created < 600_000_000, "this test process started less than 10 min ago");
        // On the epoch within a few seconds of the wall clock (btime is whole seconds).
        assert!(now.abs_diff(wall_us()) < 2_000_000, "{now} against the wall clock {}", wall_us());
        let ids: Vec<u64> = (0..1000).map(|_| new_request_id()).collect();
        assert!(ids.windows(2).all(|w| w[1] > w[0]), "ids are fresh within a process");
        assert!(ids.iter().all(|&id| id < 1 << 53 && (id as f64) as u64 == id), "exact as a JSON double");
        assert!(ids[0] <= clock.now_us() + 1000);
    }

    /// Two processes forked one after the other are ordered by their creation, whichever
    /// takes its id first: the later fork's first id is the larger.
    #[test]
    fn a_process_forked_later_takes_a_later_first_id() {
        let first = Clock::read().process_created_us();
        let child = std::process::Command::new("sh")
            .args(["-c", "sed 's/^.*) //' /proc/self/stat | cut -d' ' -f20; echo $$"])
            .output()
            .unwrap();
        let out = String::from_utf8(child.stdout).unwrap();
        let mut lines = out.lines();
        let (ticks, pid): (u64, u64) =
            (lines.next().unwrap().parse().unwrap(), lines.next().unwrap().parse().unwrap());
        let clock = Clock::read();
        let tick_us = 1_000_000 / clock_ticks_per_s();
        let child_id = clock.boot_epoch_us.unwrap() + ticks * tick_us + pid % tick_us;
        assert!(child_id > first, "the child ({child_id}) was created after this process ({first})");
    }
}
