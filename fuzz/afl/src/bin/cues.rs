//! AFL++ target `cues`: see `myograsp::fuzzing::cues`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::cues(data));
}
