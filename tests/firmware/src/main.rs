//! The l4kde demo plans on an emulated Cortex-M.
//!
//! The firmware checks the embedded networks' golden vectors, runs every
//! run of [`l4kde_core::demo::DEMO_RUNS`] (every planner on the Dubins
//! forest, and RRT with the learned selector) in a [`DemoStorage`] kept in
//! a `static`, prints one result line per check and run through
//! semihosting – the very lines the host example `demo_digest` prints –
//! and exits with status 0. Lines starting with `#` are measurements
//! (instructions, memory) that the host cannot reproduce; the comparison
//! in `run.sh` ignores them. Besides each run's instructions it measures
//! one network evaluation and one node selection (Euclidean full scan and
//! indexed, learned bounded search, on a full tree).
//!
//! Crashes never hang QEMU: a panic, a hard fault or an unexpected
//! exception prints what happened and exits with status 1. Passing
//! `-append crash=panic` or `-append crash=fault` to QEMU triggers either on
//! purpose, so that those paths are tested too.
//!
//! The image is linked with `flip-link`, which puts the stack *below*
//! `.data` and `.bss` at the bottom of RAM: a stack that overflows runs
//! off the start of RAM and faults at once, instead of growing silently
//! into the statics (the planners' tree and indexes) and corrupting them.
//! `-append crash=overflow` recurses without bound to prove it: the hard
//! fault handler checks that a canary in `.data` (just above the stack)
//! survived, says so, and exits with status 1.
//!
//! Instructions are counted with SysTick. Under `-icount shift=0` every
//! guest instruction advances QEMU's virtual clock by exactly 1 ns, and
//! SysTick runs off that clock, so its ticks are a fixed number of
//! instructions apart; a calibration loop of known length measures how
//! many.

#![no_std]
#![no_main]

use core::arch::asm;
use core::panic::PanicInfo;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception};
use cortex_m_semihosting::{debug, hprintln, nr};
use l4kde_core::demo::{
    golden_check, network_probe, run_demo, selection_probes, DemoRun, DemoStorage, ProbeSelector,
    DEMO_CAPACITY, DEMO_RUNS, NETWORK_PROBE_BATCH,
};

/// The board this image was linked for (set by `build.rs`).
const BOARD: &str = env!("L4KDE_BOARD");

/// SysTick reload value: the counter's full 24 bits.
const RELOAD: u32 = 0x00FF_FFFF;

/// Iterations of the calibration loop (two instructions each).
const CALIBRATION_LOOPS: u32 = 1_000_000;

/// A word in `.data` that nothing but [`main`] writes: with flip-link the
/// statics lie above the stack, so an overflow must leave it intact.
static CANARY: AtomicU32 = AtomicU32::new(CANARY_VALUE);
const CANARY_VALUE: u32 = 0x1dea_f00d;

/// Bytes of the handlers' stack (the main stack pointer's), in `.bss`.
const HANDLER_STACK_BYTES: usize = 1024;

/// The exception handlers' stack: in `.bss`, so above the thread's stack
/// (flip-link) and out of an overflow's way.
static mut HANDLER_STACK: [u64; HANDLER_STACK_BYTES / 8] = [0; HANDLER_STACK_BYTES / 8];

/// Bytes at the bottom of RAM that the MPU makes inaccessible.
const GUARD_BYTES: usize = 32;

/// Bytes below RAM that a second MPU region makes inaccessible (at most;
/// fewer if the bottom of RAM is not aligned to this).
const BELOW_RAM_GUARD_BYTES: u32 = 64 * 1024;

