//! AFL++ target `filters`: see `myograsp::fuzzing::filters`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::filters(data));
}
