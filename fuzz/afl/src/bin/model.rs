//! AFL++ target `model`: see `myograsp::fuzzing::model`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::model(data));
}
