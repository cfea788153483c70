//! AFL++ target `frame`: see `myograsp::fuzzing::frame`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::frame(data));
}
