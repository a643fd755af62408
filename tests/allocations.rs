//! Motion's real servo loop, run in this process under a counting allocator against the
//! real plant-sim and planner processes over iceoryx2, through a cycle with strikes: in
//! steady state it allocates nothing but iceoryx2's one bookkeeping record per published
//! sample (upstream iceoryx2 issue #101).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell as StdCell;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use cell_runtime::process;
use cell_shared::messages::{AxisState, ControlKind, ControlRequest, Strategy};
use cell_shared::services;
use cell_tests::Cell;
use motion::servo::{RealtimeState, Servo, ServoPorts};

struct CountingAllocator;

static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
thread_local! {
    static COUNTING: StdCell<bool> = const { StdCell::new(false) };
}

fn counted() {
    if COUNTING.with(|c| c.get()) {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        counted();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        counted();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

/// iceoryx2 0.10 allocates one reference-counted record per published sample.
const ALLOCATIONS_PER_PUBLISHED_SAMPLE: u64 = 1;
const WARM_UP_PERIODS: u64 = 1_000;
/// 2.5 s of plant time: on the fly from 20 mm the next two strikes come within it, before the
/// cycle ends (and the lockstep plant, the cell idle, holds its clock).
const MEASURED_PERIODS: u64 = 2_500;

#[test]
fn servo_loop_allocates_only_iceoryx2s_per_sample_record() {
    let mut cell = Cell::new("clock = \"lockstep\"\n");
    let config = cell.config();
    let prefix = config.cell.prefix.clone();
    cell.spawn_daemon("plant-sim");
    cell.spawn_daemon("planner");
    let mut truth = cell.ground_truth();

    let node = services::create_node(&prefix, "motion").unwrap();
    let ports = ServoPorts::open(&node, &prefix).unwrap();
    let control = services::CONTROL.publisher(&node, &prefix).unwrap();
    let mut servo = Servo::new(&config, RealtimeState::default(), process::monotonic_ns());

    let mut started = false;
    let mut published_at_start = 0;
    let mut counting_from: Option<u64> = None;
    let mut first_strike_seen = false;
    let mut measured = None;
    servo
        .run(&ports, process::monotonic_ns, |servo, _| {
            let periods = servo.timing().latency.count();
            if !started && periods == 1 {
                // Act as the supervisor: start a cycle (outside the counted window; the
                // lockstep plant lets it through at its next sample, or holds until it comes).
                started = true;
                let start = ControlRequest {
                    request_id: 42,
                    kind: ControlKind::StartCycle.code(),
                    strategy: Strategy::EnergyEq13.code(),
                    ..Default::default()
                };
                control.send_copy(start).unwrap();
            }
            // Steady state: every peer has sent at least once. iceoryx2 maps a publisher's
            // data segment (allocating, once: ~19 allocations) when its first sample is
            // received — for the planner's impulse publisher that is the first strike. So
            // the window opens once the first strike's brake is over (on the fly the slide
            // parks and goes on to the next strike without standing still in between).
            let state = servo.axis().state();
            first_strike_seen |= state == AxisState::Strike;
            let steady = first_strike_seen && !matches!(state, AxisState::Strike | AxisState::Brake);
            if counting_from.is_none() && steady && periods >= WARM_UP_PERIODS {
                counting_from = Some(periods);
                published_at_start = servo.published();
                ALLOCATIONS.store(0, Ordering::Relaxed);
                COUNTING.with(|c| c.set(true));
            }
            if counting_from.is_some_and(|from| periods >= from + MEASURED_PERIODS) {
                COUNTING.with(|c| c.set(false));
                measured =
                    Some((ALLOCATIONS.load(Ordering::Relaxed), servo.published() - published_at_start));
                return false;
            }
            true
        })
        .unwrap();

    let (allocations, published) = measured.expect("the loop ran the measured window");
    let contacts = truth.latest(Duration::from_secs(2)).expect("ground truth").contacts;
    assert!(
        contacts >= 3,
        "the measured window must include strikes after the first, saw {contacts} contacts"
    );
    assert!(published >= MEASURED_PERIODS, "one drive command per period at least: {published}");
    assert_eq!(
        allocations,
        published * ALLOCATIONS_PER_PUBLISHED_SAMPLE,
        "{allocations} allocations for {published} published samples over {MEASURED_PERIODS} periods"
    );
}