/// Makes an overflow fault where flip-link put the RAM boundary, and keeps
/// the handlers running when it does:
///
/// * QEMU ignores writes to the unmapped addresses below RAM (checked:
///   they are logged as "rejected" and execution goes on) and reads zeros
///   there, so an MPU region makes the lowest [`GUARD_BYTES`] of RAM – the
///   end of the stack – inaccessible, and a second one the
///   [`BELOW_RAM_GUARD_BYTES`] below RAM: a frame larger than the first
///   guard would step over it and run on with zeros (seen: the
///   lm3s6965evb's learned run built with `opt-level = "s"`, which needs
///   three times the stack, read a weights checksum of 0); every other
///   address keeps the default map;
/// * the thread (`main`) moves to the process stack pointer at its
///   current value, and exceptions get their own stack, so a fault entry
///   that cannot push onto the overflowed stack still has a handler stack.
///
/// Must be called first in `main`, before any interrupt is enabled.
fn protect_stack() {
    extern "C" {
        static _stack_end: u32;
    }
    // SAFETY: the MPU registers (RNR, RBAR, RASR, CTRL at 0xE000_ED98..A0,
    // 0xE000_ED94) exist on every Cortex-M3/M4 with an MPU, which both
    // boards have. Region 0 covers `GUARD_BYTES` at `_stack_end` (the
    // bottom of RAM, 32-byte aligned as the region size requires) and
    // region 1 the addresses just below it, both with no access (AP = 0)
    // and no execution; PRIVDEFENA keeps the default map elsewhere for
    // this privileged code.
    unsafe {
        let base = core::ptr::addr_of!(_stack_end) as u32;
        let size_field = (GUARD_BYTES.trailing_zeros() - 1) << 1;
        core::ptr::write_volatile(0xE000_ED98 as *mut u32, 0);
        core::ptr::write_volatile(0xE000_ED9C as *mut u32, base & !31);
        core::ptr::write_volatile(0xE000_EDA0 as *mut u32, (1 << 28) | size_field | 1);
        // Region 1: the largest power of two up to BELOW_RAM_GUARD_BYTES
        // that the bottom of RAM is aligned to, just below it (a region's
        // base must be aligned to its size).
        let below = BELOW_RAM_GUARD_BYTES.min(1 << base.trailing_zeros().min(31));
        if below >= 32 && base >= below {
            let size_field = (below.trailing_zeros() - 1) << 1;
            core::ptr::write_volatile(0xE000_ED98 as *mut u32, 1);
            core::ptr::write_volatile(0xE000_ED9C as *mut u32, base - below);
            core::ptr::write_volatile(0xE000_EDA0 as *mut u32, (1 << 28) | size_field | 1);
        }
        core::ptr::write_volatile(0xE000_ED94 as *mut u32, 0b101);
        asm!("dsb", "isb", options(nomem, nostack, preserves_flags));
    }
    // SAFETY: PSP takes the current stack pointer's value, then CONTROL's
    // SPSEL makes thread mode use it: the stack pointer's value does not
    // change, so the compiler's frame addressing stays valid. MSP then
    // points at the top of `HANDLER_STACK`, which only handlers use.
    unsafe {
        let top = core::ptr::addr_of_mut!(HANDLER_STACK) as u32 + HANDLER_STACK_BYTES as u32;
        asm!(
            "mrs {t}, msp",
            "msr psp, {t}",
            "mrs {t}, control",
            "orr {t}, {t}, #2",
            "msr control, {t}",
            "isb",
            "msr msp, {top}",
            t = out(reg) _,
            top = in(reg) top,
            options(nostack, preserves_flags),
        );
    }
}

/// Recurses without bound (each frame keeps 256 bytes live), to overflow
/// the stack on purpose.
#[inline(never)]
#[allow(unconditional_recursion)]
fn recurse(depth: u32) -> u32 {
    let mut frame = [depth; 64];
    // Keep the frame and the recursion: neither may be optimised away.
    let frame = core::hint::black_box(&mut frame);
    frame[0] = frame[63].wrapping_add(1);
    let below = recurse(core::hint::black_box(depth + 1));
    frame[1].wrapping_add(below)
}

/// SysTick wrap-arounds so far (incremented by the SysTick handler).
static WRAPS: AtomicU32 = AtomicU32::new(0);

/// Stops QEMU with a failure status; spins if there is no debugger to stop.
fn fail() -> ! {
    debug::exit(debug::EXIT_FAILURE);
    loop {
        cortex_m::asm::bkpt();
    }
}

