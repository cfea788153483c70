//! AFL++ target `mat`: see `myograsp::fuzzing::mat`.
fn main() {
    afl::fuzz!(|data: &[u8]| myograsp::fuzzing::mat(data));
}
