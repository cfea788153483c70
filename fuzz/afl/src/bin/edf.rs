//! AFL++ target `edf`: see `myograsp::fuzzing::edf`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::edf(data));
}