#[entry]
fn main() -> ! {
    // The storage lives in `.bss`, not on the stack (nor, as an initial
    // image, in flash). `#[entry]` turns this `static mut` into a
    // `&'static mut` that only `main` can reach.
    // SAFETY: the tree and its index are built from `f32`, `u32` and `u8`
    // values, for which the all-zero bit pattern is valid, and the
    // `repr(u32)` enum `DemoParts` reads a zero tag as its payload-free
    // first variant, `Empty`; the tree, the indexes and the planners
    // initialise what they use and ignore old contents.
    static mut STORAGE: DemoStorage = unsafe { core::mem::zeroed() };

    protect_stack();
    let Some(mut peripherals) = cortex_m::Peripherals::take() else {
        hprintln!("error: core peripherals already taken");
        fail();
    };
    let crash = crash_request();
    hprintln!(
        "# l4kde firmware on {}: {} tree nodes in {} bytes of static demo storage",
        BOARD,
        DEMO_CAPACITY,
        DemoStorage::BYTES
    );
    match crash {
        Some(Crash::Panic) => panic!("crash requested on the command line"),
        Some(Crash::Fault) => {
            // SAFETY: deliberately executes a permanently undefined
            // instruction; the resulting fault is the point.
            unsafe { asm!("udf #0") };
        }
        Some(Crash::Overflow) => {
            hprintln!("# overflowing the stack on purpose");
            let never = recurse(0);
            hprintln!("error: the recursion returned {}", never);
            fail();
        }
        None => {}
    }

    let syst = &mut peripherals.SYST;
    start_counter(syst);
    let (calibration_insns, calibration_ticks) = calibrate();
    hprintln!(
        "# systick: {} instructions = {} ticks",
        calibration_insns,
        calibration_ticks
    );

    let to_insns = |t: u64| t * calibration_insns / calibration_ticks.max(1);

    if !check_golden(&to_insns) {
        fail();
    }

    // The stack's high-water mark over everything before the latest paint.
    let mut peak = stack_peak();
    // `probes-only` (scripts/firmware-profile.sh) skips the demo runs; the
    // count is opaque to the compiler, so that the image keeps the normal
    // build's code and frames (with the loop compiled out, the Cortex-M3's
    // selection probes overflowed its stack).
    let runs = if cfg!(feature = "probes-only") {
        &DEMO_RUNS[..core::hint::black_box(0)]
    } else {
        &DEMO_RUNS[..]
    };
    for run in runs {
        paint_free_stack();
        let t0 = ticks();
        let result = run_demo(run, STORAGE);
        let elapsed = ticks().saturating_sub(t0);
        let stack = stack_peak();
        peak = peak.max(stack);
        // Checked before the result: a run whose stack ran out may have
        // failed, or printed a wrong line, because of it.
        if stack_exhausted(stack) {
            hprintln!(
                "error: {} used {} of the stack's {} bytes (within {} of its end)",
                RunName(run),
                stack,
                stack_bytes(),
                STACK_RESERVE
            );
            fail();
        }
        match result {
            Ok(result) => {
                hprintln!("{}", result);
                hprintln!(
                    "# {} instructions={} stack={}",
                    RunName(run),
                    to_insns(elapsed),
                    stack,
                );
            }
            Err(e) => {
                hprintln!("error: {}", e);
                fail();
            }
        }
    }

    peak = peak.max(stack_peak());
    paint_free_stack();
    const EVALS: u32 = if cfg!(feature = "probes-only") {
        NETWORK_PROBE_BATCH as u32
    } else {
        200
    };
    match network_probe(EVALS, ticks) {
        Ok(p) => {
            let per = |t: u64| to_insns(t) / u64::from(p.evaluations.max(1));
            let (single, batched) = (per(p.single), per(p.batched));
            hprintln!(
                "# one network evaluation: {} instructions single, {} batched by {}, {} multiply-adds (mean of {})",
                single,
                batched,
                NETWORK_PROBE_BATCH,
                p.multiply_adds,
                p.evaluations
            );
        }
        Err(e) => {
            hprintln!("error: {}", e);
            fail();
        }
    }
    const QUERIES: u32 = 20;
    match selection_probes(STORAGE, QUERIES, ticks) {
        Ok(probes) => {
            for (selector, p) in ProbeSelector::ALL.iter().zip(probes) {
                hprintln!(
                    "# one selection, {} on {} nodes: {} instructions, {} nodes scored (mean of {})",
                    selector.name(),
                    p.nodes,
                    to_insns(p.ticks) / u64::from(p.queries.max(1)),
                    p.scored / u64::from(p.queries.max(1)),
                    p.queries
                );
            }
        }
        Err(e) => {
            hprintln!("error: {}", e);
            fail();
        }
    }
    peak = peak.max(stack_peak());

    if !report_memory(peak) {
        fail();
    }
    debug::exit(debug::EXIT_SUCCESS);
    loop {
        cortex_m::asm::bkpt();
    }
}

/// Runs and prints the golden check ([`golden_check`]) and its
/// instruction count; `false` if a network failed it. Out of line, so
/// that its result lines do not stay in `main`'s frame below every
/// run's stack.
#[inline(never)]
fn check_golden(to_insns: &dyn Fn(u64) -> u64) -> bool {
    let t0 = ticks();
    let golden = golden_check();
    let elapsed = ticks().saturating_sub(t0);
    for line in &golden {
        hprintln!("{}", line);
    }
    hprintln!("# golden check instructions={}", to_insns(elapsed));
    golden.iter().all(|line| line.result.is_ok())
}

