//! Real-time set-up of a time-critical thread (motion's servo loop, the simulated plant).
//! Each step is tried; a missing privilege is reported (never fatal) so the cell still runs
//! on a developer's machine.

use cell_shared::messages::{RT_NO_FIFO, RT_NO_MEMLOCK, RT_NO_PIN};

/// What the set-up achieved.
#[derive(Debug, Clone, Default)]
pub struct RealtimeSetup {
    /// SCHED_FIFO is in force.
    pub fifo: bool,
    pub memory_locked: bool,
    pub pinned_cpu: Option<i32>,
    /// `RT_*` bits of the steps that failed.
    pub missing_bits: u32,
    /// Steps that failed, with the reason (for the log).
    pub missing: Vec<String>,
}

impl RealtimeSetup {
    pub fn realtime(&self) -> bool {
        self.fifo
    }

    fn fail(&mut self, bit: u32, why: String) {
        self.missing_bits |= bit;
        self.missing.push(why);
    }
}

/// Applies scheduling policy, CPU pinning, minimal timer slack and a lock of the memory
/// mapped so far to the calling thread. Call it after every port and buffer exists:
/// only `MCL_CURRENT` is locked, because `MCL_FUTURE` without CAP_IPC_LOCK makes later
/// mappings (iceoryx2's shared memory among them) fail.
pub fn apply(priority: u32, cpu: i32) -> RealtimeSetup {
    let mut setup = RealtimeSetup::default();
    // SAFETY: plain syscalls on the calling thread with valid arguments.
    unsafe {
        if priority > 0 {
            let param = libc::sched_param { sched_priority: priority as i32 };
            if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) == 0 {
                setup.fifo = true;
            } else {
                setup.fail(
                    RT_NO_FIFO,
                    format!(
                        "SCHED_FIFO priority {priority}: {} (needs CAP_SYS_NICE or an rtprio limit)",
                        std::io::Error::last_os_error()
                    ),
                );
            }
        } else {
            setup.fail(RT_NO_FIFO, "SCHED_FIFO: disabled (realtime_priority = 0)".into());
        }
        if cpu >= 0 {
            let mut set: libc::cpu_set_t = core::mem::zeroed();
            libc::CPU_SET(cpu as usize, &mut set);
            if libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) == 0 {
                setup.pinned_cpu = Some(cpu);
            } else {
                setup.fail(RT_NO_PIN, format!("pin to CPU {cpu}: {}", std::io::Error::last_os_error()));
            }
        }
        if libc::mlockall(libc::MCL_CURRENT) == 0 {
            setup.memory_locked = true;
        } else {
            setup.fail(
                RT_NO_MEMLOCK,
                format!(
                    "mlockall(MCL_CURRENT): {} (needs CAP_IPC_LOCK or a memlock limit)",
                    std::io::Error::last_os_error()
                ),
            );
        }
        // 1 ns timer slack: wake-ups as precise as the kernel allows (always permitted).
        libc::prctl(libc::PR_SET_TIMERSLACK, 1u64, 0u64, 0u64, 0u64);
    }
    setup
}

/// As [`apply`], except under the lockstep clock: there the plant and motion hand each
/// period back and forth as fast as they can, which under SCHED_FIFO would be a busy loop
/// that starves everything else (and trips the kernel's RT throttle). Simulated time needs
/// no real-time scheduling.
pub fn apply_unless_lockstep(
    config: &cell_shared::config::CellConfig,
    priority: u32,
    cpu: i32,
) -> RealtimeSetup {
    if config.cell.clock == cell_shared::config::ClockMode::Lockstep {
        let mut setup = apply(0, cpu);
        setup.missing.retain(|m| !m.starts_with("SCHED_FIFO"));
        setup.missing.push("SCHED_FIFO: not used under the lockstep clock (simulated time)".into());
        return setup;
    }
    apply(priority, cpu)
}
