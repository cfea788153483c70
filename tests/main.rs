//! The integration tests, as one test binary: each module is one concern (its own file
//! beside this one), and they share `common`. Linking one binary instead of one per file is
//! most of what a clean build of the tests costs. `no_alloc` (a counting global allocator)
//! and `memory_bound` (the peak RSS of child processes) measure the whole process, so they
//! stay binaries of their own; so does `embedded`, whose firmware build and QEMU run would
//! load both cores while the timing-sensitive serial-link tests here run (cargo runs test
//! binaries one after another).

mod common;

mod architecture;
mod bad_input;
mod cli_bench;
mod cli_demo;
mod cli_features;
mod cli_train_eval;
mod control;
mod cross_session;
mod decoder;
mod docs_config;
mod dwt_golden;
mod edf;
mod figures;
mod filter_golden;
mod fuzz_corpus;
mod hand_link;
mod hand_safety;
mod hostile_inputs;
mod io_selection;
mod lda;
mod libemg_golden;
mod libemg_listeners;
mod openbci;
mod probability_golden;
mod properties;
mod record_screen;
mod record_session;
mod stream_faults;
mod stream_hand;
mod stream_replay;
mod stream_serial;
mod stream_udp;
mod train_progress;
mod train_uci;
mod uci_features;