/// Runs SysTick from the core clock over its full 24-bit range, counting
/// wrap-arounds in the SysTick handler.
fn start_counter(syst: &mut SYST) {
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
    // The counter reads 0 until its first reload; start from a loaded value.
    while SYST::get_current() == 0 {}
}

/// SysTick ticks since [`start_counter`].
fn ticks() -> u64 {
    loop {
        let before = WRAPS.load(Ordering::SeqCst);
        let current = SYST::get_current();
        if WRAPS.load(Ordering::SeqCst) == before {
            return u64::from(before) * u64::from(RELOAD + 1) + u64::from(RELOAD - current);
        }
    }
}

/// Times a loop of known length: `(instructions, ticks)`.
fn calibrate() -> (u64, u64) {
    let t0 = ticks();
    // SAFETY: a register-only countdown loop; it touches no memory and the
    // stack, and leaves every register but its operand as it found them.
    unsafe {
        asm!(
            "2:",
            "subs {n}, {n}, #1",
            "bne 2b",
            n = inout(reg) CALIBRATION_LOOPS => _,
            options(nomem, nostack),
        );
    }
    let t1 = ticks();
    (2 * u64::from(CALIBRATION_LOOPS), t1.saturating_sub(t0))
}

/// The stack's region `[_stack_end, _stack_start)`: its lowest address
/// that may be read (above the MPU guard) and its top.
fn stack_region() -> (usize, usize) {
    extern "C" {
        static _stack_end: u32;
        static _stack_start: u32;
    }
    // Only the addresses of the linker's symbols are taken, never their values.
    let (end, top) = (
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_stack_start) as usize,
    );
    (end + GUARD_BYTES, top)
}

/// Bytes of the stack region (above the MPU guard).
fn stack_bytes() -> usize {
    let (free_start, top) = stack_region();
    top - free_start
}

/// Bytes of stack a run must leave unused: a run that comes this close to
/// the guard fails, so that the margin is seen shrinking before the stack
/// overflows. (The overflow itself faults on the MPU regions of
/// [`protect_stack`]; a frame that steps past the bottom of RAM leaves the
/// paint above it untouched, so the high-water mark cannot show one.)
const STACK_RESERVE: usize = 256;

/// A demo run's name as the result lines print it: scene, planner,
/// selector and seed.
struct RunName<'a>(&'a DemoRun);

impl core::fmt::Display for RunName<'_> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        let r = self.0;
        write!(
            f,
            "{} {} {} seed={}",
            r.scene.name(),
            r.planner.name(),
            r.selector.name(),
            r.seed
        )
    }
}

/// Whether a high-water mark of `peak` bytes leaves less than
/// [`STACK_RESERVE`] of the stack unused.
fn stack_exhausted(peak: usize) -> bool {
    peak + STACK_RESERVE >= stack_bytes()
}

/// Bytes below the stack pointer that [`paint_free_stack`] leaves alone:
/// room for its own frame.
const PAINT_MARGIN: usize = 128;

/// Lays cortex-m-rt's paint again over the free stack below the current
/// stack pointer, so that [`stack_peak`] measures what runs after it.
/// Exceptions run on their own stack, so nothing else writes there.
#[inline(never)]
fn paint_free_stack() {
    let sp: usize;
    // SAFETY: reads the stack pointer into a register; no memory access.
    unsafe { asm!("mov {}, sp", out(reg) sp, options(nomem, nostack, preserves_flags)) };
    let (free_start, _) = stack_region();
    let mut addr = free_start;
    while addr + PAINT_MARGIN < sp {
        // SAFETY: `[free_start, sp − PAINT_MARGIN)` lies below every live
        // frame of the thread (the stack grows down and this function's
        // frame is within the margin), and no exception uses this stack:
        // the words are free RAM of the stack region.
        unsafe { core::ptr::write_volatile(addr as *mut u32, cortex_m_rt::STACK_PAINT_VALUE) };
        addr += 4;
    }
}

/// The stack's high-water mark in bytes (from its top) since the last
/// paint: the lowest word that no longer holds the paint.
fn stack_peak() -> usize {
    let (free_start, top) = stack_region();
    let mut addr = free_start;
    while addr < top {
        // SAFETY: a word of the stack region above the MPU guard; reading
        // RAM has no side effect.
        let word = unsafe { core::ptr::read_volatile(addr as *const u32) };
        if word != cortex_m_rt::STACK_PAINT_VALUE {
            break;
        }
        addr += 4;
    }
    top - addr
}

