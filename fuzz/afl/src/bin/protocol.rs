//! AFL++ target `protocol`: see `myograsp::fuzzing::protocol`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::protocol(data));
}
