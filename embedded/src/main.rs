//! myograsp's decoder on a Cortex-M4F. At boot it parses the embedded decoder spec, builds
//! the core's [`Decoder`], pushes every frame of the embedded trials through it (one
//! segment per trial, as a live stream would) and prints each decision over semihosting:
//!
//! ```text
//! d <trial> <window> <class> <confidence as f64 bits, hex> <grasp> <systick ticks>
//! ```
//!
//! (`-` for class and confidence of a window refused as flawed), then what it used: heap
//! for the decoder, peak heap, stack, and the ticks of a calibration loop of 1 000 000
//! instructions, so the host can turn ticks into instructions. Samples file: `u32` trial
//! count, then per trial a `u32` frame count and its frames as little-endian f64,
//! channel-interleaved.

#![no_std]
#![no_main]

extern crate alloc;

use core::alloc::{GlobalAlloc, Layout};
use core::sync::atomic::{AtomicUsize, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m_rt::entry;
use cortex_m_semihosting::{debug, hprintln};
use embedded_alloc::LlffHeap;
use myograsp_core::decoder::Decoder;
use myograsp_core::math::Precision;
use myograsp_core::model::in_place::StaticSvm;
use myograsp_core::spec::DecoderSpec;

static SPEC: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/spec.cbor"));

/// The spec's SVM, compiled by build.rs: read in place from flash, never copied to RAM.
mod model {
    include!(concat!(env!("OUT_DIR"), "/model.rs"));
}
static SAMPLES: &[u8] = include_bytes!(concat!(env!("OUT_DIR"), "/samples.bin"));

/// Heap for the decoder and the spec while it is parsed: the SVM's arrays stay in flash, so
/// 64 KB is the most this needs (the test reports the peak).
const HEAP_BYTES: usize = 64 * 1024;
/// Stack below its top painted to measure how deep the decisions go.
const STACK_PAINT_BYTES: usize = 48 * 1024;
const PAINT: u32 = 0xDEAD_BEEF;

/// The heap, counting bytes in use and their peak.
struct Counting {
    heap: LlffHeap,
    now: AtomicUsize,
    peak: AtomicUsize,
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract, passed on.
        let p = unsafe { self.heap.alloc(layout) };
        if !p.is_null() {
            let n = self.now.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            self.peak.fetch_max(n, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        self.now.fetch_sub(layout.size(), Ordering::Relaxed);
        // SAFETY: the caller's contract, passed on.
        unsafe { self.heap.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static HEAP: Counting = Counting {
    heap: LlffHeap::empty(),
    now: AtomicUsize::new(0),
    peak: AtomicUsize::new(0),
};

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    halt()
}

fn fail(what: &str, e: impl core::fmt::Display) -> ! {
    hprintln!("error: {}: {}", what, e);
    debug::exit(debug::EXIT_FAILURE);
    halt()
}

/// After semihosting's exit (which QEMU does not return from): sleep.
fn halt() -> ! {
    loop {
        cortex_m::asm::wfi();
    }
}

fn read_u32(b: &[u8], at: &mut usize) -> Option<u32> {
    let v = u32::from_le_bytes(b.get(*at..*at + 4)?.try_into().ok()?);
    *at += 4;
    Some(v)
}

/// Paints the stack from `STACK_PAINT_BYTES` below the current pointer up to just below it.
fn paint_stack() -> usize {
    let sp = cortex_m::register::msp::read() as usize;
    let bottom = sp - STACK_PAINT_BYTES;
    for a in (bottom..sp - 256).step_by(4) {
        // SAFETY: the words between `bottom` and the live frame are unused stack (RAM is 4 MB
        // and the heap is a static far below).
        unsafe { core::ptr::write_volatile(a as *mut u32, PAINT) };
    }
    bottom
}

/// Bytes of painted stack that were written since.
fn stack_used(bottom: usize) -> usize {
    let sp_top = cortex_m::register::msp::read() as usize;
    let mut a = bottom;
    // SAFETY: reads of the region `paint_stack` painted.
    while a < sp_top && unsafe { core::ptr::read_volatile(a as *const u32) } == PAINT {
        a += 4;
    }
    STACK_PAINT_BYTES - (a - bottom)
}

#[entry]
fn main() -> ! {
    {
        use core::mem::MaybeUninit;
        static mut MEMORY: [MaybeUninit<u8>; HEAP_BYTES] = [MaybeUninit::uninit(); HEAP_BYTES];
        // SAFETY: called once, before any allocation; MEMORY is used by nothing else.
        unsafe {
            HEAP.heap
                .init(core::ptr::addr_of_mut!(MEMORY) as usize, HEAP_BYTES)
        }
    }
    let stack_bottom = paint_stack();
    let mut cp = cortex_m::Peripherals::take().unwrap_or_else(|| fail("peripherals", "taken"));
    cp.SYST.set_clock_source(SystClkSource::Core);
    cp.SYST.set_reload(0x00FF_FFFF);
    cp.SYST.clear_current();
    cp.SYST.enable_counter();
    let ticks =
        |from: u32| from.wrapping_sub(cortex_m::peripheral::SYST::get_current()) & 0x00FF_FFFF;

    // Ticks of exactly 1 000 000 instructions (500 000 × subs + bne).
    let t = cortex_m::peripheral::SYST::get_current();
    // SAFETY: a counted loop on one register.
    unsafe {
        core::arch::asm!("2:", "subs {0}, #1", "bne 2b", inout(reg) 500_000u32 => _);
    }
    let calibration = ticks(t);

    let (mut decoder, cal): (Decoder, _) = {
        let spec: DecoderSpec =
            ciborium::from_reader(SPEC).unwrap_or_else(|e| fail("decoder spec", e));
        // In f32 (the M4F's FPU is single precision: f64 would run in software), around
        // the SVM in flash; an LDA is small and comes whole with the spec.
        let built = if model::IN_PLACE {
            let svm = StaticSvm {
                count: model::COUNT,
                blocked: &model::BLOCKED,
                index: &model::INDEX,
                coef: &model::COEF,
                machines: &model::MACHINES,
            };
            spec.decoder_in_place(&svm)
        } else {
            spec.decoder_in(Precision::Single)
        };
        built.unwrap_or_else(|e| fail("decoder spec", e))
    };
    let heap_decoder = HEAP.now.load(Ordering::Relaxed);
    HEAP.peak.store(heap_decoder, Ordering::Relaxed);
    let channels = cal.channels();

    let mut at = 0;
    let trials = read_u32(SAMPLES, &mut at).unwrap_or_else(|| fail("samples", "no header"));
    let mut frame = alloc::vec![0.0f64; channels];
    let mut decisions = 0u32;
    for trial in 0..trials {
        let frames = read_u32(SAMPLES, &mut at).unwrap_or_else(|| fail("samples", "truncated"));
        decoder.new_segment();
        let mut window = 0u32;
        for _ in 0..frames {
            for v in frame.iter_mut() {
                let b = SAMPLES
                    .get(at..at + 8)
                    .unwrap_or_else(|| fail("samples", "truncated"));
                *v = f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
                at += 8;
            }
            let t = cortex_m::peripheral::SYST::get_current();
            let pushed = decoder.push(&cal, &frame);
            let spent = ticks(t);
            match pushed {
                Ok(Some(d)) => {
                    match d.decision {
                        Some(c) => hprintln!(
                            "d {} {} {} {:016x} {} {}",
                            trial,
                            window,
                            c.class,
                            c.confidence.to_bits(),
                            d.grasp.index(),
                            spent
                        ),
                        None => {
                            hprintln!("d {} {} - - {} {}", trial, window, d.grasp.index(), spent)
                        }
                    }
                    window += 1;
                    decisions += 1;
                }
                Ok(None) => {}
                Err(e) => fail("decoding", e),
            }
        }
    }
    // Where one decision's instructions go: the first window of the first trial through each
    // step on its own (conditioning, features, classifier), after the run.
    {
        let w = decoder.steps_mut().conditioner.windowing();
        let mut raw = ndarray::Array2::<f64>::zeros((w.len, channels));
        let mut at = 8;
        for mut row in raw.rows_mut() {
            for v in row.iter_mut() {
                let b = SAMPLES
                    .get(at..at + 8)
                    .unwrap_or_else(|| fail("samples", "short"));
                *v = f64::from_le_bytes(b.try_into().unwrap_or([0; 8]));
                at += 8;
            }
        }
        let mut conditioned = ndarray::Array2::<f64>::zeros((channels, w.len));
        let steps = decoder.steps_mut();
        let mut features = alloc::vec![0.0f64; steps.features.len()];
        let t = cortex_m::peripheral::SYST::get_current();
        cal.condition(raw.view(), conditioned.view_mut())
            .unwrap_or_else(|e| fail("conditioning", e));
        let conditioning = ticks(t);
        let t = cortex_m::peripheral::SYST::get_current();
        steps
            .features
            .extract(conditioned.view(), &mut features)
            .unwrap_or_else(|e| fail("features", e));
        let extracting = ticks(t);
        let t = cortex_m::peripheral::SYST::get_current();
        let _ = steps.classify.decide(&mut features);
        let classifying = ticks(t);
        hprintln!(
            "step_ticks conditioning {} features {} classifier {}",
            conditioning,
            extracting,
            classifying
        );
    }
    hprintln!("decisions {}", decisions);
    hprintln!("spec_bytes {}", SPEC.len());
    hprintln!("heap_bytes {}", HEAP_BYTES);
    hprintln!("heap_decoder_bytes {}", heap_decoder);
    hprintln!("heap_peak_bytes {}", HEAP.peak.load(Ordering::Relaxed));
    hprintln!("stack_bytes {}", stack_used(stack_bottom));
    hprintln!("ticks_per_1m_instructions {}", calibration);
    debug::exit(debug::EXIT_SUCCESS);
    halt()
}