/// Prints static RAM use and the stack's high-water mark: the larger of
/// `earlier` (the peaks measured before the latest [`paint_free_stack`])
/// and what the paint shows now. cortex-m-rt laid the paint
/// (`0xCCCC_CCCC`) over the stack region `[_stack_end, _stack_start)` at
/// reset; with flip-link that region is at the bottom of RAM and the
/// statics above it. `false` when the stack used all of its region.
fn report_memory(earlier: usize) -> bool {
    extern "C" {
        static __sdata: u32;
        static __ebss: u32;
        static _stack_end: u32;
        static _ram_end: u32;
    }
    // Only the addresses of the linker's symbols are taken, never their values.
    let (statics_start, statics_end, stack_end, ram_end) = (
        core::ptr::addr_of!(__sdata) as usize,
        core::ptr::addr_of!(__ebss) as usize,
        core::ptr::addr_of!(_stack_end) as usize,
        core::ptr::addr_of!(_ram_end) as usize,
    );
    let ram_start = statics_start.min(stack_end);
    let (free_start, top) = stack_region();
    let stack_peak = stack_peak().max(earlier);
    let statics = statics_end - statics_start;
    hprintln!(
        "# ram: statics={} stack_peak={} total={} of {}",
        statics,
        stack_peak,
        statics + stack_peak,
        ram_end - ram_start
    );
    if stack_exhausted(stack_peak) {
        hprintln!(
            "error: the stack's high-water mark ({} bytes) is within {} bytes of its region's end ({} bytes)",
            stack_peak,
            STACK_RESERVE,
            top - free_start
        );
        return false;
    }
    true
}

/// A crash asked for on QEMU's `-append` command line.
enum Crash {
    Panic,
    Fault,
    Overflow,
}

/// Reads the semihosting command line and looks for `crash=panic` or `crash=fault`.
fn crash_request() -> Option<Crash> {
    let mut buf = [0u8; 128];
    // Parameter block of SYS_GET_CMDLINE: buffer address and length; the
    // host writes the command line and its length back.
    let mut block = [buf.as_mut_ptr() as usize, buf.len()];
    // SAFETY: the block points at a live buffer of the stated length, and
    // both outlive the call.
    let status =
        unsafe { cortex_m_semihosting::syscall1(nr::GET_CMDLINE, block.as_mut_ptr() as usize) };
    if status != 0 {
        return None;
    }
    let line = buf.get(..block[1])?;
    let line = core::str::from_utf8(line).ok()?;
    line.split_ascii_whitespace().find_map(|word| match word {
        "crash=panic" => Some(Crash::Panic),
        "crash=fault" => Some(Crash::Fault),
        "crash=overflow" => Some(Crash::Overflow),
        _ => None,
    })
}

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::SeqCst);
}

// The HardFault vector: runs the handler on a fresh handler stack, whatever
// state the stacks are in (after an overflow the thread's stack pointer is
// in the guard region), and never looks at the stacked frame, which a
// failed exception entry may not have written. It replaces cortex-m-rt's
// default `HardFault`.
core::arch::global_asm!(
    ".section .text.HardFault, \"ax\"",
    ".global HardFault",
    ".type HardFault, %function",
    ".thumb_func",
    "HardFault:",
    "ldr r0, ={stack}",
    "add.w r0, r0, #{size}",
    "msr msp, r0",
    "b {handler}",
    stack = sym HANDLER_STACK,
    size = const HANDLER_STACK_BYTES,
    handler = sym hard_fault,
);

/// Reports a hard fault, and whether the statics survived it.
extern "C" fn hard_fault() -> ! {
    // SAFETY: reads the fault status registers of the System Control
    // Block (HFSR, CFSR), which every ARMv7-M core has; reading has no
    // side effect.
    let (hfsr, cfsr) = unsafe {
        (
            core::ptr::read_volatile(0xE000_ED2C as *const u32),
            core::ptr::read_volatile(0xE000_ED28 as *const u32),
        )
    };
    hprintln!("hard fault: HFSR={:#010x} CFSR={:#010x}", hfsr, cfsr);
    if CANARY.load(Ordering::SeqCst) == CANARY_VALUE {
        hprintln!("hard fault: the statics above the stack are intact");
    } else {
        hprintln!("hard fault: the statics were overwritten");
    }
    fail();
}

#[exception]
unsafe fn DefaultHandler(irqn: i16) {
    hprintln!("unexpected exception or interrupt {}", irqn);
    fail();
}

#[panic_handler]
fn panic(info: &PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    fail();
}
