//! AFL++ target `decisions`: see `myograsp::fuzzing::decisions`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::decisions(data));
}
